"""Benchmark of Monte Carlo campaigns (a script that prints figures, never a test).

Runs the runs of a campaign spec (default: examples/campaigns/rotation_sweep.yaml, NF
only) in fresh temporary folders with 1 local worker, N local worker processes and a Dask
LocalCluster of N processes on loopback (with ``QUIET_WORKER_CONFIG``), and prints wall time, samples per minute and the
scaling ratio against 1 worker. Worker start-up (spawn, imports, loading the compiled
kernels) is included: it is what a user waits for. Then, per cell (variant × controller)
of the last engine's campaign, from its ``timings.csv``: the runs, their median wall time, the
runs per second of one worker (runs / Σ wall) and the µs per derivative evaluation
(Σ wall / Σ evaluations) — the figure that shows the next regression of a cell's path.

    python examples/benchmark_campaign.py                    # 60 samples
    python examples/benchmark_campaign.py --samples 300      # the issue's target: <= 4 min with 2 workers
    python examples/benchmark_campaign.py --engines local2   # only the 2-worker pool
    python examples/benchmark_campaign.py --spec examples/campaigns/noise_sweep.yaml --samples 80 \
        --controllers nf ibvs --engines local2              # every cell of the noise sweep, short
"""

from __future__ import annotations

import argparse
import csv
import statistics
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from nfvs_drake.campaigns import DaskEngine, LocalEngine, load_spec, run_campaign
from nfvs_drake.campaigns.dask_engine import QUIET_WORKER_CONFIG

ROOT = Path(__file__).resolve().parent


def _engine_run(name: str, spec, workers: int):
    out = Path(tempfile.mkdtemp(prefix=f"nfvs_bench_{name}_"))
    t0 = time.perf_counter()
    if name == "dask":
        import dask  # optional extra: imported only for this engine
        import distributed
        cluster_options = dict(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
        with dask.config.set(QUIET_WORKER_CONFIG), distributed.LocalCluster(**cluster_options) as cluster:
            run_campaign(spec, out, DaskEngine(cluster.scheduler_address), progress=False)
    else:
        run_campaign(spec, out, LocalEngine(1 if name == "local1" else workers), progress=False)
    wall = time.perf_counter() - t0
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    ok = sum(r["success"] == "1" for r in rows)
    return wall, (out / "results.csv").read_bytes(), ok, len(rows), out


def cell_figures(out: Path) -> list[tuple]:
    """(variant, controller, runs, median wall s, runs/s of one worker, µs per derivative
    evaluation) per cell of the campaign folder ``out`` (results.csv joined with timings.csv)."""
    with open(out / "results.csv", newline="") as f:
        variant = {(r["sample"], r["controller"]): r["variant"] or "-" for r in csv.DictReader(f)}
    cells = defaultdict(list)
    with open(out / "timings.csv", newline="") as f:
        for r in csv.DictReader(f):
            if r["wall_s"] and r["derivative_evaluations"]:
                cells[(variant.get((r["sample"], r["controller"]), "-"), r["controller"])].append(
                    (float(r["wall_s"]), float(r["derivative_evaluations"])))
    figures = []
    for (v, c), runs in sorted(cells.items()):
        wall = sum(w for w, _ in runs)
        evals = sum(e for _, e in runs)
        figures.append((v, c, len(runs), statistics.median(w for w, _ in runs), len(runs) / wall if wall else 0.0,
                        1e6 * wall / evals if evals else 0.0))
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spec", default=str(ROOT / "campaigns" / "rotation_sweep.yaml"))
    parser.add_argument("--samples", type=int, default=60)
    parser.add_argument("--workers", type=int, default=2, help="workers of the pool and of the Dask cluster")
    parser.add_argument("--engines", nargs="+", default=["local1", "local2", "dask"],
                        choices=["local1", "local2", "dask"])
    parser.add_argument("--controllers", nargs="+", default=["nf"], help="the spec's controllers to run (default: nf)")
    args = parser.parse_args()
    spec = load_spec(args.spec, samples=args.samples)
    spec.controllers = list(args.controllers)
    print(f"campaign {spec.name}: {args.samples} samples x {', '.join(spec.controllers)}, {spec.duration_s:g} s each")
    print(f"{'engine':<28}{'wall [s]':>10}{'samples/min':>14}{'vs 1 worker':>13}{'success':>10}")
    first, reference, out = None, None, None
    for name in args.engines:
        wall, data, ok, n, out = _engine_run(name, spec, args.workers)
        label = {"local1": "1 worker (in process)", "local2": f"{args.workers} local workers",
                 "dask": f"Dask LocalCluster, {args.workers} procs"}[name]
        first = first or (wall if name == "local1" else None)
        ratio = f"{first / wall:.2f}x" if first else "–"
        same = "" if reference is None or data == reference else "  (results.csv DIFFERS)"
        reference = reference or data
        print(f"{label:<28}{wall:>10.1f}{60 * args.samples / wall:>14.1f}{ratio:>13}{f'{ok}/{n}':>10}{same}")
    print(f"\nper cell ({out}):")
    print(f"{'variant':<16}{'controller':<12}{'runs':>6}{'median wall [s]':>17}{'runs/s (1 worker)':>19}{'us/eval':>10}")
    for v, c, runs, median, rate, us in cell_figures(out):
        print(f"{v:<16}{c:<12}{runs:>6}{median:>17.3f}{rate:>19.2f}{us:>10.1f}")


if __name__ == "__main__":
    main()
