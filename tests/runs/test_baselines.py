"""Baseline controllers (IBVS, PBVS, 2.5D): closed-form cases, convergence, drop-in ports."""

import copy

import numpy as np
import pytest

from nfvs_drake.builders import make_controller, make_planner
from nfvs_drake.cli import main
from nfvs_drake.core.baseline_laws import hybrid_twist, ibvs_twist, interaction_matrix, pbvs_twist
from nfvs_drake.core.camera_pose import vector_to_pose
from nfvs_drake.core.rotations import rotation_from_axis_angle
from nfvs_drake.report.comparison import compare
from nfvs_drake.runs import run
from nfvs_drake.scenarios import get_scenario, transform_from_xyz_rpy, validate

CENTRED_SQUARE = [[-0.04, -0.04, 0.0], [0.04, -0.04, 0.0], [0.04, 0.04, 0.0], [-0.04, 0.04, 0.0]]


def _scenario(controller, xyz, rpy, duration=10.0, centred=False, **baseline):
    s = copy.deepcopy(get_scenario("task1"))
    s.name, s.controller, s.duration_s = f"{controller}_case", controller, duration
    s.initial_camera_in_goal = transform_from_xyz_rpy(xyz, rpy)
    if centred:
        s.target.points = copy.deepcopy(CENTRED_SQUARE)
    for k, v in baseline.items():
        setattr(s.baseline, k, v)
    return validate(s)


def test_interaction_matrix_matches_finite_differences_of_the_projection():
    rng = np.random.default_rng(0)
    P = rng.uniform([-0.1, -0.1, 0.3], [0.1, 0.1, 0.6], size=(4, 3))
    twist = rng.normal(size=6)
    L = interaction_matrix(P[:, :2] / P[:, 2:], P[:, 2])
    # Appendix A: a world point seen from the moving camera, ṁ̄ = −v − ω × m̄.
    eps = 1e-7
    P2 = P + eps * (-twist[:3] - np.cross(twist[3:], P))
    xy_dot = ((P2[:, :2] / P2[:, 2:]) - (P[:, :2] / P[:, 2:])) / eps
    np.testing.assert_allclose(L @ twist, xy_dot.reshape(-1), rtol=1e-5, atol=1e-7)


def test_pbvs_and_hybrid_laws_vanish_at_the_goal_and_reject_bad_input():
    np.testing.assert_allclose(pbvs_twist(np.eye(3), np.zeros(3), 0.4, 1.0), np.zeros(6), atol=1e-15)
    m = np.array([0.01, -0.02, 1.0])
    np.testing.assert_allclose(hybrid_twist(m, m, 1.0, np.eye(3), 0.4, 1.0), np.zeros(6), atol=1e-15)
    with pytest.raises(ValueError, match="alpha1"):
        hybrid_twist(m, m, -1.0, np.eye(3), 0.4, 1.0)
    with pytest.raises(ValueError, match="interaction"):
        ibvs_twist(m[None, :2], m[None, :2], [0.4], [0.4], 1.0, "bogus")
    # PBVS rotation part is −λθu of R_GC = Rᵀ.
    R = rotation_from_axis_angle([0.0, 0.0, 0.3])
    np.testing.assert_allclose(pbvs_twist(R, np.zeros(3), 0.4, 2.0)[3:], [0.0, 0.0, 0.6], atol=1e-12)


@pytest.mark.parametrize("theta_deg", [60.0, 90.0, 120.0])
def test_ibvs_optical_axis_rotation_retreats_to_z_over_cos_half_theta(theta_deg):
    """Chaumette (1998): straight image lines shrink the image by cos(θ/2)."""
    s = _scenario("ibvs", [0, 0, 0], [0, 0, theta_deg], centred=True, ibvs_depth="true")
    r = run(s, progress=False)
    assert r.status == "converged", r.message
    z_max = r.logs["point_depths"].mean(axis=1).max()
    assert z_max == pytest.approx(0.4 / np.cos(np.radians(theta_deg) / 2), rel=0.01)


