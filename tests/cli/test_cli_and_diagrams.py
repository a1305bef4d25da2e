import json
import re
import shutil

import numpy as np
import pytest
from PIL import Image

from helpers import REPO
from nfvs_drake.cli import build_parser, main, scenario_for_run
from nfvs_drake.report.diagram_export import diagram_builders, normalized_graphviz

ROOT = REPO


@pytest.mark.parametrize("name", sorted(diagram_builders()))
def test_committed_diagram_exports_are_up_to_date(name):
    committed = ROOT / "diagrams" / f"{name}.dot"
    assert committed.exists(), "run `nfvs-drake diagrams` and commit diagrams/"
    assert committed.read_text() == normalized_graphviz(diagram_builders()[name]()), \
        "diagrams/ is stale: run `nfvs-drake diagrams` and commit the result"


def test_diagram_export_is_reproducible_within_a_process():
    build = diagram_builders()["free_flying"]
    assert normalized_graphviz(build()) == normalized_graphviz(build())


def test_diagrams_command_writes_dot_and_svg_when_dot_exists(tmp_path, capsys):
    assert main(["diagrams", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "free_flying.dot").exists()
    if shutil.which("dot"):
        assert "wrote only .dot" not in capsys.readouterr().err
        for name in ("free_flying", "iiwa", "iiwa_rendered"):
            svg = (tmp_path / f"{name}.svg").read_text()
            assert svg.lstrip().startswith("<?xml")
            width_pt = float(re.search(r'<svg width="([0-9.]+)pt"', svg).group(1))
            assert width_pt * 96 / 72 <= 1400, f"{name}.svg is {width_pt * 96 / 72:.0f} px wide"


def test_diagrams_says_when_it_could_only_write_dot(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(shutil, "which", lambda name: None)  # no Graphviz on PATH
    assert main(["diagrams", "--out", str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    assert (tmp_path / "free_flying.dot").exists() and not list(tmp_path.glob("*.svg"))
    assert "wrote only .dot files" in err and "Graphviz" in err and err.count("\n") == 1


def test_run_command_writes_metrics_log_and_figures(tmp_path):
    out = tmp_path / "t2"
    code = main(["run", "task2", "--out", str(out), "--duration", "1.0", "--quiet"])
    metrics = json.loads((out / "metrics.json").read_text())
    assert code == 1 and metrics["status"] == "timeout"  # 1 s is too short to converge
    for key in ["scenario", "status", "sim_time_s", "wall_time_s", "features_always_in_fov", "min_border_margin_px",
                "final_feature_error_px", "time_to_converge_s", "final_rotation_error_rad",
                "final_translation_error_m", "z1_hat_final_m", "z1_true_m", "peak_camera_linear_speed_mps",
                "peak_camera_angular_speed_radps", "min_distance_ratio_gamma", "V1_max_increase", "V2_max_increase"]:
        assert key in metrics
    assert metrics["sim_time_s"] == pytest.approx(1.0)
    log = np.load(out / "log.npz")
    assert {"t", "features", "desired_features", "e_v", "e_omega", "z1_hat", "camera_twist", "phi"} <= set(log.files)
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) == 8 and pngs[0].startswith("fig2")


def test_run_command_reports_bad_scenarios(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\ntarget:\n  points: [[0, 0, 0]]\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "4 points" in capsys.readouterr().err
    assert main(["run", "nonexistent"]) == 2


def test_run_iiwa_rendered_with_video_writes_arm_metrics_figures_and_gif(tmp_path):
    out = tmp_path / "r4"
    gif = tmp_path / "cam.gif"
    code = main(["run", "task4", "--robot", "iiwa", "--camera", "rendered", "--out", str(out), "--duration", "1.0",
                 "--quiet", "--video", str(gif), "--video-fps", "10"])
    metrics = json.loads((out / "metrics.json").read_text())
    assert code == 1 and metrics["status"] == "timeout" and metrics["scenario"] == "iiwa_task4"
    for key in ["peak_joint_speed_fraction", "min_joint_limit_margin_rad", "max_joint_torque_fraction",
                "twist_tracking_error_max_mps", "twist_tracking_error_rms_radps", "all_markers_valid_every_sample",
                "max_measured_vs_analytic_px"]:
        assert key in metrics
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert {"fig10_joint_positions.png", "fig11_joint_velocities.png", "fig12_twist_tracking.png"} <= set(pngs)
    with Image.open(gif) as im:
        assert im.size == (512, 512) and im.n_frames >= 10


def test_run_rejects_inconsistent_options(capsys):
    assert main(["run", "task1", "--camera", "rendered", "--set", "camera.pixel_noise_px: 0.5", "--quiet"]) == 2
    assert "camera.pixel_noise_px applies to the ideal camera" in capsys.readouterr().err
    assert main(["run", "task1", "--html", "x.html", "--quiet"]) == 2
    assert main(["run", "iiwa_task1", "--video", "x.gif", "--quiet"]) == 2


def test_run_overrides_are_overlays_applied_in_order(capsys):
    args = build_parser().parse_args(["run", "task4", "--robot", "iiwa", "--duration", "3", "--controller", "2.5d",
                                      "--set", "gains.k1: 2e5", "--set", "gains.K_v: [1, 2, 3]",
                                      "--set", "duration_s: 4"])
    s = scenario_for_run(args)
    assert s.name == "iiwa_task4" and s.robot.kind == "iiwa"  # --robot iiwa on a built-in picks its iiwa variant
    assert s.controller == "2.5d"
    assert s.gains.k1 == 2e5 and s.gains.K_v == [1, 2, 3] and s.gains.k2 == 0.004 / 100  # the rest is the base's
    assert s.duration_s == 4.0  # --set comes last


def test_run_reports_a_bad_overlay(capsys):
    assert main(["run", "task1", "--set", "gains.kapa: 3", "--quiet"]) == 2
    assert "did you mean 'gains.kappa'" in capsys.readouterr().err
    assert main(["run", "task1", "--set-file", "/nonexistent/lab.yaml", "--quiet"]) == 2
    assert "does not exist" in capsys.readouterr().err
