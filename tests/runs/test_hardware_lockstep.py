"""The hardware path in one process over memq://, in lockstep with the simulated driver
(Drake's IiwaDriver, rendered camera) — deterministic, so faults are compared exactly:
convergence against the all-in-one rendered run, the start guard and the command rules
against the robot's own record of what it received, injected malformed messages (counted,
nothing else changes), the robot dying, the camera stopping, a SIGINT, and not armed."""

import os
import signal

import numpy as np
import pytest
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from nfvs_drake.runs import RunStatus, run
from nfvs_drake.runs.hardware_metrics import robot_clock
from nfvs_drake.runs.hardware_run import run_hardware
from nfvs_drake.runs.hardware_sim_run import LockstepRobot
from nfvs_drake.scenarios import apply_overlay, get_scenario
from nfvs_drake.systems.lcm_messages import REJECTION_REASONS

DURATION = 8.0


def scenario():
    return apply_overlay(get_scenario("iiwa_task4"), "{camera: {kind: rendered}}", "test")


def lockstep(duration=DURATION, **robot_kw):
    s = scenario()
    lcm = DrakeLcm("memq://")
    peer = LockstepRobot(s, lcm, **robot_kw)
    result = run_hardware(s, lcm=lcm, lcm_url="memq://", peer=peer, duration=duration, progress=False)
    return result, peer


@pytest.fixture(scope="module")
def clean():
    return lockstep()


def test_lockstep_converges_within_20_percent_of_the_all_in_one_run(clean):
    result, _ = clean
    m = result.metrics
    assert result.status == RunStatus.CONVERGED, result.message
    assert m["true_final_feature_error_px"] <= 1.0 and m["final_feature_error_px"] <= 1.0
    reference = run(scenario(), duration=DURATION, progress=False)
    assert reference.status == RunStatus.CONVERGED
    t_ref, t_hw = reference.metrics["time_to_converge_s"], m["true_time_to_converge_s"]
    print(f"t_conv all-in-one {t_ref:.3f} s, hardware lockstep {t_hw:.3f} s ({100 * (t_hw / t_ref - 1):+.1f} %)")
    assert abs(t_hw / t_ref - 1.0) <= 0.20
    # one control period of transport each way: the status is one period old, the command applies a period later
    assert m["command_status_latency_ms"]["p50"] == pytest.approx(5.0, abs=0.01)
    assert m["commands"]["period_ms"]["p99"] == pytest.approx(5.0, abs=1e-6)


def test_start_guard_first_command_and_the_reach_and_limit_rules(clean):
    result, peer = clean
    truth = peer.truth()
    h = result.scenario.hardware
    first_status = truth["t"][0]  # the robot publishes its first status at its t = 0
    t_cmd, q_cmd = truth["command_t"], truth["command_q"]
    assert t_cmd[0] - first_status >= h.start_guard_s
    # the first command is the measured position (the arm at rest since t = 0)
    q_rest = truth["joint_state"][np.searchsorted(truth["t"], t_cmd[0]) - 1, :7]
    np.testing.assert_allclose(q_cmd[0], q_rest, atol=1e-9)
    limits = result.loop.station.limits
    assert np.all(q_cmd >= limits.lower_rad) and np.all(q_cmd <= limits.upper_rad)
    # reach: the command is within command_reach_periods × h × v_max of the status the
    # controller had (at most one period older than the command: one more period of motion)
    q_truth = np.array([np.interp(t_cmd, truth["t"], truth["joint_state"][:, k]) for k in range(7)]).T
    bound = (h.command_reach_periods + 1) * h.command_period_s * limits.velocity_radps
    assert np.all(np.abs(q_cmd - q_truth) <= bound)


