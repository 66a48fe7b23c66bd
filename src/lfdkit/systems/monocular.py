"""Paper 002, section II: monocular colour-suit video -> part and joint maps -> 2-D pose candidates ->
3-D ambiguity sets -> robot angles (pruned by the joint limits) -> smoothest path -> robot commands.

With a robot (``track(..., robot=...)``), as the paper: every 3-D candidate's arms are converted to the
robot's arm angles in closed form (:class:`lfdkit.robots.arm_angles.ArmAngles`, up to 4 angle sets per
arm), sets outside the joint limits are pruned, and the smoothest path runs over the remaining motor
commands; the legs (the same in every candidate of a frame) are solved by IK when the chosen poses are
retargeted (:func:`robot_trajectory`). Without a robot the path runs over the 3-D poses.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.base import Result
from lfdkit.motion.motion import Motion
from lfdkit.progress import bar
from lfdkit.robots.robot import Robot
from lfdkit.vision.detect import Detector, apply_offsets
from lfdkit.vision.lift import BodyProportions, Floor, forearm_cost, lift, sample_candidates, smoothest_path
from lfdkit.vision.render import TRACKED, focal_px
from lfdkit.vision.suit import SuitModel

__all__ = ["TrackResult", "track", "lift_sequence", "candidate_commands", "robot_trajectory", "to_motion", "mpjpe", "truth_in_camera"]

_NEED = ("neck", "l_hip", "r_hip")
#: elbow bend (rad) below which the upper-arm roll is blended toward rest (see ``ArmAngles.solve``)
ROLL_DAMPING = 0.4


@dataclass(frozen=True)
class TrackResult(Result):
    """A tracked suit video (:func:`track`): T frames, J = :data:`TRACKED` joints.

    poses3d : (T, J+1, 3) m, camera coordinates of the joints + pelvis along the smoothest path
    best3d : (T, J+1, 3) m, each frame's best candidate alone (with a robot: the lowest prior cost within its limits)
    poses2d : (T, J, 2) px, the smoothed map peaks (NaN out of view); missing : (T, J) joints out of view
        (a stand-in in ``poses3d``); lost : frame indices without a body; candidates_per_frame; wall_s : s
    arm_joints, arm_commands (T, A) rad along the path, best_arm_commands (T, A), commands_per_frame,
        pruned_fraction, frames_beyond_limits : with a robot (see :func:`lift_sequence`), else None
    """

    poses3d: np.ndarray
    best3d: np.ndarray
    poses2d: np.ndarray
    missing: np.ndarray
    candidates_per_frame: float
    lost: list[int]
    wall_s: float
    arm_joints: list[str] | None = None
    arm_commands: np.ndarray | None = None
    best_arm_commands: np.ndarray | None = None
    commands_per_frame: float | None = None
    pruned_fraction: float | None = None
    frames_beyond_limits: int | None = None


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
    robot: Robot | None = None,
    limit_tolerance: float = 0.1,
    floor: Floor | None = None,
    elbow_axes: float | None = 60.0,
    separate_arms: bool = True,
    level_ankles: float | None = 0.02,
    downsample: int = 2,
    seed: int = 0,
) -> TrackResult:
    """Track a suit video: ``frames`` iterable of (H, W, 3) images.

    Per frame: part and joint maps -> ``candidates`` 2-D poses (the peaks + samples), moved by the suit's
    calibrated joint offsets -> their 3-D ambiguity sets; the peaks are smoothed over time first (Gaussian,
    ``smooth`` frames, 0 = off; centred, so a frame waits ~3 frames, as the path search's commit does);
    the smoothest path over all candidates (``paths`` kept) with the ``forearm_prior`` weight: over the
    ``robot``'s arm commands when given (see :func:`lift_sequence`), else over the 3-D poses. ``floor``
    (the camera's height and tilt, :class:`lfdkit.vision.lift.Floor`) lets a standing leg be behind the hip.
    An arm bent by at least ``elbow_axes`` degrees in the image has its elbow where the upper arm's and the
    forearm's axes cross (:meth:`lfdkit.vision.detect.Detector.bent_elbows`; None: the map peak always).
    ``separate_arms``: one path per arm with a robot (see :func:`lift_sequence`); ``level_ankles``: without
    a floor, a leg goes behind the hip when that levels the two ankles (see :func:`lfdkit.vision.lift.lift`).
    ``downsample``: the part and joint maps at 1/downsample of the frame's resolution (2: the default, for
    speed; 1: full resolution, lower 3-D error on lossless frames at about a fifth of the frame rate, but
    not through a video codec's halved colour resolution: docs/vision.md).

    Returns ``poses3d`` (T, J+1, 3) camera coordinates of :data:`TRACKED` + pelvis along the smoothest path,
    ``best3d`` (T, J+1, 3) each frame's best candidate alone (map peaks, first sign choice; with a robot
    the lowest prior cost among those within its limits), ``poses2d`` (T, J, 2) the peaks, ``missing``
    (T, J) joints out of view (a stand-in in ``poses3d``), ``lost`` (frame indices without a body),
    ``candidates_per_frame``, ``wall_s``; with a robot also its arm commands (see :func:`lift_sequence`).
    """
    from lfdkit.errors import InvalidArgument

    if candidates < 1 or paths < 1 or smooth < 0 or forearm_prior < 0 or limit_tolerance < 0:
        raise InvalidArgument(
            f"need candidates >= 1, paths >= 1, smooth >= 0, forearm_prior >= 0, limit_tolerance >= 0; got "
            f"{candidates}, {paths}, {smooth}, {forearm_prior}, {limit_tolerance}"
        )
    if elbow_axes is not None and not 0 <= elbow_axes <= 180:
        raise InvalidArgument(f"elbow_axes is a bend in degrees (0-180) or None, got {elbow_axes}")
    if level_ankles is not None and not level_ankles >= 0:
        raise InvalidArgument(f"level_ankles is a height tolerance in metres (>= 0) or None, got {level_ankles}")
    if isinstance(downsample, bool) or not isinstance(downsample, (int, np.integer)) or not 1 <= downsample <= 8:
        raise InvalidArgument(f"downsample is a whole factor 1-8 (1 = full-resolution maps), got {downsample!r}")
    body = body or BodyProportions()
    det = Detector(suit, elbow_axes=elbow_axes, downsample=int(downsample))
    w, h = suit.size
    focal = focal_px(fovy, h)
    rng = np.random.default_rng(seed)
    samples: list[np.ndarray | None] = []
    lost: list[int] = []
    t0 = time.perf_counter()
    idx = [TRACKED.index(n) for n in _NEED]
    n = len(frames) if hasattr(frames, "__len__") else None
    for t, frame in enumerate(bar(frames, total=n, desc="tracking", unit="frame")):
        parts = det.part_maps(frame)
        maps = det.joint_maps(parts)
        c2 = sample_candidates(maps, TRACKED, candidates, rng)
        if np.isnan(c2[0, idx]).any():
            lost.append(t)
            samples.append(None)
            continue
        c2 = apply_offsets(np.where(np.isnan(c2), c2[0:1], c2), suit.offsets, TRACKED)
        for name, x in det.bent_elbows(parts, maps).items():  # the crossing is the joint: no offset
            e = TRACKED.index(name)
            c2[:, e] += x - c2[0, e]  # sampled candidates keep their spread around it
        samples.append(c2)
    out = lift_sequence(samples, body, focal, (w / 2, h / 2), paths=paths, smooth=smooth, leg_depth=leg_depth,
                        forearm_prior=forearm_prior, perspective=perspective, robot=robot,
                        limit_tolerance=limit_tolerance, floor=floor, separate_arms=separate_arms, level_ankles=level_ankles)  # fmt: skip
    return TrackResult(**out, lost=lost, wall_s=time.perf_counter() - t0)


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
    robot: Robot | None = None,
    limit_tolerance: float = 0.1,
    floor: Floor | None = None,
    separate_arms: bool = True,
    level_ankles: float | None = 0.02,
) -> dict[str, Any]:
    """2-D pose candidates per frame (list of (N, J, 2) pixels of :data:`TRACKED`, the peaks first; None =
    lost) -> the peaks smoothed over time -> 3-D ambiguity sets -> the smoothest path. The second half of
    :func:`track`, also usable on 2-D joints from elsewhere (e.g. the true ones, to measure the lifting).

    Returns ``poses3d``, ``best3d`` (T, J+1, 3), ``poses2d`` (T, J, 2) the smoothed peaks (NaN where out of
    view), ``missing`` (T, J) joints out of view (their 3-D position is a stand-in: see
    :func:`_fill_missing`), ``candidates_per_frame``.

    With a ``robot``: each candidate's arm angle sets (:func:`candidate_commands`) within the joint limits
    (widened by ``limit_tolerance`` rad, then clipped) are the path's nodes, distances between motor
    commands its cost, as the paper. Also returns ``arm_joints`` (names), ``arm_commands`` (T, A) rad along
    the path and ``best_arm_commands`` for each frame's best candidate alone (lowest prior cost),
    ``commands_per_frame`` (after pruning), ``pruned_fraction`` (angle sets outside the limits) and
    ``frames_beyond_limits`` (frames where no set was within them: the nearest, clipped, is used).
    ``separate_arms`` (with a robot): one path per arm (:func:`_arm_paths`), else one over both arms'
    combined commands (the paper's formulation; the sum of their steps vs the step of the concatenation).
    ``level_ankles``: see :func:`lfdkit.vision.lift.lift`."""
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
    cands = [None if c is None else np.concatenate([lift(p, TRACKED, body, focal, centre, leg_depth=leg_depth,
                                                         perspective=perspective, floor=floor, level_ankles=level_ankles)
                                                   for p in c]) for c in samples]  # fmt: skip
    poses = np.full((len(cands), len(TRACKED) + 1, 3), np.nan)
    best = np.full_like(poses, np.nan)
    names = TRACKED + ["pelvis"]
    unary = [forearm_cost(cands[t], names, body, forearm_prior) for t in ok]
    extra: dict[str, Any] = {}
    arms = _arms(robot) if robot is not None else []
    if robot is not None and not ok:  # nothing tracked: the same keys, empty
        none = np.full((len(cands), 4 * len(arms)), np.nan)
        extra = {"arm_joints": [j for a in arms for j in a.joints], "arm_commands": none, "best_arm_commands": none,
                 "commands_per_frame": 0.0, "pruned_fraction": 0.0, "frames_beyond_limits": 0}  # fmt: skip
    elif ok and robot is None:
        choice, _ = smoothest_path([cands[t] for t in ok], paths, unary)
        for k, t in enumerate(ok):
            poses[t] = cands[t][choice[k]]
            best[t] = cands[t][0]
    elif ok and separate_arms:
        sizes = np.cumsum([len(cands[t]) for t in ok])[:-1]  # one vectorised solve for the whole sequence
        every = candidate_commands(np.concatenate([cands[t] for t in ok]), arms, robot, limit_tolerance)[0]
        un = [[forearm_cost(cands[t], names, body, forearm_prior, side) for t in ok] for side in "lr"]
        arm = _arm_paths(np.split(every, sizes), un, arms, limit_tolerance, paths)
        n = len(arms[0].joints)
        chosen = np.full((len(cands), 2 * n), np.nan)
        alone = np.full_like(chosen, np.nan)
        for k, t in enumerate(ok):
            (kl, ql), (kr, qr) = arm["path"][0][k], arm["path"][1][k]
            poses[t], chosen[t] = cands[t][_combined(kl, kr)], np.r_[ql, qr]
            (bl, al), (br, ar) = arm["alone"][0][k], arm["alone"][1][k]
            best[t], alone[t] = cands[t][_combined(bl, br)], np.r_[al, ar]
        extra = {
            "arm_joints": [j for a in arms for j in a.joints],
            "arm_commands": chosen,
            "best_arm_commands": alone,
            "commands_per_frame": arm["commands_per_frame"],
            "pruned_fraction": arm["pruned_fraction"],
            "frames_beyond_limits": arm["frames_beyond_limits"],
        }
    elif ok:
        nodes, pruned, beyond = [], [], 0
        sizes = np.cumsum([len(cands[t]) for t in ok])[:-1]  # one vectorised solve for the whole sequence
        every = candidate_commands(np.concatenate([cands[t] for t in ok]), arms, robot, limit_tolerance)
        lo, hi = _arm_limits(arms)
        for k, (cmd, _, excess) in enumerate(zip(*(np.split(x, sizes) for x in every), strict=True)):
            c, pose_of, kept, none_in = _within_limits(cmd, np.arange(len(cmd)), excess, limit_tolerance, lo, hi)
            pruned.append(1.0 - kept)
            beyond += none_in
            nodes.append((c, pose_of, unary[k][pose_of]))
        choice, _ = smoothest_path([c for c, _, _ in nodes], paths, [u for _, _, u in nodes])
        n_arm = nodes[0][0].shape[1]
        chosen = np.full((len(cands), n_arm), np.nan)
        alone = np.full_like(chosen, np.nan)
        for k, t in enumerate(ok):
            cmd, pose_of, u = nodes[k]
            b = int(np.argmin(u))  # each frame's best candidate alone: the lowest prior cost, first on ties
            poses[t], chosen[t] = cands[t][pose_of[choice[k]]], cmd[choice[k]]
            best[t], alone[t] = cands[t][pose_of[b]], cmd[b]
        extra = {
            "arm_joints": [j for a in arms for j in a.joints],
            "arm_commands": chosen,
            "best_arm_commands": alone,
            "commands_per_frame": float(np.mean([len(c) for c, _, _ in nodes])),
            "pruned_fraction": float(np.mean(pruned)),
            "frames_beyond_limits": beyond,
        }
    missing = np.zeros((len(cands), len(TRACKED)), bool)
    missing[ok] = np.isnan(peaks[ok]).any(axis=2)
    if missing.any():
        _fill_missing(poses, missing, ok, body, peaks, focal, centre)
        _fill_missing(best, missing, ok, body, peaks, focal, centre)
        if robot is not None:  # arm angles of the stand-ins, the set nearest the chosen one
            for key, P in (("arm_commands", poses), ("best_arm_commands", best)):
                _refill_commands(extra[key], P, missing, arms, robot, limit_tolerance)
    return {
        "poses3d": poses,
        "best3d": best,
        "poses2d": peaks,
        "missing": missing,
        "candidates_per_frame": float(np.mean([len(cands[t]) for t in ok])) if ok else 0.0,
        **extra,
    }


def _limit_excess(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Angle sets (..., n) rad -> their largest excess over the limits (...); inf where a joint has no
    angle (out of view)."""
    excess = np.max(np.maximum(lo - q, 0) + np.maximum(q - hi, 0), axis=-1)
    return np.where(np.isfinite(excess), excess, np.inf)


def _within_limits(
    q: np.ndarray, cand: np.ndarray, excess: np.ndarray, tol: float, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """One frame's angle sets (R, B, n) of candidates ``cand`` (R,) with their excess (R, B) -> the sets
    within the limits widened by ``tol``, clipped (M, n), the candidate of each (M,), the fraction kept, and
    whether none was within them (then the least-violating ones are used, clipped)."""
    valid = excess <= tol
    kept = float(valid.mean())
    beyond = not valid.any()
    if beyond:
        valid = excess <= excess.min() + 1e-9
    return np.clip(q[valid], lo, hi), np.repeat(cand, q.shape[1])[valid.ravel()], kept, beyond


def _combined(k_left: int, k_right: int) -> int:
    """The candidate with the left arm's 2-D sample and signs of ``k_left`` and the right arm's signs of
    ``k_right`` (:func:`lfdkit.vision.lift.lift` orders a sample's 16 candidates l_elbow, l_wrist, r_elbow,
    r_wrist, most significant first)."""
    return 16 * (k_left // 16) + 4 * ((k_left % 16) // 4) + k_right % 4


def _arm_paths(
    cmds: list[np.ndarray], unary: list[list[np.ndarray]], arms: list, tol: float, paths: int
) -> dict[str, Any]:
    """One smoothest path per arm over its own angle sets: the two arms' front/back choices and angle sets
    are independent, so each arm's path is searched alone (16 nodes per frame instead of 256; the path
    cost is the sum of the two arms' command steps). ``cmds``: per frame (K, 16, 2n) from
    :func:`candidate_commands`; ``unary``: per side (left, right) per frame (K,) the prior cost.

    Measured on the CMU wave: with the paths searched jointly, placing the raised right arm's elbow better
    (:meth:`lfdkit.vision.detect.Detector.bent_elbows`) changed the hanging left arm's commands in every
    frame (MPJPE 0.068 vs 0.051 m searched per arm, where each arm's choice depends on its own joints only).

    Returns ``path`` and ``alone``: per side per frame (candidate index, commands (n,)) along the path /
    each frame's lowest-prior set alone; ``commands_per_frame`` (left x right sets within the limits),
    ``pruned_fraction``, ``frames_beyond_limits`` (frames where an arm had no set within the limits)."""
    lo, hi = _arm_limits(arms)
    n = len(lo) // 2
    out: dict[str, Any] = {"path": [], "alone": []}
    counts, kept = np.ones(len(cmds)), np.ones(len(cmds))
    beyond = np.zeros(len(cmds), bool)
    for s in range(2):
        sl = slice(s * n, (s + 1) * n)
        nodes = []
        for t, cmd in enumerate(cmds):
            K = np.arange(len(cmd))
            rep = K[K % 4 == 0] if s == 0 else K[(K % 16) // 4 == 0]  # one candidate per sample x this arm's signs
            sets = np.arange(0, 16, 4) if s == 0 else np.arange(4)  # one set per this arm's angle set
            q = cmd[np.ix_(rep, sets)][..., sl]  # (R, 4, n)
            c, k_of, frac, none_in = _within_limits(q, rep, _limit_excess(q, lo[sl], hi[sl]), tol, lo[sl], hi[sl])
            kept[t] *= frac
            beyond[t] |= none_in
            counts[t] *= len(c)
            nodes.append((c, k_of, unary[s][t][k_of]))
        choice, _ = smoothest_path([c for c, _, _ in nodes], paths, [u for _, _, u in nodes])
        out["path"].append([(int(k[i]), c[i]) for (c, k, _), i in zip(nodes, choice, strict=True)])
        b = [int(np.argmin(u)) for _, _, u in nodes]  # the lowest prior cost, first on ties
        out["alone"].append([(int(k[i]), c[i]) for (c, k, _), i in zip(nodes, b, strict=True)])
    out.update(
        commands_per_frame=float(counts.mean()),
        pruned_fraction=float(1.0 - kept.mean()),
        frames_beyond_limits=int(beyond.sum()),
    )
    return out


def _arms(robot: Robot) -> list:
    from lfdkit.errors import InvalidArgument
    from lfdkit.robots.arm_angles import ArmAngles

    if robot.kind != "humanoid" or not {"left", "right"} <= set(robot.mapping.get("arms", {})):
        raise InvalidArgument(
            f"imitating a person from video needs a humanoid with two arms; {robot.name!r} is not one"
        )
    return [ArmAngles(robot, side) for side in ("left", "right")]


def _arm_limits(arms: list) -> tuple[np.ndarray, np.ndarray]:
    return np.concatenate([a.lower for a in arms]), np.concatenate([a.upper for a in arms])


def candidate_commands(
    cands: np.ndarray, arms: list, robot: Robot, tol: float = 0.1, roll_damping: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3-D candidates (K, J+1, 3) camera coordinates of :data:`TRACKED` + pelvis -> every arm angle set
    (K, 16, 8) rad [candidate, left set x right set, left arm's 4 then right arm's 4 joints], whether
    each is within the limits widened by ``tol`` (K, 16) and its largest excess over them (K, 16) rad.

    The arms are read in the person's chest frame (lateral from the shoulders, up from the pelvis to the
    neck) and put in the robot's (its forward/left/up axes), so the angles are relative to the chest."""
    from lfdkit.robots.retarget import robot_axes

    roll_damping = ROLL_DAMPING if roll_damping is None else roll_damping
    j = {n: k for k, n in enumerate(TRACKED + ["pelvis"])}
    left = cands[:, j["l_shoulder"]] - cands[:, j["r_shoulder"]]
    left /= np.linalg.norm(left, axis=1, keepdims=True)
    up = cands[:, j["neck"]] - cands[:, j["pelvis"]]
    up -= np.sum(up * left, 1, keepdims=True) * left
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    body = np.stack([np.cross(left, up), left, up], axis=2)  # (K, 3, 3) columns forward, left, up
    to_robot = robot_axes(robot) @ body.transpose(0, 2, 1)  # camera -> robot model frame
    per_side = []
    for arm, side in zip(arms, "lr", strict=True):
        s, e, w = (cands[:, j[f"{side}_{n}"]] for n in ("shoulder", "elbow", "wrist"))
        q = arm.solve(np.einsum("kij,kj->ki", to_robot, e - s), np.einsum("kij,kj->ki", to_robot, w - e),
                      roll_damping=roll_damping)  # fmt: skip
        per_side.append(q)  # (K, 4, 4)
    ql, qr = per_side
    cmd = np.concatenate([np.repeat(ql, 4, axis=1), np.tile(qr, (1, 4, 1))], axis=2)  # (K, 16, 8)
    lo, hi = _arm_limits(arms)
    excess = _limit_excess(cmd, lo, hi)
    return cmd, excess <= tol, excess


def _refill_commands(Q: np.ndarray, P: np.ndarray, missing: np.ndarray, arms: list, robot: Robot, tol: float) -> None:
    """Frames with arm joints out of view: the stand-in poses' angle sets, the one nearest the frame
    before (in place)."""
    lo, hi = _arm_limits(arms)
    arm_joints = {TRACKED.index(f"{s}_{n}") for s in "lr" for n in ("shoulder", "elbow", "wrist")}
    for t in np.flatnonzero(missing[:, sorted(arm_joints)].any(axis=1)):
        if not np.isfinite(P[t]).all():
            continue
        cmd, valid, excess = candidate_commands(P[t][None], arms, robot, tol)
        ref = Q[t - 1] if t > 0 and np.isfinite(Q[t - 1]).all() else np.nan_to_num(Q[t])
        c = np.clip(cmd[0], lo, hi)
        cost = np.linalg.norm(c - ref, axis=1) + 1e3 * ~valid[0]
        Q[t] = c[int(np.argmin(cost))]


def robot_trajectory(res: dict[str, Any], robot: Robot, fps: float = 30.0, which: str = "path"):
    """:func:`track`'s result -> the robot's ``JointTrajectory`` over the tracked (not lost) frames: the
    chosen poses retargeted (``full``: legs, torso, head by IK), the arms set to the path's closed-form
    angles when the result has them. ``which`` = ``path`` or ``best`` (each frame's best candidate)."""
    from lfdkit.errors import InvalidArgument
    from lfdkit.robots.retarget import retarget

    if which not in ("path", "best"):
        raise InvalidArgument(f"which must be 'path' or 'best', got {which!r}")
    P = res["poses3d" if which == "path" else "best3d"]
    ok = np.isfinite(P).all(axis=(1, 2))
    rr = retarget(to_motion(P[ok], fps), robot, mode="full", fps=fps)
    key = "arm_commands" if which == "path" else "best_arm_commands"
    if key in res:
        q = rr.trajectory.positions
        q[:, [rr.trajectory.joints.index(n) for n in res["arm_joints"]]] = res[key][ok]
    return rr.trajectory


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
