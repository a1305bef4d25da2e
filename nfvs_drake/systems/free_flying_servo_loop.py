"""FreeFlyingServoLoop: the free-flying navigation-function loop — camera (eq. 14), planner
(eq. 28) and adaptive controller (eqs. 36–42) — as one LeafSystem, for speed."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, WitnessFunctionDirection

from ..core.camera_pose import pose_to_vector, unit_pose
from ..core.kernels import loop_kernel
from ..core.kernels.status_codes import OK
from ..core.normal_estimator_model import STATE_SIZE
from ..core.rotations import finite_vector
from .branch_records import BranchLog
from .camera_kinematics import CameraKinematics
from .context_log import context_log, declare_context_log
from .controller import AdaptiveHomographyController
from .frame_sample_hold import frame_sample, frame_value
from .planner import NavigationFunctionPlanner
from .twist_hold import held_twist

CAMERA, UPSILON_D, Z1_HAT = slice(0, 7), slice(7, 13), 13  # rows of the continuous state
# Rows of the one discrete state vector: the planner's n* and switches seen, the controller's
# branch normal, switch count and the planner's n* at its last decision.
N_STAR, SEEN, BRANCH, SWITCHES, PLAN_SEEN = slice(0, 3), 3, slice(4, 7), 7, slice(8, 11)
# Then the controller's n* estimator state (core/normal_estimation).
NSTATE = slice(11, 11 + STATE_SIZE)
# With a sampled camera, then: the held frame (8, px) and frames taken, the held Υ_d (6) and
# samples taken — the two FrameSampleHolds of the modular loop —, and whether the latest frame
# was valid (the features hold's ``valid``: 1, or 0 when a board's frame failed its fit).
_H = NSTATE.stop
FEATURES_HELD, FRAMES, UPSILON_D_HELD, UPSILON_D_SAMPLES = slice(_H, _H + 8), _H + 8, slice(_H + 9, _H + 15), _H + 15
VALID = _H + 16


class FreeFlyingServoLoop(LeafSystem):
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
    the planner and the law go on (ẑ1* adapts on the held frame).

    State: continuous [camera pose (7: quaternion w, x, y, z of R_WC; p_WC m), Υ_d (6),
    ẑ1* (1, m)]; discrete, one vector (11): the planner's n* (3) and switches seen (1), the
    controller's branch normal (3), switch count (1) and the planner's n* at its last
    decision (3) — the modular systems' discrete groups, in their order; with a sampled
    camera then the held frame (8), frames taken (1), the held Υ_d (6), samples taken (1) and
    the latest frame's validity (1).
    Events: at initialisation the planner's Υ_d(0) and n* from the first image; at every step
    start one unrestricted update doing what the modular systems' two do, in Drake's order —
    the planner's re-plan (its unrestricted update), then, on the state that leaves, the
    controller's branch decision (its discrete update); the witness of the branch in use.

    Output ports carry the names the modular loop exports: ``camera.features`` and
    ``camera.true_features`` (8, px; ``camera.features`` is the measured frame when sampled),
    ``camera.pose`` (7), ``camera.point_depths`` (4, m),
    ``servo.camera_twist`` (6: v_c m/s, ω_c rad/s), ``planner.upsilon_d`` (6),
    ``planner.gamma_d``, ``planner.navigation_function``, ``planner.stall_measure``,
    ``controller.gamma`` (1 each), ``planner.log_record`` and ``controller.log_record``
    (the planner's and controller's records, same layouts), and ``log_record``: every
    logged signal of the loop in one vector (:attr:`log_layout`), for one sink per step.
    """

    def __init__(self, camera: CameraKinematics, planner: NavigationFunctionPlanner,
                 controller: AdaptiveHomographyController, frame_rate_hz: float | None = None, measurement=None):
        super().__init__()
        self.camera, self.planner, self.controller = camera, planner, controller
        self.frame_rate_hz, self._measurement = frame_rate_hz, measurement
        upsilon_d0 = planner.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
        x0 = np.concatenate([pose_to_vector(camera.X_WC_initial), upsilon_d0,
                             [controller.z1_hat_initial_m]])
        self.DeclareContinuousState(BasicVector(x0))
        self.DeclareDiscreteState(BasicVector(np.concatenate([
            planner.n_star_prior / np.linalg.norm(planner.n_star_prior), [0.0], np.full(3, np.nan), [0.0],
            np.full(3, np.nan), controller.normals.initial_state()]
            + ([np.zeros(8), [0.0], np.zeros(6), [0.0], [1.0]] if frame_rate_hz else []))))
        if frame_rate_hz:
            self.DeclarePeriodicDiscreteUpdateEvent(1.0 / float(frame_rate_hz), 0.0, self._take_frame)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize)
        self.DeclarePerStepUnrestrictedUpdateEvent(self._step_start)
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
        n_star, branch = d[N_STAR].copy(), d[BRANCH].copy()
        points_C, features = self.camera.view_of_state(x[CAMERA])
        measured, y_d = features, x[UPSILON_D]
        if self.frame_rate_hz:  # what the holds give: the last frame and Υ_d then (frame 0 before it)
            measured = d[FEATURES_HELD].copy() if d[FRAMES] > 0 else frame_value(features, 0, self._measurement)
            y_d = d[UPSILON_D_HELD].copy() if d[UPSILON_D_SAMPLES] > 0 else y_d
        plan = self.planner.evaluate_memoised(x[UPSILON_D], n_star)
        n_ref = _reference_normal(branch, n_star)
        law = self.controller.law(measured, y_d, plan.upsilon_d_dot, float(x[Z1_HAT]), n_ref)
        valid = not self.frame_rate_hz or d[VALID] > 0.5
        self._memo = (key, LoopEvaluation(x, points_C, features, plan, law, n_star, measured, d[NSTATE].copy(), valid))
        return self._memo[1]

    def _take_frame(self, context, discrete_state):
        """The holds' periodic update at t_k = k/f_c: frame k (kept only when valid), and Υ_d at t_k."""
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value().copy()
        k = int(d[FRAMES])
        u = self.camera.view_of_state(x[CAMERA])[1]
        value, valid = frame_sample(u, k, self._measurement)
        if valid:
            d[FEATURES_HELD] = value
        d[VALID], d[FRAMES] = 1.0 if valid else 0.0, k + 1
        d[UPSILON_D_HELD], d[UPSILON_D_SAMPLES] = x[UPSILON_D], d[UPSILON_D_SAMPLES] + 1
        discrete_state.get_mutable_vector(0).SetFromVector(d)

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
        x_dot = np.empty(14)
        x_dot[CAMERA] = self.camera.state_derivative(e.x[CAMERA], e.applied)
        x_dot[UPSILON_D] = e.plan.upsilon_d_dot
        x_dot[Z1_HAT] = e.law.z1_hat_dot
        derivatives.get_mutable_vector().SetFromVector(x_dot)

    def _compiled_derivative(self, x, d) -> np.ndarray | None:
        """ẋ at (``x``, ``d``) in one call of ``loop_kernel.nf_derivative``: the same compiled
        functions on the same arguments as :meth:`evaluate`, so the same ẋ; None when a kernel
        leaves the case to the Python path (which :meth:`DoCalcTimeDerivatives` then takes)."""
        n_star, branch = d[N_STAR].copy(), d[BRANCH].copy()
        held = bool(self.frame_rate_hz)
        if held and not (d[FRAMES] > 0 and d[UPSILON_D_SAMPLES] > 0):
            return None  # before the first frame, frame 0 is measured now (evaluate does it)
        if held and d[VALID] < 0.5:
            return None  # an invalid frame: the camera holds (the Python path stops its twist)
        camera, estimator, law = self._kernel_constants
        n_ref = _reference_normal(branch, n_star)
        features = d[FEATURES_HELD].copy() if held else _NO_HOLD[0]
        upsilon_d = d[UPSILON_D_HELD].copy() if held else _NO_HOLD[1]
        status, x_dot = loop_kernel.nf_derivative(x, *camera, *self.planner.kernel_arguments(n_star), *estimator, *law,
                                                  n_ref, *self.controller.law_kernel_gains(), features, upsilon_d, held)
        return x_dot if status == OK else None

    def _planner_record(self, e) -> np.ndarray:
        states = {"upsilon_d": e.x[UPSILON_D], "n_star": e.n_star}
        return self.planner.log_record.fill([e.plan], lambda name, fn: states[name])

    def _controller_record(self, e) -> np.ndarray:
        states = {"z1_hat": e.x[Z1_HAT:Z1_HAT + 1], "n_star_estimator": e.nstate}
        return self.controller.log_record.fill([e.law], lambda name, fn: states[name])

    # --- events: the planner's re-plan, then the controller's decision, as in the modular loop
    def _initialize(self, context, state):
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value().copy()
        features = self.camera.view_of_state(x[CAMERA])[1]
        x[UPSILON_D], d[N_STAR] = self.planner.initial_plan(frame_value(features, 0, self._measurement))  # what it measures
        d[PLAN_SEEN] = d[N_STAR]  # the controller's initialisation event
        state.get_mutable_continuous_state().SetFromVector(x)
        state.get_mutable_discrete_state(0).SetFromVector(d)

    def _step_start(self, context, state):
        """The modular loop's two step-start events in their order: the planner's re-plan
        (an unrestricted update: when the controller's switch count, including a switch seen
        now, grew) and then, on the state it leaves, the controller's branch decision."""
        p = self.evaluate(context).measured  # the step-end evaluation, from the memo
        d = context.get_discrete_state(0).value().copy()
        before = d.copy()
        n_old, plan_seen, count, nstate = d[BRANCH].copy(), d[PLAN_SEEN].copy(), d[SWITCHES], d[NSTATE].copy()
        t = context.get_time()
        dec = self.controller.branches.decide(p, d[N_STAR].copy(), n_old, plan_seen, nstate, t)
        replanned = False
        if count + dec.switch > d[SEEN]:  # the planner re-plans from this image with the estimate of n*
            x = context.get_continuous_state_vector().CopyToVector()
            x[UPSILON_D] = self.planner.replanned_pose(p, dec.replan_normal)
            state.get_mutable_continuous_state().SetFromVector(x)
            d[N_STAR], d[SEEN] = dec.replan_normal, count + dec.switch
            # what the controller sees then
            dec = self.controller.branches.decide(p, d[N_STAR].copy(), n_old, plan_seen, nstate, t)
            replanned = True
        n_new, new_count = self.controller.branches.update(dec, n_old, plan_seen, count, t,
                                                           lambda: context_log(self._log, context))
        d[SWITCHES] = new_count
        if n_new is not n_old:
            d[BRANCH] = n_new
        d[PLAN_SEEN] = d[N_STAR]
        d[NSTATE] = dec.nstate
        if not replanned and np.array_equal(d, before, equal_nan=True):
            return EventStatus.DidNothing()
        state.get_mutable_discrete_state(0).SetFromVector(d)
        return EventStatus.Succeeded()

    def DoGetWitnessFunctions(self, context):
        return [self._witness]

    def _branch_margin(self, context) -> float:
        """The controller's witness: the branch in use stays valid (BranchTracker.witness_value)."""
        n_s = context.get_discrete_state(0).value()[BRANCH]
        # The evaluation at the step's end is the one the loggers and the next step's first stage use.
        return self.controller.branches.witness_value(self.evaluate(context).measured, n_s) if finite_vector(n_s) else 1.0


