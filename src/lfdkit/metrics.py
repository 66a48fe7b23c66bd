"""Shared metrics: joint RMSE, variance-weighted SSE (paper 000, Eq. 14), latency percentiles, MPJPE."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

__all__ = ["joint_rmse_deg", "weighted_sse", "latency_ms", "mpjpe"]


def joint_rmse_deg(Q: np.ndarray, Q_ref: np.ndarray) -> float:
    """Root-mean-square joint-angle error over frames and joints, degrees. Q, Q_ref: (T, n) radians."""
    return float(np.rad2deg(np.sqrt(np.mean((np.asarray(Q) - np.asarray(Q_ref)) ** 2))))


def weighted_sse(est: np.ndarray, true: np.ndarray, var: np.ndarray) -> np.ndarray:
    """Per-frame sum over DOFs of squared errors divided by each DOF's variance (Eq. 14), shape (T,)."""
    v = np.where(np.asarray(var) > 1e-12, var, 1.0)
    return np.sum((np.asarray(est) - np.asarray(true)) ** 2 / v, axis=1)


def latency_ms(
    fn: Callable[[np.ndarray], object], frames: np.ndarray, warmup: int = 20, passes: int = 1
) -> dict[str, float]:
    """Per-call latency of ``fn(frame)`` over ``passes`` runs through ``frames`` (after ``warmup`` calls):
    p50, p99, mean in ms. With few frames, more passes give a p99 that is not just the slowest call."""
    for f in frames[: min(warmup, len(frames))]:
        fn(f)
    ts = np.empty(len(frames) * passes)
    i = 0
    for _ in range(passes):
        for f in frames:
            t = time.perf_counter()
            fn(f)
            ts[i] = time.perf_counter() - t
            i += 1
    ts *= 1e3
    return {"p50": float(np.percentile(ts, 50)), "p99": float(np.percentile(ts, 99)), "mean": float(ts.mean())}


def mpjpe(poses3d: np.ndarray, truth3d_cam: np.ndarray) -> float:
    """Mean per-joint position error (m) of poses (T, J, 3) against the truth (T, J, 3), after aligning the
    pelvis (the last joint), over the tracked (finite) entries."""
    a = poses3d - poses3d[:, -1:]
    b = truth3d_cam - truth3d_cam[:, -1:]
    e = np.linalg.norm(a - b, axis=2)
    return float(np.nanmean(e))
