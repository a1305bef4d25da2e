# A ROS camera_info file (camera_calibration_parsers format, as `rosrun camera_calibration
# cameracalibrator.py` writes it) for a D435-like colour camera, 640 x 480, plumb_bob lens.
#   nfvs-drake run lab_board --camera-info examples/calibration/lab_camera_ros.yaml
image_width: 640
image_height: 480
camera_name: lab_color
camera_matrix:
  rows: 3
  cols: 3
  data: [615.2, 0.0, 319.6, 0.0, 614.7, 240.3, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.118, 0.094, 0.00091, -0.00062, -0.031]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [603.1, 0.0, 319.2, 0.0, 0.0, 605.4, 240.6, 0.0, 0.0, 0.0, 1.0, 0.0]
