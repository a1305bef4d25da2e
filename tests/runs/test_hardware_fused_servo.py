"""The hardware loop's fused NF servo (FusedServoController) against the modular servo diagram
(planner, ReferenceAtCapture, controller, TwistHold) in memq:// lockstep: the same commands
and every logged signal, sample for sample, on a converging run, a run that re-plans twice
(a tilted board the prior n* does not fit) and a run whose camera loses the target."""

import copy

import numpy as np
import pytest
from pydrake.common.schema import Transform
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform, RollPitchYaw

from nfvs_drake.builders import ports
from nfvs_drake.builders.servo_controller import build_servo_controller
from nfvs_drake.runs.hardware_run import run_hardware
from nfvs_drake.runs.hardware_sim_run import LockstepRobot
from nfvs_drake.scenarios import get_scenario, validate


def tilted_board() -> object:
    """iiwa_task4 with the target tilted by 30° about an in-plane axis (1 rad from x): the
    prior n* is wrong, and the loop re-plans at t ≈ 2.1 s (twice)."""
    s = copy.deepcopy(get_scenario("iiwa_task4"))
    X = s.target.pose.GetDeterministicValue()
    tilt = RollPitchYaw(np.radians(30) * np.cos(1.0), np.radians(30) * np.sin(1.0), 0.0).ToRotationMatrix()
    s.target.pose = Transform(RigidTransform(X.rotation().multiply(tilt), X.translation()))
    s.name = "iiwa_task4_tilted"
    return validate(s)


def lockstep(s, duration: float, fused: bool):
    lcm = DrakeLcm("memq://")
    return run_hardware(s, lcm=lcm, lcm_url="memq://", peer=LockstepRobot(s, lcm), duration=duration,
                        progress=False, fused_servo=fused)


CASES = {"converges": (lambda: get_scenario("iiwa_task4"), 3.0),
         "replans": (tilted_board, 2.6),
         "features_lost": (lambda: get_scenario("iiwa_task3"), 4.0)}


@pytest.mark.parametrize("case", sorted(CASES))
def test_fused_servo_sends_the_modular_commands_sample_for_sample(case):
    make, duration = CASES[case]
    s = make()
    fused, modular = lockstep(s, duration, True), lockstep(s, duration, False)
    assert fused.loop.servo.fused is not None and modular.loop.servo.fused is None
    assert fused.status == modular.status and fused.message == modular.message
    assert sorted(fused.logs) == sorted(modular.logs)
    for key, value in modular.logs.items():
        np.testing.assert_array_equal(fused.logs[key], value, err_msg=key)
    switches = fused.metrics["branch_switches"]
    assert switches == modular.metrics["branch_switches"]
    if case == "replans":  # the re-plan path was taken (Υ_d reset, n* changed)
        n_star = fused.logs["n_star"]
        assert len(switches) >= 1 and np.any(np.abs(np.diff(n_star, axis=0)) > 1e-6)
    if case == "features_lost":
        assert fused.status.value == "features_lost" and fused.logs["features_valid"].min() == 0.0


def test_fused_servo_has_the_ports_the_loop_uses():
    s = get_scenario("iiwa_task4")
    fused = build_servo_controller(s, capture_period_s=s.hardware.command_period_s, fused=True).diagram
    modular = build_servo_controller(s, capture_period_s=s.hardware.command_period_s).diagram

    def names(d, kind):
        n = d.num_input_ports() if kind == "in" else d.num_output_ports()
        port = d.get_input_port if kind == "in" else d.get_output_port
        return {port(i).get_name(): port(i).size() for i in range(n)}

    assert names(fused, "in") == names(modular, "in")
    used = ({ports.SERVO_CAMERA_TWIST, *ports.MONITORED_SERVO_OUTPUTS}
            | {port for _, owner, port in ports.LOGGED_SIGNALS if owner == "servo"})
    out_fused, out_modular = names(fused, "out"), names(modular, "out")
    for name in used:
        assert out_fused[name] == out_modular[name], name


def test_the_compiled_servo_calls_are_the_python_paths_bit_for_bit(monkeypatch):
    """loop_kernel.servo_derivative (at every integrator stage) and loop_kernel.servo_outputs
    (the step-end evaluation behind the twist and the records) against the servo's Python path
    (planner.evaluate_memoised, controller.law) at the same state and inputs, throughout a
    re-planning run: the same ẋ, twist and log records, bit for bit, and the compiled path taken."""
    from nfvs_drake.systems.fused_servo_controller import FusedServoController
    from nfvs_drake.systems.nf_step_events import N_STAR, NSTATE
    from nfvs_drake.systems.servo_kernel_calls import UPSILON_D, Z1_HAT, CompiledServo

    derivative, evaluation = CompiledServo.derivative, CompiledServo.evaluation
    stages, ends, servos = [], [], []

    def checked_derivative(self, values):
        x_dot = derivative(self, values)
        if x_dot is not None:
            plan, law = servos[0]._python_evaluation(values)
            stages.append((x_dot, np.concatenate([plan.upsilon_d_dot, [law.z1_hat_dot]])))
        return x_dot

    def checked_evaluation(self, values):
        parts = evaluation(self, values)
        if parts is not None:
            servo, (_, x, d, _, _, _) = servos[0], values
            records = [(servo.planner.record_of(plan, x[UPSILON_D], d[N_STAR]),
                        servo.controller.record_of(law, x[Z1_HAT:], d[NSTATE]),
                        law.twist) for plan, law in (parts, servo._python_evaluation(values))]
            ends.append(records)
        return parts

    init = FusedServoController.__init__

    def kept(self, *args):
        init(self, *args)
        servos.insert(0, self)

    monkeypatch.setattr(FusedServoController, "__init__", kept)
    monkeypatch.setattr(CompiledServo, "derivative", checked_derivative)
    monkeypatch.setattr(CompiledServo, "evaluation", checked_evaluation)
    result = lockstep(tilted_board(), 2.6, True)
    assert result.metrics["branch_switches"]  # the re-plan path is in the run
    assert len(stages) > 500 and len(ends) > 400
    for fast, reference in stages:
        assert fast.tobytes() == reference.tobytes()
    for fast, reference in ends:
        assert all(a.tobytes() == b.tobytes() for a, b in zip(fast, reference))


@pytest.mark.parametrize("name", ["iiwa_task4", "iiwa_apriltag"])
def test_a_hardware_run_compiles_nothing_after_the_warm_up(name):
    """Every kernel the loop calls has the specialisation the warm-up compiled: an argument of
    another type (a Context's read-only view) compiled a second one at the first tick of every
    hardware run, a 20-25 ms pause of the control loop before its second command."""
    from nfvs_drake.core.kernels import warm, warm_up

    warm_up()
    before = {k.py_func.__qualname__: len(k.signatures) for k in warm._KERNELS}
    lockstep(get_scenario(name), 0.6, True)
    after = {k.py_func.__qualname__: len(k.signatures) for k in warm._KERNELS}
    assert after == before, {k: (before[k], n) for k, n in after.items() if n != before[k]}
