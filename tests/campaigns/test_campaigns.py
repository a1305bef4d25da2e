"""Monte Carlo campaigns end to end: the same seed gives a byte-identical results.csv with
1 and 2 local workers and on a Dask LocalCluster; a campaign killed by SIGTERM resumes
without repeating or losing a run; a changed spec is refused; every sample's YAML re-runs
to its row; the summary and figures are written."""

import csv
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from nfvs_drake.campaigns import DaskEngine, LocalEngine, load_spec, run_campaign
from nfvs_drake.campaigns.dask_engine import QUIET_WORKER_CONFIG
from nfvs_drake.campaigns.runner import outcome_cells
from nfvs_drake.cli import exit_codes, main
from nfvs_drake.runs.simulation import run
from nfvs_drake.scenarios import load_scenario

SPEC = """
name: small
scenario: task4
overlay: |
  gains: {k2: 4.0e-05}
  speed_limits: {planner_v_max_mps: 0.15, planner_omega_max_radps: 0.4, z1_star_max_m: 0.6,
                 twist_v_max_mps: 0.3, twist_omega_max_radps: 0.8}
controllers: [nf, ibvs]
samples: 4
seed: 5
duration_s: 6.0
initial_pose: {rotation_deg: [0.0, 60.0]}
perturbations: {pixel_noise_px: [0.0, 0.3]}
"""


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small campaign run in this process (1 worker): (spec path, its folder)."""
    root = tmp_path_factory.mktemp("campaign")
    spec_path = root / "small.yaml"
    spec_path.write_text(SPEC)
    out = root / "one_worker"
    outcome = run_campaign(load_spec(spec_path), out, LocalEngine(1), progress=False)
    assert outcome.complete and outcome.runs_total == 8
    return spec_path, out


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_results_rows_are_sorted_and_complete(reference):
    _, out = reference
    rows = _rows(out / "results.csv")
    assert [(r["sample"], r["controller"]) for r in rows] == [(str(i), c) for i in range(4) for c in ("nf", "ibvs")]
    assert all(r["status"] for r in rows)
    assert {float(r["pixel_noise_px"]) for r in rows} != {0.0}  # σ drawn per sample in [0, 0.3]
    timings = _rows(out / "timings.csv")
    assert len(timings) == 8 and all(float(t["wall_s"]) > 0 for t in timings)
    summary = _rows(out / "summary.csv")
    assert [s["controller"] for s in summary] == ["nf", "ibvs"]
    for s in summary:
        mine = [r for r in rows if r["controller"] == s["controller"]]
        assert int(s["successes"]) == sum(r["success"] == "1" for r in mine)
        assert sum(int(v) for k, v in s.items() if k.startswith("status_")) == 4
        assert float(s["wilson_low"]) <= float(s["success_rate"]) <= float(s["wilson_high"])
    for s in summary:  # re-plans: the median and maximum of the cell's rows
        replans = sorted(int(r["replans"]) for r in rows if r["controller"] == s["controller"])
        assert float(s["replans_max"]) == replans[-1]
        assert float(s["replans_median"]) == (replans[1] + replans[2]) / 2
    assert all(r["replans"] == "0" for r in rows if r["controller"] == "ibvs")  # no branch to switch
    text = (out / "summary.md").read_text()
    assert "95 % Wilson interval" in text and "rejected draws by reason" in text and "re-plans median / max" in text
    for name in ("success_vs_rotation.png", "success_vs_noise.png", "min_margin_distribution.png"):
        assert (out / name).stat().st_size > 10_000
    assert sorted(p.name for p in (out / "samples").iterdir()) == [f"{i:04d}.yaml" for i in range(4)]


def test_replans_are_counted_over_the_run_and_after_t_conv():
    switches = [{"time_s": 0.2}, {"time_s": 1.5}, {"time_s": 2.5}]
    cells = outcome_cells({"branch_switches": switches, "time_to_converge_s": 2.0}, "converged", "")
    assert (cells["replans"], cells["replans_after_t_conv"]) == (3, 1)
    cells = outcome_cells({"branch_switches": switches, "time_to_converge_s": None}, "timeout", "")
    assert (cells["replans"], cells["replans_after_t_conv"]) == (3, None)  # no t_conv: nothing is "after" it
    assert outcome_cells({}, "error", "boom")["replans"] is None  # no metrics: an empty cell, not 0


def test_two_workers_give_the_same_results_csv(reference, tmp_path):
    spec_path, out = reference
    outcome = run_campaign(load_spec(spec_path), tmp_path / "two", LocalEngine(2), progress=False)
    assert outcome.complete
    assert (tmp_path / "two" / "results.csv").read_bytes() == (out / "results.csv").read_bytes()


def test_a_dask_local_cluster_gives_the_same_results_csv(reference, tmp_path):
    distributed = pytest.importorskip("distributed", reason="pip install -e '.[cluster]' to test the Dask engine")
    spec_path, out = reference
    dask = pytest.importorskip("dask")
    with dask.config.set(QUIET_WORKER_CONFIG), distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cluster:
        outcome = run_campaign(load_spec(spec_path), tmp_path / "dask", DaskEngine(cluster.scheduler_address),
                               progress=False)
    assert outcome.complete
    assert (tmp_path / "dask" / "results.csv").read_bytes() == (out / "results.csv").read_bytes()


def test_an_unreachable_scheduler_is_one_line(reference, capsys, tmp_path):
    pytest.importorskip("distributed")
    spec_path, _ = reference
    code = main(["montecarlo", str(spec_path), "--out", str(tmp_path / "x"), "--dask-scheduler",
                 "tcp://127.0.0.1:9", "--quiet"])
    err = capsys.readouterr().err
    assert code == exit_codes.BAD_INPUT and "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err


def test_sigterm_then_rerun_completes_without_repeating_or_losing_a_run(reference, tmp_path):
    spec_path, out = reference
    target = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "nfvs_drake.cli", "montecarlo", str(spec_path), "--out",
                             str(target), "--quiet"], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if (target / "results.csv").exists() and len(_rows(target / "results.csv")) >= 2:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == exit_codes.INTERRUPTED, err
    assert "interrupted by SIGTERM" in err and "Traceback" not in err
    partial = _rows(target / "results.csv")
    assert 2 <= len(partial) < 8
    assert "Incomplete" in (target / "summary.md").read_text()
    assert main(["montecarlo", str(spec_path), "--out", str(target), "--quiet"]) == exit_codes.CONVERGED
    assert (target / "results.csv").read_bytes() == (out / "results.csv").read_bytes()
    assert len(_rows(target / "timings.csv")) == 8  # each run once


def test_a_changed_spec_in_an_existing_folder_is_refused(reference, tmp_path, capsys):
    spec_path, out = reference
    changed = tmp_path / "changed.yaml"
    changed.write_text(SPEC.replace("duration_s: 6.0", "duration_s: 7.0"))
    code = main(["montecarlo", str(changed), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == exit_codes.BAD_INPUT and "different spec (fields: duration_s)" in err
    code = main(["montecarlo", str(spec_path), "--out", str(out), "--quiet", "--samples", "2"])
    assert code == exit_codes.BAD_INPUT and "only 'samples' may grow" in capsys.readouterr().err


def test_a_sample_yaml_reruns_alone_to_its_row(reference):
    _, out = reference
    row = _rows(out / "results.csv")[3]  # sample 1, ibvs
    s = load_scenario(out / "samples" / "0001.yaml")
    s.controller = row["controller"]
    result = run(s, progress=False, catch_signals=False)
    expected = outcome_cells(result.metrics, result.status.value, result.message)
    assert row["status"] == expected["status"]
    assert float(row["final_error_px"]) == expected["final_error_px"]


def test_more_samples_extend_a_finished_campaign(reference, tmp_path):
    spec_path, out = reference
    grown = tmp_path / "grown"
    shutil.copytree(out, grown)
    outcome = run_campaign(load_spec(spec_path, samples=5), grown, LocalEngine(1), progress=False)
    assert outcome.complete and outcome.runs_done_before == 8 and outcome.runs_done_now == 2
    fresh = run_campaign(load_spec(spec_path, samples=5), tmp_path / "fresh", LocalEngine(1), progress=False)
    assert fresh.complete
    assert (grown / "results.csv").read_bytes() == (tmp_path / "fresh" / "results.csv").read_bytes()


def test_a_line_cut_by_a_hard_kill_is_dropped_and_run_again(reference, tmp_path):
    spec_path, out = reference
    cut = tmp_path / "cut"
    shutil.copytree(out, cut)
    text = (cut / "results.csv").read_text()
    lines = text.splitlines(keepends=True)
    (cut / "results.csv").write_text("".join(lines[:-2]) + lines[-2][:40])  # the last row lost, the one before cut
    outcome = run_campaign(load_spec(spec_path), cut, LocalEngine(1), progress=False)
    assert outcome.runs_done_before == 6 and outcome.runs_done_now == 2
    assert (cut / "results.csv").read_bytes() == (out / "results.csv").read_bytes()
