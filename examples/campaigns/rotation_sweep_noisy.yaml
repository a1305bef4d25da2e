# The rotation sweep's samples (same seed, same poses) with a sampled camera: 30 Hz frames,
# sigma = 0.5 px Gaussian noise on every coordinate, and focal lengths 5 % too long in the A the
# planner and controller use (the camera keeps the true A). NF only.
#
#   nfvs-drake montecarlo examples/campaigns/rotation_sweep_noisy.yaml --out out/rotation_sweep_noisy --workers 2
name: rotation_sweep_noisy
description: >
  rotation_sweep's 300 orbit starts (0-150 deg, random axes) for NF with a 30 Hz sampled camera,
  0.5 px pixel noise and a 5 % focal-length error; success judged on the true features.
scenario: task4
overlay: |
  gains: {k2: 4.0e-05}
  speed_limits: {planner_v_max_mps: 0.15, planner_omega_max_radps: 0.4, z1_star_max_m: 0.6,
                 twist_v_max_mps: 0.3, twist_omega_max_radps: 0.8}
controllers: [nf]
samples: 300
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
