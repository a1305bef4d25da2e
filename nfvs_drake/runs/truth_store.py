"""The ground truth of a real-time ``hardware-sim``, written as it grows at a cost that does not grow.

``hardware-sim`` writes its truth (true features, camera pose, point depths, joint state every
``TRUTH_PERIOD_S``, and every command received) while the robot runs, so that a rehearsal can
be judged even when the simulator is killed. Rewriting the whole truth each time costs time
in proportion to the run's length, and that time is taken from the robot's 5 ms loop (measured
on the 2-core development VM: 8–14 ms per write at 10–60 s, 140 ms at 10 minutes; a status
gap of 15 ms is the controller's default watchdog). So :class:`TruthStore` writes the truth:

- **while the robot runs:** each :meth:`TruthStore.flush` writes only the rows since the last
  one as ``DIR/truth_parts/NNNNNN.npz``. Each part is written under a temporary name and then
  renamed. The Drake logs are cleared after each copy, so a flush costs the same at minute
  ten as at second two;
- **at the end:** :meth:`TruthStore.finish` writes every row as one compressed
  ``DIR/truth.npz``, then removes the parts.

``DIR/truth.json`` always says how far the simulator got. :func:`load_truth` reads
``truth.npz`` when it is there, and otherwise joins the parts written so far (a simulator still
running, or killed).
"""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np
from drake import lcmt_iiwa_command

from ..systems.lcm_messages import Rejected, decode
from .atomic_write import write_atomic
from .simulation import logs_of

PARTS = "truth_parts"


class CommandLog:
    """Every well-formed command received: robot time (s) and positions (rad).
    :meth:`take` hands over the rows since its last call (a flush), :meth:`arrays` all of them."""

    def __init__(self, lcm, channel: str, clock):
        self.t, self.q, self.rejected = [], [], 0
        self._taken = 0
        self._clock = clock
        lcm.Subscribe(channel, self._handle)

    def _handle(self, data: bytes) -> None:
        try:
            msg = decode(lcmt_iiwa_command, bytes(data))
        except Rejected:
            self.rejected += 1
            return
        if msg.num_joints == 7:
            self.t.append(self._clock())
            self.q.append(list(msg.joint_position))

    @staticmethod
    def _as_arrays(t, q) -> dict:
        return {"command_t": np.asarray(t, dtype=float), "command_q": np.asarray(q, dtype=float).reshape(-1, 7)}

    def arrays(self) -> dict:
        return self._as_arrays(self.t, self.q)

    def take(self) -> dict:
        start, self._taken = self._taken, len(self.t)
        return self._as_arrays(self.t[start:self._taken], self.q[start:self._taken])


def write_info(out: Path, info: dict) -> None:
    """``out/truth.json`` (how the simulator ended, or that it is running), replaced atomically."""
    write_atomic(Path(out) / "truth.json", lambda fh: fh.write((json.dumps(info, indent=2) + "\n").encode()))


class TruthStore:
    """The truth of the module docstring in ``out``: ``loggers`` (name → VectorLogSink, all at one
    period) are read from the simulator's ``context``; ``commands`` is the :class:`CommandLog`."""

    def __init__(self, out: Path, loggers: dict, commands: CommandLog):
        self.out, self.loggers, self.commands = Path(out), loggers, commands
        self.parts: list[dict] = []  # every row written so far, in memory for the final write
        self._dir = self.out / PARTS
        for stale in (self.out / "truth.npz", self.out / "truth.json"):  # a folder used before
            stale.unlink(missing_ok=True)
        shutil.rmtree(self._dir, ignore_errors=True)
        self._dir.mkdir(parents=True)
        np.savez(io.BytesIO(), warm=np.zeros(1))  # the first savez of a process costs ~3 ms: not in the loop

    def _take(self, context) -> dict:
        part = {**logs_of(self.loggers, context), **self.commands.take()}
        for sink in self.loggers.values():
            sink.FindMutableLog(context).Clear()
        self.parts.append(part)
        return part

    def flush(self, context, info: dict) -> None:
        """Write the rows since the last flush as the next part, and ``info`` as truth.json."""
        part = self._take(context)
        write_atomic(self._dir / f"{len(self.parts) - 1:06d}.npz", lambda fh: np.savez(fh, **part))
        write_info(self.out, info)

    def finish(self, context, info: dict) -> dict:
        """Write every row as ``truth.npz`` (compressed) and ``info`` as truth.json, remove the
        parts; returns the truth."""
        self._take(context)
        truth = join_parts(self.parts)
        write_atomic(self.out / "truth.npz", lambda fh: np.savez_compressed(fh, **truth))
        write_info(self.out, info)
        shutil.rmtree(self._dir, ignore_errors=True)
        return truth


def join_parts(parts: list[dict]) -> dict:
    """The parts' rows joined in order (one array per name)."""
    if not parts:
        return {}
    return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}


def _read_npz(path: Path) -> dict:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def load_truth(folder: Path) -> dict:
    """The arrays of ``folder/truth.npz``, or, while hardware-sim runs (or after it was killed),
    of the parts it has written so far (``hardware-sim --out folder``)."""
    folder = Path(folder)
    final = folder / "truth.npz"
    for _ in range(2):  # the simulator may finish (parts → truth.npz) while they are read
        if final.exists():
            return _read_npz(final)
        names = sorted((folder / PARTS).glob("*.npz")) if (folder / PARTS).is_dir() else []
        if not names:
            break
        try:
            return join_parts([_read_npz(name) for name in names])
        except FileNotFoundError:
            continue
    raise FileNotFoundError(f"no ground truth in '{folder}' (no truth.npz, no {PARTS}/): pass the --out folder of "
                            "`nfvs-drake hardware-sim`")


def load_truth_info(folder: Path) -> dict | None:
    """``folder/truth.json`` (what hardware-sim says of its run: how it ended, its scheduling,
    how far it fell behind its real-time schedule), or None where there is none yet or it
    cannot be read."""
    try:
        return json.loads((Path(folder) / "truth.json").read_text())
    except (OSError, ValueError):
        return None


__all__ = ["PARTS", "CommandLog", "TruthStore", "join_parts", "load_truth", "load_truth_info", "write_info"]
