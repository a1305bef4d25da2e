"""Ctrl-C (SIGINT) and SIGTERM during a run: stop at the current step, keep the results.

:func:`stop_signals` installs handlers for the duration of a run that only *record* the
signal; the run's monitor sees the request after the integrator step in progress and ends
the simulation with status ``interrupted``, so the partial log and metrics are computed
and written like any other run's. A second signal raises ``KeyboardInterrupt`` at once
(the run still reports ``interrupted`` with what was logged so far). Outside the main
thread (e.g. a worker thread) signals cannot be caught; the handlers are then not
installed and a request can still be made with :meth:`StopRequest.request`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import threading


@dataclasses.dataclass
class StopRequest:
    """Set by a signal handler (or by a caller); read by the run's monitor."""

    signal_name: str | None = None

    def request(self, signal_name: str) -> None:
        self.signal_name = signal_name

    @property
    def requested(self) -> bool:
        return self.signal_name is not None


@contextlib.contextmanager
def stop_signals(enabled: bool = True):
    """Context manager yielding a :class:`StopRequest` that SIGINT/SIGTERM set while it is
    active (previous handlers restored on exit)."""
    stop = StopRequest()
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(signum, frame):
        if stop.requested:  # second signal: the user insists
            raise KeyboardInterrupt
        stop.request(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


__all__ = ["StopRequest", "stop_signals"]
