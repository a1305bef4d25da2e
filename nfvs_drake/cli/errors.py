"""The one exception the commands raise for a user's mistake (printed as one line, exit 2)."""

from __future__ import annotations


class UserError(Exception):
    """Bad input or environment: a flag, a file, an output folder. The message names it and
    says what to do."""


__all__ = ["UserError"]