def test_ibvs_half_turn_about_the_optical_axis_diverges_with_a_clear_status():
    s = _scenario("ibvs", [0, 0, 0], [0, 0, 180], duration=20.0, centred=True, ibvs_depth="true")
    r = run(s, progress=False)
    assert r.status == "diverged", r.message
    assert "diverged" in r.message
    ang = r.logs["camera_twist"][:, 3:]
    assert np.abs(ang).max() < 1e-6  # it only moves backwards (Chaumette 1998)
    assert np.all(r.logs["camera_twist"][:, 2] <= 1e-12)  # v_z < 0: away from the target


def test_pbvs_pure_translation_moves_the_camera_on_a_straight_line():
    s = _scenario("pbvs", [0.05, -0.03, -0.1], [0, 0, 0])
    r = run(s, progress=False)
    assert r.status == "converged", r.message
    P = np.array([vector_to_pose(x).translation() for x in r.logs["camera_pose"]])
    u = (P[-1] - P[0]) / np.linalg.norm(P[-1] - P[0])
    d = P - P[0]
    assert np.linalg.norm(d - np.outer(d @ u, u), axis=1).max() < 1e-9


@pytest.mark.parametrize("controller", ["ibvs", "pbvs", "2.5d"])
def test_each_baseline_converges_on_a_small_displacement(controller):
    r = run(_scenario(controller, [0.01, -0.01, -0.02], [3, -2, 5]), progress=False)
    m = r.metrics
    assert m["status"] == "converged", m["message"]
    assert m["final_feature_error_px"] < 0.1 and m["final_translation_error_m"] < 1e-3


@pytest.mark.parametrize("controller", ["ibvs", "pbvs", "2.5d"])
def test_baselines_have_the_ports_of_the_nf_controller(controller):
    def ports(sys):
        return ([sys.get_input_port(i).get_name() for i in range(sys.num_input_ports())],
                [sys.get_output_port(i).get_name() for i in range(sys.num_output_ports())])

    nf = get_scenario("task1")
    s = copy.deepcopy(nf)
    s.controller = controller
    assert ports(make_controller(s)) == ports(make_controller(nf))
    ref_out = ports(make_planner(s))[1]
    assert set(ports(make_planner(nf))[1]) <= set(ref_out)  # GoalReference stands in for the planner


def test_compare_reproduces_the_expected_picture(tmp_path):
    """On the stress cases: NF keeps every feature in view and converges on the large general
    motion and the 160° rotation; IBVS diverges on the 180° rotation; PBVS and 2.5D push
    features out of the image (measured, not assumed: see the README table)."""
    rows = compare(["general_large", "rot180"], ["nf", "ibvs", "pbvs", "2.5d"], tmp_path, progress=False)
    by = {(m["scenario"], m["controller"]): m for m in rows}
    assert by["general_large", "nf"]["status"] == "converged"
    assert by["general_large", "nf"]["max_feature_excursion_px"] == 0.0
    assert by["general_large", "pbvs"]["status"] == "features_left_fov"
    assert by["general_large", "pbvs"]["max_feature_excursion_px"] > 10.0
    assert by["rot180", "ibvs"]["status"] == "diverged"
    assert by["rot180", "2.5d"]["status"] == "features_left_fov"
    # The paper's method does not survive an exact half turn either (reported honestly):
    # its path retreats by metres, then the desired camera swings onto the target plane.
    assert by["rot180", "nf"]["status"] == "self_occlusion" and by["rot180", "nf"]["max_camera_retreat_m"] > 1.0
    assert by["rot180", "nf"]["self_occlusion_event"]["camera"] == "desired"
    assert by["rot180", "nf"]["max_feature_excursion_px"] == 0.0
    md = (tmp_path / "compare.md").read_text()
    assert "| general_large | nf | converged" in md and "rot180 / nf: **self_occlusion**" in md
    assert (tmp_path / "compare.csv").read_text().count("\n") == len(rows) + 1
    assert (tmp_path / "traj_general_large.png").exists() and (tmp_path / "traj_rot180.png").exists()


def test_compare_command(tmp_path, capsys):
    assert main(["compare", "--scenarios", "task2", "--controllers", "nf", "pbvs", "--out", str(tmp_path),
                 "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "| task2 | nf | converged" in out and "| task2 | pbvs | converged" in out
