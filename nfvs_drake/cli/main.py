"""``nfvs-drake`` entry point: dispatch, and the translation of every error into one or two
lines and an exit code (``exit_codes.py``); a traceback only with ``--debug``."""

from __future__ import annotations

import sys
import warnings

from ..core.kernels import warm_up
from ..robot.iiwa_model import RobotModelError
from ..scenarios import ScenarioError
from . import exit_codes
from .errors import UserError
from .hardware_commands import hardware_sim_command, replay_command, run_hardware_command
from .montecarlo_command import montecarlo_command
from .other_commands import compare_command, diagrams_command, list_command, scenarios_command, target_command
from .parser import build_parser
from .run_command import run_command

# The commands that simulate: their kernels are compiled (first run on a machine, with a note)
# or loaded before anything else, so the first run's timings and progress are the run's.
SIMULATING = {"run", "montecarlo", "compare", "replay"}


def _run(args) -> int:
    return run_hardware_command(args) if args.hardware else run_command(args)


COMMANDS = {"run": _run, "hardware-sim": hardware_sim_command, "replay": replay_command, "montecarlo": montecarlo_command,
            "compare": compare_command, "diagrams": diagrams_command,
            "scenarios": scenarios_command, "target": target_command, "list": list_command}


def _note(message, category, filename, lineno, file=None, line=None):
    print(f"note: {message}", file=sys.stderr)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    args = build_parser().parse_args(argv)  # bad flags: argparse prints usage + one line, exit 2
    with warnings.catch_warnings():
        if not debug:
            warnings.showwarning = _note  # deprecations as one line, not a file:line report
        try:
            if args.command_name in SIMULATING and not getattr(args, "dry_run", False):
                warm_up()
            return COMMANDS[args.command_name](args)
        except (ScenarioError, RobotModelError, UserError) as err:
            if debug:
                raise
            print(f"error: {err}", file=sys.stderr)
            return exit_codes.BAD_INPUT
        except KeyboardInterrupt:
            if debug:
                raise
            print("interrupted before the simulation started; nothing was written", file=sys.stderr)
            return exit_codes.INTERRUPTED
        except OSError as err:
            if debug:
                raise
            where = f" '{err.filename}'" if err.filename else ""
            print(f"error: cannot write{where}: {err.strerror or err}", file=sys.stderr)
            return exit_codes.BAD_INPUT
        except Exception as err:  # a bug: say so in one line, keep the traceback for --debug
            if debug:
                raise
            print(f"error: internal error {type(err).__name__}: {err} — please report it with the output of "
                  "the same command with --debug", file=sys.stderr)
            return exit_codes.BAD_INPUT


__all__ = ["main"]
