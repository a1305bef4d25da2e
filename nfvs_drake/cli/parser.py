"""The argument parser of ``nfvs-drake``: sub-commands, flags, their help and defaults."""

from __future__ import annotations

import argparse
import math

from ..kinds import CameraKind, ControllerKind, KindError, RobotKind, parse_kind, spellings
from ..report.comparison import DEFAULT_SCENARIOS
from ..scenarios import builtin_scenarios
from . import exit_codes
from .hardware_parser import HARDWARE_EPILOG, add_hardware_run_flags, add_hardware_sim, add_replay

DESCRIPTION = """Navigation-function-based visual servo control (Chen, Dawson, Dixon, Chitrakaran,
Automatica 2007) simulated with Drake. `nfvs-drake COMMAND --help` shows the options of a
command; e.g. `nfvs-drake run task4`, `nfvs-drake list`."""

RUN_EPILOG = """Every option that changes the scenario is an overlay, applied in this order: the named
flags, each --set-file, each --set; the result is validated once, before anything is built
or written. The output folder is created when the simulation starts."""


def positive_finite(flag: str):
    """argparse type: a finite number > 0, the error naming ``flag``."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{flag} must be a finite number > 0, got {text!r}")
        return value
    return parse


def int_at_least(flag: str, minimum: int):
    """argparse type: an integer >= ``minimum``, the error naming ``flag``."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag} expects an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{flag} must be >= {minimum}, got {value}")
        return value
    return parse


def controller_choice(text: str) -> str:
    """argparse type for controller names: a ControllerKind spelling (else the message of
    ``kinds.parse_kind``, with its "did you mean")."""
    try:
        return parse_kind(ControllerKind, text, "--controller").value
    except KindError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


class _Parser(argparse.ArgumentParser):
    """argparse with a two-line error (what is wrong, where the help is) instead of the
    whole usage block; still exit code 2."""

    def error(self, message):
        self.exit(exit_codes.BAD_INPUT, f"{self.prog}: error: {message}\n(see `{self.prog} --help`)\n")


def _formatter(prog):
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=30, width=100)


class _DefaultsFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    def __init__(self, prog):
        super().__init__(prog, max_help_position=30, width=100)


def _add_run(sub) -> None:
    names = ", ".join(builtin_scenarios())
    p = sub.add_parser("run", help="simulate a scenario and write metrics, log and figures", formatter_class=_formatter,
                       description="Simulate one scenario and write metrics.json, log.npz, scenario.yaml and the "
                                   "figures to the output folder.", epilog=RUN_EPILOG + "\n\n" + exit_codes.HELP + "\n\n" + HARDWARE_EPILOG)
    p.add_argument("scenario", help=f"a built-in scenario ({names}) or a scenario YAML file")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/SCENARIO[_rendered][_CONTROLLER])")
    p.add_argument("--duration", type=positive_finite("--duration"), metavar="S",
                   help="simulated time in s (overlay duration_s; default: the scenario's)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--dry-run", action="store_true",
                   help="validate the scenario with every overlay, print it as YAML, simulate nothing")
    p.add_argument("--robot", choices=spellings(RobotKind), help="what carries the camera (overlay robot.kind)")
    p.add_argument("--robot-model", metavar="PATH|URL",
                   help="robot model: an SDF/URDF file path, or a file:// or package:// URL (overlay "
                        "robot.model_url); the packages a file's meshes use are found in a package.xml folder above "
                        "it, else give them with --robot-package (nothing is downloaded), e.g. "
                        "../shared/drake_models/iiwa_description/sdf/iiwa14_no_collision.sdf")
    p.add_argument("--robot-package", metavar="NAME=DIR", action="append",
                   help="folder of a package the robot model uses (repeatable), e.g. drake_models=/path/drake_models")
    p.add_argument("--camera", choices=spellings(CameraKind),
                   help="analytic features or RgbdSensor + marker detector (overlay camera.kind)")
    p.add_argument("--camera-info", metavar="FILE.yaml",
                   help="camera calibration: a ROS camera_info or OpenCV FileStorage YAML (overlay "
                        "camera.calibration_file: image size, intrinsics, distortion)")
    p.add_argument("--controller", type=controller_choice, choices=spellings(ControllerKind),
                   help="servo law (overlay controller)")
    p.add_argument("--set-file", metavar="FILE.yaml", action="append",
                   help="YAML overlay applied on top of the scenario (repeatable)")
    p.add_argument("--set", metavar="'FIELD: VALUE'", action="append",
                   help="one field as YAML, e.g. --set 'gains.k1: 2e5' (repeatable, applied last)")
    p.add_argument("--html", metavar="FILE.html",
                   help="also record the arm with Meshcat and write a self-contained HTML replay (robot iiwa)")
    p.add_argument("--video", metavar="FILE.gif",
                   help="also write the rendered camera's view with detected and desired features (camera rendered)")
    p.add_argument("--video-fps", type=positive_finite("--video-fps"), default=10.0, metavar="FPS",
                   help="frames per second of --video (default: 10)")
    p.add_argument("--modular", action="store_true",
                   help="simulate the modular diagram (station + servo controller) even where the fused free-flying "
                        "loop stands for it (same results, about 1.8x slower)")
    add_hardware_run_flags(p)
    p.set_defaults(command_name="run")


