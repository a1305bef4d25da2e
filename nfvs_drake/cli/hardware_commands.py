"""``nfvs-drake run --hardware`` and ``nfvs-drake hardware-sim``."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from ..kinds import RobotKind
from ..runs import RunStatus
from ..runs.hardware_replay import ReplayBus, replay
from ..runs.hardware_run import publishes, run_hardware
from ..runs.hardware_sim_run import load_truth, serve_hardware_sim
from ..runs.realtime_lag import late_near
from ..runs.truth_store import load_truth_info
from ..scenarios import ScenarioError, apply_overlay, builtin_scenarios, get_scenario, load_scenario
from ..systems.lcm_inbox import LINK
from ..systems.lcm_log import LcmLogError
from . import exit_codes
from .errors import UserError
from .run_command import dry_run, prepare_output_folder, remove_if_empty, scenario_for_run, write_results

STATUS_EXIT = {RunStatus.CONVERGED: exit_codes.CONVERGED, RunStatus.INTERRUPTED: exit_codes.INTERRUPTED,
               RunStatus.HARDWARE_TIMEOUT: exit_codes.HARDWARE_TIMEOUT,
               RunStatus.FEATURES_LOST: exit_codes.HARDWARE_FEATURES_LOST}


def iiwa_scenario(scenario, command: str):
    """``scenario`` on the iiwa: the built-in iiwa variant of a free-flying built-in, else a ScenarioError."""
    if scenario.robot.kind == RobotKind.IIWA:
        return scenario
    if f"iiwa_{scenario.name}" in builtin_scenarios():
        print(f"note: {command}: running 'iiwa_{scenario.name}' (the iiwa variant of '{scenario.name}')",
              file=sys.stderr)
        return get_scenario(f"iiwa_{scenario.name}")
    raise ScenarioError(f"{command} drives a KUKA iiwa: scenario '{scenario.name}' has robot.kind "
                        f"'{scenario.robot.kind}'; use an iiwa scenario (robot.kind: iiwa)")


def _hardware_scenario(args, command: str):
    scenario = scenario_for_run(args)
    scenario = iiwa_scenario(scenario, command) if scenario.robot.kind != RobotKind.IIWA else scenario
    if args.lcm:
        scenario = apply_overlay(scenario, f"{{hardware: {{lcm_url: '{args.lcm}'}}}}", "--lcm")
    return scenario


def run_hardware_command(args) -> int:
    """``run --hardware``: the servo controller against the robot and camera on the bus."""
    if args.video or args.html or args.modular:
        raise UserError("--video, --html and --modular are for simulated runs; a hardware run writes metrics.json, "
                        "log.npz, scenario.yaml and the figures")
    scenario = _hardware_scenario(args, "run --hardware")
    url = scenario.hardware.lcm_url
    if args.dry_run:
        return dry_run(scenario)
    out = Path(args.out or f"out/{scenario.name}_hardware")
    truth = truth_reader(args.truth)
    record = record_path(args.record)
    sends = publishes(url, args.arm)
    print(f"run --hardware on {url}: " + ("commands are published (armed)" if sends else
                                          "NOT ARMED: listening and computing, no command is published (add --arm "
                                          "to move the robot)"), file=sys.stderr)
    created = prepare_output_folder(out, "--out")
    try:
        result = run_hardware(scenario, lcm_url=url, armed=args.arm, progress=not args.quiet, truth=truth,
                              record=record)
    except BaseException:
        remove_if_empty(out, created)
        raise
    robot_late = robot_lateness(args.truth, scenario, result)
    code = write_results(scenario, result, out)
    m = result.metrics
    c = m["commands"]
    print(f"  commands: {c['published']} published, {c['withheld']} withheld (not armed), {c['hold_commands']} hold; "
          f"period {_ms(c['period_ms'])}; command→status latency {_ms(m['command_status_latency_ms'])}; "
          f"image age {_ms(m['image_age_ms'])}; {m['messages_rejected']} messages rejected")
    stalls = m.get("controller_stalls") or {}
    if stalls.get("count"):
        waited = stalls.get("looked_again", 0)
        print(f"  the controller was paused {stalls['count']} time(s), at most {stalls['max_ms']:.0f} ms"
              + (f"; {waited} time(s) with no status waiting after, and the robot was given the status watchdog's "
                 "limit to answer before it judged" if waited else "; a status was waiting each time"))
    if "true_final_feature_error_px" in m:
        print(f"  ground truth (--truth): final feature error {m['true_final_feature_error_px']:.3g} px")
    if robot_late is not None:
        t, ms = robot_late
        print(f"  hardware-sim itself was {ms:.0f} ms behind its real-time schedule at robot time t = {t:.3f} s (its "
              "process did not get the CPU): the status watchdog read the statuses it owed as the robot's silence; "
              "on a busy or virtual machine see docs/hardware.md (rehearsing on few cores)")
    if record:
        print(f"  recorded {m['record']['events']} LCM events to {record} (`nfvs-drake replay {record}` re-runs it)")
    if result.status == RunStatus.INTERRUPTED:
        print(f"  interrupted: a hold command was sent and the partial results are in {out}/", file=sys.stderr)
    return code or STATUS_EXIT.get(result.status, exit_codes.NOT_CONVERGED)


def robot_lateness(truth_dir: str | None, scenario, result) -> tuple[float, float] | None:
    """With ``--truth``: hardware-sim's lateness (truth.json, runs/realtime_lag) added to the
    metrics as ``robot_simulator``, and, when the run ended ``hardware_timeout``, the simulator's
    late episode (robot time s, ms behind) right after the newest status the controller had —
    the robot simulator's own stall, not the link's — else None."""
    info = load_truth_info(truth_dir) if truth_dir else None
    if not info or "max_behind_ms" not in info:
        return None
    link = result.logs.get("link")
    late = None
    if result.status == RunStatus.HARDWARE_TIMEOUT and link is not None and len(link):
        h = scenario.hardware
        last_status = float(link[-1, LINK["status_utime_s"]])
        window = h.status_timeout_periods * h.command_period_s + 4 * h.command_period_s
        late = late_near(info, last_status, window)
        if late is None:  # the simulator writes an episode once it has caught up: it may still be stopped
            time.sleep(0.3)
            info = load_truth_info(truth_dir) or info
            late = late_near(info, last_status, window)
    result.metrics["robot_simulator"] = {k: info.get(k) for k in ("statuses_late", "max_behind_ms", "max_behind_at_s",
                                                                  "late_episodes", "scheduling")}
    if result.status == RunStatus.HARDWARE_TIMEOUT:
        result.metrics["robot_simulator"]["late_at_timeout"] = (None if late is None
                                                                else {"at_s": late[0], "behind_ms": late[1]})
    return late


def record_path(path: str | None) -> str | None:
    """``--record FILE.lcmlog``: checked before the run (its folder exists, it is not a folder)."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise UserError(f"--record '{p}' is a folder: give a file name, e.g. {p / 'run.lcmlog'}")
    if not p.parent.is_dir():
        raise UserError(f"--record '{p}': folder '{p.parent}' does not exist; create it first")
    return str(p)


