"""The architecture: layers import only downwards, modules stay small, every system is
exported; each station and the servo controller work alone, joined only by port names."""

import ast
import inspect
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import LeafSystem

import nfvs_drake.systems as systems_package
from helpers import REPO
from nfvs_drake.builders import build_free_flying_station, build_iiwa_station, build_loop, build_servo_controller, ports
from nfvs_drake.core.camera_pose import vector_to_pose
from nfvs_drake.kinds import CameraKind, ControllerKind, parse_kind
from nfvs_drake.runs.status import ConvergenceCheck, FovExitEvent, RunEvents, RunStatus, classify_run
from nfvs_drake.scenarios import apply_overlay, get_scenario

PACKAGE = REPO / "nfvs_drake"
# Rank of each layer; a module may import its own folder and lower ranks only.
LAYERS = {"kinds": 0, "core": 1, "vision": 2, "robot": 2, "systems": 3, "scenarios": 4,
          "builders": 5, "runs": 6, "report": 7, "campaigns": 8, "cli": 9}
MAX_LINES = 300


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py"))


def _layer_of(parts):
    """(folder, rank) of a module given by its parts below nfvs_drake ('core', 'rotations')."""
    head = parts[0].removesuffix(".py")
    return head, LAYERS[head]


def _imported_modules(path: Path):
    """Parts (below nfvs_drake) of every nfvs_drake module ``path`` imports, and the line
    numbers of imports that are not at module level."""
    tree = ast.parse(path.read_text())
    rel = path.relative_to(PACKAGE).parts
    package = ["nfvs_drake", *rel[:-1]]  # the package the module is in
    targets, local = [], []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Import, ast.ImportFrom)) and node not in tree.body:
            local.append(node.lineno)
        names = []
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[: len(package) - (node.level - 1)]
            names = [base + (node.module.split(".") if node.module else [alias.name]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module.split(".")]
        elif isinstance(node, ast.Import):
            names = [alias.name.split(".") for alias in node.names]
        targets += [n[1:] for n in names if n[0] == "nfvs_drake" and len(n) > 1]
    return targets, local


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down_only_and_live_at_module_level(path):
    rel = path.relative_to(PACKAGE).parts
    if rel == ("__init__.py",):
        return  # the package root may name any layer
    folder, rank = _layer_of(rel)
    imported, local = _imported_modules(path)
    for target in imported:
        other, other_rank = _layer_of(target)
        assert other == folder or other_rank < rank, f"{'/'.join(rel)} ({folder}) imports {'.'.join(target)}"
    assert not local, f"{'/'.join(rel)}: imports inside functions at lines {local}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_modules_stay_small(path):
    assert len(path.read_text().splitlines()) <= MAX_LINES


def test_every_leaf_system_is_exported_from_systems():
    found = set()
    for path in _modules():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef) and any(getattr(b, "id", None) == "LeafSystem" for b in node.bases):
                assert path.parent.name == "systems", f"LeafSystem {node.name} outside systems/: {path}"
                found.add(node.name)
    exported = {n for n, obj in vars(systems_package).items() if inspect.isclass(obj) and issubclass(obj, LeafSystem)}
    assert found == exported


def test_kinds_are_defined_once_and_other_spellings_say_what_was_meant():
    assert [k.value for k in ControllerKind] == ["nf", "ibvs", "pbvs", "2.5d"]
    assert f"{ControllerKind.HYBRID}" == "2.5d" and ControllerKind.HYBRID == "2.5d"
    with pytest.raises(ValueError, match=r"controller must be one of nf, ibvs, pbvs, 2.5d; got 'hbvs'; did you mean '2.5d'\?$"):
        parse_kind(ControllerKind, "hbvs", "controller")
    with pytest.raises(ValueError, match=r"got 'ibv'; did you mean 'ibvs'\?$"):
        parse_kind(ControllerKind, "ibv", "controller")
    with pytest.raises(ValueError, match="camera.kind must be one of ideal, rendered; got 'fisheye'"):
        parse_kind(CameraKind, "fisheye", "camera.kind")


