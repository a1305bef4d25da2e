"""hardware-sim's own lateness (runs/realtime_lag) against constructed clocks: a simulator
that keeps up, one that stalls and catches up, and the episode the controller looks up after a
hardware_timeout."""

import numpy as np

from nfvs_drake.runs.realtime_lag import RealTimeLag, late_near

H = 0.005  # the status period, s


def _steady(lag, t0, t1, jitter, rng):
    for t in np.arange(t0, t1, 0.001):
        lag.observe(10.0 + t + rng.uniform(0.0, jitter), t)


def test_a_simulator_that_keeps_up_is_never_late():
    lag, rng = RealTimeLag(H), np.random.default_rng(0)
    _steady(lag, 0.0, 3.0, 0.004, rng)  # up to 4 ms of jitter: less than a period
    s = lag.summary()
    assert s["statuses_late"] == 0 and s["late_episodes"] == [] and s["max_behind_ms"] < 4.0 + 1e-9


def test_a_stall_and_its_catch_up_are_measured():
    lag = RealTimeLag(H)
    _steady(lag, 0.0, 1.0, 0.0, np.random.default_rng(1))
    # At t = 1.0 s of simulated time the process stops for 20 ms; it then runs 10x real time
    # until it has caught up: behind = 20 ms - 0.9 x (simulated time since), down to 0.
    clock = 10.0 + 1.0 + 0.020
    t = 1.0
    while True:
        lag.observe(clock, t)
        behind = clock - 10.0 - t
        if behind <= 1e-12:
            break
        t, clock = t + 0.001, clock + 0.0001
    _steady(lag, t + 0.001, 2.0, 0.0, np.random.default_rng(2))
    s = lag.summary()
    # behind > 5 ms while the simulated time is in [1.0, 1.0 + 15/0.9 ms): periods 200..203
    assert s["statuses_late"] == 4
    assert abs(s["max_behind_ms"] - 20.0) < 1e-6 and abs(s["max_behind_at_s"] - 1.0) < 1e-9
    assert len(s["late_episodes"]) == 1 and abs(s["late_episodes"][0][1] - 20.0) < 1e-3
    # the controller's newest status was the one of t = 0.995-1.0 s: the episode is right after it
    assert late_near(s, 0.995, 0.035) == (s["late_episodes"][0][0], s["late_episodes"][0][1])
    assert late_near(s, 1.2, 0.035) is None and late_near(None, 1.0, 1.0) is None


def test_a_timed_out_run_names_the_simulators_own_stall(tmp_path):
    """`run --hardware --truth DIR` after a hardware_timeout: the simulator's late episode just
    after the newest status the controller had is reported (and copied into the metrics); one
    elsewhere is not blamed."""
    import json
    from types import SimpleNamespace

    from nfvs_drake.cli.hardware_commands import robot_lateness
    from nfvs_drake.runs import RunStatus
    from nfvs_drake.scenarios import get_scenario
    from nfvs_drake.systems.lcm_inbox import LINK, LINK_FIELDS

    s = get_scenario("iiwa_task4")
    link = np.zeros((3, len(LINK_FIELDS)))
    link[:, LINK["status_utime_s"]] = [4.370, 4.375, 4.380]  # the robot's time of the newest status
    lag = RealTimeLag(H)
    for t in np.arange(4.0, 4.381, 0.001):
        lag.observe(t, t)
    lag.observe(4.381 + 0.103, 4.381)  # stopped 103 ms
    lag.observe(4.381 + 0.103, 4.481)  # caught up
    (tmp_path / "truth.json").write_text(json.dumps({"ended": "running", "scheduling": "SCHED_FIFO priority 30",
                                                     **lag.summary()}))
    result = SimpleNamespace(status=RunStatus.HARDWARE_TIMEOUT, logs={"link": link}, metrics={})
    late = robot_lateness(str(tmp_path), s, result)
    assert late is not None and abs(late[1] - 103.0) < 1e-3 and abs(late[0] - 4.381) < 1e-9
    assert result.metrics["robot_simulator"]["late_at_timeout"]["behind_ms"] == late[1]
    link[:, LINK["status_utime_s"]] = [1.0, 1.005, 1.010]  # an episode long after: not this timeout's
    result = SimpleNamespace(status=RunStatus.HARDWARE_TIMEOUT, logs={"link": link}, metrics={})
    assert robot_lateness(str(tmp_path), s, result) is None
    assert result.metrics["robot_simulator"]["late_at_timeout"] is None
    converged = SimpleNamespace(status=RunStatus.CONVERGED, logs={"link": link}, metrics={})
    assert robot_lateness(str(tmp_path), s, converged) is None and "late_at_timeout" not in converged.metrics[
        "robot_simulator"]
    assert robot_lateness(str(tmp_path / "missing"), s, converged) is None
