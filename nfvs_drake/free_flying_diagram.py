"""Builder of the free-flying-camera closed loop: planner → controller → camera (section 5)."""

from __future__ import annotations

import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from .navigation_function import NavigationFunction
from .scenario import Scenario, validate
from .systems import AdaptiveHomographyController, CameraKinematics, NavigationFunctionPlanner
from .time_scaling import SpeedLimits
from .tracking_law import TrackingGains

# Signals logged by :func:`add_loggers`: (name, system attribute, output port).
LOGGED_SIGNALS = [
    ("features", "camera", "features"),
    ("camera_pose", "camera", "camera_pose"),
    ("point_depths", "camera", "point_depths"),
    ("desired_features", "planner", "desired_features"),
    ("upsilon_d", "planner", "upsilon_d"),
    ("upsilon_d_dot", "planner", "upsilon_d_dot"),
    ("phi", "planner", "navigation_function"),
    ("time_scaling", "planner", "time_scaling"),
    ("desired_camera_twist", "planner", "desired_camera_twist"),
    ("camera_twist", "controller", "camera_twist"),
    ("e_v", "controller", "e_v"),
    ("e_omega", "controller", "e_omega"),
    ("upsilon", "controller", "upsilon"),
    ("alpha1", "controller", "alpha1"),
    ("gamma", "controller", "gamma"),
    ("z1_hat", "controller", "z1_hat"),
]


@dataclasses.dataclass
class ServoLoop:
    """A built diagram with named handles to its systems and loggers."""

    diagram: Diagram
    planner: NavigationFunctionPlanner
    controller: AdaptiveHomographyController
    camera: object  # CameraKinematics or the robot-side camera system
    loggers: dict[str, VectorLogSink]
    scenario: Scenario
    # Further named handles of robot loops (plant, arm controller, limits, postures, ...).
    extras: dict = dataclasses.field(default_factory=dict)


def make_planner(s: Scenario, speed_limits: SpeedLimits | None = None) -> NavigationFunctionPlanner:
    """The scenario's planner; ``speed_limits`` defaults to the scenario's time scaling.
    For a baseline controller (``s.controller`` != ``nf``) a GoalReference with the
    planner's port names takes its place."""
    if s.controller != "nf":
        from .systems.baseline_controllers import GoalReference
        ref = GoalReference(s.goal_features(), s.n_star_prior)
        ref.set_name("planner")
        return ref
    A = s.A()
    if speed_limits is None:
        speed_limits = s.speed_limits.planner_limits()
    nav = NavigationFunction(s.goal_features(), s.gains.K, s.gains.kappa, s.image_bounds.to_bounds())
    planner = NavigationFunctionPlanner(A, s.goal_features(), s.n_star_prior, nav, s.gains.k1, speed_limits,
                                        s.planner_phi_hold)
    planner.set_name("planner")
    return planner


def make_controller(s: Scenario, v_max=None, omega_max=None) -> AdaptiveHomographyController:
    """The scenario's controller; the twist saturation defaults to the scenario's."""
    if v_max is None and omega_max is None:
        v_max, omega_max = s.speed_limits.twist_limits()
    if s.controller != "nf":
        from .systems.baseline_controllers import BaselineController
        b = s.baseline
        c = BaselineController(s.controller, s.A(), s.goal_features(), s.n_star_prior, gain=b.gain,
                               depth_m=b.depth_estimate_m, interaction=b.ibvs_interaction, depth=b.ibvs_depth,
                               v_max_mps=v_max, omega_max_radps=omega_max)
        c.set_name("controller")
        return c
    gains = TrackingGains(K_v=tuple(s.gains.K_v), K_omega=tuple(s.gains.K_omega), k2=s.gains.k2)
    c = AdaptiveHomographyController(s.A(), s.goal_features(), s.n_star_prior, gains, s.z1_hat_initial_m, v_max, omega_max)
    c.set_name("controller")
    return c


def connect_true_depths(builder: DiagramBuilder, camera, controller):
    """Feed ground-truth depths to a controller that asks for them (IBVS with depth 'true')."""
    if controller.HasInputPort("point_depths"):
        builder.Connect(camera.GetOutputPort("point_depths"), controller.GetInputPort("point_depths"))


def add_loggers(builder: DiagramBuilder, systems: dict, period: float, signals=LOGGED_SIGNALS) -> dict[str, VectorLogSink]:
    loggers = {}
    for name, owner, port in signals:
        sink = LogVectorOutput(systems[owner].GetOutputPort(port), builder, period)
        sink.set_name(f"log_{name}")
        loggers[name] = sink
    return loggers


def build_free_flying_loop(scenario: Scenario, *, log: bool = True) -> ServoLoop:
    """Wire NavigationFunctionPlanner, AdaptiveHomographyController and CameraKinematics.

    features (camera) → planner (initialisation only) and controller; planner's Υ_d, Υ̇_d →
    controller; controller's camera_twist → camera. Only the pixel features reach the
    controller. No algebraic loop: the camera's and planner's outputs depend on state only.
    """
    s = validate(scenario)
    builder = DiagramBuilder()
    planner = builder.AddSystem(make_planner(s))
    controller = builder.AddSystem(make_controller(s))
    camera = builder.AddSystem(CameraKinematics(s.A(), s.target_points_world(), s.X_WC_initial()))
    camera.set_name("camera")
    builder.Connect(camera.GetOutputPort("features"), planner.GetInputPort("features"))
    builder.Connect(camera.GetOutputPort("features"), controller.GetInputPort("features"))
    builder.Connect(planner.GetOutputPort("upsilon_d"), controller.GetInputPort("upsilon_d"))
    builder.Connect(planner.GetOutputPort("upsilon_d_dot"), controller.GetInputPort("upsilon_d_dot"))
    builder.Connect(controller.GetOutputPort("camera_twist"), camera.GetInputPort("camera_twist"))
    connect_true_depths(builder, camera, controller)
    loggers = add_loggers(builder, {"camera": camera, "planner": planner, "controller": controller},
                          s.log_period_s) if log else {}
    diagram = builder.Build()
    diagram.set_name(f"free_flying_{s.name}")
    return ServoLoop(diagram=diagram, planner=planner, controller=controller, camera=camera, loggers=loggers, scenario=s)
