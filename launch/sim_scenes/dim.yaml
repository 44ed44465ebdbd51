# The default scene with its lamp at 0.3 and its window at 0.5 times their power: both still
# saturate the camera (radiance > 1). Mesh: ../default_scene/room.ply.
base: ../default_scene/scene.yaml
parts:
  - name: window
    emission: [1.3, 1.45, 1.7]
  - name: lamp
    emission: [6, 5.4, 4.5]
