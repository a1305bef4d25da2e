"""The kinds a scenario chooses between, defined once: controllers, cameras, robots and
the IBVS options. Scenario files, the command line, the builders and the comparison all
read these enums; nothing else spells the strings.

Each enum's values are the YAML / command-line spellings. Old spellings that still load
are in ``_DEPRECATED``: :func:`parse_kind` maps them to the new value and says so.
"""

from __future__ import annotations

import enum
import warnings


class StrKind(str, enum.Enum):
    """An enum whose members are their spellings: ``str(k)``, f-strings and JSON give the
    value (``"nf"``), and members compare equal to their spelling."""

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


class ControllerKind(StrKind):
    """Which servo law drives the camera."""

    NF = "nf"  # the paper: navigation-function planner + adaptive homography controller
    IBVS = "ibvs"  # image-based visual servoing (interaction matrix of the points)
    PBVS = "pbvs"  # position-based visual servoing (pose from the homography)
    HYBRID = "2.5d"  # 2 1/2 D visual servoing (Malis, Chaumette & Boudet 1999)


class CameraKind(StrKind):
    """Where the features come from."""

    IDEAL = "ideal"  # the analytic pinhole projection (eq. 8)
    RENDERED = "rendered"  # RgbdSensor images + MarkerFeatureDetector, at the frame rate


class RobotKind(StrKind):
    """What carries the camera."""

    FREE_FLYING = "free_flying"  # the camera moves with its commanded twist (eq. 14)
    IIWA = "iiwa"  # the camera rides a simulated KUKA LBR iiwa 14


class IbvsInteraction(StrKind):
    """Features at which the IBVS interaction matrix is evaluated."""

    CURRENT = "current"
    DESIRED = "desired"
    MEAN = "mean"


class IbvsDepth(StrKind):
    """Point depths the IBVS interaction matrix uses."""

    GOAL = "goal"  # Z = Z* (the goal depths)
    ESTIMATED = "estimated"  # Z_i = Z_i*/α_i from the homography
    TRUE = "true"  # ground truth (an extra input; for closed-form checks only)


# (enum, old spelling) -> new value. ``hbvs`` was this project's name for 2.5D until 0.2.
_DEPRECATED = {(ControllerKind, "hbvs"): ControllerKind.HYBRID}


class KindError(ValueError):
    """A kind string that is not one of its enum's values."""


def parse_kind(kind_type: type[enum.Enum], value, field: str):
    """``value`` (an enum member or its spelling) as a member of ``kind_type``.

    Raises :class:`KindError` naming ``field`` and the valid spellings. A deprecated
    spelling is accepted with a ``FutureWarning`` (Python's category for deprecations
    meant for end users, shown by default) that names the new one.
    """
    if isinstance(value, kind_type):
        return value
    text = str(value)
    try:
        return kind_type(text)
    except ValueError:
        pass
    new = _DEPRECATED.get((kind_type, text))
    if new is not None:
        warnings.warn(f"{field}: {text!r} is deprecated, write '{new.value}'", FutureWarning, stacklevel=2)
        return new
    raise KindError(f"{field} must be one of {', '.join(spellings(kind_type))}; got {text!r}")


def spellings(kind_type: type[enum.Enum]) -> list[str]:
    """The valid spellings of a kind, in declaration order (for choices and messages)."""
    return [k.value for k in kind_type]


__all__ = ["CameraKind", "ControllerKind", "IbvsDepth", "IbvsInteraction", "KindError", "RobotKind", "StrKind",
           "parse_kind", "spellings"]
