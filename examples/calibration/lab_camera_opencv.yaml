%YAML:1.0
---
# The same calibration as lab_camera_ros.yaml in OpenCV's FileStorage YAML (cv::FileStorage,
# as OpenCV's calibration sample writes it); OpenCV files do not name the model: 5 coefficients
# are plumb_bob, 8 rational_polynomial.
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 615.2, 0., 319.6, 0., 614.7, 240.3, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.118, 0.094, 0.00091, -0.00062, -0.031 ]