def test_one_function_classifies_every_ending():
    ok = ConvergenceCheck(final_error_px=0.1, time_to_converge_s=2.0, threshold_px=1.0, min_border_margin_px=50.0)
    slow = ConvergenceCheck(final_error_px=3.0, time_to_converge_s=None, threshold_px=1.0, min_border_margin_px=50.0)
    assert classify_run(RunEvents(), ok, 10.0) == (RunStatus.CONVERGED, "")
    assert classify_run(RunEvents(), slow, 10.0) == (RunStatus.TIMEOUT, "feature error 3 px after 10 s")
    fov = RunEvents(fov_exit=FovExitEvent(time_s=0.5, points=[2], margin_px=-1.0))
    assert classify_run(fov, ok, 10.0)[0] == RunStatus.FEATURES_LEFT_FOV  # an exit is never "converged"
    assert classify_run(RunEvents(error="ValueError: x", fov_exit=fov.fov_exit), ok, 10.0) == (RunStatus.ERROR,
                                                                                              "ValueError: x")


# ---------------------------------------------------------------------------------------
# Stations alone: fixed camera twist, named ports of the same sizes for every station.
# ---------------------------------------------------------------------------------------
CAMERA_PORT_SIZES = {ports.FEATURES: 8, ports.FEATURES_VALID: 1, ports.TRUE_FEATURES: 8, ports.CAMERA_POSE: 7,
                     ports.POINT_DEPTHS: 4}


def _stations():
    rendered = apply_overlay(get_scenario("iiwa_task4"), "{camera: {kind: rendered}}")
    return {"free_flying": lambda: build_free_flying_station(get_scenario("task4")),
            "iiwa": lambda: build_iiwa_station(get_scenario("iiwa_task4")),
            "iiwa_rendered": lambda: build_iiwa_station(rendered, record_every=1)}


@pytest.mark.parametrize("kind", ["free_flying", "iiwa", "iiwa_rendered"])
def test_every_station_exports_the_same_camera_ports(kind):
    station = _stations()[kind]()
    d = station.diagram
    assert [d.get_input_port(i).get_name() for i in range(d.num_input_ports())] == [ports.CAMERA_TWIST]
    assert d.get_input_port(0).size() == 6
    for name, size in CAMERA_PORT_SIZES.items():
        assert d.GetOutputPort(name).size() == size, name
    if kind != "free_flying":
        assert d.GetOutputPort("iiwa.state").size() == 14 and d.GetOutputPort("camera.realised_twist").size() == 6
    assert d.HasOutputPort("camera.rgb_image") == (kind == "iiwa_rendered")
    sim = Simulator(d)
    d.GetInputPort(ports.CAMERA_TWIST).FixValue(sim.get_mutable_context(), np.zeros(6))
    sim.AdvanceTo(0.11)  # frames at 0, 1/30, 2/30 and 3/30 s
    ctx = sim.get_context()
    np.testing.assert_allclose(d.GetOutputPort(ports.FEATURES).Eval(ctx),
                               d.GetOutputPort(ports.TRUE_FEATURES).Eval(ctx), atol=0.5)  # zero twist: at rest
    assert d.GetOutputPort(ports.FEATURES_VALID).Eval(ctx)[0] == 1.0
    if kind == "iiwa_rendered":  # the detector's records live in the Context
        log = station.detector.FindLog(ctx)
        assert log.frames_timed == 4 and len(log.recorded_frames) == 4 and not log.loss_events
        assert station.detector.FindLog(d.CreateDefaultContext()).recorded_frames == []
        assert station.detector.state(station.detector.GetMyContextFromRoot(ctx))["frames"][0] == 4
    if kind == "iiwa":
        q = station.twist_to_joint.state(station.twist_to_joint.GetMyContextFromRoot(ctx))
        np.testing.assert_allclose(q["q_k"], station.q_initial, atol=1e-12)  # zero twist holds the arm
        assert set(q) == {"q_k", "qdot_previous", "qdot_k", "sample_time", "task_scale",
                          "requested_joint_speed_fraction"}


