"""Benchmark of the closed loops: wall time, real-time factor, integrator steps and
derivative evaluations for built-in tasks (not a test; prints figures only).

    python examples/benchmark_core.py [--repeat 1] [--tasks task1 iiwa_task1 ...]
    python examples/benchmark_core.py --tasks iiwa_task1 iiwa_task2 iiwa_task3 iiwa_task4 \
        --control-period 0.02 --accuracy 1e-3     # the arm at 50 Hz, looser error control
"""

import argparse
import time

from nfvs_drake.runs import run
from nfvs_drake.scenarios import builtin_scenarios


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--tasks", nargs="*", default=["task1", "task2", "task3", "task4"])
    parser.add_argument("--control-period", type=float, help="override robot.control_period_s (s)")
    parser.add_argument("--accuracy", type=float, help="override the integrator accuracy")
    args = parser.parse_args()
    print(f"{'task':10s} {'sim [s]':>8s} {'wall [s]':>9s} {'RTF':>6s} {'steps':>7s} {'f evals':>8s} "
          f"{'us/eval':>8s} status")
    for name in args.tasks:
        best = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            s = builtin_scenarios()[name]
            if args.control_period:
                s.robot.control_period_s = args.control_period
            if args.accuracy:
                s.simulator.accuracy = args.accuracy
            r = run(s, progress=False)
            wall = time.perf_counter() - t0
            if best is None or wall < best[0]:
                best = (wall, r)
        wall, r = best
        m = r.metrics
        extra = (f"  err {m['final_feature_error_px']:.3g} px  peak joint speed {m['peak_joint_speed_fraction']:.2f}"
                 if "peak_joint_speed_fraction" in m else "")
        print(f"{name:10s} {m['sim_time_s']:8.2f} {m['wall_time_s']:9.2f} {m['realtime_factor']:6.2f} "
              f"{m['integrator_steps']:7d} {m['derivative_evaluations']:8d} "
              f"{1e6 * m['wall_time_s'] / m['derivative_evaluations']:8.0f} {m['status']}{extra}")


if __name__ == "__main__":
    main()
