"""CSV export: one row per frame, columns ``time_s`` then ``<joint>_x, <joint>_y, <joint>_z`` in metres."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfdkit.motion.motion import Motion

__all__ = ["write_motion_csv"]


def write_motion_csv(motion: Motion, path: str | Path) -> None:
    cols = ["time_s"] + [f"{j}_{a}" for j in motion.joints for a in "xyz"]
    t = np.arange(motion.n_frames) / motion.fps
    data = np.column_stack([t, motion.positions.reshape(motion.n_frames, -1)])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.6f")
