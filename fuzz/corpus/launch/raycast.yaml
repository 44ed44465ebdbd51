# Ray-casts every frame of a recorded sequence onto its mesh with ground-truth poses and reports
# the per-reason rejection counts:
#   relume run launch/raycast.yaml dataset=../shared/data/room_a
mode: lockstep
args:
  dataset: {doc: "dataset folder (TUM or 7-Scenes layout)"}
  mesh: {default: "$(arg dataset)/mesh/scene.ply"}
  calibration: {default: ""}
  pixel_stride: {default: 1}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), calibration: $(arg calibration)}
  - type: raycaster
    name: raycaster
    params: {mesh: $(arg mesh), pixel_stride: $(arg pixel_stride)}
