# The default scene with its lamp at 0.3 and its window at 0.5 times their power: both still
# saturate the camera (radiance > 1). Mesh: ../default_scene/room.ply.
base: base.yaml
parts:
  - name: window
    emission: [1.3, 1.45, 1.7]
  - name: lamp
    emission: [6, 5.4, 4.5]

---base---
# The embedded default scene: a 4 x 5 x 2.6 m room with a ceiling lamp, a window, a checker
# floor, a striped poster wall, a table, a cabinet and a crate. sim_camera path-traces it;
# room.ply beside it is the same geometry without materials, for the ray-caster and tracker
# (tests/render/sim_test.cpp checks that the two agree).
parts:
  - name: floor
    quad: {corner_m: [-2, -2.5, 0], edge_u_m: [4, 0, 0], edge_v_m: [0, 5, 0]}
    albedo: [0.75, 0.72, 0.65]
    texture: {type: checker, size_m: 0.5, albedo2: [0.25, 0.22, 0.2]}
  - name: ceiling
    quad: {corner_m: [-2, -2.5, 2.6], edge_u_m: [0, 5, 0], edge_v_m: [4, 0, 0]}
    albedo: [0.8, 0.8, 0.8]
  - name: wall_south
    quad: {corner_m: [-2, -2.5, 0], edge_u_m: [0, 0, 2.6], edge_v_m: [4, 0, 0]}
    albedo: [0.7, 0.45, 0.35]
  - name: wall_north
    quad: {corner_m: [-2, 2.5, 0], edge_u_m: [4, 0, 0], edge_v_m: [0, 0, 2.6]}
    albedo: [0.55, 0.65, 0.75]
  - name: wall_west_poster
    quad: {corner_m: [-2, -2.5, 0], edge_u_m: [0, 5, 0], edge_v_m: [0, 0, 2.6]}
    albedo: [0.85, 0.85, 0.8]
    texture: {type: stripes, size_m: 0.12, axis: y, albedo2: [0.2, 0.3, 0.55]}
  - name: wall_east
    quad: {corner_m: [2, -2.5, 0], edge_u_m: [0, 0, 2.6], edge_v_m: [0, 5, 0]}
    albedo: [0.6, 0.7, 0.5]
  - name: window
    quad: {corner_m: [-1.0, 2.495, 1.0], edge_u_m: [1.4, 0, 0], edge_v_m: [0, 0, 1.0]}
    albedo: [0, 0, 0]
    emission: [2.6, 2.9, 3.4]
  - name: lamp_fixture
    box: {min_m: [-0.27, -0.27, 2.505], max_m: [0.27, 0.27, 2.6]}
    albedo: [0.8, 0.8, 0.8]
  - name: lamp
    quad: {corner_m: [-0.25, -0.25, 2.5], edge_u_m: [0, 0.5, 0], edge_v_m: [0.5, 0, 0]}
    albedo: [0, 0, 0]
    emission: [20, 18, 15]
  - name: table
    box: {min_m: [-0.6, -0.4, 0.0], max_m: [0.6, 0.4, 0.75]}
    albedo: [0.6, 0.45, 0.3]
  - name: cabinet
    box: {min_m: [1.4, 1.2, 0.0], max_m: [2.0, 2.3, 1.8]}
    albedo: [0.5, 0.3, 0.25]
    texture: {type: checker, size_m: 0.1, albedo2: [0.35, 0.2, 0.15]}
  - name: crate
    box: {min_m: [-1.8, -2.2, 0.0], max_m: [-1.3, -1.7, 0.5]}
    albedo: [0.65, 0.55, 0.35]
