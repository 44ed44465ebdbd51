# The default scene with its lamp and its window at twice their power.
# Mesh: ../default_scene/room.ply.
base: ../default_scene/scene.yaml
parts:
  - name: window
    emission: [5.2, 5.8, 6.8]
  - name: lamp
    emission: [40, 36, 30]
