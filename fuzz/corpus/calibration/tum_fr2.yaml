%YAML:1.0
---
# TUM RGB-D freiburg2 (Kinect), published colour intrinsics and distortion; depth is registered to colour
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 520.9, 0., 325.1, 0., 521.0, 249.7, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.2312, -0.7849, -0.0033, -0.0001, 0.9172 ]
depth_scale: 5000.0
color_response: "srgb"
exposure: 1.0
