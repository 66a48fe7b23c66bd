"""Paper 002, section II: monocular colour-suit video -> part and joint maps -> 2-D pose candidates ->
3-D ambiguity sets -> smoothest path -> robot joint angles.

Deviation from the paper, stated: the smoothest-path search runs over the 3-D pose candidates and
the chosen pose sequence is then retargeted to the robot by IK (joint limits hold by construction),
instead of converting every candidate to robot angles and pruning those outside the limits.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from lfdkit.motion.motion import Motion
from lfdkit.vision.detect import Detector, apply_offsets
from lfdkit.vision.lift import BodyProportions, forearm_cost, lift, sample_candidates, smoothest_path
from lfdkit.vision.render import TRACKED, focal_px
from lfdkit.vision.suit import SuitModel

__all__ = ["track", "lift_sequence", "to_motion", "mpjpe", "truth_in_camera"]

_NEED = ("neck", "l_hip", "r_hip")


def track(
    frames,
    suit: SuitModel,
    *,
    body: BodyProportions | None = None,
    fovy: float = 45.0,
    candidates: int = 1,
    paths: int = 10,
    smooth: float = 1.0,
    leg_depth: bool = True,
    forearm_prior: float = 0.2,
    perspective: bool = True,
    seed: int = 0,
) -> dict[str, Any]:
    """Track a suit video: ``frames`` iterable of (H, W, 3) images.

    Per frame: part and joint maps -> ``candidates`` 2-D poses (the peaks + samples), moved by the suit's
    calibrated joint offsets -> their 3-D ambiguity sets; the peaks are smoothed over time first (Gaussian,
    ``smooth`` frames, 0 = off; centred, so a frame waits ~3 frames, as the path search's commit does);
    the smoothest path over all candidates (``paths`` kept) with the ``forearm_prior`` weight.

    Returns ``poses3d`` (T, J+1, 3) camera coordinates of :data:`TRACKED` + pelvis along the smoothest path,
    ``best3d`` (T, J+1, 3) each frame's best candidate alone (map peaks, first sign choice), ``poses2d``
    (T, J, 2) the peaks, ``missing`` (T, J) joints out of view (a stand-in in ``poses3d``), ``lost`` (frame
    indices without a body), ``candidates_per_frame``, ``wall_s``.
    """
    from lfdkit.errors import InvalidArgument

    if candidates < 1 or paths < 1 or smooth < 0 or forearm_prior < 0:
        raise InvalidArgument(
            f"need candidates >= 1, paths >= 1, smooth >= 0, forearm_prior >= 0; got {candidates}, {paths}, "
            f"{smooth}, {forearm_prior}"
        )
    body = body or BodyProportions()
    det = Detector(suit)
    w, h = suit.size
    focal = focal_px(fovy, h)
    rng = np.random.default_rng(seed)
    samples: list[np.ndarray | None] = []
    lost: list[int] = []
    t0 = time.perf_counter()
    idx = [TRACKED.index(n) for n in _NEED]
    for t, frame in enumerate(frames):
        maps = det.joint_maps(det.part_maps(frame))
        c2 = sample_candidates(maps, TRACKED, candidates, rng)
        if np.isnan(c2[0, idx]).any():
            lost.append(t)
            samples.append(None)
            continue
        samples.append(apply_offsets(np.where(np.isnan(c2), c2[0:1], c2), suit.offsets, TRACKED))
    out = lift_sequence(samples, body, focal, (w / 2, h / 2), paths=paths, smooth=smooth, leg_depth=leg_depth,
                        forearm_prior=forearm_prior, perspective=perspective)  # fmt: skip
    out.update(lost=lost, wall_s=time.perf_counter() - t0)
    return out


def lift_sequence(
    samples: list[np.ndarray | None],
    body: BodyProportions,
    focal: float,
    centre: tuple[float, float],
    *,
    paths: int = 10,
    smooth: float = 1.0,
    leg_depth: bool = True,
    forearm_prior: float = 0.2,
    perspective: bool = True,
) -> dict[str, Any]:
    """2-D pose candidates per frame (list of (N, J, 2) pixels of :data:`TRACKED`, the peaks first; None =
    lost) -> the peaks smoothed over time -> 3-D ambiguity sets -> the smoothest path. The second half of
    :func:`track`, also usable on 2-D joints from elsewhere (e.g. the true ones, to measure the lifting).

    Returns ``poses3d``, ``best3d`` (T, J+1, 3), ``poses2d`` (T, J, 2) the smoothed peaks (NaN where out of
    view), ``missing`` (T, J) joints out of view (their 3-D position is a stand-in: see
    :func:`_fill_missing`), ``candidates_per_frame``."""
    from scipy.ndimage import gaussian_filter1d

    samples = [None if c is None else np.array(c, float) for c in samples]
    ok = [t for t, c in enumerate(samples) if c is not None]
    peaks = np.full((len(samples), len(TRACKED), 2), np.nan)
    if ok:
        peaks[ok] = np.array([samples[t][0] for t in ok])
        if smooth > 0 and len(ok) > 1:
            run = np.split(np.array(ok), np.flatnonzero(np.diff(ok) > 1) + 1)  # smooth within unbroken runs
            for r in run:
                seg = peaks[r]
                filled = seg.copy()  # gaps (a joint out of view) bridged linearly, so they do not pull the rest
                for jj in range(seg.shape[1]):
                    for c in range(2):
                        good = np.isfinite(seg[:, jj, c])
                        if good.any() and not good.all():
                            t = np.arange(len(seg))
                            filled[:, jj, c] = np.interp(t, t[good], seg[good, jj, c])
                sm = gaussian_filter1d(np.nan_to_num(filled), smooth, axis=0, mode="nearest")
                peaks[r] = np.where(np.isnan(seg), np.nan, sm)
        for t in ok:
            samples[t][0] = peaks[t]
    cands = [None if c is None else np.concatenate([lift(p, TRACKED, body, focal, centre, leg_depth=leg_depth, perspective=perspective)
                                                   for p in c]) for c in samples]  # fmt: skip
    poses = np.full((len(cands), len(TRACKED) + 1, 3), np.nan)
    best = np.full_like(poses, np.nan)
    if ok:
        names = TRACKED + ["pelvis"]
        unary = [forearm_cost(cands[t], names, body, forearm_prior) for t in ok] if forearm_prior > 0 else None
        choice, _ = smoothest_path([cands[t] for t in ok], paths, unary)
        for k, t in enumerate(ok):
            poses[t] = cands[t][choice[k]]
            best[t] = cands[t][0]
    missing = np.zeros((len(cands), len(TRACKED)), bool)
    missing[ok] = np.isnan(peaks[ok]).any(axis=2)
    if missing.any():
        _fill_missing(poses, missing, ok, body, peaks, focal, centre)
        _fill_missing(best, missing, ok, body, peaks, focal, centre)
    return {
        "poses3d": poses,
        "best3d": best,
        "poses2d": peaks,
        "missing": missing,
        "candidates_per_frame": float(np.mean([len(cands[t]) for t in ok])) if ok else 0.0,
    }


def _fill_missing(
    P: np.ndarray,
    missing: np.ndarray,
    ok: list[int],
    body: BodyProportions,
    peaks: np.ndarray,
    focal: float,
    centre: tuple[float, float],
) -> None:
    """Joints out of view (``missing`` (T, J)) get a stand-in for the robot, in place: their parent plus
    the nearest seen frame's parent-to-joint vector (earlier first), else the bone hanging straight down.
    They stay listed in ``missing``: a stand-in, not a measurement. A seen joint below a missing one (an
    ankle under an unseen knee) is put back on its own camera ray at its bone's length from the stand-in,
    on the side nearer the last seen direction."""
    from lfdkit.vision.lift import BONES, _on_ray, camera_rays

    names = TRACKED + ["pelvis"]
    j = {n: k for k, n in enumerate(names)}
    for a, b in BONES:  # parents first: a missing knee is filled before its ankle
        jb, ja = j[b], j[a]
        if jb >= len(TRACKED):
            continue
        seen = [t for t in ok if not missing[t, jb] and np.isfinite(P[t, jb]).all()]
        for t in ok:
            if not missing[t, jb] and np.isfinite(P[t, jb]).all():
                continue
            src = max((u for u in seen if u < t), default=None)
            src = min((u for u in seen if u > t), default=None) if src is None else src
            v = P[src, jb] - P[src, ja] if src is not None else np.array([0.0, -body.length(a, b), 0.0])
            if missing[t, jb]:
                P[t, jb] = P[t, ja] + v
            else:  # seen in 2-D, lost in 3-D with its parent
                two = _on_ray(P[t, ja], camera_rays(peaks[t, jb], focal, centre), body.length(a, b))
                P[t, jb] = min(two, key=lambda q: float(np.linalg.norm(q - P[t, ja] - v)))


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
