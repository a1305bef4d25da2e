"""``nfvs-drake replay``: the hardware controller re-run offline on a recorded LCM log.

``run --hardware --record FILE.lcmlog`` writes every message the controller received, with
its drain time, each drain's marker and every command it sent
(``systems/message_bus.py``). The controller is a function of those messages and times: a
:class:`ReplayBus` hands them back drain by drain — the same messages at the same clock
readings — and the run goes through the same steps (waiting, the resync of a real-time
run, the ticks, the hold). The replayed commands are compared with the recorded ones byte
for byte (:class:`ReplayReport`).

What a replay cannot reproduce, and says: a log cut short (the recording process killed) or
a controller that asks for more drains than were recorded (it diverged, e.g. another
version of the code) — the replay then sees silence, which its watchdogs treat as a silent
robot; the wall-clock figures (the replay is unpaced: ``loop_cpu_fraction`` is the
replay's). The drain times, and so the image ages, are exact (each drain's marker holds
its time as a double); the command send times and latencies are the recorded ones to the
log's resolution, 1 µs (an LCM event's timestamp).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
from drake import lcmt_iiwa_command

from ..scenarios import load_scenario
from ..systems.lcm_log import LcmLogError, read_lcm_log
from ..systems.message_bus import DRAIN_CHANNEL, RECORD_FORMAT, RUN_CHANNEL, read_drain_marker
from .hardware_run import run_hardware
from .simulation import RunResult


class ReplayPeer:
    """The lockstep peer of a replayed lockstep run: its clock is the replay's; it has no robot."""

    def __init__(self, bus: ReplayBus):
        self._bus = bus

    def time(self) -> float:
        return self._bus.now

    def advance_to(self, t: float) -> None:
        pass

    def truth(self):
        return None


@dataclasses.dataclass
class _Drain:
    now: float
    stop: bool
    messages: list[tuple[str, bytes]]


class ReplayBus:
    """A recorded run's bus (the MessageBus's methods): :meth:`drain` hands back the next
    recorded drain; :meth:`publish` keeps what the controller sends and returns the recorded
    send time of the same command."""

    kind = "replay"

    def __init__(self, path: str | Path):
        self.path = Path(path)
        events = read_lcm_log(self.path)
        if not events or events[0].channel != RUN_CHANNEL:
            raise LcmLogError(f"'{self.path}' was not recorded by `run --hardware --record` (its first event is "
                              f"not {RUN_CHANNEL})")
        try:
            self.header = json.loads(events[0].data.decode())
        except (UnicodeDecodeError, json.JSONDecodeError) as err:
            raise LcmLogError(f"'{self.path}': the {RUN_CHANNEL} event is not JSON ({err})") from None
        if self.header.get("format") != RECORD_FORMAT:
            raise LcmLogError(f"'{self.path}': record format {self.header.get('format')!r}, this version reads "
                              f"{RECORD_FORMAT}")
        self.follows = self.header["clock"]  # the recorded run's path: real_time or lockstep
        self.period = float(self.header["control_period_s"])
        self.drains: list[_Drain] = []
        self.sent: list[tuple[float, str, bytes]] = []
        self.truncated = False
        i = 1
        while i < len(events):
            ev = events[i]
            if ev.channel == DRAIN_CHANNEL:
                now, stop, n = read_drain_marker(ev.data)
                block = events[i + 1:i + 1 + n]
                if len(block) < n:
                    self.truncated = True
                self.drains.append(_Drain(now, stop, [(e.channel, e.data) for e in block]))
                i += 1 + n
            else:
                self.sent.append((ev.timestamp_us * 1e-6, ev.channel, ev.data))
                i += 1
        self.now = self.drains[0].now if self.drains else 0.0
        self.stop_requested = False
        self.recorder = None
        self.peer = ReplayPeer(self) if self.follows == "lockstep" else None
        self.replayed: list[tuple[str, bytes]] = []
        self.drains_used = 0
        self.exhausted_at: float | None = None  # the clock when the replay ran past the record
        self._handlers: dict[str, object] = {}
        self._stop = None

    def clock(self) -> float:
        return self.now

    def subscribe(self, channel: str, handler) -> None:
        self._handlers[channel] = handler

    def drain(self, timeout_ms: int = 0) -> int:
        if self.drains_used >= len(self.drains):
            if self.exhausted_at is None:
                self.exhausted_at = self.now
            self.now += self.period  # silence from here: the watchdogs end the run
            return 0
        d = self.drains[self.drains_used]
        self.drains_used += 1
        self.now = d.now
        self.stop_requested = d.stop or bool(self._stop is not None and self._stop.requested)
        handled = 0
        for channel, data in d.messages:
            handler = self._handlers.get(channel)
            if handler is not None:
                handler(data)
                handled += 1
        return handled

    def collect(self, timeout_ms: int = 0) -> None:
        pass  # the recorded drains already hold what was collected between them

    def publish(self, channel: str, data: bytes) -> float:
        i = len(self.replayed)
        self.replayed.append((channel, bytes(data)))
        return self.sent[i][0] if i < len(self.sent) else self.now

    def pump(self) -> None:
        self.drain()

    def watch(self, stop) -> None:
        self._stop = stop

    def begin_record(self, info: dict) -> None:
        pass

    def end_record(self) -> None:
        pass


