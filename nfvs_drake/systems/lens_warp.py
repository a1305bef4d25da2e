"""LensWarp: the rendered pinhole image warped into the image a distorting lens makes.

Drake's RgbdSensor (and ``CameraConfig``) render pinhole images only; a calibrated lab camera
has lens distortion (plumb_bob or rational_polynomial). This system applies the
calibration's distortion to every rendered frame with ``cv2.remap`` (bilinear), so the loop
can be tested on distorted images and the measurement chain's undistortion checked.
"""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import ImageRgba8U

from ..vision.undistortion import DistortionWarp


class LensWarp(LeafSystem):
    """Ports: input ``color_image`` (ImageRgba8U, the pinhole render); output ``color_image``
    (ImageRgba8U, distorted: :class:`~nfvs_drake.vision.undistortion.DistortionWarp`). No state."""

    def __init__(self, warp: DistortionWarp):
        super().__init__()
        self.warp = warp
        self._image = self.DeclareAbstractInputPort("color_image", AbstractValue.Make(ImageRgba8U()))
        self.DeclareAbstractOutputPort("color_image", lambda: AbstractValue.Make(ImageRgba8U()), self._calc)

    def _calc(self, context, output):
        src = self._image.Eval(context)
        out = ImageRgba8U(src.width(), src.height())
        out.mutable_data[:] = self.warp(src.data)
        output.set_value(out)


__all__ = ["LensWarp"]
