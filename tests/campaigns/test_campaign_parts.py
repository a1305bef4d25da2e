"""The parts of a Monte Carlo campaign against independent truth: the Wilson interval (the
roots of its defining quadratic), the sampled poses (orbit geometry, feasibility recomputed
from the written YAML), the sampled noisy camera, the calibration error, the workspace
status, and the spec's error messages."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from nfvs_drake.builders.loop import build_loop
from nfvs_drake.campaigns import CampaignSpec, CampaignSpecError, load_spec, wilson_interval
from nfvs_drake.campaigns.runner import RunTask, run_task
from nfvs_drake.campaigns.sampling import REJECTION_REASONS, arm_check_for, draw_sample
from nfvs_drake.campaigns.spec_io import base_scenario, check_spec
from nfvs_drake.runs.simulation import run
from nfvs_drake.scenarios import get_scenario, load_scenario
from nfvs_drake.systems import frame_noise


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (297, 300), (150, 300), (1, 1)])
def test_wilson_interval_is_the_root_pair_of_its_quadratic(k, n):
    z = 1.959963984540054
    p = k / n
    # |p̂ − p| = z √(p(1−p)/n)  ⇔  (1 + z²/n) p² − (2p̂ + z²/n) p + p̂² = 0
    roots = np.sort(np.roots([1 + z * z / n, -(2 * p + z * z / n), p * p]).real)
    lo, hi = wilson_interval(k, n)
    np.testing.assert_allclose([lo, hi], roots, atol=1e-12)
    assert 0.0 <= lo <= p <= hi <= 1.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def _spec(**fields) -> CampaignSpec:
    spec = CampaignSpec(name="t", scenario="task4", controllers=["nf"], samples=5, seed=7)
    for key, value in fields.items():
        setattr(spec, key, value)
    return check_spec(spec)


def test_samples_are_feasible_deterministic_and_independent_of_order():
    spec = _spec()
    spec.initial_pose.rotation_deg = [0.0, 150.0]
    base = base_scenario(spec)
    forward = [draw_sample(spec, base, i) for i in range(12)]
    backward = [draw_sample(spec, base, i) for i in reversed(range(12))][::-1]
    rejected = dict.fromkeys(REJECTION_REASONS, 0)
    for a, b in zip(forward, backward):
        assert a.scenario_yaml == b.scenario_yaml and a.parameters == b.parameters
        s = load_scenario(a.scenario_yaml)  # what a worker and `nfvs-drake run` read
        X = s.X_WC_initial()
        assert np.all(s.points_in_camera(X)[:, 2] > 0)
        assert s.image_bounds.border_margin(s.initial_features()) >= spec.initial_pose.feature_margin_px
        X_WT = s.target.pose.GetDeterministicValue()
        assert X_WT.rotation().matrix()[:, 2] @ (X.translation() - X_WT.translation()) > 0  # printed side
        assert 0.0 <= a.parameters.rotation_deg <= 150.0
        assert a.parameters.attempts == 1 + sum(a.parameters.rejections.values())
        for key, v in a.parameters.rejections.items():
            rejected[key] += v
    assert rejected["camera_behind_board"] > 0  # random axes up to 150 deg: many turn the camera behind the board
    assert draw_sample(_spec(seed=8), base, 0).scenario_yaml != forward[0].scenario_yaml


def test_an_orbit_start_keeps_the_target_centroid_where_the_goal_camera_sees_it():
    spec = _spec()
    spec.initial_pose.rotation_deg = [40.0, 40.0]
    base = base_scenario(spec)
    c_goal = base.points_in_camera(base.X_WG()).mean(axis=0)
    for i in range(5):
        smp = draw_sample(spec, base, i)
        s = load_scenario(smp.scenario_yaml)
        np.testing.assert_allclose(s.points_in_camera(s.X_WC_initial()).mean(axis=0), c_goal, atol=1e-9)
        R = s.initial_camera_in_goal.GetDeterministicValue().rotation()
        assert math.degrees(R.ToAngleAxis().angle()) == pytest.approx(40.0, abs=1e-9)


def test_perturbations_reach_the_scenario():
    spec = _spec()
    q = spec.perturbations
    q.pixel_noise_px, q.focal_length_error, q.principal_point_offset_px = [0.5, 0.5], [0.05, 0.05], [-3.0, 3.0]
    q.z1_hat_error, q.board_tilt_deg = [0.2, 0.2], [10.0, 10.0]
    base = base_scenario(spec)
    s = load_scenario(draw_sample(spec, base, 0).scenario_yaml)
    assert s.camera.pixel_noise_px == 0.5 and s.camera.sampled
    A, A_est = s.A(), s.A_estimated()
    np.testing.assert_allclose(A_est[[0, 1], [0, 1]], 1.05 * A[[0, 1], [0, 1]])
    assert np.all(np.abs(A_est[:2, 2] - A[:2, 2]) <= 3.0)
    assert s.z1_hat_initial_m == pytest.approx(1.2 * s.z1_star_true_m())
    n_board = s.target.pose.GetDeterministicValue().rotation().matrix()[:, 2]
    assert math.degrees(math.acos(n_board @ [0.0, 0.0, 1.0])) == pytest.approx(10.0, abs=1e-9)
    loop = build_loop(s, log=False)
    np.testing.assert_allclose(loop.controller.A, A_est)  # the controller's A is the erroneous one


def test_sampled_camera_holds_each_frame_with_noise_of_the_given_sigma():
    s = get_scenario("task4")
    s.camera.pixel_noise_px, s.camera.noise_seed, s.camera.frame_rate_hz = 0.5, 11, 30.0
    loop = build_loop(s, log=False)
    sim = Simulator(loop.diagram)
    sim.Initialize()
    ctx = sim.get_mutable_context()
    measured, true = loop.diagram.GetOutputPort("camera.features"), loop.diagram.GetOutputPort("camera.true_features")
    np.testing.assert_allclose(measured.Eval(ctx) - true.Eval(ctx), frame_noise(11, 0, 0.5), atol=1e-12)
    sim.AdvanceTo(0.010)
    first = measured.Eval(ctx).copy()
    sim.AdvanceTo(0.030)
    np.testing.assert_array_equal(measured.Eval(ctx), first)  # held until the next frame (t = 1/30 s)
    sim.AdvanceTo(0.040)
    assert not np.array_equal(measured.Eval(ctx), first)
    draws = np.array([frame_noise(3, k, 0.5) for k in range(4000)]).ravel()
    assert abs(draws.std() - 0.5) < 0.01 and abs(draws.mean()) < 0.01
    np.testing.assert_array_equal(frame_noise(3, 17, 0.5), frame_noise(3, 17, 0.5))


def test_a_camera_leaving_the_workspace_ends_the_run_with_its_status():
    s = get_scenario("task1")  # IBVS retreats ~0.17 m on a 90 deg optical-axis turn (Chaumette 1998)
    s.controller, s.workspace_max_distance_m = "ibvs", 0.1
    result = run(s, progress=False, catch_signals=False)
    assert result.status == "workspace_exceeded"
    assert "0.1 m" in result.message and result.metrics["workspace_event"]["distance_m"] > 0.1
    with pytest.raises(Exception, match="workspace_max_distance_m"):
        s.initial_camera_in_goal.translation = [0.2, 0.0, 0.0]
        run(s, progress=False, catch_signals=False)


def test_a_failing_task_is_a_row_with_its_message_never_an_exception():
    result = run_task(RunTask(sample=3, controller="nf", scenario_yaml="gains: {k1: fast}"))
    assert result["outcome"]["status"] == "error" and not result["outcome"]["success"]
    assert "gains.k1" in result["outcome"]["message"]


@pytest.mark.parametrize("text, field", [
    ("initial_pose: {rotaton_deg: [0, 90]}", "did you mean 'initial_pose.rotation_deg'"),
    ("initial_pose: {rotation_deg: [90, 10]}", "initial_pose.rotation_deg: low 90 is above high 10"),
    ("initial_pose: {rotation_deg: [0, 200]}", "initial_pose.rotation_deg must lie within [0, 180]"),
    ("perturbations: {pixel_noise_px: [-1, 0]}", "perturbations.pixel_noise_px"),
    ("controllers: [nf, lqr]", "controllers must be one of nf, ibvs, pbvs, 2.5d"),
    ("samples: 0", "samples must be an integer >= 1"),
    ("samples: many", "samples: expected an integer"),
    ("initial_pose: {mode: spiral}", "initial_pose.mode must be one of orbit, free"),
    ("scenario: task9", "campaign spec scenario"),
    ("overlay: 'gains: {kapa: 3}'", "did you mean 'gains.kappa'"),
])
def test_a_bad_spec_is_one_message_naming_the_field(tmp_path, text, field):
    path = tmp_path / "spec.yaml"
    path.write_text(text + "\n")
    with pytest.raises(CampaignSpecError) as info:
        spec = load_spec(path)
        base_scenario(spec)
    assert field in str(info.value) and "\n" not in str(info.value)


def test_iiwa_samples_are_reachable_and_unreachable_draws_are_counted():
    spec = _spec(scenario="iiwa_task4", robot="iiwa")
    p = spec.initial_pose
    p.mode, p.rotation_deg, p.translation_m, p.feature_margin_px = "free", [0.0, 30.0], [0.3, 0.3, 0.6], 0.0
    base = base_scenario(spec)
    check = arm_check_for(spec, base)
    samples = [draw_sample(spec, base, i, check) for i in range(3)]
    assert sum(s.parameters.rejections["unreachable"] for s in samples) > 0
    for smp in samples:
        s = load_scenario(smp.scenario_yaml)
        assert s.robot.kind == "iiwa" and check(s)  # the arm reaches the accepted start
