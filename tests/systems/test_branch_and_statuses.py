"""One plane normal and one continuous decomposition branch for planner and controller on
tilted boards; the self-occlusion (γ → 0, eq. 55) and planner-local-minimum statuses."""

import numpy as np
import pytest

import nfvs_drake.builders.servo_controller as servo_module
from nfvs_drake.builders import build_loop
from nfvs_drake.core.homography_estimator import HomographyEstimator
from nfvs_drake.core.pose_image_map import PoseImageMap
from nfvs_drake.core.rotations import angle_deg
from nfvs_drake.core.tracking_law import lyapunov_v2, measured_pose
from nfvs_drake.runs import run
from nfvs_drake.runs.metrics import image_path_deviation_px
from nfvs_drake.scenarios import apply_overlay, get_scenario
from nfvs_drake.systems import NavigationFunctionPlanner

# Task 4 on boards tilted 35° (default prior n* = (0, 0, 1)); found by
# examples/tilted_board_batch.py (seed 1): in the first the nearest-to-prior branch at
# t = 0 is the true one, in the second it is the other one.
RIGHT_FIRST = """{name: tilt35_right, duration_s: 6.0,
  target: {pose: {rotation: !Rpy {deg: [-34.903494416774265, -2.5973212158313803, 0.0]}}},
  initial_camera_in_goal: {translation: [-0.009200826123290921, 0.03932431125845301, -0.010896103635700649],
                           rotation: !Rpy {deg: [5.859554554435955, 2.3565863169161343, -9.293758848915584]}}}"""
WRONG_FIRST = """{name: tilt35_wrong, duration_s: 6.0,
  target: {pose: {rotation: !Rpy {deg: [29.1937165357866, 19.30613671421965, 0.0]}}},
  initial_camera_in_goal: {translation: [-0.013592331219376613, -0.019296612866379174, 0.044932944173096775],
                           rotation: !Rpy {deg: [-4.613709846615127, 0.17688766428700567, -6.0915235366881575]}}}"""


def _v2(r):
    s = r.scenario
    return lyapunov_v2(r.logs["e_omega"], r.logs["e_v"], s.z1_star_true_m(), r.logs["z1_hat"][:, 0], s.gains.k2)


def _with_true_prior(s):
    return apply_overlay(s, f"{{n_star_prior: {s.n_star_true().tolist()}}}")


@pytest.fixture(scope="module")
def tilted():
    out = {}
    for key, text in (("right", RIGHT_FIRST), ("wrong", WRONG_FIRST)):
        s = apply_overlay(get_scenario("task4"), text)
        out[key] = (run(s, progress=False), run(_with_true_prior(s), progress=False))
    return out


def test_planner_and_controller_start_from_one_normal(tilted):
    for r, _ in tilted.values():
        n_planner, n_branch = r.logs["n_star"][0], r.logs["branch_normal"][0]
        assert angle_deg(n_planner, n_branch) < 1e-6  # the controller's branch is the planner's normal


def test_right_first_branch_is_kept_and_follows_the_true_prior_run(tilted):
    r, ref = tilted["right"]
    m = r.metrics
    assert m["branch_normal_initial_error_deg"] < 1e-4 and m["branch_normal_final_error_deg"] < 1e-4
    assert m["branch_switches"] == [] and r.status == "converged"
    assert image_path_deviation_px(r.logs, ref.logs) < 2.0
    V2 = _v2(r)
    assert np.max(np.diff(V2)) <= 1e-4 * V2[0]


def test_a_wrong_first_branch_is_left_once_logged_and_re_planned(tilted):
    """Both decompositions explain the first image exactly; the wrong one's normal drifts as
    the camera moves while the true one stays put, until the true one is the nearer to the
    planned n*: one logged switch, the planner re-plans with the true normal in the same
    step, the branch normal moves continuously otherwise and V2 never rises."""
    r, _ = tilted["wrong"]
    m = r.metrics
    assert m["branch_normal_initial_error_deg"] > 1.0  # the first choice was wrong
    assert len(m["branch_switches"]) == 1 and m["branch_normal_final_error_deg"] < 1e-4
    t_switch = m["branch_switches"][0]["time_s"]
    t, n = r.logs["t"], r.logs["branch_normal"]
    before = t < t_switch
    steps = [angle_deg(a, b) for a, b in zip(n[before][:-1], n[before][1:])]
    assert max(steps) < 5.0  # no silent jump before the logged switch
    after = t > t_switch
    assert max(angle_deg(x, r.scenario.n_star_true()) for x in n[after]) < 1e-2  # then the true normal, kept
    assert angle_deg(r.logs["n_star"][-1], r.scenario.n_star_true()) < 1e-2  # the planner re-planned with it
    # V2 falls along the whole run: at the switch the re-plan sets Υ_d = Υ, so e_ω = e_v = 0.
    V2 = _v2(r)
    assert np.max(np.diff(V2)) <= 1e-4 * V2[0]
    k = int(np.searchsorted(t, t_switch))
    np.testing.assert_allclose(r.logs["e_omega"][k + 1], 0.0, atol=1e-9)  # [k]: logged before the step
    assert r.status == "converged"


