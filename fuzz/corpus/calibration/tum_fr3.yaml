%YAML:1.0
---
# TUM RGB-D freiburg3 (Asus Xtion), published intrinsics; images are undistorted
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 535.4, 0., 320.1, 0., 539.2, 247.6, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
depth_scale: 5000.0
color_response: "srgb"
exposure: 1.0
