"""Command line: ``nfvs-drake run|compare|diagrams|scenarios|list``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def _cmd_run(args) -> int:
    from .plotting import save_figures
    from .robot_model import RobotModelError
    from .scenario import ScenarioError, get_scenario
    from .simulation import run

    try:
        scenario = get_scenario(args.scenario)
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.robot is not None:
        if args.robot == "iiwa" and scenario.robot.kind != "iiwa" and f"iiwa_{scenario.name}" in _builtin_names():
            print(f"note: --robot iiwa on built-in '{scenario.name}': running 'iiwa_{scenario.name}' (board on the "
                  "table, time scaling on)", file=sys.stderr)
            scenario = get_scenario(f"iiwa_{scenario.name}")
        scenario.robot.kind = args.robot
    if args.duration is not None:
        if not args.duration > 0:
            print("error: --duration must be positive (s)", file=sys.stderr)
            return 2
        scenario.duration_s = args.duration
    if args.robot_model is not None:
        scenario.robot.model_url = args.robot_model
    for spec in args.robot_package or []:
        name, sep, folder = spec.partition("=")
        if not sep:
            print(f"error: --robot-package expects NAME=DIR, got '{spec}'", file=sys.stderr)
            return 2
        scenario.robot.packages[name] = folder
    if args.camera is not None:
        scenario.camera.kind = args.camera
    if args.controller is not None:
        scenario.controller = args.controller
    if args.video and scenario.camera.kind != "rendered":
        print("error: --video shows the rendered camera's view; use it with --camera rendered", file=sys.stderr)
        return 2
    if args.html and scenario.robot.kind != "iiwa":
        print("error: --html records the arm with Meshcat; use it with robot kind 'iiwa'", file=sys.stderr)
        return 2
    suffix = ("_rendered" if scenario.camera.kind == "rendered" else "") + \
        (f"_{scenario.controller}" if scenario.controller != "nf" else "")
    out = Path(args.out or f"out/{scenario.name}{suffix}")
    out.mkdir(parents=True, exist_ok=True)
    meshcat = None
    if args.html:
        from pydrake.geometry import Meshcat, MeshcatParams
        meshcat = Meshcat(MeshcatParams(host="localhost"))
    try:
        if meshcat is not None:
            meshcat.StartRecording(frames_per_second=30.0)
        record_every = max(1, int(round(scenario.camera.frame_rate_hz / args.video_fps))) if args.video else 0
        result = run(scenario, progress=not args.quiet, meshcat=meshcat, record_every=record_every)
    except (ScenarioError, RobotModelError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        Path(args.html).parent.mkdir(parents=True, exist_ok=True)
        Path(args.html).write_text(meshcat.StaticHtml())
        print(f"  wrote Meshcat replay {args.html}")
    if args.video and result.loop is not None and "detector" in result.loop.extras:
        from .video import write_camera_video
        frames = result.loop.extras["detector"].recorded_frames
        fps = scenario.camera.frame_rate_hz / max(1, int(round(scenario.camera.frame_rate_hz / args.video_fps)))
        print(f"  wrote camera video {write_camera_video(args.video, frames, result.logs, fps)} ({len(frames)} frames)")
    (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    np.savez_compressed(out / "log.npz", **result.logs)
    limits = result.loop.extras.get("limits") if result.loop is not None else None
    files = save_figures(scenario, result.logs, out, limits) if len(result.logs.get("t", [])) > 1 else []
    m = result.metrics
    print(f"{scenario.name}: {result.status}  final feature error {m['final_feature_error_px']:.3g} px  "
          f"time to converge {m['time_to_converge_s']} s  wall {m['wall_time_s']:.1f} s "
          f"(real-time factor {m['realtime_factor']:.2f})")
    if result.message:
        print(f"  {result.message}")
    print(f"  wrote {out / 'metrics.json'}, {out / 'log.npz'} and {len(files)} figures to {out}/")
    return 0 if result.status == "converged" else 1


def _builtin_names():
    from .scenario import builtin_scenarios
    return set(builtin_scenarios())


def _cmd_diagrams(args) -> int:
    from .diagram_export import export_diagrams

    for path in export_diagrams(args.out):
        print(path)
    return 0


def _cmd_scenarios(args) -> int:
    from .scenario import builtin_scenarios, dump_scenario

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, s in builtin_scenarios().items():
        path = out / f"{name}.yaml"
        path.write_text(dump_scenario(s, header=f"Built-in scenario '{name}' of nfvs-drake (generated by "
                                                f"`nfvs-drake scenarios`).\n\n{s.description}\n\n"
                                                "Frames: see nfvs_drake/scenario.py. Units: m, deg, px, s."))
        print(path)
    return 0


def _cmd_compare(args) -> int:
    from .comparison import compare
    from .scenario import ScenarioError

    try:
        rows = compare(args.scenarios, args.controllers, args.out, progress=not args.quiet)
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print((Path(args.out) / "compare.md").read_text())
    print(f"wrote {args.out}/compare.md, compare.csv and {len(set(r['scenario'] for r in rows))} trajectory figures")
    return 0


def _cmd_list(args) -> int:
    from .scenario import builtin_scenarios

    for name, s in builtin_scenarios().items():
        print(f"{name:10s} {s.description}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="nfvs-drake", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="simulate a scenario and write metrics, log and figures")
    p.add_argument("scenario", help="built-in name (task1..4, iiwa_task1..4) or path to a scenario YAML")
    p.add_argument("--out", help="output folder (default out/SCENARIO[_rendered][_CONTROLLER])")
    p.add_argument("--duration", type=float, help="simulated time in s (overrides the scenario)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--robot", choices=["free_flying", "iiwa"], help="what carries the camera (overrides robot.kind)")
    p.add_argument("--robot-model", metavar="URL", help="robot model URL (package:// or file://), e.g. "
                   "package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf")
    p.add_argument("--robot-package", metavar="NAME=DIR", action="append",
                   help="folder of a package the robot model uses (repeatable), e.g. drake_models=/path/drake_models")
    p.add_argument("--camera", choices=["ideal", "rendered"], help="analytic features or RgbdSensor + marker detector")
    p.add_argument("--video", metavar="FILE.gif", help="write the rendered camera's view with detected and desired features")
    p.add_argument("--video-fps", type=float, default=10.0, help="frames per second of --video (default 10)")
    p.add_argument("--controller", choices=["nf", "ibvs", "pbvs", "hbvs"], help="controller (overrides the scenario)")
    p.add_argument("--html", metavar="FILE", help="record the run with Meshcat and write a self-contained HTML replay")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("diagrams", help="export block diagrams (.dot, .svg when graphviz is installed)")
    p.add_argument("--out", default="diagrams")
    p.set_defaults(func=_cmd_diagrams)
    p = sub.add_parser("scenarios", help="write the built-in scenarios as YAML")
    p.add_argument("--out", default="examples/scenarios")
    p.set_defaults(func=_cmd_scenarios)
    from .comparison import CONTROLLERS, DEFAULT_SCENARIOS
    p = sub.add_parser("compare", help="run controllers on scenarios and tabulate comparison metrics")
    p.add_argument("--scenarios", nargs="+", default=list(DEFAULT_SCENARIOS), help="built-in names or YAML paths")
    p.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=list(CONTROLLERS))
    p.add_argument("--out", default="out/compare")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_compare)
    p = sub.add_parser("list", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_list)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
