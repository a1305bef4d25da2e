"""Event times and extremes from the continuous solution (runs/event_times.py), against
closed forms and high-accuracy reference runs."""

import numpy as np
import pytest

from nfvs_drake.core.camera_model import feature_rates, intrinsic_matrix, project_points
from nfvs_drake.core.rotations import rotation_from_axis_angle
from nfvs_drake.runs import run
from nfvs_drake.runs.event_times import CubicHermite
from nfvs_drake.scenarios import apply_overlay, get_scenario


def test_feature_rates_match_finite_differences_of_the_projection():
    rng = np.random.default_rng(0)
    A = intrinsic_matrix()
    for _ in range(50):
        P = rng.normal(size=(4, 3)) * [0.1, 0.1, 0.05] + [0, 0, 0.5]
        twist = rng.normal(size=6) * [0.1, 0.1, 0.1, 0.5, 0.5, 0.5]
        h = 1e-6
        # A world-fixed point seen from the camera after it moved by the twist for ±h.
        moved = []
        for sgn in (1, -1):
            R = rotation_from_axis_angle(sgn * h * twist[3:])  # R_C(0)C(h)
            moved.append(project_points(A, (P - sgn * h * twist[:3]) @ R))
        fd = (moved[0] - moved[1]).reshape(-1) / (2 * h)
        np.testing.assert_allclose(feature_rates(A, P, twist), fd, rtol=1e-6, atol=1e-6)


def test_cubic_hermite_is_exact_on_cubics_and_finds_their_maximum():
    t = np.array([0.0, 0.3, 1.0])
    f = lambda x: -2 * x**3 + x**2 + 1.5 * x  # noqa: E731
    df = lambda x: -6 * x**2 + 2 * x + 1.5  # noqa: E731
    c = CubicHermite(t, f(t), df(t))
    for x in np.linspace(0, 1, 17):
        assert c(x) == pytest.approx(f(x), abs=1e-12)
    x_star = (2 + np.sqrt(40)) / 12  # f'(x) = 0 in [0.3, 1]
    assert c.interval_max(1) == pytest.approx((x_star, f(x_star)), abs=1e-12)


def test_ibvs_convergence_time_within_a_millisecond_of_the_closed_form():
    """IBVS with the current interaction matrix and true depths on task 2 (fronto-parallel
    board, pure translation along the optical axis): the error s − s* always lies in the
    range of L, so ė = −λ e exactly and t_conv = ln(e0 / threshold) / λ."""
    s = apply_overlay(get_scenario("task2"), "{controller: ibvs, baseline: {ibvs_depth: 'true', gain: 1.0}}")
    r = run(s, progress=False)
    e0 = np.max(np.abs(s.initial_features() - s.goal_features()))
    exact = np.log(e0 / s.convergence_threshold_px) / s.baseline.gain
    m = r.metrics
    assert r.status == "converged"
    assert abs(m["time_to_converge_s"] - exact) < 1e-3, (m["time_to_converge_s"], exact)
    assert m["time_to_converge_at_steps_s"] - exact > 1e-3  # the step-sampled time is late


def test_fov_exit_time_within_a_millisecond_of_a_high_accuracy_run():
    """2.5D servoing pushes a feature out of the image on the 160° turn: the exit time on the
    interpolant of the default run (steps up to 50 ms) agrees with a run at accuracy 1e-9
    and 1 ms steps; the step at which the monitor saw it ended about 19 ms later."""
    s = apply_overlay(get_scenario("rot160"), "{controller: 2.5d}")
    r = run(s, progress=False)
    ref = run(apply_overlay(s, "{simulator: {accuracy: 1e-9, max_step_size: 0.001}}"), progress=False)
    assert r.status == ref.status == "features_left_fov"
    t, t_ref = r.metrics["fov_event"]["time_s"], ref.metrics["fov_event"]["time_s"]
    assert abs(t - t_ref) < 1e-3
    assert r.logs["t"][-1] - t_ref > 1e-2  # the step that detected the exit ended much later