def _add_montecarlo(sub) -> None:
    p = sub.add_parser(
        "montecarlo", help="run a Monte Carlo campaign (success rates over sampled starts and perturbations)",
        formatter_class=_DefaultsFormatter, epilog=MONTECARLO_EPILOG + "\n\n" + exit_codes.HELP,
        description="Draw the spec's samples (initial poses, pixel noise, calibration error, ẑ1*(0) error, board "
                    "tilt), run each for every controller and write results.csv, timings.csv, summary.md/.csv, "
                    "the figures and samples/NNNN.yaml (each re-runnable with 'nfvs-drake run'). Rerunning the same "
                    "command on the same folder runs only what is missing.")
    p.add_argument("spec", metavar="SPEC.yaml", help="campaign spec, e.g. examples/campaigns/rotation_sweep.yaml")
    p.add_argument("--out", required=True, metavar="DIR", help="campaign folder (created; resumed when it exists)")
    p.add_argument("--workers", type=int_at_least("--workers", 1), default=1, metavar="N",
                   help="local worker processes (1 = run in this process)")
    p.add_argument("--dask-scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster instead, e.g. tcp://10.0.0.5:8786 (needs the 'cluster' "
                        "extra)")
    p.add_argument("--samples", type=int_at_least("--samples", 1), default=None, metavar="N",
                   help="override the spec's samples")
    p.add_argument("--seed", type=int_at_least("--seed", 0), default=None, metavar="S", help="override the spec's seed")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(command_name="montecarlo")


MONTECARLO_EPILOG = """A campaign interrupted (Ctrl-C, SIGTERM) keeps every finished run in results.csv; run the same
command again to finish it. The same spec and seed give a byte-identical results.csv with any
--workers or engine."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``nfvs-drake`` (``args.command_name`` says which command)."""
    parser = _Parser(prog="nfvs-drake", description=DESCRIPTION, epilog=exit_codes.HELP,
                                     formatter_class=_formatter)
    parser.add_argument("--debug", action="store_true", help="show Python tracebacks of errors (for bug reports)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")
    _add_run(sub)
    p = sub.add_parser("compare", help="run controllers on scenarios and tabulate comparison metrics",
                       formatter_class=_DefaultsFormatter, epilog=exit_codes.HELP,
                       description="Run every controller on every scenario; write compare.md, compare.csv and one "
                                   "image-trajectory figure per scenario.")
    p.add_argument("--scenarios", nargs="+", default=list(DEFAULT_SCENARIOS), metavar="SCENARIO",
                   help="built-in names or scenario YAML files")
    p.add_argument("--controllers", nargs="+", type=controller_choice, default=spellings(ControllerKind),
                   choices=spellings(ControllerKind), metavar="CONTROLLER",
                   help=f"servo laws, of {', '.join(spellings(ControllerKind))}")
    p.add_argument("--out", default="out/compare", metavar="DIR", help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(command_name="compare")
    _add_montecarlo(sub)
    add_hardware_sim(sub, _formatter, positive_finite)
    add_replay(sub, _formatter)
    p = sub.add_parser("diagrams", help="export block diagrams (.dot, .svg when graphviz is installed)",
                       formatter_class=_DefaultsFormatter, description="Export the block diagrams of the free-flying, "
                       "iiwa, rendered-iiwa, rendered AprilTag and filtered loops as Graphviz .dot (and .svg when "
                       "`dot` is installed).")
    p.add_argument("--out", default="diagrams", metavar="DIR", help="output folder")
    p.set_defaults(command_name="diagrams")
    p = sub.add_parser("scenarios", help="write the built-in scenarios as YAML", formatter_class=_DefaultsFormatter,
                       description="Write every built-in scenario as a YAML file (only the fields that differ from "
                                   "the schema's defaults), a starting point for your own.")
    p.add_argument("--out", default="examples/scenarios", metavar="DIR", help="output folder")
    p.set_defaults(command_name="scenarios")
    p = sub.add_parser("target", help="write a scenario's target as a printable PDF at true scale",
                       formatter_class=_DefaultsFormatter,
                       description="Write the scenario's target (AprilTag board or marker discs) at 1:1 scale with a "
                                   "scale bar, the tag family, ids and sizes: print it at 100 % and check the bar.")
    p.add_argument("scenario", help="a built-in scenario or a scenario YAML file")
    p.add_argument("--out", default="target.pdf", metavar="FILE.pdf", help="output file (.pdf, .svg or .png)")
    p.set_defaults(command_name="target")
    p = sub.add_parser("list", help="list the built-in scenarios", description="List the built-in scenarios.")
    p.set_defaults(command_name="list")
    return parser


__all__ = ["build_parser", "controller_choice", "int_at_least", "positive_finite"]
