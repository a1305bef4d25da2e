# Rotation sweep: 300 free-flying starts turned up to 150 deg about random axes, orbiting the
# target centroid (the camera keeps facing the board), every start feasible (all features
# >= 10 px inside the image, camera on the board's printed side and not grazing it);
# NF, IBVS, PBVS and 2.5D on the same samples.
#
#   nfvs-drake montecarlo examples/campaigns/rotation_sweep.yaml --out out/rotation_sweep --workers 2
name: rotation_sweep
description: >
  300 orbit starts with initial rotations of 0-150 deg about uniformly random axes (task-4 base
  scenario: paper gains of section 5.4 with the planner time-scaled to 0.15 m/s and 0.4 rad/s and
  the twist saturated at 0.3 m/s and 0.8 rad/s, adaptation gain k2 / 100 as on the iiwa), ideal
  continuous camera, exact calibration, ẑ1*(0) = 0.75 z1*.
scenario: task4
overlay: |
  gains: {k2: 4.0e-05}
  speed_limits: {planner_v_max_mps: 0.15, planner_omega_max_radps: 0.4, z1_star_max_m: 0.6,
                 twist_v_max_mps: 0.3, twist_omega_max_radps: 0.8}
controllers: [nf, ibvs, pbvs, 2.5d]
samples: 300
seed: 2026
duration_s: 20.0
success_threshold_px: 1.0
initial_pose:
  mode: orbit
  rotation_deg: [0.0, 150.0]
  axis: uniform
  feature_margin_px: 10.0
