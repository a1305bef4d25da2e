"""What the camera saw: an animated GIF of the recorded frames with the detected (circles)
and desired (crosses) features drawn, written with Pillow (a dependency of matplotlib)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw


def write_camera_video(path, frames, logs: dict, fps: float, scale: float = 1.0) -> Path:
    """``frames``: list of (t s, H×W×3 uint8, detected features (8, px; NaN = missing), valid).
    Desired features at each frame time are interpolated from ``logs['desired_features']``."""
    if not frames:
        raise ValueError("no camera frames were recorded (is camera.kind 'rendered'?)")
    t_log = logs["t"]
    desired = logs["desired_features"]
    images = []
    for t, rgb, feats, valid in frames:
        img = Image.fromarray(rgb)
        if scale != 1.0:
            img = img.resize((int(rgb.shape[1] * scale), int(rgb.shape[0] * scale)))
        draw = ImageDraw.Draw(img)
        d = np.array([np.interp(t, t_log, desired[:, k]) for k in range(8)])
        for i in range(4):
            du, dv = d[2 * i] * scale, d[2 * i + 1] * scale
            draw.line([(du - 9, dv), (du + 9, dv)], fill=(255, 0, 255), width=2)
            draw.line([(du, dv - 9), (du, dv + 9)], fill=(255, 0, 255), width=2)
            draw.text((du + 6, dv + 4), str(i + 1), fill=(120, 0, 120))
            u, v = feats[2 * i] * scale, feats[2 * i + 1] * scale
            if np.isfinite(u) and np.isfinite(v):
                draw.ellipse([(u - 5, v - 5), (u + 5, v + 5)], outline=(0, 0, 0), width=2)
        draw.text((6, 6), f"t = {t:5.2f} s  {'all markers' if valid else 'MARKER LOST'}  "
                          "o detected  + desired (magenta)", fill=(0, 0, 0) if valid else (200, 0, 0))
        images.append(img.convert("P", palette=Image.ADAPTIVE, colors=128))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000.0 / fps)), loop=0)
    return path


__all__ = ["write_camera_video"]
