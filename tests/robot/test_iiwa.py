"""System tests of the eye-in-hand loop on the iiwa: the four tasks, limits and time scaling."""

import copy

import numpy as np
import pytest
from pydrake.common.schema import Transform
from pydrake.systems.analysis import Simulator

from helpers import OFFICIAL_URL, official_models_dir
from nfvs_drake.builders import build_iiwa_station, build_loop
from nfvs_drake.runs import run
from nfvs_drake.scenarios import ScenarioError, SpeedLimitsConfig, builtin_scenarios, get_scenario

IIWA_TASKS = ["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"]


@pytest.fixture(scope="module")
def results(iiwa_ideal_results):
    return iiwa_ideal_results


@pytest.mark.parametrize("name", IIWA_TASKS)
def test_iiwa_task_converges_within_the_arms_limits(results, name):
    r = results[name]
    m = r.metrics
    assert m["status"] == "converged", m["message"]
    assert m["features_always_in_fov"] is True
    assert m["final_feature_error_px"] < 1.0
    assert m["peak_joint_speed_fraction"] <= 1.0
    assert m["joint_limit_reached"] is False and m["min_joint_limit_margin_rad"] > 0.05
    assert m["V1_max_increase"] <= 1e-6  # time scaling keeps V1 non-increasing
    # The arm realises the commanded camera twist closely once it is moving.
    assert m["twist_tracking_error_rms_mps"] < 0.03 and m["twist_tracking_error_rms_radps"] < 0.08
    # The camera ends at the goal (ground truth, not used by the controller).
    assert m["final_translation_error_m"] < 2e-3 and m["final_rotation_error_rad"] < 5e-3
    # The planner's desired speed honours the scenario's limits.
    lim = r.scenario.speed_limits
    assert m["peak_desired_linear_speed_mps"] <= lim.planner_v_max_mps * (1 + 1e-6)
    assert m["peak_desired_angular_speed_radps"] <= lim.planner_omega_max_radps * (1 + 1e-6)


def test_without_time_scaling_the_paper_gains_exceed_the_joint_speed_limits(results):
    s = get_scenario("iiwa_task4")
    s.speed_limits = SpeedLimitsConfig()  # no planner time scaling, no twist saturation
    s.duration_s = 3.0
    unscaled = run(s, progress=False).metrics
    scaled = results["iiwa_task4"].metrics
    # The unlimited joint velocities the twists would need: far beyond the limits without
    # scaling, within them with it; the limiter keeps the realised speeds inside either way.
    assert unscaled["peak_requested_joint_speed_fraction"] > 2.0
    assert unscaled["min_task_scale"] < 0.5
    assert unscaled["peak_joint_speed_fraction"] <= 1.0
    assert scaled["peak_requested_joint_speed_fraction"] <= 1.0
    assert scaled["min_task_scale"] == 1.0


def test_iiwa_station_realises_a_constant_camera_twist():
    """The station alone (twist → joints → ID controller → plant): realised twist = command."""
    station = build_iiwa_station(get_scenario("iiwa_task4"))
    V = np.array([0.02, -0.01, 0.03, 0.1, -0.05, 0.2])
    sim = Simulator(station.diagram)
    ctx = sim.get_mutable_context()
    station.diagram.GetInputPort("camera_twist").FixValue(ctx, V)
    sim.AdvanceTo(0.5)
    twist = station.diagram.GetOutputPort("camera.realised_twist").Eval(sim.get_context())
    # J(q_k) is held over each 20 ms period while q moves: an O(h) error, about 2e-4 here.
    np.testing.assert_allclose(twist, V, atol=1e-3)


def test_unreachable_scenario_pose_is_a_scenario_error():
    s = copy.deepcopy(builtin_scenarios()["iiwa_task2"])
    s.target.pose = Transform(translation=[1.4, 0.0, 0.0])
    s.goal_camera_pose = Transform(translation=[1.4, 0.0, 0.4], rotation=s.goal_camera_pose.rotation)
    with pytest.raises(ScenarioError, match="not reachable"):
        build_loop(s)


def test_drakes_official_model_runs_the_same_task(results):
    folder = official_models_dir()
    if folder is None:
        pytest.skip("Drake's official iiwa14 model folder is not available")
    s = get_scenario("iiwa_task4")
    s.robot.model_url = OFFICIAL_URL
    s.robot.packages = {"drake_models": folder}
    m = run(s, progress=False).metrics
    ref = results["iiwa_task4"].metrics
    assert m["status"] == "converged", m["message"]
    # Same kinematics and dynamics: the runs agree closely.
    assert abs(m["time_to_converge_s"] - ref["time_to_converge_s"]) < 0.05
    assert m["peak_joint_speed_fraction"] == pytest.approx(ref["peak_joint_speed_fraction"], rel=1e-3)
