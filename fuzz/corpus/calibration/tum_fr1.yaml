%YAML:1.0
---
# TUM RGB-D freiburg1 (Kinect), published colour intrinsics and distortion; depth is registered to colour
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 517.3, 0., 318.6, 0., 516.5, 255.3, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.2624, -0.9531, -0.0054, 0.0026, 1.1633 ]
depth_scale: 5000.0
color_response: "srgb"
exposure: 1.0
