"""Prove a refactor changed nothing: record reference runs, then compare two recordings.

    python examples/check_no_behaviour_change.py record DIR      # with the code to check
    python examples/check_no_behaviour_change.py diff REF NEW    # exit 0 iff identical

``record`` drives only the command line (``nfvs-drake run`` / ``nfvs-drake compare``), whose
interface is stable across refactors, so the same script records the code before and after
a change (``git stash`` / ``git checkout`` the old commit, ``pip install -e .``, record).
It runs task1..4, iiwa_task4, iiwa_task4 with the rendered camera, each controller on
rot160, and ``compare`` on rot160. ``diff`` requires every array of every ``log.npz`` to be
bit-identical (same names, shapes, dtypes and bytes; ``RENAMED`` maps old names to new
ones) and every metric equal, except the wall-clock ones, and the comparison tables equal.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

RUNS = {
    "task1": ["task1"], "task2": ["task2"], "task3": ["task3"], "task4": ["task4"],
    "iiwa_task4": ["iiwa_task4"], "iiwa_task4_rendered": ["iiwa_task4", "--camera", "rendered"],
    "rot160_nf": ["rot160", "--controller", "nf"], "rot160_ibvs": ["rot160", "--controller", "ibvs"],
    "rot160_pbvs": ["rot160", "--controller", "pbvs"], "rot160_2.5d": ["rot160", "--controller", "2.5d"],
}
# Metrics that measure the machine, not the run.
WALL_CLOCK = {"wall_time_s", "realtime_factor"}
# Log arrays renamed by a refactor: old name -> new name (values must still be identical).
RENAMED: dict[str, str] = {}
# Metric keys / values renamed by a refactor (old -> new), compared after renaming.
RENAMED_VALUES = {"hbvs": "2.5d"}


def record(out: Path) -> int:
    out.mkdir(parents=True, exist_ok=True)
    exe = [sys.executable, "-m", "nfvs_drake.cli"]
    for name, args in RUNS.items():
        print(f"[record] {name}", flush=True)
        subprocess.run(exe + ["run", *args, "--out", str(out / name), "--quiet"], check=False)
    print("[record] compare rot160", flush=True)
    subprocess.run(exe + ["compare", "--scenarios", "rot160", "--out", str(out / "compare_rot160"), "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    return 0


def _normalise(value):
    if isinstance(value, str):
        return RENAMED_VALUES.get(value, value)
    if isinstance(value, dict):
        return {k: _normalise(v) for k, v in value.items() if k not in WALL_CLOCK}
    if isinstance(value, list):
        return [_normalise(v) for v in value]
    return value


def _csv_rows(path: Path):
    import csv
    with open(path, newline="") as fh:
        return [[_normalise(c) for c in row] for row in csv.reader(fh)]


def diff(ref: Path, new: Path) -> int:
    problems = []
    for name in RUNS:
        a, b = ref / name, new / name
        la, lb = np.load(a / "log.npz"), np.load(b / "log.npz")
        names_a = {RENAMED.get(k, k) for k in la.files}
        if names_a != set(lb.files):
            problems.append(f"{name}: log arrays differ: only in ref {sorted(names_a - set(lb.files))}, "
                            f"only in new {sorted(set(lb.files) - names_a)}")
        n_equal = 0
        for k in la.files:
            kb = RENAMED.get(k, k)
            if kb not in lb.files:
                continue
            x, y = la[k], lb[kb]
            if x.shape != y.shape or x.dtype != y.dtype or x.tobytes() != y.tobytes():
                dev = np.nanmax(np.abs(x - y)) if x.shape == y.shape else "shape"
                problems.append(f"{name}: array '{k}' differs (max |diff| {dev})")
            else:
                n_equal += 1
        ma = _normalise(json.loads((a / "metrics.json").read_text()))
        mb = _normalise(json.loads((b / "metrics.json").read_text()))
        for k in sorted(set(ma) | set(mb)):
            if ma.get(k, "<missing>") != mb.get(k, "<missing>"):
                problems.append(f"{name}: metric '{k}': {ma.get(k, '<missing>')!r} != {mb.get(k, '<missing>')!r}")
        print(f"{name:22s} {n_equal:3d}/{len(la.files)} arrays bit-identical, {len(la['t'])} samples")
    ca, cb = _csv_rows(ref / "compare_rot160" / "compare.csv"), _csv_rows(new / "compare_rot160" / "compare.csv")
    if ca != cb:
        problems.append("compare_rot160/compare.csv differs")
    else:
        print(f"{'compare rot160':22s} compare.csv identical ({len(ca) - 1} rows)")
    for p in problems:
        print("DIFFERENT:", p)
    print("identical" if not problems else f"{len(problems)} difference(s)")
    return 0 if not problems else 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("record")
    p.add_argument("out", type=Path)
    p = sub.add_parser("diff")
    p.add_argument("ref", type=Path)
    p.add_argument("new", type=Path)
    args = parser.parse_args(argv)
    return record(args.out) if args.command == "record" else diff(args.ref, args.new)


if __name__ == "__main__":
    sys.exit(main())
