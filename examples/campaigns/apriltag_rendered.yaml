# Rendered AprilTag board on the free-flying camera: every sample renders its frames with
# RgbdSensor (RenderEngineVtk), detects the 2 x 2 tag36h11 board with the AprilTag library and
# servos on the N-point homography's features. Orbit starts 0-120 deg about random axes (the
# board seen at most 60 deg from its normal, where the detector reads it),
# focal lengths up to 3 % off (u and v independently) in the planner's and controller's A.
#
#   nfvs-drake montecarlo examples/campaigns/apriltag_rendered.yaml --out out/apriltag_rendered --workers 2
name: apriltag_rendered
description: >
  apriltag_free (rendered RgbdSensor frames of a 2 x 2 AprilTag board, free-flying camera) from
  50 orbit starts of 0-120 deg about random axes, with independent u/v focal-length errors of
  up to 3 %; success judged on the true features.
scenario: apriltag_free
controllers: [nf]
samples: 50
seed: 2026
duration_s: 20.0
success_threshold_px: 1.0
initial_pose:
  mode: orbit
  rotation_deg: [0.0, 120.0]
  axis: uniform
  feature_margin_px: 10.0
  max_view_angle_deg: 60.0
perturbations:
  focal_length_error: [-0.03, 0.03]
