"""TwistHold: no motion without valid features."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem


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
        ok = self._valid.Eval(context)[0] > 0.5
        output.SetFromVector(self._twist.Eval(context) if ok else np.zeros(6))


__all__ = ["TwistHold"]