def test_malformed_messages_are_counted_and_change_nothing(clean):
    clean_result, _ = clean
    s = scenario()
    junk = {"IIWA_STATUS": [b"", b"\x00" * 3, os.urandom(480), b"\xff" * 9000], s.hardware.image_channel: [
        os.urandom(2000), b"\x01" * 10]}
    sent = {"n": 0}

    def inject(robot):
        k = int(round(robot.time() / 0.005))
        if k % 25 == 0:  # every 125 ms: every kind of junk, and a stale (out-of-order) status
            for channel, payloads in junk.items():
                for p in payloads:
                    robot.lcm.Publish(channel, p)
            old = lcmt_iiwa_status()
            old.utime, old.num_joints = 1, 7
            old.joint_position_measured = old.joint_velocity_estimated = old.joint_position_commanded = [0.0] * 7
            old.joint_position_ipo = old.joint_torque_measured = old.joint_torque_commanded = [0.0] * 7
            old.joint_torque_external = [0.0] * 7
            robot.lcm.Publish("IIWA_STATUS", old.encode())
            sent["n"] += 1

    result, _ = lockstep(duration=3.0, after_step=inject)
    counts = result.metrics["messages"]
    status, images = counts["IIWA_STATUS"], counts[s.hardware.image_channel]
    assert status["out_of_order"] >= sent["n"] - 5 and status["truncated"] + status["malformed"] >= 2 * (sent["n"] - 5)
    assert status["oversized"] >= sent["n"] - 5 and images["truncated"] + images["malformed"] >= 2 * (sent["n"] - 5)
    assert set(status) == {"accepted", *REJECTION_REASONS}
    assert result.status not in (RunStatus.ERROR, RunStatus.HARDWARE_TIMEOUT, RunStatus.FEATURES_LOST)
    # deterministic lockstep: the run is the clean run's, sample for sample
    n = len(result.logs["t"])
    for key in ("measured_features", "joint_position_command", "camera_twist"):
        np.testing.assert_array_equal(result.logs[key], clean_result.logs[key][:n])


def test_robot_dies_hardware_timeout_within_the_watchdog_and_partial_results_kept():
    result, peer = lockstep(duration=6.0, alive_until=2.0)
    assert result.status == RunStatus.HARDWARE_TIMEOUT, result.message
    ev = result.events.hardware_timeout
    h = result.scenario.hardware
    # fires at the first latch after 3 silent periods: within one more period
    assert 3 * h.command_period_s < ev.status_age_s <= 4 * h.command_period_s + 1e-9
    assert len(result.logs["t"]) > 100 and result.metrics["commands"]["hold_commands"] == 3
    assert result.metrics["final_feature_error_px"] is not None


def assert_arm_holds(result, peer):
    """The last command the robot received is the hold (the last measured position), and
    half a second later the arm stands there."""
    hold = np.asarray(result.loop.station.publisher.record.hold_positions[-1])
    np.testing.assert_array_equal(peer.truth()["command_q"][-1], hold)
    peer.advance_to(peer.time() + 0.5)
    truth = peer.truth()
    assert np.max(np.abs(truth["joint_state"][-1, 7:])) < 1e-3
    np.testing.assert_allclose(truth["joint_state"][-1, :7], hold, atol=2e-3)


def test_camera_stops_the_arm_holds_features_lost():
    result, peer = lockstep(duration=6.0, images_until=2.0)
    assert result.status == RunStatus.FEATURES_LOST, result.message
    assert "no image" in result.message
    # on the robot's clock the last frame left before 2.0 s (frames at k/30 s); the watchdog
    # fired within two periods after its 100 ms (three frame periods)
    last_frame = np.floor(2.0 * 30 - 1e-9) / 30
    end = robot_clock(result.logs)[-1]
    assert last_frame + 0.1 <= end <= last_frame + 0.1 + 2 * result.scenario.hardware.command_period_s + 1e-9, end
    assert_arm_holds(result, peer)


def test_sigint_sends_a_hold_then_ends_interrupted():
    def interrupt(robot):
        if abs(robot.time() - 1.5) < 1e-9:
            os.kill(os.getpid(), signal.SIGINT)

    result, peer = lockstep(duration=6.0, after_step=interrupt)
    assert result.status == RunStatus.INTERRUPTED
    assert result.metrics["commands"]["hold_commands"] == 3
    assert 1.0 < result.logs["t"][-1] < 1.6
    assert_arm_holds(result, peer)


def test_not_armed_on_a_real_bus_publishes_nothing():
    s = scenario()
    lcm = DrakeLcm("memq://")
    peer = LockstepRobot(s, lcm)
    result = run_hardware(s, lcm=lcm, lcm_url="udpm://239.241.129.92:20185?ttl=0", armed=False, peer=peer, duration=1.0,
                          progress=False)
    assert len(peer.truth()["command_t"]) == 0
    assert result.metrics["commands"]["published"] == 0 and result.metrics["commands"]["withheld"] > 100
    assert result.metrics["armed"] is False
