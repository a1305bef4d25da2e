"""Benchmark of Monte Carlo campaigns (a script that prints figures, never a test).

Runs the NF runs of a campaign spec (default: examples/campaigns/rotation_sweep.yaml, NF
only) in fresh temporary folders with 1 local worker, N local worker processes and a Dask
LocalCluster of N processes on loopback (with ``QUIET_WORKER_CONFIG``), and prints wall time, samples per minute and the
scaling ratio against 1 worker. Worker start-up (spawn, imports, loading the compiled
kernels) is included: it is what a user waits for.

    python examples/benchmark_campaign.py                    # 60 samples
    python examples/benchmark_campaign.py --samples 300      # the issue's target: <= 4 min with 2 workers
    python examples/benchmark_campaign.py --engines local2   # only the 2-worker pool
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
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
    return wall, (out / "results.csv").read_bytes(), ok, len(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--spec", default=str(ROOT / "campaigns" / "rotation_sweep.yaml"))
    parser.add_argument("--samples", type=int, default=60)
    parser.add_argument("--workers", type=int, default=2, help="workers of the pool and of the Dask cluster")
    parser.add_argument("--engines", nargs="+", default=["local1", "local2", "dask"],
                        choices=["local1", "local2", "dask"])
    args = parser.parse_args()
    spec = load_spec(args.spec, samples=args.samples)
    spec.controllers = ["nf"]
    print(f"campaign {spec.name}: {args.samples} NF samples, {spec.duration_s:g} s each")
    print(f"{'engine':<28}{'wall [s]':>10}{'samples/min':>14}{'vs 1 worker':>13}{'success':>10}")
    first, reference = None, None
    for name in args.engines:
        wall, data, ok, n = _engine_run(name, spec, args.workers)
        label = {"local1": "1 worker (in process)", "local2": f"{args.workers} local workers",
                 "dask": f"Dask LocalCluster, {args.workers} procs"}[name]
        first = first or (wall if name == "local1" else None)
        ratio = f"{first / wall:.2f}x" if first else "–"
        same = "" if reference is None or data == reference else "  (results.csv DIFFERS)"
        reference = reference or data
        print(f"{label:<28}{wall:>10.1f}{60 * args.samples / wall:>14.1f}{ratio:>13}{f'{ok}/{n}':>10}{same}")


if __name__ == "__main__":
    main()
