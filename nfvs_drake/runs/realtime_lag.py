"""How far a real-time simulator fell behind its schedule: hardware-sim's own lateness.

A simulated robot paced at real time (Drake's ``set_target_realtime_rate(1)``) sends its
status every period h of simulated time. When its process does not get the CPU (a busy or
virtualised host), simulated time stops while the clock goes on, and the statuses it owes are
sent late, in a burst, once it runs again: to the controller that is a silent robot. The
offset clock − simulated time is constant while the simulator keeps up (pacing holds it at
its smallest); :class:`RealTimeLag` measures how far above that smallest offset it rises — the
time the simulator is behind its schedule — at each step, counts the status periods it
passed more than one period late, and keeps each late episode's worst point."""

from __future__ import annotations

import math

MAX_EPISODES = 100  # the late episodes kept (the worst point of each), the first ones


class RealTimeLag:
    """Call :meth:`observe` after every simulator step with the clock (s, e.g.
    ``time.perf_counter()``) and the simulated time (s). ``period_s``: the status period h."""

    def __init__(self, period_s: float):
        self.period = float(period_s)
        self._base = math.inf  # the smallest clock − simulated time seen
        self._last_late = -1  # the last status period counted late
        self._episode: list[float] | None = None  # [simulated time of the worst point, behind s] of the open episode
        self.late_periods = 0  # status periods passed more than one period late
        self.max_behind_s, self.max_behind_at_s = 0.0, math.nan
        self.episodes: list[tuple[float, float]] = []  # (simulated time s, behind ms) of each late episode's worst point

    def observe(self, clock_s: float, sim_s: float) -> float:
        """The time the simulator is behind its schedule now (s)."""
        offset = clock_s - sim_s
        self._base = min(self._base, offset)
        behind = offset - self._base
        if behind > self.max_behind_s:
            self.max_behind_s, self.max_behind_at_s = behind, sim_s
        if behind > self.period:
            k = int(math.floor(sim_s / self.period + 1e-9))
            if k != self._last_late:
                self.late_periods += 1
                self._last_late = k
            if self._episode is None:
                self._episode = [sim_s, behind]
            elif behind > self._episode[1]:
                self._episode[:] = [sim_s, behind]
        elif self._episode is not None:
            self._close()
        return behind

    def _close(self) -> None:
        if len(self.episodes) < MAX_EPISODES:
            self.episodes.append((self._episode[0], 1e3 * self._episode[1]))
        self._episode = None

    def summary(self) -> dict:
        """JSON-safe: ``statuses_late``, ``max_behind_ms``, ``max_behind_at_s`` and
        ``late_episodes`` ([simulated time s, behind ms] of each episode's worst point)."""
        episodes = list(self.episodes)
        if self._episode is not None:
            episodes.append((self._episode[0], 1e3 * self._episode[1]))
        return {"statuses_late": self.late_periods, "max_behind_ms": 1e3 * self.max_behind_s,
                "max_behind_at_s": None if math.isnan(self.max_behind_at_s) else self.max_behind_at_s,
                "late_episodes": [[round(t, 6), round(ms, 3)] for t, ms in episodes]}


def late_near(summary: dict | None, t_s: float, window_s: float) -> tuple[float, float] | None:
    """The worst late episode of ``summary`` (:meth:`RealTimeLag.summary`) whose worst point
    is within [``t_s``, ``t_s`` + ``window_s``] of simulated time, as (time s, behind ms), else None."""
    if not summary:
        return None
    near = [(t, ms) for t, ms in summary.get("late_episodes", []) if t_s - 1e-9 <= t <= t_s + window_s]
    return max(near, key=lambda e: e[1]) if near else None


__all__ = ["MAX_EPISODES", "RealTimeLag", "late_near"]
