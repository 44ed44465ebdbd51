# Replays a recorded sequence (TUM RGB-D or 7-Scenes layout) into the recorder, in lockstep, so
# that the output is an exact copy in the TUM layout.
#   relume run launch/replay_record.yaml dataset=../shared/data/room_a out=/tmp/r
mode: lockstep
args:
  dataset: {doc: "dataset folder to replay"}
  out: {doc: "folder to record into"}
  calibration: {default: "", doc: "calibration file; empty = <dataset>/calib/camera.yaml"}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), calibration: $(arg calibration)}
  - type: recorder
    name: recorder
    params: {out: $(arg out)}
