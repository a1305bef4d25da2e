"""FreeFlyingBaselineLoop: the free-flying loop of a baseline controller (IBVS, PBVS, 2.5D) —
camera (eq. 14), the goal reference that stands for the planner, and the baseline law — as
one LeafSystem, for speed."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..core.camera_pose import pose_to_vector, unit_pose
from .baseline_controller import BaselineController
from .camera_kinematics import CameraKinematics
from .feature_filter import FeatureKalmanFilter
from .frame_sample_hold import frame_sample, frame_value
from .goal_reference import GoalReference
from .log_record import record_slices
from .twist_hold import held_twist

# Rows of the discrete state of a sampled camera: the held frame (8, px), frames taken and
# whether the latest frame was valid — the modular loop's FrameSampleHold —, then with a
# feature filter its estimate (8, px), variance (px²), the twist of its last update (6) and
# updates (1). A continuous camera has no discrete state.
FEATURES_HELD, FRAMES, VALID = slice(0, 8), 8, 9
ESTIMATE, VARIANCE, LAST_TWIST, UPDATES = slice(10, 18), 18, slice(19, 25), 25


class FreeFlyingBaselineLoop(LeafSystem):
    """The closed loop ``build_loop`` makes of a free-flying station and a baseline servo
    controller (CameraKinematics → BaselineController → TwistHold → CameraKinematics, with a
    GoalReference for the planner), in one system, as
    :class:`~nfvs_drake.systems.FreeFlyingServoLoop` is for NF: the same equations, computed
    by the same methods of those systems (used as libraries, never simulated), with the same
    events — so a run gives the same trajectory, sample for sample.

    The law is evaluated once per image (it is a function of the measured features and the
    reference's n* only: once per frame of a sampled camera) and the framework's calls between
    the systems are gone. The modular loop's Υ_d hold feeds an input the law ignores and is
    not repeated.

    The camera is the ideal one, measuring continuously (always valid) or — with
    ``frame_rate_hz`` — sampled at the frame times k/f_c through ``measurement(p̄, k) → (value,
    valid)`` (noise, a lens, a board's N-point fit, tag dropout). An invalid frame keeps the last
    valid one and commands zero twist until the next valid frame, as the modular hold and
    TwistHold do; the feature filter then predicts without correcting (its ``valid`` is the
    frame's, which the modular TwistHold reads through it).

    State: continuous, the camera pose (7: quaternion w, x, y, z of R_WC; p_WC m); with a
    sampled camera, discrete: the held frame (8), frames taken (1) and the latest frame's
    validity (1), updated at the frame times. Output ports carry the names the modular loop exports (see FreeFlyingServoLoop),
    the reference's and the baseline's records as ``planner.log_record`` and
    ``controller.log_record``, and ``log_record``: every logged signal in one vector
    (:attr:`log_layout`).
    """

    def __init__(self, camera: CameraKinematics, planner: GoalReference, controller: BaselineController,
                 frame_rate_hz: float | None = None, measurement=None, feature_filter: FeatureKalmanFilter | None = None,
                 filter_delay_s: float = 1e-4):
        super().__init__()
        if not controller.fusable:
            raise ValueError("FreeFlyingBaselineLoop: IBVS with the true point depths reads the station's ground "
                             "truth; build that loop with build_loop")
        if feature_filter is not None and not frame_rate_hz:
            raise ValueError("FreeFlyingBaselineLoop: the feature filter runs on a sampled camera's frames")
        self.camera, self.planner, self.controller = camera, planner, controller
        self.frame_rate_hz, self._measurement, self.feature_filter = frame_rate_hz, measurement, feature_filter
        self.DeclareContinuousState(BasicVector(pose_to_vector(camera.X_WC_initial)))
        if frame_rate_hz:
            d0 = np.zeros(26 if feature_filter is not None else 10)
            d0[VALID] = 1.0
            self.DeclareDiscreteState(BasicVector(d0))
            self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(frame_rate_hz), 0.0, self._take_frame)
        if feature_filter is not None:  # FeatureKalmanFilter's update, its delay after each frame time
            self.DeclarePeriodicDiscreteUpdateEvent(feature_filter.period, float(filter_delay_s), self._filter_frame)
        if len(controller.log_record.sources) != 1:
            raise ValueError("FreeFlyingBaselineLoop fills the controller's log record from one evaluation; a record "
                             "with more sources needs them here")
        # The reference's values are constants (no source, no state): its record once.
        self._reference = planner.log_record.fill([], lambda name, fn: fn(None))
        fields = {name: self._reference[rows] for name, rows in record_slices(planner.log_record_layout).items()}
        self.n_star = fields["n_star"].copy()  # what the modular loop connects to the law's n_star
        self._memo: tuple | None = None  # (state, evaluation) of the last evaluate()
        state = {self.all_state_ticket()}

        def port(name, size, fn):
            self.DeclareVectorOutputPort(name, size, lambda c, o: o.SetFromVector(fn(self.evaluate(c))),
                                         prerequisites_of_calc=state)

        def constant(name, value):
            self.DeclareVectorOutputPort(name, len(value), lambda c, o, v=value: o.SetFromVector(v),
                                         prerequisites_of_calc={self.nothing_ticket()})

        port("camera.features", 8, lambda e: e.measured)
        port("camera.true_features", 8, lambda e: e.features)
        port("camera.pose", 7, lambda e: e.pose())
        port("camera.point_depths", 4, lambda e: e.points_C[:, 2])
        port("camera.features_valid", 1, lambda e: [1.0 if e.valid else 0.0])
        port("servo.camera_twist", 6, lambda e: e.applied)
        for name, field in (("planner.upsilon_d", "upsilon_d"), ("planner.gamma_d", "gamma_d"),
                            ("planner.navigation_function", "navigation_function"),
                            ("planner.stall_measure", "stall_measure")):
            constant(name, fields[field].copy())
        port("controller.gamma", 1, lambda e: [e.law["gamma"]])
        if feature_filter is not None:
            port("filter.features", 8, lambda e: e.filtered)
        constant("planner.log_record", self._reference.copy())
        port("controller.log_record", controller.log_record.size, self._controller_record)
        blocks = [([("features", 8)], lambda e: e.features), ([("camera_pose", 7)], BaselineLoopEvaluation.pose),
                  ([("point_depths", 4)], lambda e: e.points_C[:, 2]),
                  ([(f"planner.{n}", k) for n, k in planner.log_record_layout], lambda e: self._reference),
                  ([(f"controller.{n}", k) for n, k in controller.log_record_layout], self._controller_record),
                  ([("applied_camera_twist", 6)], lambda e: e.applied)]
        if frame_rate_hz:
            blocks.append(([("measured_features", 8)], lambda e: e.measured))
        self.log_layout = [field for fields_, _ in blocks for field in fields_]
        port("log_record", sum(size for _, size in self.log_layout),
             lambda e: np.concatenate([value(e) for _, value in blocks]))

    def FindLog(self, context):  # noqa: N802 (the loops' interface)
        """No branch log: a baseline tracks no decomposition branch."""
        return None

    def evaluate(self, context) -> BaselineLoopEvaluation:
        """Camera view and the baseline law at ``context`` (memoised: the loggers and the monitor
        ask at the step's end, the integrator again at the next step's start)."""
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value() if self.frame_rate_hz else _NO_STATE
        key = (x.tobytes(), d.tobytes())
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        points_C, features = self.camera.view_of_state(x)
        measured = features
        if self.frame_rate_hz:  # what the hold gives: the last frame (frame 0 before it)
            measured = d[FEATURES_HELD].copy() if d[FRAMES] > 0 else frame_value(features, 0, self._measurement)
        filtered = measured  # the feature filter's output: its input before its first update
        if self.feature_filter is not None and d[UPDATES] > 0:
            filtered = d[ESTIMATE].copy()
        law = self.controller.law_memoised(filtered, self.n_star)
        valid = not self.frame_rate_hz or d[VALID] > 0.5
        self._memo = (key, BaselineLoopEvaluation(x, points_C, features, law, measured, filtered, valid))
        return self._memo[1]

    def _filter_frame(self, context, discrete_state):
        """FeatureKalmanFilter's periodic update: the held frame (a refused one only predicts)
        and the twist commanded now."""
        e = self.evaluate(context)
        d = context.get_discrete_state(0).value().copy()
        twist = e.applied  # what the TwistHold commands now (zero while the frame is refused)
        estimate, variance = self.feature_filter.updated(d[UPDATES], d[ESTIMATE].copy(), d[VARIANCE],
                                                         d[LAST_TWIST].copy(), twist, e.measured, e.valid)
        d[ESTIMATE], d[VARIANCE], d[LAST_TWIST], d[UPDATES] = estimate, variance, twist, d[UPDATES] + 1
        discrete_state.get_mutable_vector(0).SetFromVector(d)

    def _take_frame(self, context, discrete_state):
        """The hold's periodic update at t_k = k/f_c: frame k, kept only when valid."""
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value().copy()
        k = int(d[FRAMES])
        u = self.camera.view_of_state(x)[1]
        value, valid = frame_sample(u, k, self._measurement)
        if valid:
            d[FEATURES_HELD] = value
        d[VALID], d[FRAMES] = 1.0 if valid else 0.0, k + 1
        discrete_state.get_mutable_vector(0).SetFromVector(d)

    def DoCalcTimeDerivatives(self, context, derivatives):
        e = self.evaluate(context)
        derivatives.get_mutable_vector().SetFromVector(self.camera.state_derivative(e.x, e.applied))

    def _controller_record(self, e) -> np.ndarray:
        return self.controller.log_record.fill([e.law], None)


_NO_STATE = np.zeros(0)  # the discrete state of a continuous camera


class BaselineLoopEvaluation:
    """One evaluation of :class:`FreeFlyingBaselineLoop`: the camera state ``x``, its m̄_i
    (``points_C``, m) and p̄ (``features``, px, true), the baseline law's outputs (a dict by port
    name), what the camera measures (``measured``: the held frame when sampled), whether that
    frame is valid, and the twist applied (``applied``: the law's, or zero while invalid)."""

    __slots__ = ("x", "points_C", "features", "law", "measured", "filtered", "valid", "applied")

    def __init__(self, x, points_C, features, law, measured, filtered, valid=True):
        self.x, self.points_C, self.features, self.law, self.measured = x, points_C, features, law, measured
        self.filtered = filtered  # what the law reads: the feature filter's output (``measured`` without one)
        self.valid, self.applied = valid, held_twist(law["camera_twist"], valid)

    def pose(self) -> np.ndarray:
        """camera.pose: the unit quaternion (w, x, y, z) of R_WC, then p_WC (m)."""
        return unit_pose(self.x)


__all__ = ["BaselineLoopEvaluation", "FreeFlyingBaselineLoop"]
