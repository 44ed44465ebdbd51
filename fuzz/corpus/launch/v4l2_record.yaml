# Captures a V4L2 camera into the recorder, so that the session can be replayed headless later:
#   relume run launch/v4l2_record.yaml device=/dev/video0 out=/tmp/v
#   relume run launch/replay_record.yaml dataset=/tmp/v out=/tmp/copy
mode: realtime
args:
  device: {default: /dev/video0, doc: "V4L2 colour device"}
  out: {doc: "folder to record into"}
  width: {default: 640}
  height: {default: 480}
  fps: {default: 30}
  frames: {default: 0, doc: "frames to capture; 0 = until Ctrl-C"}
  depth_device: {default: "", doc: "optional Z16 depth device"}
  calibration: {default: "$(dirname)/../calib/webcam_640x480.yaml", doc: "camera calibration"}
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
  - type: recorder
    name: recorder
    params: {out: $(arg out), record_poses: false}
