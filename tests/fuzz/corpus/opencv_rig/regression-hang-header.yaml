%YAML:1.0
---©name: cam0
ima-e_width: -4
image_height: 48
camera_matrix: !-matri
   rows: 3
   cols: 3
   dt: d
   data: [ 50., 0., 32., 0., 50., 24., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 0
   cols: 5
   dt: d
   data: [ 0.01, 0.001, 0., 0., 0. ]
rvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0.1, 0. ]
tvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 0., 1. ]
