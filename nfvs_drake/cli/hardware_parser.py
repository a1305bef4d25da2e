"""The flags of ``run --hardware`` and the ``hardware-sim`` command."""

from __future__ import annotations

import argparse

from ..scenarios import builtin_scenarios
from ..scenarios.hardware_checks import lcm_url_problem
from . import exit_codes

DEFAULT_LCM = "udpm://239.241.129.92:20185?ttl=0"
SIM_CAMERAS = ("synthetic", "rendered")  # hardware-sim --camera (the first is the default)

HARDWARE_EPILOG = """hardware runs (--hardware):
  The servo controller as an LCM client of drake-iiwa-driver (IIWA_STATUS / IIWA_COMMAND, position
  mode, 200 Hz) and of a camera driver (lcmt_image_array on hardware.image_channel). Without --arm
  it listens and computes but publishes nothing (except on memq://). Rehearse first against
  `nfvs-drake hardware-sim SCENARIO` in another terminal (exit codes 3 and 4 above)."""


def lcm_url(flag: str):
    """argparse type: an LCM URL, the error naming ``flag``."""
    def parse(text: str) -> str:
        problem = lcm_url_problem(text, flag)
        if problem:
            raise argparse.ArgumentTypeError(problem)
        return text
    return parse


def add_hardware_run_flags(p) -> None:
    """``--hardware``, ``--lcm``, ``--arm``, ``--truth``, ``--record`` on the ``run`` parser."""
    g = p.add_argument_group("hardware (a real robot and camera over LCM; see docs/hardware.md)")
    g.add_argument("--hardware", action="store_true",
                   help="servo a robot over LCM (drake-iiwa-driver and a camera driver, or `nfvs-drake hardware-sim`) "
                        "at real time instead of simulating it")
    g.add_argument("--lcm", type=lcm_url("--lcm"), metavar="URL",
                   help=f"LCM bus (default: hardware.lcm_url, {DEFAULT_LCM}; memq:// only within one process)")
    g.add_argument("--arm", action="store_true",
                   help="publish the commands (needed on any bus but memq://); without it the controller only listens "
                        "and computes")
    g.add_argument("--truth", metavar="DIR",
                   help="the --out folder of a hardware-sim rehearsal: join its ground truth (true features) with the "
                        "results")
    g.add_argument("--record", metavar="FILE.lcmlog",
                   help="write every message the controller received and sent, with its times, to this standard LCM "
                        "log (lcm-logplayer plays it); `nfvs-drake replay FILE.lcmlog` re-runs the controller on it")


def add_hardware_sim(sub, formatter, positive_finite) -> None:
    """The ``hardware-sim`` sub-command."""
    names = ", ".join(n for n in builtin_scenarios() if n.startswith("iiwa"))
    p = sub.add_parser("hardware-sim", help="a simulated iiwa and camera that speak only LCM, at real time",
                       formatter_class=formatter, epilog=exit_codes.HELP,
                       description="Simulate the iiwa (Drake's IiwaDriver in position mode: IIWA_STATUS at 200 Hz, "
                                   "IIWA_COMMAND) and the camera (lcmt_image_array frames on hardware.image_channel, "
                                   "whatever camera.kind says: drawn or rendered, see --camera) at real time, speaking only "
                                   "LCM, to rehearse `nfvs-drake run SCENARIO --hardware`. Runs until Ctrl-C/SIGTERM "
                                   "(exit 130) or --duration (exit 0); writes its ground truth to --out every 2 s (the rows "
                                   "since the last write, truth_parts/) and as truth.npz at the end, with truth.json "
                                   "saying how it ended.")
    p.add_argument("scenario", help=f"an iiwa scenario ({names}) or a scenario YAML file")
    p.add_argument("--lcm", type=lcm_url("--lcm"), metavar="URL", help=f"LCM bus (default: hardware.lcm_url, "
                                                                      f"{DEFAULT_LCM})")
    p.add_argument("--out", metavar="DIR", default=None, help="ground-truth folder (default: out/hardware_sim_SCENARIO)")
    p.add_argument("--duration", type=positive_finite("--duration"), metavar="S",
                   help="stop after S s of simulated time (default: run until stopped)")
    p.add_argument("--stop-images-at", type=positive_finite("--stop-images-at"), metavar="S",
                   help="rehearse a camera fault: publish no image from S s (simulated time) after the controller's "
                        "first command on")
    p.add_argument("--camera", dest="sim_camera", choices=SIM_CAMERAS, default=SIM_CAMERAS[0],
                   help="how the camera makes its frames: 'synthetic' draws the target from the true pose with OpenCV "
                        "(cheap: the robot, its camera and the controller fit a 2-core laptop at full rate); "
                        "'rendered' renders the scene with Drake's RgbdSensor (most of a core at 30 frames/s: the arm "
                        "may occlude, textures are filtered; needs 3+ free cores; figures on the benchmarks page)")
    p.add_argument("--camera-info", metavar="FILE.yaml", help="camera calibration file (overlay camera.calibration_file)")
    p.add_argument("--set-file", metavar="FILE.yaml", action="append", help="YAML overlay (repeatable)")
    p.add_argument("--set", metavar="'FIELD: VALUE'", action="append", help="one field as YAML (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(command_name="hardware-sim", robot=None, robot_model=None, robot_package=None, camera=None,
                   controller=None)


def add_replay(sub, formatter) -> None:
    """The ``replay`` sub-command."""
    p = sub.add_parser("replay", help="re-run the hardware controller offline on a recorded LCM log",
                       formatter_class=formatter,
                       description="Re-run the controller of a `run --hardware --record FILE.lcmlog` offline on the "
                                   "recorded messages and their times, write the usual results, and compare the "
                                   "commands it sends with the recorded ones byte for byte (replay.json). Exit 0 when "
                                   "every command is reproduced, 1 when not (it says where and by how much), 2 for a "
                                   "file that is not such a record.")
    p.add_argument("log", metavar="FILE.lcmlog", help="the log that `run --hardware --record` wrote")
    p.add_argument("--out", metavar="DIR", default=None, help="output folder (default: out/replay_SCENARIO)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(command_name="replay")


__all__ = ["DEFAULT_LCM", "SIM_CAMERAS", "HARDWARE_EPILOG", "add_hardware_run_flags", "add_hardware_sim", "add_replay",
           "lcm_url"]
