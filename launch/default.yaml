# The main job on the embedded default scene: needs no hardware and no download.
#   relume run launch/default.yaml out=out/default
# A synthetic camera feeds a recorder, which writes a TUM RGB-D sequence that dataset_replay
# can play back.
mode: lockstep
args:
  out: {default: out/default, doc: "output folder"}
  frames: {default: 30, doc: "frames to generate"}
nodes:
  - type: test_pattern_camera
    name: camera
    params: {frames: $(arg frames)}
  - type: recorder
    name: recorder
    params: {out: $(arg out)/sequence}
