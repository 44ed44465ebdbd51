# Virtual objects for the default demo, on the table of scene.yaml (top at z = 0.75 m).
objects:
  - name: mirror_ball
    primitive: {sphere: {radius_m: 0.1, segments: 64}}
    translation_m: [0.25, 0.05, 0.85]
    material: {type: mirror, albedo: [0.95, 0.95, 0.95]}
  - name: plaster_cube
    primitive: {box: {size_m: [0.16, 0.16, 0.16]}}
    translation_m: [-0.2, -0.1, 0.83]
    rotation_rpy_deg: [0, 0, 30]
    material: {type: diffuse, albedo: [0.85, 0.8, 0.7]}
  - name: gold_ball
    primitive: {sphere: {radius_m: 0.07, segments: 48}}
    translation_m: [-0.05, 0.2, 0.82]
    material: {type: glossy, albedo: [0.95, 0.7, 0.3], roughness: 0.3, metallic: 1.0}
