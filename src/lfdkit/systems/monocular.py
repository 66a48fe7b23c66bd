"""Paper 002, section II: monocular colour-suit video -> part and joint maps -> 2-D pose candidates ->
3-D ambiguity sets -> smoothest path -> robot joint angles (work in progress, issue 7).

Deviation from the paper, stated: the smoothest-path search runs over the 3-D pose candidates and
the chosen pose sequence is then retargeted to the robot by IK (joint limits hold by construction),
instead of converting every candidate to robot angles and pruning those outside the limits.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from lfdkit.motion.motion import Motion
from lfdkit.vision.detect import Detector
from lfdkit.vision.lift import BodyProportions, lift, sample_candidates, smoothest_path
from lfdkit.vision.render import TRACKED
from lfdkit.vision.suit import SuitModel

__all__ = ["track", "to_motion", "mpjpe", "truth_in_camera"]

_NEED = ("neck", "l_hip", "r_hip")


def track(
    frames,
    suit: SuitModel,
    *,
    body: BodyProportions | None = None,
    fovy: float = 45.0,
    candidates: int = 8,
    paths: int = 10,
    seed: int = 0,
) -> dict[str, Any]:
    """Track a suit video: ``frames`` iterable of (H, W, 3) images.

    Returns ``poses3d`` (T, J+1, 3) camera coordinates of :data:`TRACKED` + pelvis along the smoothest path,
    ``best3d`` (T, J+1, 3) each frame's best candidate alone (map peaks, first sign choice), ``poses2d``
    (T, J, 2) the peaks, ``lost`` (frame indices without a body), ``candidates_per_frame``, ``wall_s``.
    """
    body = body or BodyProportions()
    det = Detector(suit)
    w, h = suit.size
    focal = 0.5 * h / np.tan(np.deg2rad(fovy) / 2)
    rng = np.random.default_rng(seed)
    cands, peaks, lost = [], [], []
    t0 = time.perf_counter()
    idx = [TRACKED.index(n) for n in _NEED]
    for t, frame in enumerate(frames):
        maps = det.joint_maps(det.part_maps(frame))
        c2 = sample_candidates(maps, TRACKED, candidates, rng)
        if np.isnan(c2[0, idx]).any():
            lost.append(t)
            cands.append(None)
            peaks.append(np.full((len(TRACKED), 2), np.nan))
            continue
        c2 = np.where(np.isnan(c2), c2[0:1], c2)  # a joint with no mass keeps the peak's NaN for all
        sets = [lift(p, TRACKED, body, focal, (w / 2, h / 2)) for p in c2]
        cands.append(np.concatenate(sets))
        peaks.append(c2[0])
    ok = [t for t, c in enumerate(cands) if c is not None]
    poses = np.full((len(cands), len(TRACKED) + 1, 3), np.nan)
    best = np.full_like(poses, np.nan)
    if ok:
        choice, _ = smoothest_path([cands[t] for t in ok], paths)
        for k, t in enumerate(ok):
            poses[t] = cands[t][choice[k]]
            best[t] = cands[t][0]
    return {
        "poses3d": poses,
        "best3d": best,
        "poses2d": np.array(peaks),
        "lost": lost,
        "candidates_per_frame": float(np.mean([len(c) for c in cands if c is not None])) if ok else 0.0,
        "wall_s": time.perf_counter() - t0,
    }


def to_motion(poses3d: np.ndarray, fps: float) -> Motion:
    """Camera-coordinate poses (T, J+1, 3) -> a marker Motion (z up, landmark-named joints) for retargeting."""
    P = np.asarray(poses3d, float)
    world = np.stack([-P[..., 2], -P[..., 0], P[..., 1]], axis=-1)  # x away from the camera, z up
    world[..., 2] -= np.nanmin(world[..., 2]) - 0.08  # ankles ~8 cm above the floor
    names = TRACKED + ["pelvis"]
    # the retargeter's torso landmark: between pelvis and neck
    torso = 0.5 * (world[:, names.index("pelvis")] + world[:, names.index("neck")])
    return Motion(positions=np.concatenate([world, torso[:, None]], axis=1), joints=names + ["torso"], fps=fps,
                  source={"format": "monocular"})  # fmt: skip


def truth_in_camera(truth: dict) -> np.ndarray:
    """Renderer ground truth (``SuitRenderer.truth()`` or its .npz) -> camera-coordinate joints (T, J+1, 3)
    of :data:`TRACKED` + pelvis (mid-hips), the layout :func:`track` returns."""
    cam = (np.asarray(truth["joints3d"]) - truth["cam_pos"]) @ truth["cam_R"]
    i = {n: k for k, n in enumerate(TRACKED)}
    return np.concatenate([cam, 0.5 * (cam[:, i["l_hip"]] + cam[:, i["r_hip"]])[:, None]], axis=1)


def mpjpe(poses3d: np.ndarray, truth3d_cam: np.ndarray) -> float:
    """Mean per-joint position error (m) after aligning the pelvis (last joint), over tracked frames."""
    a = poses3d - poses3d[:, -1:]
    b = truth3d_cam - truth3d_cam[:, -1:]
    e = np.linalg.norm(a - b, axis=2)
    return float(np.nanmean(e))