def test_a_half_turn_ends_with_self_occlusion_before_the_desired_camera_crosses_the_plane():
    r = run(get_scenario("rot180"), progress=False)
    ev = r.metrics["self_occlusion_event"]
    assert r.status == "self_occlusion", r.message
    assert ev["camera"] == "desired" and 0 < ev["gamma"] < r.scenario.self_occlusion_gamma
    assert 7.0 < ev["time_s"] < 7.75  # the Π failure (desired camera behind the plane) came at 7.74 s
    assert np.all(r.logs["gamma_d"][:, 0] > 0)
    assert "reached the target plane" in r.message


class _LinearNavigationFunction:
    """φ(p) = φ0 + wᵀ(p − p0): a stand-in whose gradient w is chosen in the left null space
    of L_Υd at the start, so that Lᵀ∇φ = 0 while ∇φ ≠ 0 — the spurious critical point of
    Remark 2 by construction."""

    def __init__(self, phi0, w, p0):
        self.phi0, self.w, self.p0 = phi0, np.asarray(w, float), np.asarray(p0, float)

    def value_and_gradient(self, p):
        return self.phi0 + self.w @ (np.asarray(p) - self.p0), self.w


def _stalled_planner_loop(scenario, w_in_null_space: bool):
    s = scenario
    p0 = s.initial_features()
    upsilon0, _ = measured_pose(p0, HomographyEstimator(s.goal_features().reshape(4, 2), s.A(), s.n_star_prior))
    L = PoseImageMap(s.A(), s.goal_features(), s.n_star_prior).jacobian(upsilon0)
    U, _, _ = np.linalg.svd(L)
    w = U[:, -1] if w_in_null_space else U[:, 0]  # left null space of L, or its range
    nav = _LinearNavigationFunction(0.06, 4e-3 * w, p0)

    def make_planner(s, speed_limits=None):
        planner = NavigationFunctionPlanner(s.A(), s.goal_features(), s.n_star_prior, nav, s.gains.k1)
        planner.set_name("planner")
        return planner

    def build(scenario, **kwargs):
        original = servo_module.make_planner
        servo_module.make_planner = make_planner
        try:
            return build_loop(scenario, **kwargs)
        finally:
            servo_module.make_planner = original

    return build


def test_a_planner_stalled_at_a_spurious_critical_point_ends_with_its_own_status():
    s = apply_overlay(get_scenario("task4"), "{duration_s: 2.0}")
    r = run(s, progress=False, build=_stalled_planner_loop(s, w_in_null_space=True))
    ev = r.metrics["planner_stall_event"]
    assert r.status == "planner_local_minimum", r.message
    assert ev["phi"] == pytest.approx(0.06, rel=1e-6) and ev["stall_measure"] < 1e-8
    assert ev["since_s"] == 0.0 and ev["time_s"] == pytest.approx(s.planner_stall_time_s, abs=0.06)
    # The same φ with its gradient in the range of L is no critical point: the planner moves.
    r = run(s, progress=False, build=_stalled_planner_loop(s, w_in_null_space=False))
    assert r.status != "planner_local_minimum" and r.metrics["planner_stall_event"] is None


# A real spurious minimum of the navigation function through Π (found by orbiting the goal
# camera 95.9° about the target centroid on a board tilted 40°, true n* as the prior).
SPURIOUS_MINIMUM = """{name: spurious_minimum, duration_s: 8.0,
  target: {pose: {rotation: !Rpy {deg: [-16.32978435365951, 36.84329169554448, 0.0]}}},
  n_star_prior: [-0.575438992078, 0.281165611396, 0.767994703995],
  initial_camera_in_goal: {translation: [0.228964080259, 0.270127357796, 0.212081291953],
                           rotation: !Rpy {deg: [-40.777625167, -51.92470404, 97.619615251]}}}"""


def test_the_paper_planner_stalls_in_a_real_spurious_minimum_and_the_run_says_so():
    """Theorem 1 assumes ∇φ ∉ NS(L_Υdᵀ); here eq. (28) drives Υ_d to a point where the
    reduced gradient vanishes (ratio ~1e-13) while φ ≈ 0.07 and the image is ~20 px from
    the goal, about 76° of rotation away from it: the run stops early with its own status."""
    s = apply_overlay(get_scenario("task4"), SPURIOUS_MINIMUM)
    r = run(s, progress=False)
    ev = r.metrics["planner_stall_event"]
    assert r.status == "planner_local_minimum", r.message
    assert 0.05 < ev["phi"] < 0.1 and ev["stall_measure"] < 1e-9
    assert np.degrees(np.linalg.norm(ev["upsilon_d"][3:])) > 60  # far from the goal orientation
    assert r.metrics["sim_time_s"] < 3.0 and r.metrics["final_feature_error_px"] > 5
