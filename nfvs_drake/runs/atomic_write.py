"""Files replaced atomically: a reader sees the old file or the new one, never half of one."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomic(path: Path, write) -> None:
    """``write(fh)`` into ``path.partial`` (binary, a file object: numpy would append ``.npz`` to a
    path), then rename it over ``path``."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    with open(tmp, "wb") as fh:
        write(fh)
    os.replace(tmp, path)


__all__ = ["write_atomic"]