_NO_HOLD = (np.zeros(8), np.zeros(6))  # the kernel's held-frame arguments of a continuous camera (unused)


def _reference_normal(branch, n_star):
    """The normal the law chooses its branch by: the branch decided at the step's start, else
    (NaN before the first decision) the planner's n* — the controller's reference_normal."""
    return branch if finite_vector(branch) else n_star


class LoopEvaluation:
    """One evaluation of :class:`FreeFlyingServoLoop`: state ``x``, the camera's m̄_i
    (``points_C``, m) and p̄ (``features``, px, true), the PlannerEvaluation, the LawOutputs,
    the planner's n* and what the camera measures (``measured``: the held frame when sampled),
    whether that frame is valid, and the twist applied to the camera (``applied``: the law's,
    or zero while the frame is invalid — the TwistHold's output)."""

    __slots__ = ("x", "points_C", "features", "plan", "law", "n_star", "measured", "nstate", "valid", "applied")

    def __init__(self, x, points_C, features, plan, law, n_star, measured, nstate, valid=True):
        self.x, self.points_C, self.features, self.plan, self.law = x, points_C, features, plan, law
        self.n_star, self.measured = n_star, measured  # the planner's plane normal (goal frame)
        self.nstate = nstate  # the n* estimator's state
        self.valid, self.applied = valid, held_twist(law.twist, valid)

    def pose(self) -> np.ndarray:
        """camera.pose: the unit quaternion (w, x, y, z) of R_WC, then p_WC (m)."""
        return unit_pose(self.x[CAMERA])


__all__ = ["FreeFlyingServoLoop", "LoopEvaluation"]
