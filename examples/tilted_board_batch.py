"""Tilted boards with the default prior n* = (0, 0, 1): does the closed loop keep one
decomposition branch, V2 non-increasing, and follow the true-prior run when its first
branch choice was right? (issue: one plane normal and a continuous branch).

For each board tilt, random feasible initial poses are drawn (every point ≥ 10 px inside
the image at t = 0); each is run twice on the free-flying camera with the task-4 gains:
with the default prior and with the true normal as the prior. Printed per tilt: runs,
how often the first branch was wrong, statuses, the largest V2 increase (relative to V2(0),
switches included), Θ jumps and logged branch switches, and the image-path deviation from
the true-prior run for the runs whose first branch was right.

    python examples/tilted_board_batch.py [--tilts 10 20 35 50] [--samples 13] [--seed 1]
"""

from __future__ import annotations

import argparse
import copy
import sys
from collections import Counter

import numpy as np
from pydrake.math import RollPitchYaw

from nfvs_drake.core.tracking_law import lyapunov_v2
from nfvs_drake.runs import run
from nfvs_drake.runs.metrics import image_path_deviation_px
from nfvs_drake.scenarios import get_scenario, transform_from_xyz_rpy, validate
from nfvs_drake.scenarios.schema import ScenarioError


def tilted_case(tilt_deg: float, rng) -> object | None:
    """Task 4 with the board tilted by ``tilt_deg`` about a random in-plane axis and a
    random initial pose (rotation ≤ 25°, translation ≤ 6 cm); None if infeasible."""
    s = copy.deepcopy(get_scenario("task4"))
    axis = rng.uniform(0, 2 * np.pi)
    rpy = np.degrees([tilt_deg * np.cos(axis) * np.pi / 180, tilt_deg * np.sin(axis) * np.pi / 180, 0.0])
    s.target.pose = transform_from_xyz_rpy([0, 0, 0], rpy)
    rot = rng.normal(size=3)
    rot *= np.radians(rng.uniform(5, 25)) / np.linalg.norm(rot)
    xyz = rng.uniform(-0.06, 0.06, size=3)
    s.initial_camera_in_goal = transform_from_xyz_rpy(xyz, np.degrees(RollPitchYaw(rot).vector()))
    s.name = f"tilt{tilt_deg:g}"
    s.duration_s = 10.0
    try:
        validate(s)
    except ScenarioError:
        return None
    if s.image_bounds.border_margin(s.initial_features()) < 10 or s.image_bounds.border_margin(s.goal_features()) < 10:
        return None
    return s


def theta_jumps(logs) -> int:
    """Steps in which the measured Θ moves far more than the camera's rotation allows."""
    th, w, t = logs["upsilon"][:, 3:], logs["applied_camera_twist"][:, 3:], logs["t"]
    dth = np.linalg.norm(np.diff(th, axis=0), axis=1)
    bound = 5.0 * np.diff(t) * np.maximum(np.linalg.norm(w[1:], axis=1), np.linalg.norm(w[:-1], axis=1)) + 0.02
    return int(np.sum(dth > bound))


def v2_increase(result, between_switches: bool = False) -> float:
    """Largest increase of V2 (eq. 47) between consecutive samples, relative to V2(0): along
    the whole run, or leaving out the integrator step in which a branch switch happened."""
    s, logs = result.scenario, result.logs
    V2 = lyapunov_v2(logs["e_omega"], logs["e_v"], s.z1_star_true_m(), logs["z1_hat"][:, 0], s.gains.k2)
    inc = np.diff(V2)
    if between_switches:
        for sw in result.metrics["branch_switches"]:
            k = int(np.searchsorted(logs["t"], sw["time_s"]))  # the step ending at the switch
            inc[max(k - 1, 0):k] = 0.0
    return float(max(inc.max(initial=0.0), 0.0) / V2[0])


def one_case(s) -> dict:
    a = run(s, progress=False)
    truth = copy.deepcopy(s)
    truth.n_star_prior = s.n_star_true().tolist()
    b = run(truth, progress=False)
    m = a.metrics
    return {"status": a.status.value, "wrong_first_branch": m["branch_normal_initial_error_deg"] > 1.0,
            "v2_increase": v2_increase(a), "v2_increase_between_switches": v2_increase(a, True), "theta_jumps": theta_jumps(a.logs),
            "switches": len(m["branch_switches"]), "path_dev_px": image_path_deviation_px(a.logs, b.logs),
            "status_true_prior": b.status.value, "n_err_deg": m["branch_normal_final_error_deg"]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tilts", nargs="+", type=float, default=[10, 20, 35, 50])
    parser.add_argument("--samples", type=int, default=13, help="feasible initial poses per tilt")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print(f"{'tilt':>5s} {'runs':>4s} {'wrong 1st':>9s} {'max V2 incr (right/wrong)':>26s} {'between sw.':>11s} "
          f"{'Θ jumps':>7s} {'switches':>8s} {'path dev right [px]':>19s}  statuses")
    for tilt in args.tilts:
        rows = []
        while len(rows) < args.samples:
            s = tilted_case(tilt, rng)
            if s is not None:
                rows.append(one_case(s))
                print(f"  [{tilt:g}°] {len(rows)}/{args.samples} {rows[-1]}", file=sys.stderr, flush=True)
        right = [r for r in rows if not r["wrong_first_branch"]]
        wrong = [r for r in rows if r["wrong_first_branch"]]
        v2r = max((r["v2_increase"] for r in right), default=0.0)
        v2w = max((r["v2_increase"] for r in wrong), default=0.0)
        v2b = max((r["v2_increase_between_switches"] for r in rows), default=0.0)
        dev = max((r["path_dev_px"] for r in right), default=0.0)
        print(f"{tilt:5g} {len(rows):4d} {len(wrong):9d} {v2r:12.2e} / {v2w:11.2e} {v2b:11.2e} "
              f"{sum(r['theta_jumps'] for r in rows):7d} "
              f"{sum(r['switches'] for r in rows):8d} {dev:19.3f}  {dict(Counter(r['status'] for r in rows))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