def replay_command(args) -> int:
    """``replay FILE.lcmlog``: the controller re-run on a recorded run's messages."""
    path = Path(args.log)
    if not path.is_file():
        raise UserError(f"replay: '{path}' is not a file: pass the FILE.lcmlog that `run --hardware --record` wrote")
    try:
        bus = ReplayBus(path)  # the log is read once
        scenario = load_scenario(bus.header["scenario_yaml"])
    except (LcmLogError, KeyError, ValueError) as err:
        raise UserError(f"replay: {err}") from None
    out = Path(args.out or f"out/replay_{scenario.name}")
    created = prepare_output_folder(out, "--out")
    try:
        result, report = replay(bus, progress=not args.quiet)
    except BaseException:
        remove_if_empty(out, created)
        raise
    code = write_results(result.scenario, result, out)
    (out / "replay.json").write_text(json.dumps(report.as_dict(), indent=2) + "\n")
    print(f"  replay of {path} ({bus.follows} run): {report.identical_commands} of {report.recorded_commands} "
          f"recorded commands reproduced byte for byte ({report.replayed_commands} replayed); wrote {out}/replay.json")
    for reason in report.reasons:
        print(f"  not reproduced: {reason}")
    return code or (exit_codes.CONVERGED if report.reproduced else exit_codes.NOT_CONVERGED)


