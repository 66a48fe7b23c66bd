"""Video frames drawn without matplotlib: human skeletons seen by an orthographic camera, and captions.

A per-frame matplotlib canvas costs ~0.1 s (76 s for a 30-s walk); these are drawn with Pillow, a few
hundred frames per second, so a video's cost is the robot's rendering, not the human panel's.

Camera: the same azimuth convention as :func:`lfdkit.robots.sim.render_trajectory` (MuJoCo's free
camera looks along ``(cos az, sin az)``), a fixed scale at which the person's height fills
``fill`` of the frame, following the first person's root horizontally, the floor (z = 0) near the bottom.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

__all__ = ["Person", "skeleton_frames", "caption", "captioned_side_by_side"]

_BG = (246, 246, 248)
_FLOOR = (170, 170, 176)


@dataclass(frozen=True)
class Person:
    """One skeleton to draw: ``points`` (T, J, 3) metres (z up), ``bones`` index pairs into J, an RGB colour."""

    points: np.ndarray
    bones: Sequence[tuple[int, int]]
    colour: tuple[int, int, int] = (31, 119, 180)


def _font(size: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        return ImageFont.load_default()


def skeleton_frames(people: Sequence[Person], size: tuple[int, int] = (320, 240), *, azimuth: float = 135.0,
                    fill: float = 0.75, follow: bool = True, text: str | None = None) -> np.ndarray:  # fmt: skip
    """RGB frames (T, H, W, 3) uint8 of the skeletons, with an optional caption ``text``."""
    w, h = size
    T = min(len(p.points) for p in people)
    a = np.deg2rad(azimuth)
    right = np.array([np.sin(a), -np.cos(a), 0.0])  # screen x: to the right of the viewing direction
    allp = np.concatenate([np.asarray(p.points[:T], float).reshape(-1, 3) for p in people])
    ok = np.isfinite(allp).all(1)
    zlo = min(0.0, float(np.percentile(allp[ok, 2], 1))) if ok.any() else 0.0
    zhi = float(np.percentile(allp[ok, 2], 99.5)) if ok.any() else 1.0
    span = max(zhi - zlo, 0.5)
    px_per_m = fill * h / span
    base_y = h - 0.08 * h  # the floor's row
    root = np.asarray(people[0].points[:T, 0], float) @ right
    if follow:  # the root moves across the frame by less than half a metre at a time: a smoothed track
        from scipy.ndimage import uniform_filter1d

        cx = uniform_filter1d(np.nan_to_num(root), size=min(15, T), mode="nearest")
    else:  # a fixed camera centred on everyone
        cx = np.full(T, float(np.median(allp[ok] @ right)) if ok.any() else 0.0)
    lw = max(2, h // 80)
    font = _font(max(10, h // 18))
    out = np.empty((T, h, w, 3), np.uint8)
    for t in range(T):
        img = Image.new("RGB", (w, h), _BG)
        dr = ImageDraw.Draw(img)
        dr.line([(0, base_y - zlo * px_per_m), (w, base_y - zlo * px_per_m)], fill=_FLOOR, width=1)
        for p in people:
            P = np.asarray(p.points[t], float)
            x = (P @ right - cx[t]) * px_per_m + w / 2
            y = base_y - (P[:, 2] - zlo) * px_per_m
            for i, j in p.bones:
                if np.isfinite([x[i], y[i], x[j], y[j]]).all():
                    dr.line([(x[i], y[i]), (x[j], y[j])], fill=p.colour, width=lw)
            r = lw
            for xi, yi in zip(x, y, strict=True):
                if np.isfinite(xi) and np.isfinite(yi):
                    dr.ellipse([xi - r, yi - r, xi + r, yi + r], fill=p.colour)
        if text:
            _label(dr, text, font)
        out[t] = np.asarray(img)
    return out


def _label(dr: ImageDraw.ImageDraw, text: str, font) -> None:
    x0, y0, x1, y1 = dr.textbbox((4, 3), text, font=font)
    dr.rectangle([x0 - 3, y0 - 2, x1 + 3, y1 + 2], fill=(255, 255, 255))
    dr.text((4, 3), text, fill=(20, 20, 20), font=font)


def caption(frames: np.ndarray, text: str) -> np.ndarray:
    """The frames (T, H, W, 3) with ``text`` in a white box at the top left (a copy)."""
    frames = np.asarray(frames)
    font = _font(max(10, frames.shape[1] // 18))
    out = np.empty_like(frames)
    for t, f in enumerate(frames):
        img = Image.fromarray(f)
        _label(ImageDraw.Draw(img), text, font)
        out[t] = np.asarray(img)
    return out


def captioned_side_by_side(videos: Sequence[np.ndarray], captions: Sequence[str | None]) -> np.ndarray:
    """Panels side by side (the shortest length), each with its caption: which panel shows what."""
    if len(videos) != len(captions):
        raise ValueError("one caption (or None) per video")
    T = min(len(v) for v in videos)
    panels = [v[:T] if c is None else caption(v[:T], c) for v, c in zip(videos, captions, strict=True)]
    return np.concatenate(panels, axis=2)
