# Learns a room's light with no prior mesh: the mesh is fused from the same frames as they come
# (mesh_fusion), and the ray-caster takes each new mesh as it is published. The models keep their
# place in the world when the mesh under them is replaced.
#   relume run launch/fuse_learn.yaml dataset=../shared/data/room_a out=/tmp/fuse_learn
# Written to out/: models.bin, mesh.ply (the final fused mesh), feedback and confidence images.
mode: lockstep
args:
  dataset: {doc: "dataset folder (TUM or 7-Scenes layout) with poses"}
  out: {default: out/fuse_learn}
  calibration: {default: ""}
  voxel_m: {default: 0.01}
  publish_every: {default: 10, doc: "fused frames between two meshes the ray-caster takes"}
  feedback_every: {default: 10, doc: "write every n-th feedback image; 0 = none"}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), calibration: $(arg calibration)}
  - type: mesh_fusion
    name: fusion
    params: {voxel_m: $(arg voxel_m), publish_every: $(arg publish_every), out: $(arg out)/mesh.ply}
  - type: raycaster
    name: raycaster
    params: {mesh_topic: true}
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
