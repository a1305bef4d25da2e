"""The kinds a scenario chooses between, defined once: controllers, cameras, robots and
the IBVS options. Scenario files, the command line, the builders and the comparison all
read these enums; nothing else spells the strings.

Each enum's values are the YAML / command-line spellings; :func:`parse_kind` rejects any
other spelling with a message naming the field and, where it can tell, the spelling meant.
"""

from __future__ import annotations

import difflib
import enum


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


class TargetKind(StrKind):
    """What the camera looks at."""

    POINTS = "points"  # four coloured discs at target.points (the paper's tasks)
    APRILTAG_BOARD = "apriltag_board"  # a grid of tag36h11 tags; its 4 outer corners are the points


class DistortionModel(StrKind):
    """The lens distortion model of a calibrated camera (ROS camera_info / OpenCV names)."""

    NONE = "none"  # a pinhole camera (eq. 8)
    PLUMB_BOB = "plumb_bob"  # k1, k2, p1, p2[, k3]
    RATIONAL_POLYNOMIAL = "rational_polynomial"  # k1, k2, p1, p2, k3, k4, k5, k6


class FilterKind(StrKind):
    """The measurement filter between the camera and the servo controller."""

    NONE = "none"  # the controller sees each frame's measurement
    KALMAN = "kalman"  # FeatureKalmanFilter: features predicted with the commanded twist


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


# Spellings that are not accepted but whose meaning is known: (enum, spelling) -> the value
# to suggest. ``hbvs`` was this project's name for 2.5D before the first release.
_SUGGEST = {(ControllerKind, "hbvs"): ControllerKind.HYBRID}


class KindError(ValueError):
    """A kind string that is not one of its enum's values."""


def parse_kind(kind_type: type[enum.Enum], value, field: str):
    """``value`` (an enum member or its spelling) as a member of ``kind_type``.

    Raises :class:`KindError` naming ``field``, the valid spellings and, for a near miss or
    a known former name (``hbvs``), the spelling meant ("did you mean '2.5d'?").
    """
    if isinstance(value, kind_type):
        return value
    text = str(value)
    try:
        return kind_type(text)
    except ValueError:
        pass
    valid = spellings(kind_type)
    meant = _SUGGEST.get((kind_type, text))
    close = [meant.value] if meant is not None else difflib.get_close_matches(text, valid, n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    raise KindError(f"{field} must be one of {', '.join(valid)}; got {text!r}{hint}")


def spellings(kind_type: type[enum.Enum]) -> list[str]:
    """The valid spellings of a kind, in declaration order (for choices and messages)."""
    return [k.value for k in kind_type]


__all__ = ["CameraKind", "ControllerKind", "DistortionModel", "FilterKind", "IbvsDepth", "IbvsInteraction",
           "KindError", "RobotKind", "StrKind", "TargetKind", "parse_kind", "spellings"]
