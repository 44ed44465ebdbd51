# Replays a ROS 1 bag (a TUM RGB-D .bag as it is, by default) into the TUM-layout recorder, in
# lockstep, so that every relume tool can read it:
#   relume run launch/rosbag_record.yaml bag=rgbd_dataset_freiburg1_desk.bag out=/tmp/desk
# Poses come from /tf (world_frame -> camera_frame) unless pose_topic names a PoseStamped topic.
mode: lockstep
args:
  bag: {doc: "ROS 1 bag file"}
  out: {doc: "folder to record into"}
  calibration: {default: "", doc: "calibration file; empty = from info_topic"}
  color_topic: {default: /camera/rgb/image_color}
  depth_topic: {default: /camera/depth/image}
  info_topic: {default: /camera/rgb/camera_info}
  pose_topic: {default: "", doc: "geometry_msgs/PoseStamped topic; empty = poses from /tf"}
  world_frame: {default: world}
  camera_frame: {default: "", doc: "tf frame of the camera; empty = the colour images' frame_id"}
nodes:
  - type: rosbag_replay
    name: replay
    params: {bag: $(arg bag), calibration: $(arg calibration), color_topic: $(arg color_topic), depth_topic: $(arg depth_topic), info_topic: $(arg info_topic), pose_topic: $(arg pose_topic), world_frame: $(arg world_frame), camera_frame: $(arg camera_frame)}
  - type: recorder
    name: recorder
    params: {out: $(arg out)}
