# Fuses the room's mesh from a recorded RGB-D sequence with its poses, for a room that has no
# prior mesh (TSDF fusion through Open3D). `relume fuse` runs this file (built into the binary):
#   relume fuse --dataset ../shared/data/room_a --out /tmp/fused.ply
#   relume run launch/fuse.yaml dataset=../shared/data/room_a out=/tmp/fused.ply
# Then learn with it: relume run launch/learn.yaml dataset=... mesh=/tmp/fused.ply, or
# relume evaluate --dataset ... --out ... mesh=/tmp/fused.ply.
mode: lockstep
args:
  dataset: {doc: "dataset folder (TUM or 7-Scenes layout) with poses"}
  out: {doc: "PLY file for the fused mesh"}
  calibration: {default: "", doc: "calibration file; empty = <dataset>/calib/camera.yaml"}
  stride: {default: 1, doc: "fuse every stride-th frame"}
  voxel_m: {default: 0.01}
  sdf_trunc_voxels: {default: 4}
  depth_max_m: {default: 4}
  max_memory_mb: {default: 0, doc: "0 = the memory the machine has available"}
  outlier_k: {default: 0, doc: "PCL statistical outlier removal on depth; 0 = off"}
  outlier_std: {default: 2}
  outlier_stride: {default: 2}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), calibration: $(arg calibration), stride: $(arg stride)}
  - type: mesh_fusion
    name: fusion
    params: {voxel_m: $(arg voxel_m), sdf_trunc_voxels: $(arg sdf_trunc_voxels), depth_max_m: $(arg depth_max_m), max_memory_mb: $(arg max_memory_mb), outlier_k: $(arg outlier_k), outlier_std: $(arg outlier_std), outlier_stride: $(arg outlier_stride), publish_every: 0, out: $(arg out)}