def test_free_flying_station_follows_a_constant_twist_in_closed_form():
    """Constant body twist: X_WC(t) = X_WC(0) · exp(t [ω, v]); checked for a screw about z."""
    station = build_free_flying_station(get_scenario("task1"))
    d = station.diagram
    v, w = np.array([0.01, -0.02, 0.03]), 0.4
    sim = Simulator(d)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    d.GetInputPort(ports.CAMERA_TWIST).FixValue(sim.get_mutable_context(), np.r_[v, 0.0, 0.0, w])
    T = 1.5
    sim.AdvanceTo(T)
    X = vector_to_pose(d.GetOutputPort(ports.CAMERA_POSE).Eval(sim.get_context()))
    X0 = station.camera.X_WC_initial
    # exp of a twist along and about z: rotation Rz(wT); translation ∫ Rz(wt) v dt.
    c, s = np.cos(w * T), np.sin(w * T)
    p_local = np.array([(s * v[0] - (1 - c) * v[1]) / w, ((1 - c) * v[0] + s * v[1]) / w, v[2] * T])
    expected = X0.multiply(RigidTransform(RotationMatrix.MakeZRotation(w * T), p_local))
    np.testing.assert_allclose(X.translation(), expected.translation(), atol=1e-8)
    np.testing.assert_allclose(X.rotation().matrix(), expected.rotation().matrix(), atol=1e-8)


# ---------------------------------------------------------------------------------------
# The servo controller alone, against fixed features.
# ---------------------------------------------------------------------------------------
def _servo_at(servo, features, valid=1.0):
    sim = Simulator(servo.diagram)
    ctx = sim.get_mutable_context()
    servo.diagram.GetInputPort(ports.SERVO_FEATURES).FixValue(ctx, features)
    servo.diagram.GetInputPort(ports.SERVO_FEATURES_VALID).FixValue(ctx, [valid])
    sim.Initialize()
    return sim


def test_servo_controller_alone_against_fixed_features():
    s = get_scenario("task4")
    servo = build_servo_controller(s)
    d = servo.diagram
    assert [d.get_input_port(i).get_name() for i in range(d.num_input_ports())] == ["features", "features_valid"]
    assert d.GetOutputPort("camera_twist").size() == 6 and servo.upsilon_d_hold is None
    p0 = s.initial_features()
    sim = _servo_at(servo, p0)
    ctx = sim.get_context()
    # The planner starts at the measured image (p̄_d(0) = p̄(0)), so the tracking errors are 0.
    np.testing.assert_allclose(d.GetOutputPort("planner.desired_features").Eval(ctx), p0, atol=1e-9)
    np.testing.assert_allclose(d.GetOutputPort("controller.e_v").Eval(ctx), 0.0, atol=1e-9)
    np.testing.assert_allclose(d.GetOutputPort("controller.e_omega").Eval(ctx), 0.0, atol=1e-9)
    twist = d.GetOutputPort("camera_twist").Eval(ctx)
    np.testing.assert_array_equal(twist, d.GetOutputPort("controller.camera_twist").Eval(ctx))
    assert np.linalg.norm(twist) > 0  # the feed-forward of the planned motion
    # With the camera held still, the plan still moves towards the goal and V1 falls.
    phi0 = d.GetOutputPort("planner.navigation_function").Eval(ctx)[0]
    sim.AdvanceTo(0.05)
    assert d.GetOutputPort("planner.navigation_function").Eval(sim.get_context())[0] < phi0
    # Invalid features: zero twist.
    other = build_servo_controller(s)
    held = _servo_at(other, p0, valid=0.0)
    np.testing.assert_array_equal(other.diagram.GetOutputPort("camera_twist").Eval(held.get_context()), np.zeros(6))


