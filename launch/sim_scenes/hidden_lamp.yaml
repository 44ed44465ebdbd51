# The default scene with one more lamp that the camera (1.4 m high) never sees: on top of the
# cabinet, shining at the ceiling. Its light reaches the camera only off the ceiling and walls.
# Mesh: hidden_lamp.ply (relume sim-mesh launch/sim_scenes/hidden_lamp.yaml ...).
base: ../default_scene/scene.yaml
parts:
  - name: cabinet_lamp
    quad: {corner_m: [1.5, 1.3, 1.805], edge_u_m: [0.4, 0, 0], edge_v_m: [0, 0.8, 0]}
    albedo: [0, 0, 0]
    emission: [12, 11, 9]