@dataclasses.dataclass
class ReplayReport:
    """How the replayed commands compare with the recorded ones."""

    recorded_commands: int
    replayed_commands: int
    identical_commands: int  # byte for byte, in order
    first_difference: int | None  # index of the first command that differs (None: none)
    max_position_difference_rad: float  # over the commands both have
    recorded_drains: int
    replayed_drains: int
    exhausted_at_s: float | None
    truncated_log: bool
    reasons: list[str]

    @property
    def reproduced(self) -> bool:
        return not self.reasons

    def as_dict(self) -> dict:
        return {**dataclasses.asdict(self), "reproduced": self.reproduced}


def _positions(data: bytes) -> np.ndarray:
    try:
        return np.asarray(lcmt_iiwa_command.decode(data).joint_position, dtype=float)
    except Exception:
        return np.full(7, np.nan)


def compare(bus: ReplayBus) -> ReplayReport:
    """The :class:`ReplayReport` of a finished replay on ``bus``."""
    rec, rep = [s[1:] for s in bus.sent], bus.replayed
    n = min(len(rec), len(rep))
    first = next((i for i in range(n) if rec[i] != rep[i]), None)
    identical = n if first is None else first
    diffs = [float(np.max(np.abs(_positions(rec[i][1]) - _positions(rep[i][1])))) for i in range(n)]
    max_dq = max(diffs, default=0.0)
    reasons = []
    if first is not None:
        reasons.append(f"command {first} differs from the recorded one (largest joint difference over all "
                       f"{n} commands: {max_dq:.3g} rad)")
    if len(rec) != len(rep):
        reasons.append(f"{len(rep)} commands replayed, {len(rec)} recorded")
    if bus.exhausted_at is not None:
        reasons.append(f"the controller asked for more drains than the {len(bus.drains)} recorded (from t = "
                       f"{bus.exhausted_at:.3f} s of the recorded clock): it diverged from the recording")
    if bus.truncated:
        reasons.append("the log is cut short (the recording process was killed mid-write): its last drain is partial")
    return ReplayReport(recorded_commands=len(rec), replayed_commands=len(rep), identical_commands=identical,
                        first_difference=first, max_position_difference_rad=max_dq, recorded_drains=len(bus.drains),
                        replayed_drains=bus.drains_used, exhausted_at_s=bus.exhausted_at, truncated_log=bus.truncated,
                        reasons=reasons)


def replay(record: str | Path | ReplayBus, *, progress: bool = True) -> tuple[RunResult, ReplayReport]:
    """Re-run the controller on ``record`` (a log's path, or its :class:`ReplayBus` not yet
    replayed); the run's result and the comparison."""
    bus = record if isinstance(record, ReplayBus) else ReplayBus(record)
    if bus.drains_used or bus.replayed:
        raise ValueError(f"the ReplayBus of '{bus.path}' was already replayed: read the log again")
    h = bus.header
    scenario = load_scenario(h["scenario_yaml"])
    result = run_hardware(scenario, lcm_url=h["lcm_url"], armed=bool(h["armed"]), duration=float(h["duration_s"]),
                          progress=progress, bus=bus)
    report = compare(bus)
    result.metrics["replay"] = {"of": str(bus.path), "recorded_clock": bus.follows, **report.as_dict()}
    return result, report


__all__ = ["ReplayBus", "ReplayPeer", "ReplayReport", "compare", "replay"]
