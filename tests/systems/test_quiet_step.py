"""The step-start events' "nothing changes" memo (nf_step_events.QuietStep) rests on one claim:
at a held frame (the n* estimator has seen it, BranchTracker.time_free) the branch decision
does not depend on the time. Checked here against fresh trackers asked at other times, and the
memo's bookkeeping: a change, or a frame not yet seen, is never remembered."""

import copy

import numpy as np

from nfvs_drake.builders.servo_controller import build_servo_controller
from nfvs_drake.scenarios import get_scenario, validate
from nfvs_drake.systems.nf_step_events import BRANCH, N_STAR, NSTATE, PLAN_SEEN, QuietStep, initial_nf_state


def _scenario():
    s = copy.deepcopy(get_scenario("iiwa_task4"))
    s.camera.pixel_noise_px = 0.5  # noisy features: the n* estimator filters them (not exact)
    return validate(s)


def _controller():
    s = _scenario()
    servo = build_servo_controller(s, capture_period_s=s.hardware.command_period_s)
    assert not servo.controller.branches.normals.exact
    return servo.controller, servo.planner, s


def test_a_held_frame_is_decided_alike_at_any_time():
    controller, planner, s = _controller()
    rng = np.random.default_rng(3)
    p0 = np.asarray(s.initial_features(), dtype=float).reshape(8)
    for k in range(12):
        p = p0 + rng.normal(0.0, 0.5, 8)  # a noisy frame
        d = initial_nf_state(planner, controller)
        seen = controller.branches.normals.step(d[NSTATE], p, 0.1 * k).state
        d[NSTATE] = seen
        assert controller.branches.time_free(p, d[NSTATE])
        assert not controller.branches.time_free(p + 1e-9, d[NSTATE])  # another frame: not held
        decisions = []
        for t in (0.1 * k, 0.1 * k + 0.005, 0.1 * k + 3.0):
            fresh = _controller()[0]  # a tracker without a memo
            dec = fresh.branches.decide(p, d[N_STAR], d[BRANCH], d[PLAN_SEEN], d[NSTATE], t)
            decisions.append((dec.switch, dec.reason, np.asarray(dec.estimate).tobytes(), dec.nstate.tobytes(),
                              np.asarray(dec.est.n_star).tobytes()))
        assert decisions[0] == decisions[1] == decisions[2]


def test_the_memo_keeps_only_a_held_frame_that_changed_nothing():
    controller, planner, s = _controller()
    p = np.asarray(s.initial_features(), dtype=float).reshape(8) + 0.3
    d = initial_nf_state(planner, controller)
    quiet = QuietStep(controller.branches)
    quiet.note(p, d, changed=False)  # the estimator has not seen this frame: the time matters
    assert not quiet.holds(p, d)
    d[NSTATE] = controller.branches.normals.step(d[NSTATE], p, 0.0).state
    quiet.note(p, d, changed=True)
    assert not quiet.holds(p, d)
    quiet.note(p, d, changed=False)
    assert quiet.holds(p, d) and not quiet.holds(p + 0.1, d)
    other = d.copy()
    other[BRANCH] = [0.0, 0.0, 1.0]
    assert not quiet.holds(p, other)
