"""Benchmark of the free-flying core loop: wall time, real-time factor, integrator steps
and derivative evaluations for each built-in task (not a test; prints figures only).

    python examples/benchmark_core.py [--repeat 1]
"""

import argparse
import time

from nfvs_drake.scenario import builtin_scenarios
from nfvs_drake.simulation import run


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--tasks", nargs="*", default=["task1", "task2", "task3", "task4"])
    args = parser.parse_args()
    print(f"{'task':6s} {'sim [s]':>8s} {'wall [s]':>9s} {'RTF':>6s} {'steps':>7s} {'f evals':>8s} "
          f"{'us/eval':>8s} status")
    for name in args.tasks:
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            r = run(builtin_scenarios()[name], progress=False)
            wall = time.perf_counter() - t0
            if best is None or wall < best[0]:
                best = (wall, r)
        wall, r = best
        m = r.metrics
        print(f"{name:6s} {m['sim_time_s']:8.2f} {m['wall_time_s']:9.2f} {m['realtime_factor']:6.2f} "
              f"{m['integrator_steps']:7d} {m['derivative_evaluations']:8d} "
              f"{1e6 * m['wall_time_s'] / m['derivative_evaluations']:8.0f} {m['status']}")


if __name__ == "__main__":
    main()
