"""Skeleton key frames and landmark trajectories of a motion."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lfdkit.motion.motion import Motion  # noqa: E402
from lfdkit.viz._figure import save_figure  # noqa: E402

__all__ = ["plot_motion"]

_TRACKS = ("pelvis", "head", "l_wrist", "r_wrist", "l_ankle", "r_ankle")


def plot_motion(motion: Motion, out: str | Path, *, n_keyframes: int = 5, title: str | None = None) -> Path:
    """Write a PNG: ``n_keyframes`` skeleton poses in 3-D (left) and landmark heights over time (right)."""
    out = Path(out)
    fig = plt.figure(figsize=(12, 4.8))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    P = motion.positions
    T = motion.n_frames
    keys = np.linspace(0, T - 1, n_keyframes).round().astype(int)
    cmap = plt.get_cmap("viridis")
    par = motion.parents
    for k, t in enumerate(keys):
        c = cmap(k / max(1, n_keyframes - 1))
        if motion.skeleton is not None:
            for j in range(1, len(par)):
                a, b = P[t, par[j]], P[t, j]
                ax.plot([a[0], b[0]], [a[1], b[1]], [a[2], b[2]], color=c, lw=1.5)
        ax.scatter(P[t, :, 0], P[t, :, 1], P[t, :, 2], color=c, s=6, label=f"{t / motion.fps:.2f} s")
    lo, hi = P.reshape(-1, 3).min(0), P.reshape(-1, 3).max(0)
    mid, r = (lo + hi) / 2, (hi - lo).max() / 2 + 0.05
    ax.set_xlim(mid[0] - r, mid[0] + r)
    ax.set_ylim(mid[1] - r, mid[1] + r)
    ax.set_zlim(max(0.0, mid[2] - r) if lo[2] >= -0.05 else mid[2] - r, mid[2] + r)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("key frames")
    ax2 = fig.add_subplot(1, 2, 2)
    t = np.arange(T) / motion.fps
    shown = 0
    for lm in _TRACKS:
        if motion.has_landmarks(lm):
            ax2.plot(t, motion.landmark(lm)[:, 2], label=lm)
            shown += 1
    if shown == 0:
        for j in range(min(8, len(motion.joints))):
            ax2.plot(t, P[:, j, 2], label=motion.joints[j])
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("height z (m)")
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    ax2.set_title("landmark heights")
    fig.suptitle(title or f"{motion.source.get('path', 'motion')} ({T} frames, {motion.fps:g} Hz)", fontsize=10)
    return save_figure(fig, out)


def render_skeleton_frames(
    motion: Motion,
    size: tuple[int, int] = (320, 240),
    fps: float | None = None,
    *,
    azimuth: float = 135.0,
    text: str | None = "human",
) -> np.ndarray:
    """RGB frames (T', H, W, 3) of the skeleton at ``fps`` (default: the motion's), seen from ``azimuth``
    (as the robot's replay), following the person, with the caption ``text``.

    Used for side-by-side videos of the human demonstration and the robot (:mod:`lfdkit.viz.frames`).
    """
    from lfdkit.motion.ops import at_rate
    from lfdkit.viz.frames import Person, skeleton_frames

    m = at_rate(motion, fps or None)
    par = m.parents
    bones = [(int(par[j]), j) for j in range(1, len(par)) if par[j] >= 0] if m.skeleton is not None else []
    return skeleton_frames([Person(m.positions, bones)], size, azimuth=azimuth, text=text)