def truth_reader(path: str | None):
    """``--truth DIR``: a callable that reads hardware-sim's ground truth from ``DIR`` when the run
    ends (None without the flag). ``DIR`` may not exist yet — hardware-sim, started alongside,
    creates it — but a file in its place is refused at once."""
    if path is None:
        return None
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise UserError(f"--truth '{folder}' is not a folder: pass the --out folder of `nfvs-drake hardware-sim`")
    if not folder.exists():
        print(f"note: --truth '{folder}' does not exist yet; it is read when the run ends", file=sys.stderr)
    return lambda: _truth_or_none(folder)


def _truth_or_none(folder: Path):
    try:
        return load_truth(folder)
    except Exception as err:  # a missing, partial or foreign file: the results go on without truth
        print(f"warning: --truth: {err}; the results have no ground truth", file=sys.stderr)
        return None


def _ms(stats) -> str:
    return "n/a" if not stats else f"p50 {stats['p50']:.2f} / p99 {stats['p99']:.2f} ms"


# The channels of Drake's simulated iiwa driver (BuildIiwaControl), which hardware-sim runs.
SIM_STATUS_CHANNEL, SIM_COMMAND_CHANNEL = "IIWA_STATUS", "IIWA_COMMAND"


def hardware_sim_command(args) -> int:
    """``hardware-sim``: the simulated robot and camera on the bus until stopped or --duration."""
    scenario = _hardware_scenario(args, "hardware-sim")
    hw = scenario.hardware
    fixed = {"hardware.status_channel": (hw.status_channel, SIM_STATUS_CHANNEL),
             "hardware.command_channel": (hw.command_channel, SIM_COMMAND_CHANNEL)}
    renamed = [f"{field} '{value}'" for field, (value, default) in fixed.items() if value != default]
    if renamed:  # Drake's BuildIiwaControl, which hardware-sim's robot is, fixes its channel names
        raise UserError(f"hardware-sim cannot honour {' and '.join(renamed)}: its simulated driver (Drake's "
                        f"BuildIiwaControl) always uses {SIM_STATUS_CHANNEL} / {SIM_COMMAND_CHANNEL}; rehearse with "
                        "those (the defaults) and rename the channels only for your real driver")
    url = scenario.hardware.lcm_url
    if url.startswith("memq://"):
        raise UserError("hardware-sim on memq:// would be alone on its bus (memq does not cross processes); use "
                        "udpm://, or LockstepRobot in the same process (docs/hardware.md)")
    out = Path(args.out or f"out/hardware_sim_{scenario.name}")
    prepare_output_folder(out, "--out")
    print(f"hardware-sim '{scenario.name}' on {url}: status on {scenario.hardware.status_channel}, {args.sim_camera} "
          f"images on {scenario.hardware.image_channel}; ground truth in {out}/ (Ctrl-C to stop)", file=sys.stderr)
    result = serve_hardware_sim(scenario, lcm_url=url, out=out, duration=args.duration, progress=not args.quiet,
                                stop_images_at=args.stop_images_at, camera=args.sim_camera)
    info = result.info()
    print(f"hardware-sim: {result.ended} at t = {result.sim_time_s:.2f} s (real-time factor "
          f"{info['realtime_factor']:.2f}), {result.commands_received} commands received; wrote {out}/truth.npz")
    return exit_codes.INTERRUPTED if result.ended == "stopped" else exit_codes.CONVERGED


__all__ = ["hardware_sim_command", "iiwa_scenario", "record_path", "replay_command", "run_hardware_command",
           "robot_lateness", "truth_reader"]
