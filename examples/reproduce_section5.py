"""Reproduce the simulation section (section 5) of Chen et al. (2007): all four tasks.

For each built-in task this runs the closed loop (planner → adaptive controller →
free-flying camera) with Drake's Simulator and writes, under --out/TASK/, the paper's
figure set (Figs. 2–8: desired/actual image trajectories, translational/rotational
tracking errors, ẑ1*, angular/linear velocity inputs), φ and V2, metrics.json and log.npz.
A summary table is printed and written to --out/summary.md.

    python examples/reproduce_section5.py --out out/section5
"""

import argparse
import json
from pathlib import Path

import numpy as np

from nfvs_drake.report.figures import save_figures
from nfvs_drake.report.result_tables import method_table
from nfvs_drake.runs import run
from nfvs_drake.scenarios import builtin_scenarios


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="out/section5")
    parser.add_argument("--tasks", nargs="*", default=["task1", "task2", "task3", "task4"])
    args = parser.parse_args()
    out = Path(args.out)
    metrics = {}
    for name in args.tasks:
        scenario = builtin_scenarios()[name]
        result = run(scenario)
        task_dir = out / name
        task_dir.mkdir(parents=True, exist_ok=True)
        save_figures(scenario, result.logs, task_dir)
        (task_dir / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
        np.savez_compressed(task_dir / "log.npz", **result.logs)
        metrics[name] = result.metrics
    table = method_table(metrics).rstrip("\n")  # the method page's table (report/result_tables.py)
    (out / "summary.md").write_text(table + "\n")
    print(table)


if __name__ == "__main__":
    main()
