# Success against the pixel noise: sigma in {0, 0.1, 0.25, 0.5, 1.0} px on every measured
# coordinate (30 Hz sampled camera, no calibration error), for four measurement chains, each
# with NF and IBVS, on paired samples (every cell runs the same 40 starts):
#   points4       the paper's 4 points over 8 cm (paper camera, 1267.5 px focal length, 512 x 512)
#   board         a 2 x 2 tag36h11 board over the same 8 cm (16 corners, N-point homography)
#   board_filter  the board with the Kalman feature filter
#   lab_board     a D435-like camera (640 x 480, 615 px) with a 2 x 2 board over 16 cm (built-in lab_board)
#
#   nfvs-drake montecarlo examples/campaigns/noise_sweep.yaml --out out/noise_sweep --workers 2
name: noise_sweep
description: >
  Success vs pixel noise sigma (0, 0.1, 0.25, 0.5, 1 px) for the paper's 4 points, a 2 x 2
  AprilTag board over the same 8 cm (without and with the Kalman feature filter) and a lab camera
  with a board that fits its view; NF and IBVS; 40 orbit starts of 0-90 deg about random axes per
  cell (the same in every cell).
scenario: task4
overlay: |
  gains: {k2: 4.0e-05}
  speed_limits: {planner_v_max_mps: 0.15, planner_omega_max_radps: 0.4, z1_star_max_m: 0.6,
                 twist_v_max_mps: 0.3, twist_omega_max_radps: 0.8}
controllers: [nf, ibvs]
samples: 800
seed: 2027
duration_s: 20.0
success_threshold_px: 1.0
camera_frame_rate_hz: 30.0
initial_pose:
  mode: orbit
  rotation_deg: [0.0, 90.0]
  axis: uniform
  feature_margin_px: 10.0
perturbations:
  pixel_noise_levels_px: [0.0, 0.1, 0.25, 0.5, 1.0]
variants:
  - {name: points4}
  - {name: board, overlay: "target: {kind: apriltag_board}"}
  - name: board_filter
    overlay: |
      target: {kind: apriltag_board}
      measurement_filter: {kind: kalman}
  - {name: lab_board, scenario: lab_board}
