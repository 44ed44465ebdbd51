mode: lockstep
args:
  out: {default: /tmp/relume, doc: "where"}
  n: 3
include:
  - file: inc.yaml
    args: {frames: $(arg n)}
nodes:
  - type: recorder
    name: rec
    params: {path: $(arg out)/rec, dir: $(dirname)}
    remap: {frame: camera/rgbd}
    queues: {frame: {policy: keep_last, capacity: 2}}
---include---
args:
  frames: {doc: "required"}
nodes:
  - type: test_pattern_camera
    params: {frames: $(arg frames), env: "$(env HOME)"}
