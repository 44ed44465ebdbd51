# The default scene with a small indicator LED on the east wall: it saturates the camera, but
# gives the room too little light for its radiance to be measured.
# Mesh: faint_led.ply (relume sim-mesh launch/sim_scenes/faint_led.yaml ...).
base: ../default_scene/scene.yaml
parts:
  - name: led
    quad: {corner_m: [1.995, 0.5, 1.2], edge_u_m: [0, 0, 0.12], edge_v_m: [0, 0.12, 0]}
    albedo: [0, 0, 0]
    emission: [1.6, 1.6, 1.6]
