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
from nfvs_drake.report.result_tables import iiwa_table, rendered_table
from nfvs_drake.runs import run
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
    ideal_metrics, rendered_pairs = {}, {}
    for name in args.tasks:
        ideal = run(get_scenario(name))
        _save(ideal, out / name)
        ideal_metrics[name] = ideal.metrics
        if args.no_rendered:
            continue
        s = get_scenario(name)
        s.camera.kind = "rendered"
        rendered = run(s)
        _save(rendered, out / f"{name}_rendered")
        rendered_pairs[name] = (rendered, ideal)
    # the iiwa and rendered pages' tables (report/result_tables.py); timings: examples/benchmark_rendered.py
    text = "Ideal camera:\n\n" + iiwa_table(ideal_metrics)
    if rendered_pairs:
        text += "\nRendered camera (RgbdSensor 512×512 at 30 Hz, MarkerFeatureDetector):\n\n" + rendered_table(rendered_pairs)
    text = text.rstrip("\n")
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
