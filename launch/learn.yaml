# Learns a room's light online from a recorded sequence with its poses, writes the live-feedback
# and confidence ("scan here next") images and saves the learned models:
#   relume run launch/learn.yaml dataset=../shared/data/room_a out=/tmp/learn
# A log whose poses drift or lag (a SLAM system's, odometry) has them corrected against the mesh
# first with tracking=mesh_icp (each given pose refined by frame-to-mesh ICP).
mode: lockstep
args:
  dataset: {doc: "dataset folder (TUM or 7-Scenes layout) with mesh/scene.ply"}
  mesh: {default: "$(arg dataset)/mesh/scene.ply"}
  out: {default: out/learn}
  calibration: {default: ""}
  pixel_stride: {default: 1}
  shutter_s: {default: 0, doc: "the colour camera's exposure time, s: samples its motion blurs count less (a frame's reported exposure where it has one); 0 = off"}
  adaptive_bandwidth: {default: true}
  feedback_every: {default: 10, doc: "write every n-th feedback image; 0 = none"}
  feedback_stride: {default: 1, doc: "feedback and confidence queried every n-th pixel"}
  tracking: {default: passthrough, doc: "passthrough (the log's poses as given) or mesh_icp"}
  tracking_prior: {default: refine, doc: "with mesh_icp: refine (each given pose corrected against the mesh) or first (seeded by the first pose, then tracked)"}
nodes:
  - type: dataset_replay
    name: replay
    params: {path: $(arg dataset), calibration: $(arg calibration)}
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
    params: {adaptive_bandwidth: $(arg adaptive_bandwidth), feedback_every: $(arg feedback_every), feedback_stride: $(arg feedback_stride), save: $(arg out)/models.bin}
  - type: image_writer
    name: feedback_writer
    params: {pattern: "$(arg out)/feedback_{seq:04}.png"}
    remap: {image: feedback}
  - type: image_writer
    name: confidence_writer
    params: {pattern: "$(arg out)/confidence_{seq:04}.png"}
    remap: {image: confidence}
