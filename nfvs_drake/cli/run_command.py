"""``nfvs-drake run``: the scenario with its overlays, the run, and its outputs — the core
results (metrics.json, log.npz, scenario.yaml, figures) first, the optional HTML replay and
video after them, so a failing optional output never loses a result."""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

from ..builders import build_loop, build_run_loop
from ..kinds import CameraKind, ControllerKind, RobotKind
from ..report.figures import save_figures
from ..report.meshcat_view import set_default_view
from ..report.video import write_camera_video
from ..robot.iiwa_model import model_url_from
from ..runs import RunStatus, run
from ..runs.atomic_write import write_atomic
from ..scenarios import (
    ScenarioError,
    apply_overlay,
    apply_overlay_file,
    builtin_scenarios,
    dump_scenario,
    get_scenario,
    overlay_from_assignment,
)
from . import exit_codes
from .errors import UserError


def _flag_overlays(args) -> list[tuple[str, str]]:
    """(source, YAML) overlays for the named flags of ``run``."""
    out = []
    if args.duration is not None:
        out.append(("--duration", f"{{duration_s: {args.duration!r}}}"))
    if args.robot is not None:
        out.append(("--robot", f"{{robot: {{kind: {args.robot}}}}}"))
    if args.robot_model is not None:
        try:
            url = model_url_from(args.robot_model)
        except ValueError as err:
            raise ScenarioError(f"--robot-model: {err}") from None
        out.append(("--robot-model", f"{{robot: {{model_url: {json.dumps(url)}}}}}"))
    for spec in args.robot_package or []:
        name, sep, folder = spec.partition("=")
        if not sep or not name:
            raise ScenarioError(f"--robot-package expects NAME=DIR, got {spec!r}")
        out.append(("--robot-package", f"{{robot: {{packages: {{{json.dumps(name)}: {json.dumps(folder)}}}}}}}"))
    if args.camera is not None:
        out.append(("--camera", f"{{camera: {{kind: {args.camera}}}}}"))
    if args.controller is not None:
        out.append(("--controller", f"{{controller: {json.dumps(args.controller)}}}"))
    if getattr(args, "camera_info", None) is not None:
        path = str(Path(args.camera_info).resolve())
        out.append(("--camera-info", f"{{camera: {{calibration_file: {json.dumps(path)}}}}}"))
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
        scenario = apply_overlay(scenario, overlay_from_assignment(assignment), f"--set {assignment!r}")
    return scenario


def prepare_output_folder(path: Path, flag: str) -> Path | None:
    """Create ``path`` (and parents) and check it is writable. Returns the outermost folder
    created here (for :func:`remove_if_empty`), None if ``path`` existed. UserError naming
    ``flag`` when it cannot be written."""
    path = Path(path)
    first_new = None
    for folder in [path, *path.parents]:
        if folder.is_dir():
            break
        first_new = folder
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as err:
        raise UserError(f"cannot write to the output folder '{path}' ({flag}): {err.strerror or err}; "
                        "choose a writable folder") from None
    return first_new


def remove_if_empty(path: Path, created: Path | None) -> None:
    """Remove ``path`` and its parents up to ``created`` (what :func:`prepare_output_folder`
    made) while they are empty: a run that never started leaves no folder."""
    if created is None:
        return
    for folder in [path, *path.parents]:
        try:
            folder.rmdir()  # only succeeds when empty
        except OSError:
            return
        if folder == created:
            return


def _seconds(value) -> str:
    return "not reached" if value is None else f"{value:.3f} s"


def _px(value) -> str:
    return "n/a" if value is None else f"{value:.3g} px"


def dry_run(scenario) -> int:
    """--dry-run: print the scenario with every overlay applied."""
    print(dump_scenario(scenario, header=f"Scenario '{scenario.name}' with every overlay applied (--dry-run)"), end="")
    return exit_codes.CONVERGED


