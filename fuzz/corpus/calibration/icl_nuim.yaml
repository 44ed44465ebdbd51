%YAML:1.0
---
# ICL-NUIM living room / office, TUM-compatible release (the raw POV-Ray files use fy = -480)
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 481.20, 0., 319.5, 0., 480.00, 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
depth_scale: 5000.0
color_response: "srgb"
exposure: 1.0
