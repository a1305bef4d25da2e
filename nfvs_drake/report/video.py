"""What the camera saw: an animated GIF of the recorded frames with the detected (circles)
and desired (crosses) features drawn, written with Pillow (a dependency of matplotlib)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont


def _font(size: int):
    return ImageFont.load_default(size=size)  # Pillow's bundled scalable font


def _legend(draw, size, t: float, valid: bool) -> None:
    """Top band: time and detection state; bottom band: what the symbols mean."""
    w, h = size
    big = _font(max(14, h // 28))
    draw.rectangle([(0, 0), (w, h // 14)], fill=(255, 255, 255))
    state = "all 4 features measured" if valid else "FEATURES LOST"
    draw.text((8, 4), f"t = {t:5.2f} s   {state}", fill=(0, 0, 0) if valid else (200, 0, 0), font=big)
    y = h - h // 14
    draw.rectangle([(0, y), (w, h)], fill=(255, 255, 255))
    cy, r = y + h // 28, 6
    draw.ellipse([(12 - r, cy - r), (12 + r, cy + r)], outline=(0, 0, 0), width=2)
    draw.text((24, cy - big.size // 2 - 1), "detected", fill=(0, 0, 0), font=big)
    x = 24 + int(draw.textlength("detected", font=big)) + 30
    draw.line([(x - 8, cy), (x + 8, cy)], fill=(255, 0, 255), width=2)
    draw.line([(x, cy - 8), (x, cy + 8)], fill=(255, 0, 255), width=2)
    draw.text((x + 14, cy - big.size // 2 - 1), "desired (planner)", fill=(0, 0, 0), font=big)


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
            draw.text((du + 6, dv + 4), str(i + 1), fill=(120, 0, 120), font=_font(14))
            u, v = feats[2 * i] * scale, feats[2 * i + 1] * scale
            if np.isfinite(u) and np.isfinite(v):
                draw.ellipse([(u - 5, v - 5), (u + 5, v + 5)], outline=(0, 0, 0), width=2)
        _legend(draw, img.size, t, valid)
        images.append(img.convert("P", palette=Image.ADAPTIVE, colors=128))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000.0 / fps)), loop=0)
    return path


__all__ = ["write_camera_video"]
