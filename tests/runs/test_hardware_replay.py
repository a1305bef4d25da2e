"""Record and replay: a lockstep run recorded with ``record=`` replays bit for bit (every
command byte, every logged signal); the record is a standard LCM log that Drake's reader
dispatches; a changed message or a cut log is reported, with where and by how much. (The
two-process replay is in test_hardware_realtime.py.)"""

import json

import numpy as np
import pytest
from drake import lcmt_iiwa_status
from pydrake.lcm import DrakeLcm

from nfvs_drake.cli.main import main
from nfvs_drake.runs.hardware_replay import ReplayBus, replay
from nfvs_drake.runs.hardware_run import run_hardware
from nfvs_drake.runs.hardware_sim_run import LockstepRobot
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.systems.lcm_log import LcmLogWriter, read_lcm_log
from nfvs_drake.systems.message_bus import DRAIN_CHANNEL, RUN_CHANNEL

DURATION = 2.5
TRUTH = {"features", "true_features"}  # the live run's figures use the simulator's truth, a replay's what was measured


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    s = get_scenario("iiwa_task4")
    path = tmp_path_factory.mktemp("record") / "run.lcmlog"
    lcm = DrakeLcm("memq://")
    live = run_hardware(s, lcm=lcm, lcm_url="memq://", peer=LockstepRobot(s, lcm), duration=DURATION, progress=False,
                        record=str(path))
    return live, path


def test_a_lockstep_run_replays_bit_for_bit(recorded):
    live, path = recorded
    result, report = replay(path, progress=False)
    assert report.reproduced, report.reasons
    assert report.identical_commands == report.recorded_commands == len(live.loop.station.publisher.record.positions) + 3
    assert report.replayed_drains == report.recorded_drains
    assert result.status == live.status and result.message == live.message
    assert set(live.logs) - TRUTH == set(result.logs) - TRUTH
    for key in set(live.logs) - TRUTH:
        np.testing.assert_array_equal(result.logs[key], live.logs[key], err_msg=key)
    assert result.metrics["messages"] == live.metrics["messages"]
    assert result.metrics["image_age_ms"] == live.metrics["image_age_ms"]  # drain times: exact
    for key in ("command_status_latency_ms", "commands"):  # send times: to the log's resolution, 1 µs
        rep, rec = result.metrics[key], live.metrics[key]
        for field in ("p50", "p99", "max"):
            stats = (rep.get("period_ms") or {}, rec.get("period_ms") or {}) if key == "commands" else (rep, rec)
            assert stats[0].get(field) == pytest.approx(stats[1].get(field), abs=2e-3), (key, field)
    assert result.metrics["replay"]["recorded_clock"] == "lockstep"


def test_the_record_is_a_standard_lcm_log_that_drake_reads(recorded):
    live, path = recorded
    events = read_lcm_log(path)
    assert events[0].channel == RUN_CHANNEL and json.loads(events[0].data)["clock"] == "lockstep"
    channels = [e.channel for e in events]
    h = live.scenario.hardware
    counts = live.metrics["messages"]
    assert channels.count(h.status_channel) == counts[h.status_channel]["accepted"]  # every status it received
    assert channels.count(h.image_channel) == counts[h.image_channel]["accepted"]
    assert channels.count(h.command_channel) == live.metrics["commands"]["published"] + 3  # and sent (3 holds)
    assert channels.count(DRAIN_CHANNEL) > DURATION / h.command_period_s
    lcm = DrakeLcm(f"file://{path}?mode=r&speed=0")
    seen = []
    lcm.SubscribeAllChannels(lambda channel, data: seen.append(channel))
    idle = 0
    while idle < 3:
        idle = idle + 1 if lcm.HandleSubscriptions(20) == 0 else 0
    assert seen == channels


def test_a_changed_status_and_a_cut_log_are_reported(recorded, tmp_path):
    live, path = recorded
    events = read_lcm_log(path)
    h = live.scenario.hardware
    k = [i for i, e in enumerate(events) if e.channel == h.status_channel][400]  # well after the start guard
    msg = lcmt_iiwa_status.decode(events[k].data)
    # 0.3 rad off on every joint: beyond the reach rule's bound, so the commander's clamp acts on it
    msg.joint_position_measured = [q + 0.3 for q in msg.joint_position_measured]
    changed = tmp_path / "changed.lcmlog"
    w = LcmLogWriter(changed)
    for i, e in enumerate(events):
        w.write(e.channel, msg.encode() if i == k else e.data, e.timestamp_us * 1e-6)
    w.close()
    _, report = replay(changed, progress=False)
    assert not report.reproduced and report.first_difference is not None
    assert report.max_position_difference_rad > 0 and "differs" in report.reasons[0]
    cut = tmp_path / "cut.lcmlog"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    result, report = replay(cut, progress=False)
    assert not report.reproduced and report.exhausted_at_s is not None
    assert any("more drains than" in r for r in report.reasons)
    assert result.status.value == "hardware_timeout"  # the silence after the cut is a silent robot


def test_replay_command_writes_the_results_and_says_whether_it_reproduced(recorded, tmp_path, capsys):
    _, path = recorded
    assert main(["replay", str(path), "--out", str(tmp_path / "rep"), "--quiet"]) == 0
    report = json.loads((tmp_path / "rep" / "replay.json").read_text())
    assert report["reproduced"] and report["identical_commands"] == report["recorded_commands"]
    with np.load(tmp_path / "rep" / "log.npz") as log:
        assert log["joint_position_command"].shape[1] == 7
    assert "reproduced byte for byte" in capsys.readouterr().out
    (tmp_path / "junk.lcmlog").write_bytes(b"not a log at all")
    assert main(["replay", str(tmp_path / "junk.lcmlog")]) == 2
    assert "not an LCM log" in capsys.readouterr().err
    assert ReplayBus(path).follows == "lockstep"
