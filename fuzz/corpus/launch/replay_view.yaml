# Replays a recording (TUM RGB-D or 7-Scenes layout) in real time into a live viewer window.
#   relume run launch/replay_view.yaml dataset=/tmp/r
mode: realtime
args:
  dataset: {doc: "dataset folder to replay"}
  rate: {default: 1.0, doc: "playback speed factor"}
  calibration: {default: "", doc: "calibration file; empty = <dataset>/calib/camera.yaml"}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), rate: $(arg rate), calibration: $(arg calibration)}
  - type: viewer
    name: viewer
    params: {source: frame, title: "relume replay"}
