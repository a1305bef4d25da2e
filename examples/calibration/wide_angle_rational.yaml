# A wide-angle lens calibrated with OpenCV's CALIB_RATIONAL_MODEL (8 coefficients), ROS format.
image_width: 640
image_height: 480
camera_name: wide_angle
camera_matrix:
  rows: 3
  cols: 3
  data: [420.0, 0.0, 321.2, 0.0, 420.5, 238.9, 0.0, 0.0, 1.0]
distortion_model: rational_polynomial
distortion_coefficients:
  rows: 1
  cols: 8
  data: [0.41, -0.07, 0.0006, -0.0004, 0.002, 0.74, -0.03, 0.01]
