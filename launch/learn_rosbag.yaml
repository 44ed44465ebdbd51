# Learns a room's light online from a ROS 1 bag with poses, as launch/learn.yaml does from a
# folder, and writes the live-feedback and confidence images and the learned models:
#   relume run launch/learn_rosbag.yaml bag=room.bag mesh=room.ply out=/tmp/learn
# tracking=mesh_icp corrects the bag's poses against the mesh first, as in learn.yaml.
mode: lockstep
args:
  bag: {doc: "ROS 1 bag file"}
  mesh: {doc: "the room's mesh (PLY, OBJ, ...)"}
  out: {default: out/learn_rosbag}
  calibration: {default: "", doc: "calibration file; empty = from info_topic"}
  color_topic: {default: /camera/rgb/image_color}
  depth_topic: {default: /camera/depth/image}
  info_topic: {default: /camera/rgb/camera_info}
  pose_topic: {default: "", doc: "geometry_msgs/PoseStamped topic; empty = poses from /tf"}
  world_frame: {default: world}
  camera_frame: {default: ""}
  pixel_stride: {default: 1}
  shutter_s: {default: 0, doc: "the colour camera's exposure time, s: samples its motion blurs count less (a frame's reported exposure where it has one); 0 = off"}
  feedback_every: {default: 10, doc: "write every n-th feedback image; 0 = none"}
  tracking: {default: passthrough, doc: "passthrough (the bag's poses as given) or mesh_icp"}
  tracking_prior: {default: refine, doc: "with mesh_icp: refine (each given pose corrected against the mesh) or first (seeded by the first pose, then tracked)"}
nodes:
  - type: rosbag_replay
    name: replay
    params: {bag: $(arg bag), calibration: $(arg calibration), color_topic: $(arg color_topic), depth_topic: $(arg depth_topic), info_topic: $(arg info_topic), pose_topic: $(arg pose_topic), world_frame: $(arg world_frame), camera_frame: $(arg camera_frame)}
    remap: {pose: given_pose}
  - type: pose_tracker
    name: tracker
    params: {mode: $(arg tracking), mesh: $(arg mesh), prior: $(arg tracking_prior)}
    remap: {prior: given_pose}
  - type: raycaster
    name: raycaster
    params: {mesh: $(arg mesh), pixel_stride: $(arg pixel_stride), shutter_s: $(arg shutter_s)}
  - type: illumination_learner
    name: learner
    params: {feedback_every: $(arg feedback_every), save: $(arg out)/models.bin}
  - type: image_writer
    name: feedback_writer
    params: {pattern: "$(arg out)/feedback_{seq:04}.png"}
    remap: {image: feedback}
  - type: image_writer
    name: confidence_writer
    params: {pattern: "$(arg out)/confidence_{seq:04}.png"}
    remap: {image: confidence}
