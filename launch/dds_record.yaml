# Receives frames and poses as ROS 2 topics over Fast DDS (from launch/dds_publish.yaml, or a
# ROS 2 camera driver with pose_topic="" durability=volatile) into the TUM-layout recorder, and
# exits after `frames` frames (0: when the publisher leaves):
#   relume run launch/dds_record.yaml out=/tmp/received frames=90
mode: lockstep
args:
  out: {doc: "folder to record into"}
  frames: {default: 0, doc: "frames to receive; 0 = until the publisher leaves"}
  calibration: {default: "", doc: "calibration file; empty = from the camera info"}
  domain_id: {default: 0}
  durability: {default: transient_local, doc: "transient_local (frames written before the match too) or volatile (a ROS 2 driver's default)"}
  reliability: {default: reliable, doc: "reliable or best_effort"}
  depth: {default: 30, doc: "history depth (a second of frames: a reliable KEEP_LAST writer overwrites what is not yet acknowledged); 0 = keep all"}
  pose_topic: {default: /camera/pose, doc: "empty = no poses"}
  wait_s: {default: 30, doc: "how long to wait for a publisher"}
  on_publisher_lost: {default: stop, doc: "stop or wait"}
nodes:
  - type: dds_subscriber
    name: subscriber
    params: {domain_id: $(arg domain_id), durability: $(arg durability), reliability: $(arg reliability), depth: $(arg depth), frames: $(arg frames), calibration: $(arg calibration), pose_topic: $(arg pose_topic), wait_for_publisher_s: $(arg wait_s), on_publisher_lost: $(arg on_publisher_lost)}
  - type: recorder
    name: recorder
    params: {out: $(arg out)}
