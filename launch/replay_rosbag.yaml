# Writes a recorded sequence (TUM RGB-D or 7-Scenes layout) to a ROS 1 bag, with TUM's topics,
# so that ROS tools (rqt_bag, rqt_image_view, RViz) open it and rosbag_replay plays it back:
#   relume run launch/replay_rosbag.yaml dataset=../shared/data/room_a out=/tmp/room_a.bag
mode: lockstep
args:
  dataset: {doc: "dataset folder to replay"}
  out: {doc: "bag file to write"}
  calibration: {default: "", doc: "calibration file; empty = <dataset>/calib/camera.yaml"}
  end: {default: -1, doc: "one past the last frame; -1 = all"}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), calibration: $(arg calibration), end: $(arg end)}
  - type: rosbag_recorder
    name: recorder
    params: {out: $(arg out)}
