# The default room with its lamp off, and on the ceiling a small bright spot beside a large dim
# panel: the spot's radiance is ten times the panel's (the window as in the default scene).
# Mesh: spot_and_panel.ply (relume sim-mesh launch/sim_scenes/spot_and_panel.yaml ...).
base: ../default_scene/scene.yaml
parts:
  - name: lamp
    albedo: [0.8, 0.8, 0.8]
    emission: [0, 0, 0]
  - name: spot
    quad: {corner_m: [0.85, 0.85, 2.595], edge_u_m: [0, 0.3, 0], edge_v_m: [0.3, 0, 0]}
    albedo: [0, 0, 0]
    emission: [40, 36, 30]
  - name: panel
    quad: {corner_m: [-1.3, 0.6, 2.595], edge_u_m: [0, 0.6, 0], edge_v_m: [1.2, 0, 0]}
    albedo: [0, 0, 0]
    emission: [4, 3.8, 3.6]
