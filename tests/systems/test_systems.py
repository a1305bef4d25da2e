"""The LeafSystems on their own: ports, state, initialisation, Lyapunov V1, time scaling."""

import copy

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from nfvs_drake.builders import build_loop, make_controller, make_planner
from nfvs_drake.core.time_scaling import SpeedLimits
from nfvs_drake.scenarios import builtin_scenarios, transform_from_xyz_rpy


def _ports(system):
    ins = [system.get_input_port(i).get_name() for i in range(system.num_input_ports())]
    outs = [system.get_output_port(i).get_name() for i in range(system.num_output_ports())]
    return ins, outs


def test_controller_sees_only_pixels_and_the_plan():
    s = builtin_scenarios()["task4"]
    ins, outs = _ports(make_controller(s))
    assert ins == ["features", "upsilon_d", "upsilon_d_dot", "n_star"]  # n_star: the planner's plane normal
    for name in ["camera_twist", "e_v", "e_omega", "upsilon", "alpha1", "gamma", "z1_hat"]:
        assert name in outs
    loop = build_loop(s, log=False)
    # the controller's features input is wired to the camera's pixel output, nothing else
    assert loop.controller.num_continuous_states() == 1


def _planner_alone(s, speed_limits=None, duration=4.0):
    builder = DiagramBuilder()
    planner = builder.AddSystem(make_planner(s, speed_limits))
    src = builder.AddSystem(ConstantVectorSource(s.initial_features()))
    builder.Connect(src.get_output_port(), planner.GetInputPort("features"))
    logs = {name: LogVectorOutput(planner.GetOutputPort(port), builder, 0.002)
            for name, port in [("p", "desired_features"), ("phi", "navigation_function"),
                               ("twist", "desired_camera_twist"), ("s", "time_scaling")]}
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.get_mutable_integrator().set_target_accuracy(1e-6)
    sim.Initialize()
    sim.AdvanceTo(duration)
    ctx = sim.get_context()
    return planner, {k: (v.FindLog(ctx).sample_times(), v.FindLog(ctx).data().T) for k, v in logs.items()}


def test_planner_starts_at_the_first_image_and_reaches_the_goal_with_v1_non_increasing():
    s = builtin_scenarios()["task1"]
    planner, logs = _planner_alone(s)
    t, p = logs["p"]
    np.testing.assert_allclose(p[0], s.initial_features(), atol=1e-9)  # p̄_d(0) = p̄(0)
    assert np.max(np.abs(p[-1] - s.goal_features())) < 1e-3
    phi = logs["phi"][1][:, 0]
    assert np.max(np.diff(phi)) <= 1e-9 * phi[0]
    assert planner.num_continuous_states() == 6


def test_time_scaling_bounds_the_twist_and_keeps_the_image_path():
    """s(Υ_d) ∈ (0, 1] keeps the path: arc-length resampled paths agree within 1 px."""
    s = builtin_scenarios()["task1"]
    limits = SpeedLimits(v_max_mps=0.25, omega_max_radps=0.5, z1_star_max_m=0.4)
    _, raw = _planner_alone(s, None, 4.0)
    _, scaled = _planner_alone(s, limits, 12.0)
    w_raw = np.linalg.norm(raw["twist"][1][:, 3:], axis=1)
    w_scaled = np.linalg.norm(scaled["twist"][1][:, 3:], axis=1)
    assert w_raw.max() > 2.0  # the unscaled planner is far too fast for an arm
    assert w_scaled.max() <= 0.5 + 1e-9 and np.linalg.norm(scaled["twist"][1][:, :3], axis=1).max() <= 0.25 + 1e-9
    assert np.max(np.diff(scaled["phi"][1][:, 0])) <= 0.0 + 1e-12

    def resample(p, n=400):
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        s_arc = np.concatenate([[0], np.cumsum(seg)])
        grid = np.linspace(0, s_arc[-1], n)
        return np.column_stack([np.interp(grid, s_arc, p[:, j]) for j in range(p.shape[1])])

    d = np.max(np.abs(resample(raw["p"][1]) - resample(scaled["p"][1])))
    assert d < 1.0, f"paths differ by {d:.3f} px"


def test_diagram_has_no_algebraic_loop_and_named_handles():
    loop = build_loop(builtin_scenarios()["task2"])
    ctx = loop.diagram.CreateDefaultContext()
    loop.diagram.ForcedPublish(ctx)  # evaluating everything would throw on an algebraic loop
    assert {"features", "camera_twist", "phi", "z1_hat", "gamma"} <= set(loop.loggers)
    assert loop.planner.get_name() == "planner" and loop.controller.get_name() == "controller"


def _initial_n_star(s, features):
    builder = DiagramBuilder()
    planner = builder.AddSystem(make_planner(s))
    src = builder.AddSystem(ConstantVectorSource(features))
    builder.Connect(src.get_output_port(), planner.GetInputPort("features"))
    sim = Simulator(builder.Build())
    sim.Initialize()
    ctx = planner.GetMyContextFromRoot(sim.get_context())
    return planner.GetOutputPort("n_star").Eval(ctx), planner.GetOutputPort("desired_features").Eval(ctx)


def test_planner_keeps_a_consistent_prior_normal_and_replaces_a_contradicted_one():
    s = copy.deepcopy(builtin_scenarios()["task4"])
    s.target.pose = transform_from_xyz_rpy([0.0, 0.0, 0.0], [20.0, 0.0, 0.0])  # plane tilted 20°: n* ≠ (0, 0, 1)
    truth = s.n_star_true()
    p0 = s.initial_features()
    # A wrong prior: the first image contradicts it, the decomposed normal is used.
    n, pd = _initial_n_star(s, p0)
    assert np.degrees(np.arccos(np.clip(n @ truth, -1, 1))) < 1e-4
    np.testing.assert_allclose(pd, p0, atol=1e-6)
    # The true prior plus 0.1 px of noise: the prior explains the image and is kept.
    s.n_star_prior = truth.tolist()
    noisy = p0 + np.random.default_rng(0).normal(scale=0.1, size=8)
    n, _ = _initial_n_star(s, noisy)
    np.testing.assert_allclose(n, truth, atol=1e-12)
