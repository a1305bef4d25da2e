"""Benchmark of the closed loops (a script that prints figures, never a test).

Per task: simulated and wall time, real-time factor, integrator steps, derivative
evaluations, µs per evaluation (min of ``--repeat`` runs; the kernels are warmed first),
and where the time goes — cProfile's own time grouped into the fused loop's glue (the
free-flying NF runs, see ``builders/fused_loop.py``), planner, controller, camera,
arm, logging/monitor, other Python, and Drake (C++: the integrator, the framework, the
plant; what ``AdvanceTo`` spends outside Python).

    python examples/benchmark_core.py                       # the free-flying built-ins
    python examples/benchmark_core.py --tasks iiwa_task1 iiwa_task2 iiwa_task3 iiwa_task4
    python examples/benchmark_core.py --tasks task3 --profile task3.pstats
    python examples/benchmark_core.py --tasks                 # only the law's µs per call

It also prints the cost of one NF control-law evaluation, features → twist, uncached (the
image differs at every call): the numpy reference ``tracking_law`` (homography from pixels,
decomposition, branch choice, eqs. 40–42) and the controller's ``law`` (the compiled kernel:
what a loop's derivative evaluation calls), min of 5 × 2000 calls.
"""

import argparse
import cProfile
import pstats
import time

import numpy as np

from nfvs_drake.builders import make_controller
from nfvs_drake.core.homography_estimator import HomographyEstimator
from nfvs_drake.core.kernels import warm_up
from nfvs_drake.core.tracking_law import TrackingGains, measured_pose, tracking_law
from nfvs_drake.runs import run
from nfvs_drake.scenarios import builtin_scenarios

FREE_FLYING = ["task1", "task2", "task3", "task4", "rot160", "general_large"]
# (group, substrings of a profiled function's file) — first match wins.
GROUPS = [
    ("fused loop", ("free_flying_servo_loop",)),  # its own glue; the math it calls is counted below
    ("planner", ("systems/planner.py", "planner_kernel", "navigation_function", "pose_image_map", "time_scaling")),
    ("controller", ("systems/controller.py", "tracking_law", "tracking_kernel", "homography", "rotation",
                    "small_linalg", "twist_hold", "baseline", "branch_records")),
    ("camera", ("camera_kinematics", "camera_kernel", "camera_model", "marker_detect", "frame_sample_hold",
                "rendering")),
    ("arm", ("twist_to_joint_velocity", "joint_velocity", "arm_camera", "iiwa")),
    ("logging/monitor", ("runs/monitor", "context_log", "cached_value", "log_record")),
]


def _group(filename: str) -> str:
    for name, keys in GROUPS:
        if any(k in filename for k in keys):
            return name
    return "other Python" if filename.endswith(".py") or filename.startswith("<") else "Drake (C++)"


def profile_shares(stats: pstats.Stats) -> dict[str, float]:
    """Fraction of the total own time per group."""
    totals: dict[str, float] = {}
    for (filename, _, func), (_, _, tottime, _, _) in stats.stats.items():
        key = "Drake (C++)" if filename == "~" and "pydrake" in func or "AdvanceTo" in func else _group(filename)
        totals[key] = totals.get(key, 0.0) + tottime
    whole = sum(totals.values()) or 1.0
    return {k: v / whole for k, v in sorted(totals.items(), key=lambda kv: -kv[1])}


def law_microseconds(calls: int = 2000, rounds: int = 5) -> tuple[float, float]:
    """µs per uncached NF law evaluation (features → twist) of task 4's loop at its start:
    (the numpy reference tracking_law, the controller's compiled law). Each call sees another image (a
    0.1 px perturbation), so no memo answers it."""
    s = builtin_scenarios()["task4"]
    p0, A, goal = s.initial_features(), s.A_estimated(), s.goal_features()
    estimator = HomographyEstimator(goal.reshape(4, 2), A, s.n_star_prior)
    gains = TrackingGains(K_v=tuple(s.gains.K_v), K_omega=tuple(s.gains.K_omega), k2=s.gains.k2)
    y_d, _ = measured_pose(goal + 5.0, estimator)
    yd_dot = np.full(6, 1e-3)
    images = [p0 + 0.1 * np.random.default_rng(k).normal(size=8) for k in range(calls)]
    controller = make_controller(s)
    n = np.asarray(s.n_star_prior, dtype=float)
    best = [np.inf, np.inf]
    for _ in range(rounds):
        for i, law in enumerate((lambda p: tracking_law(estimator, p, y_d, yd_dot, 0.4, gains, n),
                                 lambda p: controller.law(p, y_d, yd_dot, 0.4, n))):
            estimator._recent.clear()
            controller._estimator._recent.clear()
            t0 = time.perf_counter()
            for p in images:
                law(p)
            best[i] = min(best[i], 1e6 * (time.perf_counter() - t0) / calls)
    return best[0], best[1]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3, help="runs per task; the fastest is reported")
    parser.add_argument("--tasks", nargs="*", default=FREE_FLYING)
    parser.add_argument("--control-period", type=float, help="override robot.control_period_s (s)")
    parser.add_argument("--accuracy", type=float, help="override the integrator accuracy")
    parser.add_argument("--profile", metavar="FILE.pstats", help="write the profile of the last task's run")
    args = parser.parse_args()
    print(f"kernels ready in {warm_up():.2f} s")
    public, compiled = law_microseconds()
    print(f"one NF law evaluation, uncached: numpy reference tracking_law {public:.1f} us, the controller's compiled law "
          f"{compiled:.1f} us (min of 5 x 2000 calls)")
    print(f"{'task':14s} {'sim [s]':>8s} {'wall [s]':>9s} {'RTF':>6s} {'steps':>7s} {'f evals':>8s} "
          f"{'us/eval':>8s}  status      profile shares (own time)")
    for name in args.tasks:
        best = None
        for _ in range(args.repeat):
            s = builtin_scenarios()[name]
            if args.control_period:
                s.robot.control_period_s = args.control_period
            if args.accuracy:
                s.simulator.accuracy = args.accuracy
            t0 = time.perf_counter()
            r = run(s, progress=False)
            wall = time.perf_counter() - t0
            if best is None or wall < best[0]:
                best = (wall, r)
        wall, r = best
        m = r.metrics
        prof = cProfile.Profile()
        prof.enable()
        run(builtin_scenarios()[name], progress=False)
        prof.disable()
        stats = pstats.Stats(prof)
        shares = "  ".join(f"{k} {100 * v:.0f}%" for k, v in profile_shares(stats).items() if v >= 0.01)
        print(f"{name:14s} {m['sim_time_s']:8.2f} {wall:9.2f} {m['sim_time_s'] / wall:6.2f} "
              f"{m['integrator_steps']:7d} {m['derivative_evaluations']:8d} "
              f"{1e6 * wall / m['derivative_evaluations']:8.0f}  {m['status']:10s}  {shares}", flush=True)
        if args.profile and name == args.tasks[-1]:
            stats.dump_stats(args.profile)
            print(f"wrote {args.profile} (python -m pstats {args.profile})")


if __name__ == "__main__":
    main()
