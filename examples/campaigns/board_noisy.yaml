# The noisy rotation sweep (rotation_sweep_noisy.yaml's 300 starts, 30 Hz camera, sigma = 0.5 px
# on every measured coordinate, focal lengths 5 % too long in the planner's and controller's A)
# on four measurement chains, paired (every variant runs the same 300 starts and noise seeds):
#   points         the paper's 4 points, as rotation_sweep_noisy
#   points_filter  the same with the Kalman feature filter (FeatureKalmanFilter)
#   board          a 2 x 2 tag36h11 board over the same 8 cm: 16 corners, N-point homography
#   board_filter   the board with the filter
#
#   nfvs-drake montecarlo examples/campaigns/board_noisy.yaml --out out/board_noisy --workers 2
name: board_noisy
description: >
  rotation_sweep's 300 orbit starts (0-150 deg, random axes) for NF with a 30 Hz sampled camera,
  0.5 px noise per coordinate and a 5 % focal-length error, on the paper's 4 points and on a
  2 x 2 AprilTag board over the same 8 cm, each without and with the Kalman feature filter;
  success judged on the true features.
scenario: task4
overlay: |
  gains: {k2: 4.0e-05}
  speed_limits: {planner_v_max_mps: 0.15, planner_omega_max_radps: 0.4, z1_star_max_m: 0.6,
                 twist_v_max_mps: 0.3, twist_omega_max_radps: 0.8}
controllers: [nf]
samples: 1200
seed: 2026
duration_s: 20.0
success_threshold_px: 1.0
camera_frame_rate_hz: 30.0
initial_pose:
  mode: orbit
  rotation_deg: [0.0, 150.0]
  axis: uniform
  feature_margin_px: 10.0
perturbations:
  pixel_noise_px: [0.5, 0.5]
  focal_length_error: [0.05, 0.05]
variants:
  - {name: points}
  - {name: points_filter, overlay: "{camera: {sampled: true}, measurement_filter: {kind: kalman}}"}
  - {name: board, overlay: "target: {kind: apriltag_board}"}
  - name: board_filter
    overlay: |
      target: {kind: apriltag_board}
      measurement_filter: {kind: kalman}
