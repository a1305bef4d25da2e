"""Port names that join a station and a servo controller, and the signals a loop logs.

Every station exports the same camera ports, whatever carries the camera and however the
features are measured, so a servo controller never knows which station it drives (and a
hardware interface exporting the same names could stand in for a simulated station):

==========================  =====  ========================================================
station port                size   meaning
==========================  =====  ========================================================
``camera_twist`` (input)    6      commanded twist [v_c m/s; ω_c rad/s] in the camera frame
                                   (the paper's order, not Drake's [ω; v])
``camera.features``         8      px, what the camera measures: the analytic projection
                                   (ideal camera) or the detected markers (rendered)
``camera.features_valid``   1      1 while all four features are measured, else 0
``camera.true_features``    8      px, the analytic projection p_i = A m̄_i / z_i (eq. 8):
                                   ground truth, for metrics only
``camera.pose``             7      X_WC: quaternion (w, x, y, z) of R_WC, then p_WC in m
``camera.point_depths``     4      z_i of the target points in the camera frame, m
==========================  =====  ========================================================

The iiwa station adds ``iiwa.state`` (14: q rad, q̇ rad/s), ``iiwa.torque`` (7, N·m),
``iiwa.desired_state`` (14), ``iiwa.joint_velocity_command`` (7, rad/s), ``iiwa.task_scale``
(1), ``iiwa.requested_joint_speed_fraction`` (1) and ``camera.realised_twist`` (6); with the
rendered camera also ``camera.rgb_image`` and the detector's ``camera.marker_valid`` (4),
``camera.marker_pixel_counts`` (4) and ``camera.frame_time`` (1, s).

A servo controller takes ``features``, ``features_valid`` (and ``point_depths`` only for
IBVS with true depths, a ground-truth check) and gives ``camera_twist``; it exports its
systems' outputs as ``planner.<port>`` and ``controller.<port>``.
"""

CAMERA_TWIST = "camera_twist"
FEATURES = "camera.features"
FEATURES_VALID = "camera.features_valid"
TRUE_FEATURES = "camera.true_features"
CAMERA_POSE = "camera.pose"
POINT_DEPTHS = "camera.point_depths"
STATION_CAMERA_OUTPUTS = (FEATURES, FEATURES_VALID, TRUE_FEATURES, CAMERA_POSE, POINT_DEPTHS)

SERVO_FEATURES = "features"
SERVO_FEATURES_VALID = "features_valid"
SERVO_POINT_DEPTHS = "point_depths"
SERVO_CAMERA_TWIST = "camera_twist"

# Servo outputs a loop re-exports for the run monitor (self-occlusion and planner stalls). The
# monitor reads their values from the two log records (one evaluation each per step, shared
# with the loggers); the named ports stay exported for users.
MONITORED_SERVO_OUTPUTS = ("planner.gamma_d", "planner.navigation_function", "planner.stall_measure",
                           "planner.upsilon_d", "controller.gamma", "planner.log_record", "controller.log_record")

# Signals a loop logs: (log name, "station" | "servo", exported port). Log names are the
# keys of ``log.npz`` and of RunResult.logs.
LOGGED_SIGNALS = [
    ("features", "station", TRUE_FEATURES),
    ("camera_pose", "station", CAMERA_POSE),
    ("point_depths", "station", POINT_DEPTHS),
    ("desired_features", "servo", "planner.desired_features"),
    ("upsilon_d", "servo", "planner.upsilon_d"),
    ("upsilon_d_dot", "servo", "planner.upsilon_d_dot"),
    ("phi", "servo", "planner.navigation_function"),
    ("time_scaling", "servo", "planner.time_scaling"),
    ("desired_camera_twist", "servo", "planner.desired_camera_twist"),
    ("camera_twist", "servo", "controller.camera_twist"),
    ("e_v", "servo", "controller.e_v"),
    ("e_omega", "servo", "controller.e_omega"),
    ("upsilon", "servo", "controller.upsilon"),
    ("alpha1", "servo", "controller.alpha1"),
    ("gamma", "servo", "controller.gamma"),
    ("z1_hat", "servo", "controller.z1_hat"),
    ("n_star", "servo", "planner.n_star"),
    ("gamma_d", "servo", "planner.gamma_d"),
    ("stall_measure", "servo", "planner.stall_measure"),
    ("branch_normal", "servo", "controller.branch_normal"),
    ("n_star_estimator", "servo", "controller.n_star_estimator"),  # the n* estimator state (core/normal_estimation)
    ("applied_camera_twist", "servo", SERVO_CAMERA_TWIST),
]
ARM_LOGGED_SIGNALS = [
    ("joint_state", "station", "iiwa.state"),
    ("joint_torque", "station", "iiwa.torque"),
    ("joint_desired_state", "station", "iiwa.desired_state"),
    ("task_scale", "station", "iiwa.task_scale"),
    ("requested_joint_speed_fraction", "station", "iiwa.requested_joint_speed_fraction"),
    ("realised_camera_twist", "station", "camera.realised_twist"),
]
SAMPLED_LOGGED_SIGNALS = [("measured_features", "station", FEATURES)]
DETECTOR_LOGGED_SIGNALS = [
    ("measured_features", "station", FEATURES),
    ("features_valid", "station", FEATURES_VALID),
    ("marker_valid", "station", "camera.marker_valid"),
    ("marker_pixel_counts", "station", "camera.marker_pixel_counts"),
]
# The hardware-interface station's (hardware_station.py): what the camera measured, the arm
# and the link, every control period (the servo's signals are logged as in LOGGED_SIGNALS).
HARDWARE_LOGGED_SIGNALS = [
    ("measured_features", "station", FEATURES),
    ("features_valid", "station", FEATURES_VALID),
    ("marker_valid", "station", "camera.marker_valid"),
    ("frame_stamp", "station", "camera.frame_stamp"),
    ("joint_state", "station", "iiwa.state"),
    ("joint_position_command", "station", "iiwa.position_command"),
    ("link", "station", "hardware.link"),
    ("mode", "station", "hardware.mode"),
    ("hold_reason", "station", "hardware.hold_reason"),
]
