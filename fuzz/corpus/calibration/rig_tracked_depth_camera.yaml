%YAML:1.0
---
# A 7-Scenes-like log whose poses are the depth camera's: the colour camera placed on the rig
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 585.0, 0., 320.0, 0., 585.0, 240.0, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
depth_scale: 1000.0
color_response: "srgb"
exposure: 1.0
tracked_from_color: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 0.9999862922, 0., -0.0052359638, -0.025, 0., 1., 0., 0., 0.0052359638, 0., 0.9999862922, 0., 0., 0., 0., 1. ]
color_from_depth: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 0.9999862922, 0., 0.0052359638, 0.025, 0., 1., 0., 0., -0.0052359638, 0., 0.9999862922, 0., 0., 0., 0., 1. ]
depth_camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 585.0, 0., 320.0, 0., 585.0, 240.0, 0., 0., 1. ]
