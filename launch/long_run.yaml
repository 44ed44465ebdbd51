# A soak run: the sim camera circles the default room for `frames` frames through ray-casting,
# learning and AR, with nothing written but models.bin at the end. bench/long_run.sh runs it,
# samples the process's memory, and reads each node's latency per window of 1000 calls from the
# statistics file, so that growth with frames (rather than with new surface) and latency drift
# show up.
#   relume run launch/long_run.yaml frames=10000 out=out/long --stats out/long/stats.json
mode: lockstep
args:
  out: {default: out/long_run, doc: "output folder"}
  frames: {default: 10000, doc: "frames to simulate"}
  width: {default: 160, doc: "image width, px (height is 3/4 of it)"}
  height: {default: 120}
  focal_px: {default: 130}
  scene: {default: "$(dirname)/default_scene/scene.yaml"}
  mesh: {default: "$(dirname)/default_scene/room.ply"}
  objects: {default: "$(dirname)/default_scene/objects.yaml"}
  memory_budget_mb: {default: 0, doc: "the learner's memory budget, MB; 0 = no limit"}
nodes:
  - type: sim_camera
    name: camera
    params: {scene: $(arg scene), frames: $(arg frames), learn_frames: 60, width: $(arg width),
             height: $(arg height), focal_px: $(arg focal_px), spp: 1, max_bounces: 2}
  - type: raycaster
    name: raycaster
    params: {mesh: $(arg mesh)}
  - type: illumination_learner
    name: learner
    params: {feedback_every: 0, memory_budget_mb: $(arg memory_budget_mb), save: $(arg out)/models.bin}
  - type: emitter_fitter
    name: emitters
    params: {mesh: $(arg mesh)}
    remap: {lit: lit_snapshot}
  - type: virtual_scene_loader
    name: objects
    params: {file: $(arg objects)}
  - type: ar_renderer
    name: ar
    params: {mesh: $(arg mesh), spp: 1, start_seq: 60}
    remap: {snapshot: lit_snapshot}
