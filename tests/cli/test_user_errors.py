"""Every row of issue 11's table, as a new user would hit it: the documented exit code, a
message naming the flag or field, never a traceback, and no result lost.

Exit codes (``nfvs_drake.cli.exit_codes``): 0 converged, 1 ran but did not converge,
2 bad input or environment, 130 interrupted.
"""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers import REPO
from nfvs_drake.cli import exit_codes, main
from nfvs_drake.robot.iiwa_model import MODELS_DIR
from nfvs_drake.scenarios import get_scenario

UNWRITABLE = "/proc/nfvs_drake_test/x"  # /proc refuses new folders even to root


def _main(capsys, argv):
    """main(argv) → (exit code, stdout, stderr); argparse's own errors exit via SystemExit."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


@pytest.mark.parametrize("argv", [["run", "task2", "--quiet"], ["compare", "--scenarios", "task2", "--quiet"],
                                  ["scenarios"], ["diagrams"],
                                  ["montecarlo", str(REPO / "examples" / "campaigns"
                                                     / "rotation_sweep.yaml"), "--quiet"]])
def test_unwritable_out_is_one_line_and_exit_2(capsys, argv):
    code, _, err = _main(capsys, argv + ["--out", UNWRITABLE])
    assert code == exit_codes.BAD_INPUT
    assert "--out" in err and UNWRITABLE in err and len(err.strip().splitlines()) <= 2


def test_unwritable_out_in_a_real_process_prints_no_traceback(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "nfvs_drake.cli", "run", "task2", "--out", UNWRITABLE],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == exit_codes.BAD_INPUT, proc.stderr
    assert "Traceback" not in proc.stderr and "cannot write to the output folder" in proc.stderr


def test_unwritable_html_keeps_the_results(capsys, tmp_path):
    out = tmp_path / "run"
    code, stdout, err = _main(capsys, ["run", "iiwa_task1", "--duration", "0.2", "--quiet", "--out", str(out),
                                       "--html", f"{UNWRITABLE}/replay.html"])
    assert code == exit_codes.BAD_INPUT
    assert "--html" in err and "results above are saved" in err
    assert json.loads((out / "metrics.json").read_text())["status"] == "timeout"
    assert len(np.load(out / "log.npz")["t"]) > 1
    assert stdout.index("wrote metrics.json") >= 0  # reported before the failing optional output


def test_unwritable_video_keeps_the_results(capsys, tmp_path):
    out = tmp_path / "run"
    code, _, err = _main(capsys, ["run", "iiwa_task1", "--camera", "rendered", "--duration", "0.15", "--quiet",
                                  "--out", str(out), "--video", f"{UNWRITABLE}/view.gif"])
    assert code == exit_codes.BAD_INPUT and "--video" in err
    assert (out / "metrics.json").exists() and (out / "log.npz").exists()


@pytest.mark.parametrize("flag, value", [("--video-fps", "0"), ("--video-fps", "-5"), ("--video-fps", "nan"),
                                         ("--duration", "inf"), ("--duration", "0"), ("--duration", "soon")])
def test_bad_numeric_flags(capsys, tmp_path, flag, value):
    code, _, err = _main(capsys, ["run", "task1", "--out", str(tmp_path / "o"), flag, value])
    assert code == exit_codes.BAD_INPUT and flag in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("yaml_text, expected", [
    ("duration_s: .inf", "duration_s must be finite"),
    ("gains: {k1: .inf}", "gains.k1 must be finite"),
    ("gains: {k1: .nan}", "gains.k1 must be finite"),
    ("gains: {k1: fast}", "gains.k1: expected a number, got 'fast'"),
    ("gains: {kapa: 3}", "gains has no field 'kapa'; did you mean 'gains.kappa'?"),
    ("camera: {width: 512.5}", "camera.width: expected an integer"),
    ("simulator: {accuracy: 0}", "simulator.accuracy must be a finite number > 0"),
    ("goal_camera_pose: {translation: [0, 0, -0.4], rotation: !Rpy {deg: [0, 0, 0]}}",
     "goal_camera_pose: the goal camera is behind the board"),
])
def test_bad_scenario_files_name_the_field(capsys, tmp_path, yaml_text, expected):
    path = tmp_path / "s.yaml"
    path.write_text("name: mine\n" + yaml_text + "\n")
    code, _, err = _main(capsys, ["run", str(path), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == exit_codes.BAD_INPUT
    assert expected in err, err
    assert len(err.strip().splitlines()) <= 2
    assert not (tmp_path / "o").exists()  # no folder for a run that never started


def test_set_typos_and_types_name_the_section(capsys, tmp_path):
    code, _, err = _main(capsys, ["run", "task1", "--set", "gains.k1: fast", "--out", str(tmp_path / "o")])
    assert code == 2 and "gains.k1: expected a number, got 'fast'" in err
    code, _, err = _main(capsys, ["run", "task1", "--set", "gains: {kapa: 1}", "--out", str(tmp_path / "o")])
    assert code == 2 and "did you mean 'gains.kappa'" in err


def test_plain_robot_model_path_is_accepted(capsys, tmp_path):
    sdf = next((MODELS_DIR / "iiwa14").glob("*.sdf"))
    code, out, _ = _main(capsys, ["run", "iiwa_task1", "--robot-model", str(sdf), "--dry-run"])
    assert code == 0 and f"file://{sdf.resolve()}" in out
    code, _, _ = _main(capsys, ["run", "iiwa_task1", "--robot-model", str(sdf), "--duration", "0.05", "--quiet",
                                "--out", str(tmp_path / "o")])
    assert code == exit_codes.NOT_CONVERGED and (tmp_path / "o" / "metrics.json").exists()
    code, _, err = _main(capsys, ["run", "iiwa_task1", "--robot-model", str(tmp_path / "missing.sdf"), "--quiet"])
    assert code == 2 and "--robot-model" in err and "does not exist" in err


def test_a_run_failing_before_it_starts_leaves_no_folder(capsys, tmp_path):
    # Drake's remote package: refused when the loop is built, after validation.
    code, _, err = _main(capsys, ["run", "iiwa_task1", "--quiet", "--out", str(tmp_path / "o"), "--robot-model",
                                  "package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf"])
    assert code == 2 and "drake_models" in err
    assert not (tmp_path / "o").exists()


def _run_and_signal(tmp_path, sig):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "nfvs_drake.cli", "run", "iiwa_task1", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 120
    for line in proc.stderr:  # wait until the simulation is under way (a progress line)
        if "t = " in line and "%" in line and "t =   0.00" not in line:
            break
        assert time.monotonic() < deadline
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    return proc.returncode, stdout, stderr, out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_stops_the_run_and_keeps_a_partial_log(tmp_path, sig):
    code, stdout, stderr, out = _run_and_signal(tmp_path, sig)
    assert code == exit_codes.INTERRUPTED, stderr
    assert "Traceback" not in stdout + stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and sig.name in metrics["message"]
    t = np.load(out / "log.npz")["t"]
    assert len(t) > 1 and 0 < t[-1] < get_scenario("iiwa_task1").duration_s  # stopped part-way
    assert f"partial results are in {out}" in stderr


def test_python_api_rejects_a_non_finite_gain_before_simulating():
    from nfvs_drake.runs import run
    from nfvs_drake.scenarios import ScenarioError

    s = get_scenario("task1")
    s.gains.k1 = float("inf")
    with pytest.raises(ScenarioError, match=r"gains\.k1 must be finite"):
        run(s, progress=False)


def test_truth_may_name_a_folder_that_hardware_sim_creates_later(tmp_path, capsys):
    """No start-up race: `run --hardware --truth DIR` started before `hardware-sim` has created
    DIR is accepted (read when the run ends); a file in its place is refused at once."""
    from nfvs_drake.cli.errors import UserError
    from nfvs_drake.cli.hardware_commands import truth_reader

    later = tmp_path / "sim"
    read = truth_reader(str(later))
    assert "does not exist yet" in capsys.readouterr().err
    assert read() is None and "no ground truth" in capsys.readouterr().err  # still absent at the end: a warning
    (tmp_path / "file").write_text("x")
    with pytest.raises(UserError, match="is not a folder"):
        truth_reader(str(tmp_path / "file"))
    assert truth_reader(None) is None


@pytest.mark.parametrize("field", ["status_channel", "command_channel"])
def test_hardware_sim_refuses_renamed_channels_in_one_line(capsys, tmp_path, field):
    """hardware-sim's robot is Drake's BuildIiwaControl, which fixes IIWA_STATUS / IIWA_COMMAND:
    a scenario that renames them is refused naming the field, not silently ignored."""
    code, _, err = _main(capsys, ["hardware-sim", "iiwa_task4", "--set", f"hardware.{field}: MY_ROBOT",
                                  "--out", str(tmp_path / "sim"), "--quiet"])
    assert code == exit_codes.BAD_INPUT
    assert f"hardware.{field} 'MY_ROBOT'" in err and len(err.strip().splitlines()) <= 2
    assert not (tmp_path / "sim").exists()
