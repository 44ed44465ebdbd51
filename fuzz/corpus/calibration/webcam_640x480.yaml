%YAML:1.0
---
# Generic 640x480 webcam (about 56 degrees horizontal field of view); calibrate yours with OpenCV and replace
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 600.0, 0., 319.5, 0., 600.0, 239.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
depth_scale: 1000.0
color_response: "srgb"
exposure: 1.0
