"""FusedServoController: the NF servo controller of a hardware loop — planner (eq. 28), Υ_d at
each frame's capture time, adaptive controller (eqs. 36–42) and TwistHold — as one LeafSystem."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from .branch_records import BranchLog
from .cached_value import declare_object_cache
from .context_log import context_log, declare_context_log
from .controller import AdaptiveHomographyController
from .nf_step_events import BRANCH, N_STAR, NSTATE, PLAN_SEEN, SEEN, QuietStep, initial_nf_state, reference_normal, replan, track_branch
from .planner import NavigationFunctionPlanner
from .reference_at_capture import ReferenceAtCapture
from .servo_kernel_calls import UPSILON_D, Z1_HAT, CompiledServo
from .twist_hold import held_twist

# The servo's discrete group 0 is nf_step_events' rows (the planner's and the controller's groups).
CAPTURE_GROUPS = ("times", "values", "next", "held", "stamp", "samples")  # ReferenceAtCapture's, groups 1–6


class FusedServoController(LeafSystem):
    """The servo controller ``build_servo_controller`` makes for a camera driver's frames
    (``capture_period_s``: NavigationFunctionPlanner → ReferenceAtCapture → AdaptiveHomographyController
    → TwistHold) in one system: the same equations, computed by the same methods of those systems
    (given here, used as libraries, never simulated), with the same events in the same phases —
    so a hardware run sends the same commands, sample for sample. One Python call per
    derivative evaluation instead of two, and one evaluation per control period behind every
    output instead of the calls between four systems.

    Ports (the modular servo diagram's names): inputs ``features`` (8, px), ``features_valid``
    (1), ``frame_stamp`` (1, s), ``capture_age`` (1, s); outputs ``camera_twist`` (6: v_c m/s,
    ω_c rad/s; zero while the features are not valid), ``planner.<field>`` and
    ``controller.<field>`` for every field of the planner's and the controller's log records
    (same layouts), and ``planner.log_record`` / ``controller.log_record``.

    State: continuous [Υ_d (6), ẑ1* (1, m)]; discrete group 0 (11 + the n* estimator's): the
    planner's n* (3) and switches seen (1), the controller's branch normal (3), switch count
    (1), the planner's n* at its last decision (3) and the n* estimator's state; groups 1–6 the
    ReferenceAtCapture's (``times``, ``values``, ``next``, ``held``, ``stamp``, ``samples``).
    Events, in the modular phases: at initialisation the planner's Υ_d(0) and n* from the first
    image (unrestricted), then the controller's plan_seen (discrete); at every step start the
    planner's re-plan (unrestricted), then the controller's branch decision (discrete, on the
    state the re-plan leaves, beside the station's updates, which read this system's outputs
    before it); every ``capture_period_s`` the record of Υ_d and, on a new frame, Υ_d at its
    capture time (discrete). No witness: the modular controller's (the branch in use stays
    valid) reads the frame and the branch, both held over every step here (discrete state), so
    its value is constant over a step and could never cross zero within one.
    """

    def __init__(self, planner: NavigationFunctionPlanner, controller: AdaptiveHomographyController,
                 capture: ReferenceAtCapture):
        super().__init__()
        self.planner, self.controller, self.capture = planner, controller, capture
        for system in (planner, controller):
            if len(system.log_record.sources) != 1:
                raise ValueError("FusedServoController fills the planner's and the controller's log records from one "
                                 "evaluation each (PlannerEvaluation, LawOutputs); a record with more sources needs "
                                 "them here")
        upsilon_d0 = planner.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
        self.DeclareContinuousState(BasicVector(np.concatenate([upsilon_d0, [controller.z1_hat_initial_m]])))
        self.DeclareDiscreteState(BasicVector(initial_nf_state(planner, controller)))
        initial = capture.initial_state()
        self._capture_groups = {name: self.DeclareDiscreteState(BasicVector(initial[name])) for name in CAPTURE_GROUPS}
        self._held, self._samples = self._capture_groups["held"], self._capture_groups["samples"]
        self._features = self.DeclareVectorInputPort("features", 8)
        self._valid = self.DeclareVectorInputPort("features_valid", 1)
        self._stamp = self.DeclareVectorInputPort("frame_stamp", 1)
        self._age = self.DeclareVectorInputPort("capture_age", 1)
        # the frame and its validity, read once per change of them (not at every integrator stage)
        self._frame = declare_object_cache(self, "features, features_valid and their bytes", self._read_frame,
                                           {self._features.ticket(), self._valid.ticket()})
        # ... and with the discrete state, read once per change of either (not at every integrator stage)
        self._held_values = declare_object_cache(self, "the discrete state and the frame", self._read_held,
                                                 {self.xd_ticket(), self._features.ticket(), self._valid.ticket()})
        self.DeclareInitializationUnrestrictedUpdateEvent(self._initialize_plan)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize_plan_seen)
        self.DeclarePerStepUnrestrictedUpdateEvent(self._follow_branch)
        self.DeclarePerStepDiscreteUpdateEvent(self._track_branch)
        self.DeclarePeriodicDiscreteUpdateEvent(capture.period, 0.0, self._record_reference)
        self._log = declare_context_log(self, "branch log", BranchLog)
        self._memo: tuple | None = None  # (state and inputs, evaluation) of the last evaluate()
        # the step-start events' "nothing changes" at a held frame (nf_step_events.QuietStep)
        self._quiet_replan, self._quiet_track = QuietStep(controller.branches), QuietStep(controller.branches)
        # ẋ and the step-end evaluation in one compiled call each when the planner and the law are compiled
        self._kernels = CompiledServo(planner, controller) if planner.compiled and controller.estimator.compiled else None
        deps = {self.all_state_ticket(), self._features.ticket(), self._valid.ticket()}
        # the outputs of one evaluation (twist, records), computed once per change of the state or the frame
        self._outputs = declare_object_cache(self, "camera twist and log records", self._calc_outputs, deps)
        self.DeclareVectorOutputPort("camera_twist", 6, lambda c, o: o.SetFromVector(self._outputs.Eval(c)[0]),
                                     prerequisites_of_calc=deps)
        for index, prefix in ((1, "planner"), (2, "controller")):
            layout = getattr(self, f"{prefix}_layout")
            self.DeclareVectorOutputPort(f"{prefix}.log_record", sum(size for _, size in layout),
                                         lambda c, o, i=index: o.SetFromVector(self._outputs.Eval(c)[i]),
                                         prerequisites_of_calc=deps)
            at = 0
            for name, size in layout:
                self.DeclareVectorOutputPort(
                    f"{prefix}.{name}", size,
                    lambda c, o, i=index, rows=slice(at, at + size): o.SetFromVector(self._outputs.Eval(c)[i][rows]),
                    prerequisites_of_calc=deps)
                at += size

    @property
    def planner_layout(self) -> list[tuple[str, int]]:
        return self.planner.log_record_layout

    @property
    def controller_layout(self) -> list[tuple[str, int]]:
        return self.controller.log_record_layout

    def FindLog(self, context) -> BranchLog:
        """The branch switches recorded in ``context`` (this system's or the root Context)."""
        return context_log(self._log, self.GetMyContextFromRoot(context))

    # --- one evaluation: the planner, Υ_d at capture, the law, the hold -----------------------
    def evaluate(self, context) -> ServoEvaluation:
        """Eq. (28) at Υ_d, the law (eqs. 36–42) on the frame and Υ_d at its capture (Υ_d itself
        before the first frame), and the TwistHold's twist; answered from the last call for the
        same state and inputs."""
        values = self._values(context)
        if self._memo is not None and self._memo[0] == values[0]:
            return self._memo[1]
        return self._evaluate(values)

    def _values(self, context) -> tuple:
        """(memo key, x, d, Υ_d at capture or None before the first frame, p, valid) of ``context``:
        the memo key's first row the continuous state's bytes, the second the rest's."""
        x = context.get_continuous_state_vector().CopyToVector()
        d, held, rest_key, p, valid = self._held_values.Eval(context)
        return (x.tobytes(), rest_key), x, d, held, p, valid

    def _read_held(self, context) -> tuple:
        """(d, Υ_d at capture or None, their and the frame's bytes, p, valid): copies, not the
        Context's read-only views (numba would compile another specialisation of the law for a
        view, ~20 ms, mid-run; and the values outlive the state they were read from)."""
        xd = context.get_discrete_state()  # one handle for the three groups read
        d, held, samples = xd.value(0).copy(), xd.value(self._held).copy(), xd.value(self._samples)
        p, valid, frame_key = self._frame.Eval(context)
        return d, held if samples[0] != 0 else None, d.tobytes() + held.tobytes() + samples.tobytes() + frame_key, p, valid

    def _read_frame(self, context) -> tuple:
        """(features (8, px), features_valid (1), their bytes): the inputs every evaluation reads."""
        p, valid = self._features.Eval(context), self._valid.Eval(context)
        return p, valid, p.tobytes() + valid.tobytes()

    def _evaluate(self, values) -> ServoEvaluation:
        key, x, d, _, _, valid = values
        parts = self._kernels.evaluation(values) if self._kernels is not None else None
        plan, law = parts if parts is not None else self._python_evaluation(values)
        e = ServoEvaluation(x, d[N_STAR].copy(), d[NSTATE].copy(), plan, law, held_twist(law.twist, valid[0] > 0.5))
        self._memo = (key, e)
        return e

    def _python_evaluation(self, values) -> tuple:
        """(PlannerEvaluation, LawOutputs) from the planner's and the law's own methods (they
        answer every case: the reference where a kernel does not)."""
        _, x, d, held, p, _ = values
        n_star = d[N_STAR].copy()
        plan = self.planner.evaluate_memoised(x[UPSILON_D], n_star)
        y_d = held if held is not None else x[UPSILON_D]
        return plan, self.controller.law(p, y_d, plan.upsilon_d_dot, float(x[Z1_HAT]),
                                         reference_normal(d[BRANCH].copy(), n_star))

    def DoCalcTimeDerivatives(self, context, derivatives):
        values = self._values(context)
        if self._memo is not None and self._memo[0] == values[0]:
            e = self._memo[1]
        else:
            x_dot = self._kernels.derivative(values) if self._kernels is not None else None
            if x_dot is not None:
                derivatives.get_mutable_vector().SetFromVector(x_dot)
                return
            e = self._evaluate(values)
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([e.plan.upsilon_d_dot, [e.law.z1_hat_dot]]))

    def _calc_outputs(self, context) -> tuple:
        """(camera twist (6), planner record, controller record) of :meth:`evaluate` at ``context``."""
        e = self.evaluate(context)  # the same evaluation after another system's update: its outputs too
        if e.outputs is None:
            e.outputs = (e.applied, self._planner_record(e), self._controller_record(e))
        return e.outputs

    def _planner_record(self, e) -> np.ndarray:
        return self.planner.record_of(e.plan, e.x[UPSILON_D], e.n_star)

    def _controller_record(self, e) -> np.ndarray:
        return self.controller.record_of(e.law, e.x[Z1_HAT:Z1_HAT + 1], e.nstate)

    # --- events ------------------------------------------------------------------------------
    def _initialize_plan(self, context, state):
        upsilon_d, n_star = self.planner.initial_plan(self._features.Eval(context))
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value().copy()
        x[UPSILON_D], d[N_STAR] = upsilon_d, n_star
        state.get_mutable_continuous_state().SetFromVector(x)
        state.get_mutable_discrete_state(0).SetFromVector(d)

    def _initialize_plan_seen(self, context, discrete_state):
        d = context.get_discrete_state(0).value().copy()
        d[PLAN_SEEN] = d[N_STAR]
        discrete_state.get_mutable_vector(0).SetFromVector(d)

    def _follow_branch(self, context, state):
        """The planner's re-plan (nf_step_events.replan)."""
        d, p = context.get_discrete_state(0).value(), self._frame.Eval(context)[0]
        if self._quiet_replan.holds(p, d):
            return EventStatus.DidNothing()
        plan = replan(self.planner, self.controller, p, d, context.get_time())
        self._quiet_replan.note(p, d, plan is not None)
        if plan is None:
            return EventStatus.DidNothing()
        x = context.get_continuous_state_vector().CopyToVector()
        d = d.copy()
        x[UPSILON_D], d[N_STAR], d[SEEN] = plan
        state.get_mutable_continuous_state().SetFromVector(x)
        state.get_mutable_discrete_state(0).SetFromVector(d)
        return EventStatus.Succeeded()

    def _track_branch(self, context, discrete_state):
        """The controller's decision (nf_step_events.track_branch), on the state the re-plan left."""
        d, p = context.get_discrete_state(0).value(), self._frame.Eval(context)[0]
        if self._quiet_track.holds(p, d):
            return EventStatus.DidNothing()
        rows = track_branch(self.controller, p, d, context.get_time(), lambda: context_log(self._log, context))
        self._quiet_track.note(p, d, rows is not None)
        if rows is None:
            return EventStatus.DidNothing()
        discrete_state.get_mutable_vector(0).SetFromVector(rows)
        return EventStatus.Succeeded()

    def _record_reference(self, context, discrete_state):
        """ReferenceAtCapture's periodic update, on Υ_d after the re-plan."""
        self.capture.record(self.capture.writable_state(discrete_state, self._capture_groups), context.get_time(),
                            context.get_continuous_state_vector().CopyToVector()[UPSILON_D],
                            self._stamp.Eval(context)[0], lambda: self._age.Eval(context)[0])


class ServoEvaluation:
    """One evaluation of :class:`FusedServoController`: the continuous state ``x``, the
    planner's n*, the n* estimator's state, the PlannerEvaluation, the LawOutputs and the
    twist the TwistHold passes (``applied``: the law's, zero while the frame is not valid);
    ``outputs``, once the ports asked, the twist and the two log records."""

    __slots__ = ("x", "n_star", "nstate", "plan", "law", "applied", "outputs")

    def __init__(self, x, n_star, nstate, plan, law, applied):
        self.x, self.n_star, self.nstate, self.plan, self.law, self.applied = x, n_star, nstate, plan, law, applied
        self.outputs = None  # (twist, planner record, controller record), once asked


__all__ = ["FusedServoController", "ServoEvaluation"]
