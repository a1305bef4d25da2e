"""System tests of the eye-in-hand loop on the iiwa: the four tasks, limits and time scaling."""

import copy

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from nfvs_drake.iiwa_diagram import build_iiwa_loop, initial_posture, make_arm_plants
from nfvs_drake.robot_model import joint_limits
from nfvs_drake.scenario import ScenarioError, SpeedLimitsConfig, Transform, builtin_scenarios, get_scenario
from nfvs_drake.simulation import run
from nfvs_drake.systems import ArmCamera, CameraTwistToJointVelocity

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


def test_joint_controller_realises_a_constant_camera_twist():
    """CameraTwistToJointVelocity + InverseDynamicsController + plant: realised twist = command."""
    s = get_scenario("iiwa_task4")
    b = DiagramBuilder()
    plant, _, arm, cp, ca = make_arm_plants(s, b)
    _, q0 = initial_posture(s, cp, ca)
    plant.SetDefaultPositions(arm.model, q0)
    X_BC = arm.camera_frame.GetFixedPoseInBodyFrame()
    cam = b.AddSystem(ArmCamera(s.A(), s.target_points_world(), arm.link7.body().index(), X_BC))
    conv = b.AddSystem(CameraTwistToJointVelocity(cp, ca.camera_frame, joint_limits(cp, ca.model), q0, period_s=0.01))
    idc = b.AddSystem(InverseDynamicsController(cp, kp=np.full(7, 400.0), ki=np.zeros(7), kd=np.full(7, 40.0),
                                                has_reference_acceleration=True))
    V = np.array([0.02, -0.01, 0.03, 0.1, -0.05, 0.2])
    src = b.AddSystem(ConstantVectorSource(V))
    b.Connect(src.get_output_port(), conv.GetInputPort("camera_twist"))
    b.Connect(conv.GetOutputPort("desired_state"), idc.get_input_port_desired_state())
    b.Connect(conv.GetOutputPort("desired_acceleration"), idc.get_input_port_desired_acceleration())
    b.Connect(plant.get_state_output_port(arm.model), idc.get_input_port_estimated_state())
    b.Connect(idc.get_output_port_control(), plant.get_actuation_input_port(arm.model))
    b.Connect(plant.get_body_poses_output_port(), cam.GetInputPort("body_poses"))
    b.Connect(plant.get_body_spatial_velocities_output_port(), cam.GetInputPort("body_spatial_velocities"))
    d = b.Build()
    sim = Simulator(d)
    sim.AdvanceTo(0.5)
    twist = cam.GetOutputPort("camera_twist").Eval(cam.GetMyContextFromRoot(sim.get_context()))
    # J(q_k) is held over each 10 ms period while q moves: an O(h) error, 1e-4 here.
    np.testing.assert_allclose(twist, V, atol=5e-4)


def test_unreachable_scenario_pose_is_a_scenario_error():
    s = copy.deepcopy(builtin_scenarios()["iiwa_task2"])
    s.target.pose = Transform(translation=[1.4, 0.0, 0.0])
    s.goal_camera_pose = Transform(translation=[1.4, 0.0, 0.4], rotation=s.goal_camera_pose.rotation)
    with pytest.raises(ScenarioError, match="not reachable"):
        build_iiwa_loop(s)


def test_drakes_official_model_runs_the_same_task(results):
    from test_robot_model import OFFICIAL_URL, _official_models_dir

    folder = _official_models_dir()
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
