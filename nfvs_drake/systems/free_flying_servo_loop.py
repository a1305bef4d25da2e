"""FreeFlyingServoLoop: the free-flying navigation-function loop — camera (eq. 14), planner
(eq. 28) and adaptive controller (eqs. 36–42) — as one LeafSystem, for speed."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, WitnessFunctionDirection

from ..core.camera_pose import pose_to_vector
from ..core.kernels import loop_kernel
from ..core.kernels.status_codes import OK
from ..core.navigation_plan import PlannerEvaluation
from ..core.rotations import finite_vector
from .branch_records import BranchLog, LawOutputs
from .camera_kinematics import CameraKinematics
from .context_log import context_log, declare_context_log
from .controller import AdaptiveHomographyController
from .feature_filter import FeatureKalmanFilter
from .frame_sample_hold import frame_value
from .nf_step_events import BRANCH, N_STAR, NSTATE, initial_nf_state, reference_normal
from .planner import NavigationFunctionPlanner
from .servo_loop_events import ServoLoopEvents
from .servo_loop_state import (
    CAMERA,
    ESTIMATE,
    FEATURES_HELD,
    FRAMES,
    NO_HOLD,
    UPDATES,
    UPSILON_D,
    UPSILON_D_HELD,
    UPSILON_D_SAMPLES,
    VALID,
    Z1_HAT,
    LoopEvaluation,
)


class FreeFlyingServoLoop(ServoLoopEvents, LeafSystem):
    """The closed loop ``build_loop`` makes of a free-flying station and the NF servo
    controller (CameraKinematics → NavigationFunctionPlanner → AdaptiveHomographyController
    → TwistHold → CameraKinematics), in one system: the same equations, computed by the
    same methods of those three systems (given here, used as libraries, never simulated),
    with the same events in the same order — so a run gives the same trajectory, sample for
    sample. One Python call per derivative evaluation instead of about ten across five
    systems (the modular loop's evaluation is mostly the framework's calls between them).

    The camera is the ideal one, measuring continuously (always valid) or — with
    ``frame_rate_hz`` — sampled at the frame times k/f_c through ``measurement(p̄, k) → (value,
    valid)`` (a FrameMeasurement: noise, a lens, a board's N-point fit, tag dropout), Υ_d then
    sampled at the same instants for the controller (the modular loop's two FrameSampleHolds,
    whose periodic update this system repeats; before the first frame, frame 0's value). An
    invalid frame (a board's fit refused) keeps the last valid frame and commands zero twist
    until the next valid one, as the modular hold and TwistHold do: the camera stops, while
    the planner and the law go on (ẑ1* adapts on the held frame). With ``feature_filter`` (a
    FeatureKalmanFilter, used as a library) the servo reads the filter's estimate, updated
    ``filter_delay_s`` after each frame time with the twist commanded then, as the modular
    filter between the camera and the servo is.

    State: continuous [camera pose (7: quaternion w, x, y, z of R_WC; p_WC m), Υ_d (6),
    ẑ1* (1, m)]; discrete, one vector (``servo_loop_state``): the planner's n* (3) and switches
    seen (1), the controller's branch normal (3), switch count (1), the planner's n* at its last
    decision (3) and the n* estimator's state — the modular systems' discrete groups, in their
    order; with a sampled camera then the held frame (8), frames taken (1), the held Υ_d (6),
    samples taken (1) and the latest frame's validity (1); with the filter then its estimate
    (8), variance (1), last twist (6) and updates (1).
    Events (``servo_loop_events``), in the modular phases: at initialisation the planner's Υ_d(0)
    and n* from the first image; at every step start the planner's re-plan (unrestricted), then,
    on the state that leaves, the controller's branch decision (with the filter a discrete
    update beside the holds' frame update at the frame times and the filter's update after
    them, which reads the twist before the decision; without it in the re-plan's update); the
    witness of the branch in use.

    Output ports carry the names the modular loop exports: ``camera.features`` and
    ``camera.true_features`` (8, px; ``camera.features`` is the measured frame when sampled),
    ``camera.pose`` (7), ``camera.point_depths`` (4, m),
    ``servo.camera_twist`` (6: v_c m/s, ω_c rad/s), ``planner.upsilon_d`` (6),
    ``planner.gamma_d``, ``planner.navigation_function``, ``planner.stall_measure``,
    ``controller.gamma`` (1 each), ``filter.features`` (8, px, with the filter),
    ``planner.log_record`` and ``controller.log_record``
    (the planner's and controller's records, same layouts), and ``log_record``: every
    logged signal of the loop in one vector (:attr:`log_layout`), for one sink per step.
    """

    def __init__(self, camera: CameraKinematics, planner: NavigationFunctionPlanner,
                 controller: AdaptiveHomographyController, frame_rate_hz: float | None = None, measurement=None,
                 feature_filter: FeatureKalmanFilter | None = None, filter_delay_s: float = 1e-4):
        super().__init__()
        if feature_filter is not None and not frame_rate_hz:
            raise ValueError("FreeFlyingServoLoop: the feature filter runs on a sampled camera's frames")
        self.camera, self.planner, self.controller = camera, planner, controller
        self.frame_rate_hz, self._measurement, self.feature_filter = frame_rate_hz, measurement, feature_filter
        upsilon_d0 = planner.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
        x0 = np.concatenate([pose_to_vector(camera.X_WC_initial), upsilon_d0,
                             [controller.z1_hat_initial_m]])
        self.DeclareContinuousState(BasicVector(x0))
        self.DeclareDiscreteState(BasicVector(np.concatenate(
            [initial_nf_state(planner, controller)]
            + ([np.zeros(8), [0.0], np.zeros(6), [0.0], [1.0]] if frame_rate_hz else [])
            + ([np.zeros(8), [0.0], np.zeros(6), [0.0]] if feature_filter is not None else []))))
        if frame_rate_hz:
            self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(frame_rate_hz), 0.0, self._take_frame)
        if feature_filter is not None:  # FeatureKalmanFilter's update, its delay after each frame time
            self.DeclarePeriodicDiscreteUpdateEvent(feature_filter.period, float(filter_delay_s), self._filter_frame)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePerStepUnrestrictedUpdateEvent(self._follow_branch)
        if feature_filter is not None:  # the filter's update reads the twist before the decision
            self.DeclarePerStepDiscreteUpdateEvent(self._track_branch)
        self._witness = self.MakeWitnessFunction(
            "decomposition branch in use stays valid", WitnessFunctionDirection.kPositiveThenNonPositive,
            self._branch_margin)
        self._log = declare_context_log(self, "branch log", BranchLog)
        self._memo: tuple | None = None  # (state, evaluation) of the last evaluate()
        # The derivative in one compiled call (core/kernels/loop_kernel.py) when every part is compiled.
        self._kernel_constants = None
        if camera.compiled and planner.compiled and controller.estimator.compiled:
            estimator = controller.estimator
            self._kernel_constants = ((camera.points_W, camera.A),
                                      estimator.kernel_arguments() + estimator.plausibility_bound(), (controller.A,))
        if len(planner.log_record.sources) != 1 or len(controller.log_record.sources) != 1:
            raise ValueError("FreeFlyingServoLoop fills the planner's and the controller's log records from one "
                             "evaluation each (PlannerEvaluation, LawOutputs); a record with more sources needs them here")
        state = {self.all_state_ticket()}

        def port(name, size, fn):
            self.DeclareVectorOutputPort(name, size, lambda c, o: o.SetFromVector(fn(self.evaluate(c))),
                                         prerequisites_of_calc=state)

        port("camera.features", 8, lambda e: e.measured)
        port("camera.true_features", 8, lambda e: e.features)
        port("camera.pose", 7, lambda e: e.pose())
        port("camera.point_depths", 4, lambda e: e.points_C[:, 2])
        port("camera.features_valid", 1, lambda e: [1.0 if e.valid else 0.0])
        port("servo.camera_twist", 6, lambda e: e.applied)
        port("planner.upsilon_d", 6, lambda e: e.x[UPSILON_D])
        port("planner.gamma_d", 1, lambda e: [e.plan.gamma_d])
        port("planner.navigation_function", 1, lambda e: [e.plan.phi])
        port("planner.stall_measure", 1, lambda e: [e.plan.stall])
        port("controller.gamma", 1, lambda e: [e.law.gamma])
        if feature_filter is not None:
            port("filter.features", 8, lambda e: e.filtered)
        port("planner.log_record", planner.log_record.size, self._planner_record)
        port("controller.log_record", controller.log_record.size, self._controller_record)
        # Everything the loop logs, in one record: (fields, value) blocks; log_layout names the fields.
        blocks = [([("features", 8)], lambda e: e.features), ([("camera_pose", 7)], LoopEvaluation.pose),
                  ([("point_depths", 4)], lambda e: e.points_C[:, 2]),
                  ([(f"planner.{n}", k) for n, k in planner.log_record_layout], self._planner_record),
                  ([(f"controller.{n}", k) for n, k in controller.log_record_layout], self._controller_record),
                  ([("applied_camera_twist", 6)], lambda e: e.applied)]
        if frame_rate_hz:
            blocks.append(([("measured_features", 8)], lambda e: e.measured))
        self.log_layout = [field for fields, _ in blocks for field in fields]
        port("log_record", sum(size for _, size in self.log_layout),
             lambda e: np.concatenate([value(e) for _, value in blocks]))

    def FindLog(self, context) -> BranchLog:
        """The branch switches recorded in ``context`` (this system's or the root Context)."""
        return context_log(self._log, self.GetMyContextFromRoot(context))

    # --- one evaluation of the loop ---------------------------------------------------------
    def evaluate(self, context) -> LoopEvaluation:
        """Camera view, planner (eq. 28) and law (eqs. 36–42) at ``context``; the planner and
        the law answer repeated values from their memos."""
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value()
        # A pure function of these: the loggers and the monitor ask at the step's end, and the
        # integrator again at the next step's start.
        key = (x.tobytes(), d.tobytes())
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        e = self._compiled_evaluation(x, d) if self._kernel_constants is not None else None
        if e is not None:
            self._memo = (key, e)
            return e
        n_star, branch = d[N_STAR].copy(), d[BRANCH].copy()
        points_C, features, measured, filtered = self._seen(x, d)
        y_d = x[UPSILON_D]
        if self.frame_rate_hz and d[UPSILON_D_SAMPLES] > 0:  # the Υ_d hold: Υ_d at the last frame
            y_d = d[UPSILON_D_HELD].copy()
        plan = self.planner.evaluate_memoised(x[UPSILON_D], n_star)
        law = self.controller.law(filtered, y_d, plan.upsilon_d_dot, float(x[Z1_HAT]), reference_normal(branch, n_star))
        valid = not self.frame_rate_hz or d[VALID] > 0.5
        self._memo = (key, LoopEvaluation(x, points_C, features, plan, law, n_star, measured, d[NSTATE].copy(), valid,
                                          filtered))
        return self._memo[1]

    def _seen(self, x, d, view=None):
        """(m̄_i (4, 3, m), p̄ (8, px, true), what the camera measures, what the servo reads) at
        the state (``x``, ``d``): the holds' last frame (frame 0 before it) when sampled, and the
        feature filter's estimate (its input before its first update). ``view``: the camera's
        (m̄_i, p̄) at ``x`` when already computed."""
        points_C, features = self.camera.view_of_state(x[CAMERA]) if view is None else view
        measured = features
        if self.frame_rate_hz:
            measured = d[FEATURES_HELD].copy() if d[FRAMES] > 0 else frame_value(features, 0, self._measurement)
        filtered = d[ESTIMATE].copy() if self.feature_filter is not None and d[UPDATES] > 0 else measured
        return points_C, features, measured, filtered

    def DoCalcTimeDerivatives(self, context, derivatives):
        if self._kernel_constants is not None:
            x = context.get_continuous_state_vector().CopyToVector()
            d = context.get_discrete_state(0).value()
            if self._memo is None or self._memo[0] != (x.tobytes(), d.tobytes()):
                x_dot = self._compiled_derivative(x, d)
                if x_dot is not None:
                    derivatives.get_mutable_vector().SetFromVector(x_dot)
                    return
        e = self.evaluate(context)
        if e.x_dot is not None:  # the compiled evaluation's (nf_derivative's, bit for bit)
            derivatives.get_mutable_vector().SetFromVector(e.x_dot)
            return
        x_dot = np.empty(14)
        x_dot[CAMERA] = self.camera.state_derivative(e.x[CAMERA], e.applied)
        x_dot[UPSILON_D] = e.plan.upsilon_d_dot
        x_dot[Z1_HAT] = e.law.z1_hat_dot
        derivatives.get_mutable_vector().SetFromVector(x_dot)

    def _compiled_derivative(self, x, d) -> np.ndarray | None:
        """ẋ at (``x``, ``d``) in one call of ``loop_kernel.nf_derivative``: the same compiled
        functions on the same arguments as :meth:`evaluate`, so the same ẋ; None when a kernel
        leaves the case to the Python path (which :meth:`DoCalcTimeDerivatives` then takes)."""
        called = self._kernel_call(loop_kernel.nf_derivative, x, d)
        return called[1] if called is not None and called[0] == OK else None

    def _compiled_evaluation(self, x, d) -> LoopEvaluation | None:
        """:meth:`evaluate`'s LoopEvaluation at (``x``, ``d``) from one ``loop_kernel.nf_evaluation``
        call, built as the Python path builds it from the same kernels' results (the estimator's
        memo gets the decomposition, for the witness and the step-start decision); None where the
        Python path answers — a kernel's case for the references, or rows kept by the kernel's
        plausibility filter that are not the estimator's own."""
        called = self._kernel_call(loop_kernel.nf_evaluation, x, d)
        if called is None or called[0] != OK:
            return None
        _, points_C, features, k, dec, kept, keep, r, x_dot = called
        _, _, measured, filtered = self._seen(x, d, (points_C, features))
        decomposition = self.controller.estimator.remember(filtered, dec)
        a = decomposition.arrays
        if a is None or a.count != kept or (kept < dec[4] and not np.array_equal(a.ns, dec[7][keep[:kept]])):
            return None
        n_star = d[N_STAR].copy()
        e = LoopEvaluation(x, points_C, features, PlannerEvaluation.of_kernel(k, x[UPSILON_D]),
                           LawOutputs.of_kernel(r, decomposition), n_star, measured, d[NSTATE].copy(), True, filtered)
        e.x_dot = x_dot
        return e

    def _kernel_call(self, kernel, x, d):
        """``nf_derivative``'s or ``nf_evaluation``'s result at (``x``, ``d``) (the same
        arguments); None before the first frame (frame 0 is measured now: :meth:`evaluate` does it)
        or at an invalid frame (the camera holds: the Python path stops its twist)."""
        n_star, branch = d[N_STAR].copy(), d[BRANCH].copy()
        held = bool(self.frame_rate_hz)
        if held and not (d[FRAMES] > 0 and d[UPSILON_D_SAMPLES] > 0 and d[VALID] >= 0.5):
            return None
        camera, estimator, law = self._kernel_constants
        n_ref = reference_normal(branch, n_star)
        features = d[FEATURES_HELD].copy() if held else NO_HOLD[0]
        if self.feature_filter is not None and d[UPDATES] > 0:
            features = d[ESTIMATE].copy()  # the law reads the filter's estimate (evaluate's ``filtered``)
        upsilon_d = d[UPSILON_D_HELD].copy() if held else NO_HOLD[1]
        return kernel(x, *camera, *self.planner.kernel_arguments(n_star), *estimator, *law, n_ref,
                      *self.controller.law_kernel_gains(), features, upsilon_d, held)

    def _planner_record(self, e) -> np.ndarray:
        return self.planner.record_of(e.plan, e.x[UPSILON_D], e.n_star)

    def _controller_record(self, e) -> np.ndarray:
        return self.controller.record_of(e.law, e.x[Z1_HAT:Z1_HAT + 1], e.nstate)

    def DoGetWitnessFunctions(self, context):
        return [self._witness]

    def _branch_margin(self, context) -> float:
        """The controller's witness: the branch in use stays valid (BranchTracker.witness_value)."""
        n_s = context.get_discrete_state(0).value()[BRANCH]
        # The evaluation at the step's end is the one the loggers and the next step's first stage use.
        return self.controller.branches.witness_value(self.evaluate(context).filtered, n_s) if finite_vector(n_s) else 1.0


__all__ = ["FreeFlyingServoLoop"]
