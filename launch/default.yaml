# The main job on the embedded default scene: needs no hardware and no download.
#   relume run launch/default.yaml out=out/default
# A simulated RGB-D camera circles a lamp-lit furnished room (launch/default_scene/room.ply);
# each frame is ray-cast onto the room's mesh and learned from online. The job writes the
# live-feedback estimates, the learned models, and the simulated sequence itself (TUM layout,
# replayable with launch/replay_record.yaml or launch/learn.yaml).
mode: lockstep
args:
  out: {default: out/default, doc: "output folder"}
  frames: {default: 60, doc: "frames to simulate"}
  mesh: {default: "$(dirname)/default_scene/room.ply"}
nodes:
  - type: sim_camera
    name: camera
    params: {mesh: $(arg mesh), frames: $(arg frames)}
  - type: raycaster
    name: raycaster
    params: {mesh: $(arg mesh)}
  - type: illumination_learner
    name: learner
    params: {feedback_every: 10, save: $(arg out)/models.bin}
  - type: image_writer
    name: feedback_writer
    params: {pattern: "$(arg out)/feedback/{name}_{seq:04}.exr"}
    remap: {image: feedback}
  - type: recorder
    name: recorder
    params: {out: $(arg out)/sequence}