def run_command(args) -> int:
    hardware_only = [flag for flag, value in (("--arm", getattr(args, "arm", False)), ("--lcm", getattr(args, "lcm", None)),
                                              ("--truth", getattr(args, "truth", None)),
                                              ("--record", getattr(args, "record", None))) if value]
    if hardware_only:
        raise UserError(f"{', '.join(hardware_only)} {'is' if len(hardware_only) == 1 else 'are'} for hardware runs: "
                        "add --hardware (docs/hardware.md)")
    scenario = scenario_for_run(args)
    if args.video and scenario.camera.kind != CameraKind.RENDERED:
        raise UserError("--video shows the rendered camera's view; use it with --camera rendered")
    if args.html and scenario.robot.kind != RobotKind.IIWA:
        raise UserError("--html records the arm with Meshcat; use it with robot kind 'iiwa' (--robot iiwa)")
    if args.dry_run:
        return dry_run(scenario)
    suffix = ("_rendered" if scenario.camera.kind == CameraKind.RENDERED else "") + \
        (f"_{scenario.controller}" if scenario.controller != ControllerKind.NF else "")
    out = Path(args.out or f"out/{scenario.name}{suffix}")
    created = prepare_output_folder(out, "--out")
    try:
        meshcat = None
        if args.html:
            meshcat = Meshcat(MeshcatParams(host="localhost"))
            meshcat.StartRecording(frames_per_second=30.0)
        record_every = max(1, int(round(scenario.camera.frame_rate_hz / args.video_fps))) if args.video else 0
        result = run(scenario, progress=not args.quiet, meshcat=meshcat, record_every=record_every,
                     build=build_loop if args.modular else build_run_loop)
    except BaseException:  # nothing was simulated: leave no empty folder behind
        remove_if_empty(out, created)
        raise
    code = write_results(scenario, result, out)
    code = max(code, _write_optional(args, scenario, result, meshcat))
    if result.status == RunStatus.INTERRUPTED:
        print(f"  interrupted: the partial results are in {out}/", file=sys.stderr)
        return exit_codes.INTERRUPTED
    if code:
        return code
    return exit_codes.CONVERGED if result.status == RunStatus.CONVERGED else exit_codes.NOT_CONVERGED


def write_results(scenario, result, out: Path) -> int:
    """metrics.json, log.npz, scenario.yaml and the figures; 0, or BAD_INPUT if one failed."""
    code = 0
    m = result.metrics
    try:
        write_atomic(out / "metrics.json", lambda fh: fh.write((json.dumps(m, indent=2) + "\n").encode()))
        write_atomic(out / "log.npz", lambda fh: np.savez_compressed(fh, **result.logs))
        (out / "scenario.yaml").write_text(dump_scenario(scenario, header=f"The scenario of this run "
                                                         f"({scenario.name}); `nfvs-drake run` re-runs it."))
    except OSError as err:
        print(f"error: could not write the results to '{out}': {err}", file=sys.stderr)
        return exit_codes.BAD_INPUT
    files = []
    if len(result.logs.get("t", [])) > 1:
        limits = getattr(result.loop.station, "limits", None) if result.loop is not None else None
        try:
            files = save_figures(scenario, result.logs, out, limits)
        except Exception as err:  # a figure must not cost the metrics and log already written
            print(f"error: the figures could not be drawn: {type(err).__name__}: {err}", file=sys.stderr)
            code = exit_codes.BAD_INPUT
    rtf = m.get("realtime_factor")
    print(f"{scenario.name}: {result.status}  final feature error {_px(m.get('final_feature_error_px'))}  "
          f"time to converge {_seconds(m.get('time_to_converge_s'))}  wall {m['wall_time_s']:.1f} s"
          + (f" (real-time factor {rtf:.2f})" if rtf is not None else ""))
    if result.message:
        print(f"  {result.message}")
    bound = m.get("frame_rate_bound")
    if bound:
        print(f"  frame-rate bound active: camera frames every {1e3 * bound['period_s']:.1f} ms, so the adaptive "
              f"gain k2 is normalised (halved at an image rate of {bound['max_image_rate_px_per_s']:.0f} px/s) and "
              f"the plan moves the image at most {bound['image_step_px']:g} px a frame "
              f"(|v_cd| <= {bound['planner_v_max_mps']:.3g} m/s, |w_cd| <= {bound['planner_omega_max_radps']:.3g} rad/s) "
              "(docs/method.md, 'A sampled camera: the frame-rate bound')")
    print(f"  wrote metrics.json, log.npz, scenario.yaml and {len(files)} figures to {out}/")
    return code


def _write_optional(args, scenario, result, meshcat) -> int:
    """The --html replay and the --video; 0, or BAD_INPUT after reporting a failure."""
    code = 0
    if meshcat is not None:
        try:
            meshcat.StopRecording()
            set_default_view(meshcat, scenario)
            meshcat.PublishRecording()
            path = Path(args.html)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(meshcat.StaticHtml())
            print(f"  wrote Meshcat replay {path}")
        except OSError as err:
            print(f"error: could not write the Meshcat replay (--html '{args.html}'): {err.strerror or err}; "
                  "the results above are saved", file=sys.stderr)
            code = exit_codes.BAD_INPUT
    if args.video and result.detector_log is not None:
        frames = result.detector_log.recorded_frames
        fps = scenario.camera.frame_rate_hz / max(1, int(round(scenario.camera.frame_rate_hz / args.video_fps)))
        try:
            path = write_camera_video(args.video, frames, result.logs, fps)
            print(f"  wrote camera video {path} ({len(frames)} frames)")
        except (OSError, ValueError) as err:
            print(f"error: could not write the video (--video '{args.video}'): {getattr(err, 'strerror', None) or err}"
                  "; the results above are saved", file=sys.stderr)
            code = exit_codes.BAD_INPUT
    return code


__all__ = ["dry_run", "prepare_output_folder", "remove_if_empty", "run_command", "scenario_for_run", "write_results"]
