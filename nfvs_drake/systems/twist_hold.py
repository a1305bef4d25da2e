"""TwistHold: no motion without valid features."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

_STOP = np.zeros(6)


def held_twist(twist, valid: bool) -> np.ndarray:
    """What TwistHold commands: ``twist`` while the features are valid, else zero (6: v_c m/s,
    ω_c rad/s)."""
    return twist if valid else _STOP


class TwistHold(LeafSystem):
    """Passes the commanded camera twist through while the features are valid and commands
    zero twist (the camera, or the arm, holds its pose) when they are not.

    Ports: inputs ``camera_twist`` (6: v_c m/s, ω_c rad/s) and ``valid`` (1: > 0.5 means
    valid); output ``camera_twist`` (6). No state.
    """

    def __init__(self):
        super().__init__()
        self._twist = self.DeclareVectorInputPort("camera_twist", 6)
        self._valid = self.DeclareVectorInputPort("valid", 1)
        self.DeclareVectorOutputPort("camera_twist", 6, self._calc)

    def _calc(self, context, output):
        output.SetFromVector(held_twist(self._twist.Eval(context), self._valid.Eval(context)[0] > 0.5))


__all__ = ["TwistHold", "held_twist"]
