"""hardware-sim's ground truth written part by part (runs/truth_store.py): every row once, in
order, readable while the simulator runs, after it was killed, and as one file at the end."""

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Sine

from nfvs_drake.runs.truth_store import PARTS, CommandLog, TruthStore, load_truth
from nfvs_drake.systems.command_publisher import position_command

PERIOD = 0.01


def _logged_sine():
    builder = DiagramBuilder()
    sine = builder.AddSystem(Sine(amplitude=1.0, frequency=2.0, phase=0.0, size=2))
    logs = {"wave": LogVectorOutput(sine.get_output_port(0), builder, PERIOD)}
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    return simulator, logs


def _send(lcm, commands, q0: float, n: int) -> None:
    for k in range(n):
        lcm.Publish("IIWA_COMMAND", position_command(k, [q0 + k] * 7))
        lcm.HandleSubscriptions(0)


def test_each_flush_writes_only_its_rows_and_the_end_writes_them_all(tmp_path):
    simulator, logs = _logged_sine()
    context = simulator.get_context()
    lcm = DrakeLcm("memq://")
    commands = CommandLog(lcm, "IIWA_COMMAND", context.get_time)
    store = TruthStore(tmp_path, logs, commands)
    for k, t in enumerate((0.5, 1.0, 1.5)):
        simulator.AdvanceTo(t)
        _send(lcm, commands, 10.0 * k, 3)
        store.flush(context, {"ended": "running", "sim_time_s": t})
    parts = sorted((tmp_path / PARTS).glob("*.npz"))
    assert len(parts) == 3
    with np.load(parts[1]) as second:  # the rows of (0.5, 1.0] only, and its three commands
        assert second["t"][0] == pytest.approx(0.5 + PERIOD) and second["t"][-1] == pytest.approx(1.0)
        np.testing.assert_array_equal(second["command_q"][:, 0], [10.0, 11.0, 12.0])

    def expected(t_end):
        t = np.arange(0.0, t_end + 1e-9, PERIOD)
        return t, np.sin(2.0 * t)  # Sine: frequency in rad/s

    running = load_truth(tmp_path)  # a simulator still running (or killed): the parts joined
    t, wave = expected(1.5)
    np.testing.assert_allclose(running["t"], t, atol=1e-12)
    np.testing.assert_allclose(running["wave"][:, 0], wave, atol=1e-12)
    assert running["command_q"].shape == (9, 7)

    simulator.AdvanceTo(2.0)
    truth = store.finish(context, {"ended": "duration", "sim_time_s": 2.0})
    assert not (tmp_path / PARTS).exists() and (tmp_path / "truth.npz").exists()
    final = load_truth(tmp_path)
    t, wave = expected(2.0)
    np.testing.assert_allclose(final["t"], t, atol=1e-12)  # every row once, in order
    np.testing.assert_allclose(final["wave"][:, 1], wave, atol=1e-12)
    for name in final:
        np.testing.assert_array_equal(final[name], truth[name])


def test_a_folder_used_before_is_not_read_as_this_run(tmp_path):
    simulator, logs = _logged_sine()
    np.savez(tmp_path / "truth.npz", t=np.arange(5.0))  # an earlier rehearsal's truth
    store = TruthStore(tmp_path, logs, CommandLog(DrakeLcm("memq://"), "IIWA_COMMAND", lambda: 0.0))
    with pytest.raises(FileNotFoundError, match="no ground truth"):
        load_truth(tmp_path)
    simulator.AdvanceTo(0.1)
    store.flush(simulator.get_context(), {"ended": "running"})
    assert load_truth(tmp_path)["t"][-1] == pytest.approx(0.1)


def test_no_truth_says_which_folder_to_pass(tmp_path):
    with pytest.raises(FileNotFoundError, match="--out folder of `nfvs-drake hardware-sim`"):
        load_truth(tmp_path / "missing")
