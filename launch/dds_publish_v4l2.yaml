# The sensor side of a split graph on a live V4L2 camera: publishes its frames (no poses: on a
# robot, its own SLAM publishes geometry_msgs/PoseStamped on /camera/pose in the same domain,
# which launch/dds_server.yaml pairs with the frames by stamp):
#   relume run launch/dds_publish_v4l2.yaml device=/dev/video0 depth_device=/dev/video2
mode: realtime
args:
  device: {default: /dev/video0, doc: "V4L2 colour device"}
  width: {default: 640}
  height: {default: 480}
  fps: {default: 30}
  frames: {default: 0, doc: "frames to capture; 0 = until Ctrl-C"}
  depth_device: {default: "", doc: "optional Z16 depth device"}
  calibration: {default: "$(dirname)/../calib/webcam_640x480.yaml", doc: "camera calibration"}
  domain_id: {default: 0}
  reliability: {default: reliable, doc: "reliable or best_effort"}
  depth: {default: 30, doc: "history depth (a second of frames: a reliable KEEP_LAST writer overwrites what is not yet acknowledged); 0 = keep all"}
nodes:
  - type: v4l2_camera
    name: camera
    params:
      device: $(arg device)
      width: $(arg width)
      height: $(arg height)
      fps: $(arg fps)
      frames: $(arg frames)
      depth_device: $(arg depth_device)
      calibration: $(arg calibration)
  - type: dds_publisher
    name: publisher
    params: {domain_id: $(arg domain_id), reliability: $(arg reliability), depth: $(arg depth), publish_poses: false}
