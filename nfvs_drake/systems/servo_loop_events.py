"""The fused NF loop's events (:class:`~nfvs_drake.systems.FreeFlyingServoLoop`), in the
modular loop's phases: at initialisation the planner's plan of the first image; at every step
start the planner's re-plan (unrestricted), then — discrete, on the state it leaves — the
controller's branch decision, the holds' frame (at the frame times) and the feature filter's
update (its delay after them), each writing only its own rows of the one discrete vector.
Without the filter nothing reads the twist between the re-plan and the decision, and the
decision is taken in the re-plan's update (the same values, one Python call a step)."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import EventStatus

from .context_log import context_log
from .frame_sample_hold import frame_sample, frame_value
from .nf_step_events import N_STAR, NF_ROWS, PLAN_SEEN, SEEN, decision, replan, track_branch
from .servo_loop_state import (
    CAMERA,
    ESTIMATE,
    FEATURES_HELD,
    FRAMES,
    LAST_TWIST,
    UPDATES,
    UPSILON_D,
    UPSILON_D_HELD,
    UPSILON_D_SAMPLES,
    VALID,
    VARIANCE,
)


class ServoLoopEvents:
    """FreeFlyingServoLoop's event handlers (a mixin: the loop holds ``camera``, ``planner``,
    ``controller``, ``feature_filter``, ``_measurement``, ``_log``, ``_memo``, ``evaluate`` and
    ``_seen``)."""

    def _initialize(self, context, state):
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value().copy()
        features = self.camera.view_of_state(x[CAMERA])[1]
        x[UPSILON_D], d[N_STAR] = self.planner.initial_plan(frame_value(features, 0, self._measurement))  # what it measures
        d[PLAN_SEEN] = d[N_STAR]  # the controller's initialisation event
        state.get_mutable_continuous_state().SetFromVector(x)
        state.get_mutable_discrete_state(0).SetFromVector(d)

    def _follow_branch(self, context, state):
        """The planner's re-plan at a step start (its unrestricted update, nf_step_events.replan)
        from what the servo reads (the step-end evaluation, from the memo). Without the feature
        filter no update of this step start reads the twist between the re-plan and the branch
        decision, so the decision is taken here too, on the state the re-plan leaves (one Python
        call a step); the filter's update needs the twist in between: then :meth:`_track_branch`."""
        d = context.get_discrete_state(0).value()
        p, t = self.evaluate(context).filtered, context.get_time()
        dec = decision(self.controller, p, d, t)
        plan = replan(self.planner, self.controller, p, d, t, dec)
        x = None
        if plan is not None:
            x = context.get_continuous_state_vector().CopyToVector()
            d = d.copy()
            x[UPSILON_D], d[N_STAR], d[SEEN] = plan
        rows = None
        if self.feature_filter is None:  # without a re-plan, on the rows the decision saw
            rows = track_branch(self.controller, p, d, t, lambda: context_log(self._log, context),
                                dec if plan is None else None)
        if plan is None and rows is None:
            return EventStatus.DidNothing()
        if x is not None:
            state.get_mutable_continuous_state().SetFromVector(x)
        if rows is not None:
            d = np.array(d)
            d[NF_ROWS] = rows
        state.get_mutable_discrete_state(0).SetFromVector(d)
        return EventStatus.Succeeded()

    def _track_branch(self, context, discrete_state):
        """With the feature filter: the controller's branch decision (its discrete update,
        nf_step_events.track_branch), on the state the re-plan left, beside the holds' and the
        filter's updates (its rows only)."""
        rows = track_branch(self.controller, self._servo_features(context), context.get_discrete_state(0).value(),
                            context.get_time(), lambda: context_log(self._log, context))
        if rows is None:
            return EventStatus.DidNothing()
        discrete_state.get_mutable_vector(0).get_mutable_value()[NF_ROWS] = rows
        return EventStatus.Succeeded()

    def _servo_features(self, context) -> np.ndarray:
        """What the servo reads at ``context`` (evaluate's ``filtered``) without the law: after a
        re-plan the decision asks at a state no evaluation has seen."""
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value()
        if self._memo is not None and self._memo[0] == (x.tobytes(), d.tobytes()):
            return self._memo[1].filtered
        return self._seen(x, d)[3]

    def _take_frame(self, context, discrete_state):
        """The holds' periodic update at t_k = k/f_c: frame k (kept only when valid), and Υ_d at t_k
        (its rows only: the branch decision may update the others at the same instant)."""
        x = context.get_continuous_state_vector().CopyToVector()
        d = context.get_discrete_state(0).value()
        k = int(d[FRAMES])
        u = self.camera.view_of_state(x[CAMERA])[1]
        value, valid = frame_sample(u, k, self._measurement)
        out = discrete_state.get_mutable_vector(0).get_mutable_value()
        if valid:
            out[FEATURES_HELD] = value
        out[VALID], out[FRAMES] = 1.0 if valid else 0.0, k + 1
        out[UPSILON_D_HELD], out[UPSILON_D_SAMPLES] = x[UPSILON_D], d[UPSILON_D_SAMPLES] + 1

    def _filter_frame(self, context, discrete_state):
        """FeatureKalmanFilter's periodic update: the held frame (a refused one only predicts) and
        the twist commanded now (after a re-plan at this step start, before its branch decision)."""
        e = self.evaluate(context)
        d = context.get_discrete_state(0).value()
        twist = e.applied  # what the TwistHold commands now (zero while the frame is refused)
        estimate, variance = self.feature_filter.updated(d[UPDATES], d[ESTIMATE].copy(), d[VARIANCE],
                                                         d[LAST_TWIST].copy(), twist, e.measured, e.valid)
        out = discrete_state.get_mutable_vector(0).get_mutable_value()
        out[ESTIMATE], out[VARIANCE], out[LAST_TWIST], out[UPDATES] = estimate, variance, twist, d[UPDATES] + 1


__all__ = ["ServoLoopEvents"]
