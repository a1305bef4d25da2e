"""The frame-rate bound (core/frame_rate_bound): the normalised adaptation that keeps the
sampled adaptive loop stable, checked against the eigenvalues of the one-frame step matrix
(independent truth), the paper's law where it does not apply, and closed-loop runs."""

import json
import math

import numpy as np
import pytest

from nfvs_drake.builders import make_controller
from nfvs_drake.cli.main import main
from nfvs_drake.core.frame_rate_bound import FRAME_IMAGE_STEP_PX, FRAME_RATE_MARGIN, adaptation_normaliser, frame_speed_limits
from nfvs_drake.runs import run
from nfvs_drake.scenarios import apply_overlay, get_scenario, validate
from nfvs_drake.scenarios.schema import ScenarioError


def _spectral_radius(K_v, z1, w, k2, T):
    """One held frame of z1* ė_v = −K_v e_v + z̃ w, ż̃ = −k2 w e_v as a forward-Euler step."""
    M = np.array([[-K_v / z1, w / z1], [-k2 * w, 0.0]])
    return max(abs(np.linalg.eigvals(np.eye(2) + T * M)))


def test_the_jury_condition_is_where_the_sampled_adaptive_loop_becomes_unstable():
    rng = np.random.default_rng(3)
    for _ in range(200):
        K_v, z1, k2, T = rng.uniform(0.5, 2), rng.uniform(0.2, 1.0), 10 ** rng.uniform(-5, -2), 1 / rng.uniform(15, 200)
        w_edge = np.sqrt(K_v / (k2 * T))  # k2 w² T = K_v
        assert _spectral_radius(K_v, z1, 0.9 * w_edge, k2, T) < 1.0
        assert _spectral_radius(K_v, z1, 1.1 * w_edge, k2, T) > 1.0
        # The normalised gain k2/(1 + k2 c w²) stays inside the bound for any image rate w.
        c = adaptation_normaliser([K_v] * 3, T)
        for w in (0.1 * w_edge, w_edge, 10 * w_edge, 1e3 * w_edge):
            k2_eff = k2 / (1 + k2 * c * w * w)
            assert k2_eff * w * w * T < FRAME_RATE_MARGIN * K_v * (1 + 1e-12)
            assert _spectral_radius(K_v, z1, w, k2_eff, T) < 1.0


def test_a_continuous_camera_keeps_the_paper_law_and_a_sampled_one_is_normalised():
    s = get_scenario("task4")
    assert make_controller(s).gains.adaptation_normaliser == 0.0
    sampled = apply_overlay(s, "{camera: {sampled: true}}")
    c = make_controller(validate(sampled)).gains.adaptation_normaliser
    assert c == pytest.approx((1 / 30.0) / (FRAME_RATE_MARGIN * 1.0))


@pytest.mark.parametrize("task", ["task1", "task2", "task3", "task4"])
def test_the_paper_gains_converge_on_a_30_hz_camera(task):
    r = run(apply_overlay(get_scenario(task), "{camera: {sampled: true}}"), progress=False)
    assert r.status == "converged", r.message


def test_the_plan_moves_the_image_at_most_a_step_per_frame():
    """The planner's time scaling on a frame camera: ω_max = Δ/(f T), v_max = Δ z1*_max/(f T)
    (Δ = 20 px, eq. 8); task 3's k1 = 1e6 plan, which finishes in 0.11 s on a continuous camera,
    is slowed to the bound (its desired camera turns no faster than ω_max)."""
    s = apply_overlay(get_scenario("task3"), "{camera: {sampled: true}, duration_s: 1.0}")
    r = run(s, progress=False)
    f = s.A_estimated()[0, 0]
    omega_max = FRAME_IMAGE_STEP_PX / (f / 30.0)
    assert abs(r.metrics["frame_rate_bound"]["planner_omega_max_radps"] - omega_max) < 1e-12
    w = np.linalg.norm(r.logs["desired_camera_twist"][:, 3:], axis=1)
    assert w.max() <= omega_max * (1 + 1e-9) and w.max() > 0.5 * omega_max
    assert frame_speed_limits(f, 1 / 30, 1.0) == (omega_max, omega_max)


def test_gains_too_fast_for_the_frame_rate_are_refused_naming_the_field():
    with pytest.raises(ScenarioError, match=r"gains\.K_omega"):
        validate(apply_overlay(get_scenario("task4"), "{camera: {sampled: true}, gains: {K_omega: [40, 40, 40]}}"))


def test_a_run_reports_when_the_bound_is_active(tmp_path, capsys):
    """metrics.json says whether the adaptation is normalised (the Jury edge with margin β,
    W_max = √(β K_v,min / (k2 T)): 61.2 px/s for task 4's gains at 30 Hz), and the CLI prints one
    line; a continuous camera reports none."""
    out = tmp_path / "sampled"
    assert main(["run", "task1", "--set", "camera.sampled: true", "--set", "duration_s: 0.2", "--out", str(out),
                 "--quiet"]) in (0, 1)
    printed = capsys.readouterr().out
    bound = json.loads((out / "metrics.json").read_text())["frame_rate_bound"]
    assert bound["active"] and abs(bound["period_s"] - 1 / 30) < 1e-12
    g = get_scenario("task1").gains
    assert abs(bound["max_image_rate_px_per_s"] - math.sqrt(FRAME_RATE_MARGIN * min(g.K_v) / (g.k2 / 30))) < 1e-9
    assert printed.count("frame-rate bound active") == 1
    continuous = run(apply_overlay(get_scenario("task1"), "{duration_s: 0.05}"), progress=False)
    assert continuous.metrics["frame_rate_bound"] is None
