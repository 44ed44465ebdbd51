%YAML:1.0
---
# Reference room (Blender Cycles, shared/data/room_a); pixel centres at integer coordinates
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 426.666667, 0., 319.5, 0., 426.666667, 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
depth_scale: 5000.0
color_response: "srgb"
exposure: 1.0
