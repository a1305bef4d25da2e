"""Command line: ``nfvs-drake run|compare|diagrams|scenarios|list``.

Every override of ``run`` is a scenario overlay (``nfvs_drake.scenarios.io``): the named
flags first, then each ``--set-file``, then each ``--set``, in the order given; the result
is validated once before anything is built.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

from .kinds import CameraKind, ControllerKind, KindError, RobotKind, parse_kind, spellings
from .report.comparison import DEFAULT_SCENARIOS, compare
from .report.diagram_export import export_diagrams
from .report.figures import save_figures
from .report.video import write_camera_video
from .robot.iiwa_model import RobotModelError
from .runs import RunStatus, run
from .scenarios import (ScenarioError, apply_overlay, apply_overlay_file, builtin_scenarios, dump_scenario,
                        get_scenario, overlay_from_assignment)


def _flag_overlays(args) -> list[tuple[str, str]]:
    """(source, YAML) overlays for the named flags of ``run``."""
    out = []
    if args.duration is not None:
        out.append(("--duration", f"{{duration_s: {args.duration!r}}}"))
    if args.robot is not None:
        out.append(("--robot", f"{{robot: {{kind: {args.robot}}}}}"))
    if args.robot_model is not None:
        out.append(("--robot-model", f"{{robot: {{model_url: {json.dumps(args.robot_model)}}}}}"))
    for spec in args.robot_package or []:
        name, sep, folder = spec.partition("=")
        if not sep or not name:
            raise ScenarioError(f"--robot-package expects NAME=DIR, got '{spec}'")
        out.append(("--robot-package", f"{{robot: {{packages: {{{json.dumps(name)}: {json.dumps(folder)}}}}}}}"))
    if args.camera is not None:
        out.append(("--camera", f"{{camera: {{kind: {args.camera}}}}}"))
    if args.controller is not None:
        out.append(("--controller", f"{{controller: {json.dumps(args.controller)}}}"))
    return out


def scenario_for_run(args):
    """The scenario of ``nfvs-drake run`` with every override applied (ScenarioError if bad)."""
    scenario = get_scenario(args.scenario)
    if (args.robot == RobotKind.IIWA and scenario.robot.kind != RobotKind.IIWA
            and f"iiwa_{scenario.name}" in builtin_scenarios()):
        print(f"note: --robot iiwa on built-in '{scenario.name}': running 'iiwa_{scenario.name}' (board on the "
              "table, time scaling on)", file=sys.stderr)
        scenario = get_scenario(f"iiwa_{scenario.name}")
    for source, text in _flag_overlays(args):
        scenario = apply_overlay(scenario, text, source)
    for path in args.set_file or []:
        scenario = apply_overlay_file(scenario, path)
    for assignment in args.set or []:
        scenario = apply_overlay(scenario, overlay_from_assignment(assignment), f"--set '{assignment}'")
    return scenario


def _cmd_run(args) -> int:
    try:
        scenario = scenario_for_run(args)
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.video and scenario.camera.kind != CameraKind.RENDERED:
        print("error: --video shows the rendered camera's view; use it with --camera rendered", file=sys.stderr)
        return 2
    if args.html and scenario.robot.kind != RobotKind.IIWA:
        print("error: --html records the arm with Meshcat; use it with robot kind 'iiwa'", file=sys.stderr)
        return 2
    suffix = ("_rendered" if scenario.camera.kind == CameraKind.RENDERED else "") + \
        (f"_{scenario.controller}" if scenario.controller != ControllerKind.NF else "")
    out = Path(args.out or f"out/{scenario.name}{suffix}")
    out.mkdir(parents=True, exist_ok=True)
    meshcat = Meshcat(MeshcatParams(host="localhost")) if args.html else None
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
    if args.video and result.detector_log is not None:
        frames = result.detector_log.recorded_frames
        fps = scenario.camera.frame_rate_hz / max(1, int(round(scenario.camera.frame_rate_hz / args.video_fps)))
        print(f"  wrote camera video {write_camera_video(args.video, frames, result.logs, fps)} ({len(frames)} frames)")
    (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
    np.savez_compressed(out / "log.npz", **result.logs)
    limits = getattr(result.loop.station, "limits", None) if result.loop is not None else None
    files = save_figures(scenario, result.logs, out, limits) if len(result.logs.get("t", [])) > 1 else []
    m = result.metrics
    print(f"{scenario.name}: {result.status}  final feature error {m['final_feature_error_px']:.3g} px  "
          f"time to converge {m['time_to_converge_s']} s  wall {m['wall_time_s']:.1f} s "
          f"(real-time factor {m['realtime_factor']:.2f})")
    if result.message:
        print(f"  {result.message}")
    print(f"  wrote {out / 'metrics.json'}, {out / 'log.npz'} and {len(files)} figures to {out}/")
    return 0 if result.status == RunStatus.CONVERGED else 1


def _cmd_diagrams(args) -> int:
    for path in export_diagrams(args.out):
        print(path)
    return 0


def _cmd_scenarios(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, s in builtin_scenarios().items():
        path = out / f"{name}.yaml"
        path.write_text(dump_scenario(s, header=f"Built-in scenario '{name}' of nfvs-drake (generated by "
                                                f"`nfvs-drake scenarios`).\n\n{s.description}\n\n"
                                                "Only the fields that differ from the schema's defaults are listed "
                                                "(nfvs_drake/scenarios/schema.py documents every field). "
                                                "Frames: see nfvs_drake/scenarios/schema.py. Units: m, deg, px, s."))
        print(path)
    return 0


def _cmd_compare(args) -> int:
    try:
        rows = compare(args.scenarios, args.controllers, args.out, progress=not args.quiet)
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print((Path(args.out) / "compare.md").read_text())
    print(f"wrote {args.out}/compare.md, compare.csv and {len(set(r['scenario'] for r in rows))} trajectory figures")
    return 0


def _cmd_list(args) -> int:
    for name, s in builtin_scenarios().items():
        print(f"{name:10s} {s.description}")
    return 0


def _controller_choice(text: str) -> str:
    """argparse type for controller names: a ControllerKind spelling; a deprecated one (see
    ``kinds.parse_kind``) is mapped, with a note on stderr."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FutureWarning)
        try:
            kind = parse_kind(ControllerKind, text, "--controller")
        except KindError as err:
            raise argparse.ArgumentTypeError(str(err)) from None
    for w in caught:
        print(f"note: {w.message}", file=sys.stderr)
    return kind.value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nfvs-drake`` (each sub-command sets ``func``)."""
    parser = argparse.ArgumentParser(prog="nfvs-drake", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="simulate a scenario and write metrics, log and figures")
    p.add_argument("scenario", help="built-in name (task1..4, iiwa_task1..4, ...; see `list`) or a scenario YAML")
    p.add_argument("--out", help="output folder (default out/SCENARIO[_rendered][_CONTROLLER])")
    p.add_argument("--duration", type=float, help="simulated time in s (overlay duration_s)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--robot", choices=spellings(RobotKind), help="what carries the camera (overlay robot.kind)")
    p.add_argument("--robot-model", metavar="URL", help="robot model URL (package:// or file://), e.g. "
                   "package://drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf")
    p.add_argument("--robot-package", metavar="NAME=DIR", action="append",
                   help="folder of a package the robot model uses (repeatable), e.g. drake_models=/path/drake_models")
    p.add_argument("--camera", choices=spellings(CameraKind), help="analytic features or RgbdSensor + marker detector")
    p.add_argument("--video", metavar="FILE.gif", help="write the rendered camera's view with detected and desired features")
    p.add_argument("--video-fps", type=float, default=10.0, help="frames per second of --video (default 10)")
    p.add_argument("--controller", type=_controller_choice, choices=spellings(ControllerKind),
                   help="servo law (overlay controller); 2.5d was called hbvs before 0.2")
    p.add_argument("--html", metavar="FILE", help="record the run with Meshcat and write a self-contained HTML replay")
    p.add_argument("--set-file", metavar="FILE.yaml", action="append",
                   help="YAML overlay applied on top of the scenario (repeatable)")
    p.add_argument("--set", metavar="'FIELD: VALUE'", action="append",
                   help="one field as YAML, e.g. --set 'gains.k1: 2e5' (repeatable, applied last)")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("diagrams", help="export block diagrams (.dot, .svg when graphviz is installed)")
    p.add_argument("--out", default="diagrams")
    p.set_defaults(func=_cmd_diagrams)
    p = sub.add_parser("scenarios", help="write the built-in scenarios as YAML")
    p.add_argument("--out", default="examples/scenarios")
    p.set_defaults(func=_cmd_scenarios)
    p = sub.add_parser("compare", help="run controllers on scenarios and tabulate comparison metrics")
    p.add_argument("--scenarios", nargs="+", default=list(DEFAULT_SCENARIOS), help="built-in names or YAML paths")
    p.add_argument("--controllers", nargs="+", type=_controller_choice, default=spellings(ControllerKind),
                   choices=spellings(ControllerKind))
    p.add_argument("--out", default="out/compare")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_cmd_compare)
    p = sub.add_parser("list", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_list)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
