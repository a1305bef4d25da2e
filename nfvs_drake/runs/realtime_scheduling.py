"""Scheduling for the real-time loops (``run --hardware`` and ``hardware-sim``'s robot).

A 5 ms loop on a shared machine needs two things Python does not give by default:

- **the CPU when its period comes**: the loop asks for ``SCHED_FIFO`` at a given priority
  (Linux; permitted to root or with ``CAP_SYS_NICE``, and within the kernel's real-time
  throttling, ``/proc/sys/kernel/sched_rt_runtime_us``, so a runaway loop cannot lock the
  machine). Where that is refused it falls back to a lower niceness under ``SCHED_OTHER``,
  and where even that is refused to the default; :class:`SchedulingPolicy` says which one
  runs and why, and the run reports it (``metrics.json`` ``scheduling``);
- **no garbage-collector pause inside a tick**: :func:`quiet_gc` collects everything built
  at start-up, freezes it (``gc.freeze()``: never scanned again) and switches the automatic
  collector off for the loop; :func:`collect_when_idle` runs the young generation's
  collection in the idle time before a period's wall tick instead (reference counting
  frees almost everything at once; only cycles wait for it).
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import os
import time

CONTROLLER_FIFO_PRIORITY = 20  # run --hardware
ROBOT_FIFO_PRIORITY = 30  # hardware-sim's robot: a real robot's controller has its own hardware, so it goes first
CONTROLLER_NICENESS = -5  # the fallbacks under SCHED_OTHER
ROBOT_NICENESS = -10
IDLE_COLLECT_MIN_S = 0.001  # collect the young generation only when at least this much idle time is left
IDLE_COLLECT_BUDGET_S = 0.002  # and at most once per this much of the loop's own time


@dataclasses.dataclass(frozen=True)
class SchedulingPolicy:
    """What a loop runs under: ``policy`` ("SCHED_FIFO" or "SCHED_OTHER"), its ``priority``
    (FIFO) or ``niceness`` (OTHER), and ``fallback``: why it is not what was asked ('' when it is)."""

    policy: str
    priority: int
    niceness: int
    fallback: str

    def describe(self) -> str:
        if self.policy == "SCHED_FIFO":
            return f"SCHED_FIFO priority {self.priority}"
        return f"SCHED_OTHER niceness {self.niceness} ({self.fallback})"

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def realtime_scheduling(fifo_priority: int, fallback_niceness: int) -> SchedulingPolicy:
    """Put this process under ``SCHED_FIFO`` at ``fifo_priority`` where permitted, else at
    ``fallback_niceness`` (module docstring); returns what it runs under."""
    why = "SCHED_FIFO is not available on this system"
    if hasattr(os, "sched_setscheduler") and hasattr(os, "SCHED_FIFO"):
        # Children (the camera process, a renderer) do not inherit the real-time class.
        fifo = os.SCHED_FIFO | getattr(os, "SCHED_RESET_ON_FORK", 0)
        try:
            os.sched_setscheduler(0, fifo, os.sched_param(int(fifo_priority)))
            return SchedulingPolicy("SCHED_FIFO", int(fifo_priority), os.nice(0), "")
        except PermissionError:
            why = "SCHED_FIFO not permitted: run as root or with CAP_SYS_NICE"
        except OSError as err:
            why = f"SCHED_FIFO refused: {err.strerror or err}"
    try:
        os.nice(int(fallback_niceness) - os.nice(0))
        return SchedulingPolicy("SCHED_OTHER", 0, os.nice(0), why)
    except OSError:
        return SchedulingPolicy("SCHED_OTHER", 0, os.nice(0),
                                f"{why}; a lower niceness ({fallback_niceness}) was refused too, so it runs at the "
                                "default and may be late on a loaded machine")


@contextlib.contextmanager
def scheduled(fifo_priority: int, fallback_niceness: int):
    """:func:`realtime_scheduling` for the block, then the process's scheduling as it was
    (a library call must not leave its caller real-time); yields the SchedulingPolicy."""
    saved = _current()
    try:
        yield realtime_scheduling(fifo_priority, fallback_niceness)
    finally:
        _restore(saved)


def _current():
    if not hasattr(os, "sched_getscheduler"):
        return None, os.nice(0)
    return (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority), os.nice(0)


def _restore(saved) -> None:
    policy, niceness = saved
    with contextlib.suppress(OSError):
        if policy is not None:
            os.sched_setscheduler(0, policy[0], os.sched_param(policy[1]))
        os.nice(niceness - os.nice(0))


@contextlib.contextmanager
def quiet_gc():
    """No automatic garbage collection inside the block (module docstring); the state of
    the collector is restored after it."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


class _IdleCollector:
    def __init__(self):
        self.last = 0.0
        self.collections = 0

    def __call__(self, idle_s: float) -> None:
        now = time.perf_counter()
        if gc.isenabled() or idle_s < IDLE_COLLECT_MIN_S or now - self.last < IDLE_COLLECT_BUDGET_S:
            return
        gc.collect(0)
        self.last = now
        self.collections += 1


collect_when_idle = _IdleCollector()
"""``collect_when_idle(idle_s)``: the young generation's collection, when the automatic
collector is off (:func:`quiet_gc`) and ``idle_s`` of idle time is left before a wall tick."""


__all__ = ["CONTROLLER_FIFO_PRIORITY", "CONTROLLER_NICENESS", "ROBOT_FIFO_PRIORITY", "ROBOT_NICENESS",
           "SchedulingPolicy", "collect_when_idle", "quiet_gc", "realtime_scheduling", "scheduled"]
