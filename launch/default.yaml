# The main job on the embedded default scene: needs no hardware and no download.
#   relume run launch/default.yaml out=out/default
# A simulated RGB-D camera path-traces a furnished room with a ceiling lamp and a window
# (launch/default_scene/scene.yaml). Each frame is ray-cast onto the room's mesh and learned
# from online; the lamp and the window saturate the camera, and the emitter fitter recovers their
# radiance from the light the room reflects. For the first learn_frames frames the camera looks
# round the room; then it circles the table, and the AR renderer composites three virtual
# objects (default_scene/objects.yaml) into its frames with the light learned so far, sampling
# the emitters for their shadows. Written to out/:
#   ar/ar_NNNN.png       the AR frames;            ar_summary.json  timings, emitters, rho
#   feedback/*.exr       live-feedback estimates, and their confidence ("scan here next", 0..1)
#   models.bin           the learned models
#   sequence/            the simulated RGB-D sequence itself (TUM layout, replayable)
mode: lockstep
args:
  out: {default: out/default, doc: "output folder"}
  frames: {default: 48, doc: "frames to simulate"}
  learn_frames: {default: 24, doc: "frames before the AR renderer starts"}
  spp: {default: 2, doc: "AR samples per pixel"}
  scene: {default: "$(dirname)/default_scene/scene.yaml"}
  mesh: {default: "$(dirname)/default_scene/room.ply"}
  objects: {default: "$(dirname)/default_scene/objects.yaml"}
nodes:
  - type: sim_camera
    name: camera
    params: {scene: $(arg scene), frames: $(arg frames), learn_frames: $(arg learn_frames)}
  - type: raycaster
    name: raycaster
    params: {mesh: $(arg mesh)}
  - type: illumination_learner
    name: learner
    params: {feedback_every: 8, save: $(arg out)/models.bin}
  - type: emitter_fitter
    name: emitters
    params: {mesh: $(arg mesh)}
    remap: {lit: lit_snapshot}
  - type: virtual_scene_loader
    name: objects
    params: {file: $(arg objects)}
  - type: ar_renderer
    name: ar
    params: {mesh: $(arg mesh), spp: $(arg spp), start_seq: $(arg learn_frames), summary: $(arg out)/ar_summary.json}
    remap: {snapshot: lit_snapshot}
  - type: image_writer
    name: ar_writer
    params: {pattern: "$(arg out)/ar/ar_{seq:04}.png"}
  - type: image_writer
    name: feedback_writer
    params: {pattern: "$(arg out)/feedback/{name}_{seq:04}.exr"}
    remap: {image: feedback}
  - type: image_writer
    name: confidence_writer
    params: {pattern: "$(arg out)/feedback/{name}_{seq:04}.exr"}
    remap: {image: confidence}
  - type: recorder
    name: recorder
    params: {out: $(arg out)/sequence}
