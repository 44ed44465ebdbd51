# Tracks a recorded sequence against its mesh with frame-to-mesh ICP, seeded by the first
# ground-truth pose, and writes the estimated trajectory:
#   relume run launch/track.yaml dataset=../shared/data/room_a out=/tmp/track
#   relume tracking-metrics /tmp/track/trajectory.txt ../shared/data/room_a/groundtruth.txt
mode: lockstep
args:
  dataset: {doc: "dataset folder (TUM or 7-Scenes layout)"}
  mesh: {default: "$(arg dataset)/mesh/scene.ply", doc: "room mesh"}
  out: {default: out/track}
  calibration: {default: ""}
  relocalize: {default: false, doc: "search the whole room after a loss (recovers from cuts)"}
  prior: {default: first, doc: "first: seeded by the first pose; refine: corrects every given pose"}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), calibration: $(arg calibration)}
    remap: {pose: groundtruth}
  - type: pose_tracker
    name: tracker
    params: {mode: mesh_icp, mesh: $(arg mesh), prior: $(arg prior), relocalize: $(arg relocalize)}
    remap: {prior: groundtruth}
  - type: trajectory_writer
    name: trajectory
    params: {out: $(arg out)/trajectory.txt}
