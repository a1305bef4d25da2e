"""Standard LCM log files (the format ``lcm-logger`` writes and ``lcm-logplayer`` plays).

Each event is, big-endian: the sync word ``0xEDA1DA01`` (uint32), the event number (int64),
the timestamp (int64, µs), the channel's length (int32), the data's length (int32), the
channel (ASCII) and the data. Drake reads such a file as a bus:
``DrakeLcm("file:///path/run.lcmlog?mode=r&speed=0")`` dispatches every event to its
subscribers (LCM's log-file provider). The writer here takes the timestamp from the caller
— the controller's clock at a message's arrival or send — rather than the system clock,
which is what a replay needs.
"""

from __future__ import annotations

import dataclasses
import struct
from pathlib import Path

SYNC = 0xEDA1DA01
_HEADER = struct.Struct(">IqqII")  # sync, event number, timestamp µs, channel length, data length
MAX_CHANNEL_BYTES = 255  # LCM's limit on a channel name


class LcmLogError(ValueError):
    """A file that is not a readable LCM log (the message says where it stops making sense)."""


@dataclasses.dataclass(frozen=True)
class LogEvent:
    number: int
    timestamp_us: int
    channel: str
    data: bytes


class LcmLogWriter:
    """Appends events to ``path`` (created or replaced). Buffered: :meth:`flush` pushes what
    is written to the file, :meth:`close` ends it (a run calls it however it ends)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file = open(self.path, "wb")
        self.events = 0

    def write(self, channel: str, data: bytes, time_s: float) -> None:
        """One event on ``channel`` stamped ``time_s`` (s; stored as whole µs)."""
        name = channel.encode("ascii")
        if len(name) > MAX_CHANNEL_BYTES:
            raise ValueError(f"LCM channel name longer than {MAX_CHANNEL_BYTES} bytes: {channel[:40]}...")
        self._file.write(_HEADER.pack(SYNC, self.events, int(round(time_s * 1e6)), len(name), len(data)))
        self._file.write(name)
        self._file.write(data)
        self.events += 1

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    @property
    def closed(self) -> bool:
        return self._file.closed


def read_lcm_log(path: str | Path) -> list[LogEvent]:
    """Every event of the log at ``path``. A log cut short at its end (the writer killed) keeps
    the events before the cut; anything else unreadable is an :class:`LcmLogError`."""
    raw = Path(path).read_bytes()
    if raw and raw[:4] != SYNC.to_bytes(4, "big")[:len(raw[:4])]:
        raise LcmLogError(f"'{path}' is not an LCM log: no sync word at byte 0")
    events, at = [], 0
    while at < len(raw):
        if len(raw) - at < _HEADER.size:
            break  # a truncated last event (the recording process died mid-write)
        sync, number, stamp, n_channel, n_data = _HEADER.unpack_from(raw, at)
        if sync != SYNC:
            raise LcmLogError(f"'{path}' is not an LCM log: no sync word at byte {at}")
        start = at + _HEADER.size
        end = start + n_channel + n_data
        if end > len(raw):
            break
        channel = raw[start:start + n_channel].decode("ascii", errors="replace")
        events.append(LogEvent(number, stamp, channel, raw[start + n_channel:end]))
        at = end
    if not events and raw:
        raise LcmLogError(f"'{path}' holds no complete LCM log event")
    return events


__all__ = ["LcmLogError", "LcmLogWriter", "LogEvent", "SYNC", "read_lcm_log"]
