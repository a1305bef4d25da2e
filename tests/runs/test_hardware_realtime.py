"""Two processes over udpm:// at real time: `nfvs-drake hardware-sim` and `nfvs-drake run
--hardware`, as a lab rehearses — convergence with the link's timing, and the faults (the
simulator killed, frozen for 0.5 s (SIGSTOP), the images stopped, malformed messages, SIGINT).

Marked ``realtime``: they run in the second phase of the README's test command
(`pytest -m realtime -n 0`), alone on the machine, since another test sharing the 2 CPUs
would make the 5 ms periods late. They skip with the reason where the multicast group is
not routed to ``lo``, and each checks with the interface counters that its traffic stayed
on ``lo``. The rehearsal runs at full rate (200 Hz, 30 frames/s; its watchdogs wider than
the defaults, see RIG) with hardware-sim's synthetic camera, on task 2; hardware-sim's robot
and the controller under SCHED_FIFO where permitted, else at niceness 0 (they pass either
way: a container without CAP_SYS_NICE, as CI may be, is the second)."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm

from nfvs_drake.runs.truth_store import load_truth

pytestmark = pytest.mark.realtime

GROUP = "239.241.129.92"
URL = f"udpm://{GROUP}:20185?ttl=0"
# Full rate (200 Hz commands and statuses, 30 frames/s), hardware-sim's camera synthetic (its
# default). first_message_timeout_s: the simulator's camera process may take over 10 s to start
# on a loaded VM. The watchdogs: hardware-sim's simulated robot and the controller, sharing 2
# cores with the camera, stall now and then (measured on the 2-core VM: robot status gaps of
# 15-31 ms a few times a minute, and 60-120 ms pauses of either process about once in ten
# rehearsals). Where SCHED_FIFO is not permitted (a container without CAP_SYS_NICE, as CI may
# be) everything runs at niceness 0 and it is worse: a CI run saw status gaps of 125 ms and, with
# the camera then at niceness 10, image gaps over 200 ms; on the VM without CAP_SYS_NICE and with
# a busy loop beside, status gaps of 139-146 ms. These tests are about the two processes and
# their faults (a kill, a 0.5 s freeze, the images stopped, junk, SIGINT), all far beyond these
# limits, so the rehearsal's watchdogs are 40 periods (200 ms) and 15 frames (500 ms); the
# defaults (3 and 3) are tested exactly in lockstep (tests/runs/test_hardware_lockstep.py), and
# docs/hardware.md reports full-rate rehearsals with them.
WATCHDOG_PERIODS = 40
IMAGE_WATCHDOG_FRAMES = 15
RIG = ["--set", "hardware.first_message_timeout_s: 40", "--set", f"hardware.status_timeout_periods: {WATCHDOG_PERIODS}",
       "--set", f"hardware.image_timeout_frames: {IMAGE_WATCHDOG_FRAMES}"]
# Task 2 (translation along the optical axis). Task 4 over two processes converged in 16 of 20
# rehearsals at full rate with the default watchdogs on the 2-core VM (docs/hardware.md); it runs
# in lockstep in tests/runs/test_hardware_lockstep.py, and here in the record-and-replay test.
SCENARIO = "iiwa_task2"
CLI = [sys.executable, "-m", "nfvs_drake.cli"]


def loopback_route_or_skip():
    route = subprocess.run(["ip", "route", "get", GROUP], capture_output=True, text=True)
    flags = int(Path("/sys/class/net/lo/flags").read_text(), 16) if Path("/sys/class/net/lo/flags").exists() else 0
    if route.returncode != 0 or " dev lo" not in route.stdout or not flags & 0x1000:
        pytest.skip(f"the multicast group {GROUP} is not routed to lo (`ip route get {GROUP}`: "
                    f"{route.stdout.strip() or route.stderr.strip()}); as root: `ip link set lo multicast on && ip route "
                    "add 239.241.129.0/24 dev lo` (.ci/run does). These tests never send to another interface.")


def tx_packets() -> dict:
    return {p.name: int((p / "statistics" / "tx_packets").read_text()) for p in Path("/sys/class/net").iterdir()
            if (p / "statistics" / "tx_packets").exists()}


class Rehearsal:
    """hardware-sim in the background, its ground truth in ``sim_dir``, the interface counters."""

    def __init__(self, tmp: Path, sim_args=(), duration=40, scenario=SCENARIO):
        loopback_route_or_skip()
        self.scenario = scenario
        self.sim_dir, self.run_dir = tmp / "sim", tmp / "run"
        self.before = tx_packets()
        self.sim = subprocess.Popen(CLI + ["hardware-sim", scenario, "--out", str(self.sim_dir), "--duration",
                                           str(duration), "--quiet", *RIG, *sim_args], stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True, start_new_session=True)

    def controller(self, *args, duration=10):
        return subprocess.Popen(CLI + ["run", self.scenario, "--hardware", "--arm", "--truth", str(self.sim_dir),
                                       "--out", str(self.run_dir), "--duration", str(duration), "--quiet", *RIG, *args],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def metrics(self) -> dict:
        return json.loads((self.run_dir / "metrics.json").read_text())

    def truth(self) -> dict:
        return load_truth(self.sim_dir)  # the parts written so far while hardware-sim runs, truth.npz after

    def stop(self):
        if self.sim.poll() is None:
            os.killpg(self.sim.pid, signal.SIGTERM)
            self.sim.wait(timeout=20)

    def traffic_stayed_on_lo(self):
        after = tx_packets()
        delta = {k: after[k] - self.before.get(k, 0) for k in after}
        others = {k: v for k, v in delta.items() if k != "lo"}
        assert delta["lo"] > 100, delta  # hundreds of packets per second of run
        assert all(v < 50 for v in others.values()), f"traffic left lo: {delta}"


@pytest.fixture
def rehearsal(tmp_path):
    made = []

    def make(**kw):
        made.append(Rehearsal(tmp_path, **kw))
        return made[-1]
    yield make
    for r in made:
        r.stop()


def test_two_processes_converge_and_report_the_link(rehearsal):
    r = rehearsal()
    ctl = r.controller()
    out, _ = ctl.communicate(timeout=180)
    r.stop()
    assert (r.run_dir / "metrics.json").exists(), out[-3000:]
    m = r.metrics()
    print(out[-2000:])
    print(json.dumps({k: m[k] for k in ("commands", "command_status_latency_ms", "image_age_ms", "status_age_ms",
                                        "loop_cpu_fraction", "true_time_to_converge_s")}, indent=1))
    assert ctl.returncode == 0, out[-2000:]
    assert m["status"] == "converged" and m["true_final_feature_error_px"] <= 1.0
    assert m["commands"]["published"] > 500 and m["messages_rejected"] == 0
    r.traffic_stayed_on_lo()


def _wait_for_commands(r, n, ctl=None, timeout=90):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if ctl is not None and ctl.poll() is not None:
            raise AssertionError(f"the controller ended before {n} commands: {ctl.communicate()[0][-2000:]}")
        try:
            if r.truth()["command_t"].size >= n:
                return
        except (OSError, KeyError, ValueError):
            pass
        time.sleep(0.2)
    raise AssertionError("the controller never commanded the simulator")


def test_killing_hardware_sim_ends_the_run_with_hardware_timeout(rehearsal):
    r = rehearsal()
    ctl = r.controller(duration=30)
    _wait_for_commands(r, 150, ctl)
    os.killpg(r.sim.pid, signal.SIGKILL)
    killed = time.monotonic()
    out, _ = ctl.communicate(timeout=60)
    m = r.metrics()
    assert ctl.returncode == 3, out[-2000:]  # hardware_timeout
    assert m["status"] == "hardware_timeout"
    period = m["commands"]["control_period_ms"] * 1e-3
    age = m["events"]["hardware_timeout"]["status_age_s"]
    print(f"watchdog fired with the newest status {1e3 * age:.1f} ms old; the process ended "
          f"{time.monotonic() - killed:.1f} s after the kill (results written)")
    # the watchdog checks at each latch (every period, late by up to a period or two under
    # load here): the exact bound (≤ 4 periods) is the lockstep test's. A pause of this process
    # around the kill (the VM's) gives the robot the watchdog's limit once more before it judges.
    t_fired, stalls = m["events"]["hardware_timeout"]["time_s"], m["controller_stalls"]
    looked = any(p["looked_again"] and t_fired - 2 * WATCHDOG_PERIODS * period <= p["at_s"] <= t_fired
                 for p in stalls["pauses"])
    assert WATCHDOG_PERIODS * period < age <= (WATCHDOG_PERIODS * (2 if looked else 1) + 3) * period, stalls
    assert (r.run_dir / "log.npz").exists() and m["commands"]["hold_commands"] == 3
    r.traffic_stayed_on_lo()


def test_stopping_only_the_images_holds_the_arm_features_lost(rehearsal):
    r = rehearsal(sim_args=["--stop-images-at", "3"])  # 3 s after the controller's first command
    ctl = r.controller(duration=30)
    out, _ = ctl.communicate(timeout=120)
    m = r.metrics()
    assert ctl.returncode == 4, out[-2000:]  # features_lost
    assert m["status"] == "features_lost" and "no image" in m["message"]
    # the simulator goes on; wait for a truth write 1.5 s of robot time after the run's end
    ended_at = json.loads((r.sim_dir / "truth.json").read_text())["sim_time_s"]
    deadline = time.monotonic() + 15
    while json.loads((r.sim_dir / "truth.json").read_text())["sim_time_s"] < ended_at + 1.5:
        assert time.monotonic() < deadline, "hardware-sim wrote no truth for 15 s"
        time.sleep(0.2)
    truth = r.truth()
    r.stop()
    assert np.max(np.abs(truth["joint_state"][-1, 7:])) < 1e-2  # the arm stands
    r.traffic_stayed_on_lo()


def test_malformed_messages_are_counted_and_the_run_goes_on(rehearsal):
    r = rehearsal()
    stop = threading.Event()
    sent = {"n": 0}

    def junk():
        lcm = DrakeLcm(URL)
        while not stop.is_set():
            for channel, data in (("IIWA_STATUS", os.urandom(300)), ("IIWA_STATUS", b"\x00"),
                                  ("DRAKE_RGBD_CAMERA_IMAGES_nfvs", os.urandom(5000))):
                lcm.Publish(channel, data)
            sent["n"] += 1
            time.sleep(0.1)
    thread = threading.Thread(target=junk, daemon=True)
    ctl = r.controller()
    thread.start()
    out, _ = ctl.communicate(timeout=120)
    stop.set()
    thread.join()
    m = r.metrics()
    # The run goes on: every junk message is counted and dropped, the run ends with a named
    # status and exit code, never an error. (DrakeLcm keeps one waiting message per channel on
    # udpm, so junk arriving just before a real message displaces it: a watchdog may then end
    # the run safely, with a hold. The lockstep test shows junk changes nothing, sample for sample.)
    assert m["status"] in ("converged", "timeout", "hardware_timeout", "features_lost"), out[-2000:]
    assert ctl.returncode in (0, 1, 3, 4) and m["messages_rejected"] > 0
    assert all(sum(v for k, v in c.items() if k != "accepted") > 0 for c in m["messages"].values())
    print(f"{sent['n']} rounds of junk sent, {m['messages_rejected']} messages rejected: {m['messages']}")
    r.traffic_stayed_on_lo()


def test_freezing_hardware_sim_for_half_a_second_ends_in_hardware_timeout(rehearsal):
    r = rehearsal()
    ctl = r.controller(duration=30)
    _wait_for_commands(r, 150, ctl)
    os.killpg(r.sim.pid, signal.SIGSTOP)  # the robot and its camera freeze ...
    time.sleep(0.5)
    os.killpg(r.sim.pid, signal.SIGCONT)  # ... and come back
    out, _ = ctl.communicate(timeout=60)
    m = r.metrics()
    assert ctl.returncode == 3, out[-2000:]
    assert m["status"] == "hardware_timeout" and m["commands"]["hold_commands"] == 3
    assert (r.run_dir / "log.npz").exists() and m["events"]["hardware_timeout"]["status_age_s"] > 0.015
    time.sleep(1.5)  # hardware-sim goes on after the freeze; its arm stands at the hold
    truth = r.truth()
    r.stop()
    assert np.max(np.abs(truth["joint_state"][-1, 7:])) < 1e-2
    r.traffic_stayed_on_lo()


def test_a_pause_of_the_whole_machine_is_not_the_robots_silence(rehearsal):
    # Both processes stop for longer than the status watchdog, as the whole VM does now and then:
    # the robot a little first (so that no status of its waits on the socket), the controller
    # comes back first. Its first tick finds no new status and looks once more; the robot's
    # arrives, and the run goes on (without the look-again: hardware_timeout).
    r = rehearsal()
    # The camera stops too, for the pause (400 ms) and the robot's lead, and then takes its time to
    # send again: its watchdog (2 s) out of the way. With 12 frames (400 ms) a busy host left the
    # controller 403 ms without an image (features_lost in 3 of 17 runs; not what this test is about).
    ctl = r.controller("--set", "hardware.image_timeout_frames: 60", duration=10)
    _wait_for_commands(r, 150, ctl)
    pause = 2 * WATCHDOG_PERIODS * 0.005
    os.killpg(r.sim.pid, signal.SIGSTOP)  # the robot and its camera
    time.sleep(0.012)
    os.kill(ctl.pid, signal.SIGSTOP)
    time.sleep(pause)
    os.kill(ctl.pid, signal.SIGCONT)
    time.sleep(0.001)
    os.killpg(r.sim.pid, signal.SIGCONT)
    out, _ = ctl.communicate(timeout=120)
    r.stop()
    m = r.metrics()
    assert ctl.returncode == 0 and m["status"] == "converged", out[-2000:]
    # the pause is recorded whether the robot's first status came before the controller's first
    # drain (a status waiting) or after it (the look again)
    assert m["controller_stalls"]["count"] >= 1 and m["controller_stalls"]["max_ms"] >= 0.8e3 * pause, m["controller_stalls"]
    assert "the controller was paused" in out
    r.traffic_stayed_on_lo()


def test_sigint_sends_a_hold_command_then_exit_130(rehearsal):
    r = rehearsal()
    ctl = r.controller(duration=30)
    _wait_for_commands(r, 150, ctl)
    if ctl.poll() is not None:  # ended on its own (then it may be writing its results): not a SIGINT test
        raise AssertionError(f"the controller ended before the signal: {r.metrics().get('message')}")
    ctl.send_signal(signal.SIGINT)
    out, _ = ctl.communicate(timeout=60)
    assert ctl.returncode == 130, out[-2000:]
    m = r.metrics()
    assert m["status"] == "interrupted" and m["commands"]["hold_commands"] == 3
    time.sleep(1.5)
    truth = r.truth()
    r.stop()
    assert np.max(np.abs(truth["joint_state"][-1, 7:])) < 1e-2  # held
    assert (r.run_dir / "log.npz").exists()
    r.traffic_stayed_on_lo()


def test_a_recorded_two_process_run_replays_to_the_same_joint_commands(rehearsal, tmp_path):
    """`run --hardware --record` of iiwa_task4 over two processes at full rate, then `replay`:
    the same joint-position commands, sample for sample (log.npz), and every sent command byte
    for byte (replay.json)."""
    r = rehearsal(scenario="iiwa_task4")
    record = tmp_path / "run.lcmlog"
    ctl = r.controller("--record", str(record), duration=4)
    out, _ = ctl.communicate(timeout=180)
    r.stop()
    assert (r.run_dir / "metrics.json").exists() and record.exists(), out[-3000:]
    assert r.metrics()["commands"]["published"] > 300, out[-2000:]  # it ran (whatever its status)
    rep_dir = tmp_path / "replay"
    done = subprocess.run(CLI + ["replay", str(record), "--out", str(rep_dir), "--quiet"], capture_output=True,
                          text=True, timeout=180)
    print(done.stdout[-1500:], done.stderr[-1500:])
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    report = json.loads((rep_dir / "replay.json").read_text())
    assert report["reproduced"] and report["identical_commands"] == report["recorded_commands"] > 300
    with np.load(r.run_dir / "log.npz") as live, np.load(rep_dir / "log.npz") as replayed:
        np.testing.assert_array_equal(replayed["joint_position_command"], live["joint_position_command"])
        np.testing.assert_array_equal(replayed["t"], live["t"])
    assert json.loads((rep_dir / "metrics.json").read_text())["status"] == r.metrics()["status"]
    r.traffic_stayed_on_lo()
