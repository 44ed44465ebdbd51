# The sensor side of a split graph: replays a recorded sequence (TUM RGB-D or 7-Scenes layout) at
# its own rate and publishes its frames and poses as ROS 2 topics over Fast DDS, for
# launch/dds_record.yaml or launch/dds_server.yaml in another process or on another machine, or
# for any ROS 2 tool:
#   relume run launch/dds_publish.yaml dataset=../shared/data/room_a end=90
# It waits up to wait_s for a subscriber on every topic before the first frame.
mode: realtime
args:
  dataset: {doc: "dataset folder to publish"}
  end: {default: -1, doc: "one past the last frame; -1 = all"}
  calibration: {default: "", doc: "calibration file; empty = <dataset>/calib/camera.yaml"}
  rate: {default: 1, doc: "pacing factor on the log's stamps (2 = twice as fast)"}
  domain_id: {default: 0}
  reliability: {default: reliable, doc: "reliable or best_effort"}
  depth: {default: 30, doc: "history depth (a second of frames: a reliable KEEP_LAST writer overwrites what is not yet acknowledged); 0 = keep all"}
  wait_s: {default: 30, doc: "how long to wait for a subscriber"}
  lease_s: {default: 5, doc: "liveliness lease: a subscriber notices this process gone after it"}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), calibration: $(arg calibration), end: $(arg end), rate: $(arg rate)}
  - type: dds_publisher
    name: publisher
    params: {domain_id: $(arg domain_id), reliability: $(arg reliability), depth: $(arg depth), wait_for_subscribers_s: $(arg wait_s), lease_s: $(arg lease_s)}