@pytest.mark.parametrize("controller", ["nf", "ibvs", "pbvs", "2.5d"])
def test_every_servo_law_commands_nothing_at_the_goal(controller):
    s = apply_overlay(get_scenario("task1"), f"{{controller: '{controller}'}}")
    servo = build_servo_controller(s)
    sim = _servo_at(servo, s.goal_features())
    np.testing.assert_allclose(servo.diagram.GetOutputPort("camera_twist").Eval(sim.get_context()), 0.0, atol=1e-9)


def test_frame_based_servo_samples_the_plan_at_the_frame_times():
    s = get_scenario("iiwa_task4")
    servo = build_servo_controller(s, frame_rate_hz=30.0)
    assert servo.upsilon_d_hold is not None
    sim = _servo_at(servo, s.initial_features())
    sim.AdvanceTo(0.05)  # frames at 0 and 1/30 s
    ctx = sim.get_context()
    held = servo.upsilon_d_hold.GetOutputPort("y").Eval(servo.upsilon_d_hold.GetMyContextFromRoot(ctx))
    now = servo.diagram.GetOutputPort("planner.upsilon_d").Eval(ctx)
    assert np.max(np.abs(held - now)) > 0  # the plan moved since the last frame


def test_loop_joins_station_and_servo_by_port_name_only():
    loop = build_loop(get_scenario("task4"), log=False)
    d = loop.diagram
    assert d.num_input_ports() == 0
    names = {d.get_output_port(i).get_name() for i in range(d.num_output_ports())}
    assert set(CAMERA_PORT_SIZES) | {"servo.camera_twist"} | set(ports.MONITORED_SERVO_OUTPUTS) == names
    assert loop.planner is loop.servo.planner and loop.camera is loop.station.camera


class _StillPeer:  # a lockstep clock at 0 (the interface station is only built and inspected)
    def time(self):
        return 0.0


@pytest.mark.parametrize("name", ["iiwa_task4", "iiwa_apriltag"])
def test_the_interface_station_exports_the_simulated_stations_ports_minus_ground_truth(name):
    from pydrake.lcm import DrakeLcm

    from nfvs_drake.builders.hardware_station import GROUND_TRUTH_PORTS, HardwareInterface
    from nfvs_drake.systems.message_bus import MessageBus

    s = apply_overlay(get_scenario(name), "{camera: {kind: rendered}}")
    simulated = build_iiwa_station(s).diagram
    bus = MessageBus(DrakeLcm("memq://"), period_s=s.hardware.command_period_s, peer=_StillPeer())
    hardware = HardwareInterface(bus=bus, armed=False)
    loop = build_loop(s, hardware=hardware)  # the hardware loop is build_loop on the interface station
    interface = loop.station.diagram
    assert loop.hardware and loop.camera is None and loop.detector is loop.station.detector

    def outputs(d):
        return {d.get_output_port(i).get_name(): d.get_output_port(i) for i in range(d.num_output_ports())}

    def inputs(d):
        return [(d.get_input_port(i).get_name(), d.get_input_port(i).size()) for i in range(d.num_input_ports())]

    sim_out, hw_out = outputs(simulated), outputs(interface)
    expected = set(sim_out) - set(GROUND_TRUTH_PORTS)
    assert expected <= set(hw_out), f"missing on the interface: {sorted(expected - set(hw_out))}"
    assert not set(GROUND_TRUTH_PORTS) & set(hw_out)
    for port in expected:
        if sim_out[port].get_data_type().name == "kVectorValued":
            assert hw_out[port].size() == sim_out[port].size(), port
    assert inputs(interface) == inputs(simulated)
    extra = set(hw_out) - set(sim_out)  # the link's own, and nothing else
    assert all(p.startswith(("hardware.", "camera.image_stamp", "camera.capture_age", "camera.frame_stamp",
                             "iiwa.position_command")) for p in extra), sorted(extra)
