"""The four tasks on the KUKA iiwa, with the ideal camera and with the rendered camera
(RgbdSensor + marker detector), and how far the rendered runs stray from the ideal ones.

Writes, under --out/NAME[_rendered]/, metrics.json, log.npz and the figure set (image
trajectories, errors, velocities, joint positions/velocities with limits, commanded vs
realised twist), and prints two Markdown tables (also in --out/summary.md).

    python examples/reproduce_iiwa.py --out out/iiwa [--tasks iiwa_task1 ...] [--no-rendered]
"""

import argparse
import json
from pathlib import Path

import numpy as np

from nfvs_drake.report.figures import save_figures
from nfvs_drake.runs import run
from nfvs_drake.runs.metrics import image_path_deviation_px, same_time_deviation_px
from nfvs_drake.scenarios import get_scenario


def _save(result, folder: Path):
    folder.mkdir(parents=True, exist_ok=True)
    save_figures(result.scenario, result.logs, folder, result.loop.station.limits)
    (folder / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    np.savez_compressed(folder / "log.npz", **result.logs)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="out/iiwa")
    parser.add_argument("--tasks", nargs="*", default=["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"])
    parser.add_argument("--no-rendered", action="store_true")
    args = parser.parse_args()
    out = Path(args.out)
    ideal_rows, rendered_rows = [], []
    for name in args.tasks:
        ideal = run(get_scenario(name))
        _save(ideal, out / name)
        m = ideal.metrics
        ideal_rows.append(
            f"| {name} | {m['status']} | {m['time_to_converge_s']:.2f} | {m['final_feature_error_px']:.3g} | "
            f"{m['final_translation_error_m']:.1e} | {m['final_rotation_error_rad']:.1e} | "
            f"{m['peak_joint_speed_fraction']:.2f} | {m['peak_requested_joint_speed_fraction']:.2f} | "
            f"{m['min_joint_limit_margin_rad']:.3f} | {m['max_joint_torque_fraction']:.2f} | "
            f"{m['twist_tracking_error_rms_mps']:.4f} / {m['twist_tracking_error_rms_radps']:.4f} | "
            f"{m['realtime_factor']:.2f} |")
        if args.no_rendered:
            continue
        s = get_scenario(name)
        s.camera.kind = "rendered"
        rendered = run(s)
        _save(rendered, out / f"{name}_rendered")
        r = rendered.metrics
        timing = rendered.detector_log
        rendered_rows.append(
            f"| {name} | {r['status']} | {r['all_markers_valid_every_sample']} | {r['time_to_converge_s']:.2f} | "
            f"{r['final_feature_error_px']:.3g} | {r['max_measured_vs_analytic_px']:.2f} | "
            f"{image_path_deviation_px(rendered.logs, ideal.logs):.2f} | "
            f"{same_time_deviation_px(rendered.logs, ideal.logs):.2f} | "
            f"{timing.frames_timed} | {1e3 * timing.render_s / max(timing.frames_timed, 1):.1f} | "
            f"{1e3 * timing.detect_s / max(timing.frames_timed, 1):.2f} | {r['realtime_factor']:.2f} |")
    text = "\n".join([
        "Ideal camera:", "",
        "| task | status | t_conv [s] | final err [px] | trans err [m] | rot err [rad] | peak joint speed | "
        "requested (unlimited) | min joint-limit margin [rad] | peak torque | twist tracking RMS [m/s / rad/s] | RTF |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|", *ideal_rows])
    if rendered_rows:
        text += "\n\n" + "\n".join([
            "Rendered camera (RgbdSensor 512×512 at 30 Hz, MarkerFeatureDetector):", "",
            "| task | status | all markers every frame | t_conv [s] | final err [px] | max measured − analytic [px] | "
            "path dev. vs ideal [px] | same-time dev. [px] | frames | render [ms/frame] | detect [ms/frame] | RTF |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|", *rendered_rows])
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
