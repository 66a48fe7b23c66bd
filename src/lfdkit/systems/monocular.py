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
from lfdkit.errors import InvalidArgument
from lfdkit.metrics import mpjpe
from lfdkit.motion.motion import Motion
from lfdkit.progress import bar
from lfdkit.robots.arm_commands import (
    arm_limits,
    arm_paths,
    arm_solvers,
    candidate_commands,
    combined_candidate,
    refill_commands,
    within_limits,
)
from lfdkit.robots.robot import Robot
from lfdkit.systems.monocular_config import TrackerConfig, _config  # noqa: F401  (re-exported)
from lfdkit.vision.detect import HIDEABLE, Detector, apply_offsets, body_axes
from lfdkit.vision.lift import (
    ARM_JOINTS,
    BodyProportions,
    Floor,
    bridge_hidden,
    fill_missing,
    forearm_cost,
    lift,
    sample_candidates,
    smooth_peaks,
    smoothest_path,
)
from lfdkit.vision.pose_prior import PosePrior
from lfdkit.vision.render import TRACKED, focal_px, truth_in_camera
from lfdkit.vision.suit import SuitModel

__all__ = [
    "TrackerConfig",
    "TrackResult",
    "track",
    "Detections",
    "detect_frames",
    "detect_sequence",
    "lift_sequence",
    "smooth_chosen",
    "robot_trajectory",
    "to_motion",
    "mpjpe",
    "truth_in_camera",
]

_NEED = ("neck", "l_hip", "r_hip")
#: the joints of a lifted candidate: the tracked ones, then the pelvis
_NAMES = TRACKED + ["pelvis"]


@dataclass(frozen=True)
class TrackResult(Result):
    """A tracked suit video (:func:`track`): T frames, J = :data:`TRACKED` joints.

    poses3d : (T, J+1, 3) m, camera coordinates of the joints + pelvis along the smoothest path
    best3d : (T, J+1, 3) m, each frame's best candidate alone (with a robot: the lowest prior cost within its limits)
    poses2d : (T, J, 2) px, the smoothed map peaks (NaN out of view); missing : (T, J) joints out of view
        (a stand-in in ``poses3d``); hidden : (T, J) joints hidden behind the body, bridged over time
        (``TrackerConfig.hidden_evidence``); lost : frame indices without a body; candidates_per_frame; wall_s : s
    turn : (T,) sin of the torso's turn from the image plane, > 0 the left side nearer (0: in the plane)
    arm_joints, arm_commands (T, A) rad along the path, best_arm_commands (T, A), commands_per_frame,
        pruned_fraction, frames_beyond_limits : with a robot (see :func:`lift_sequence`), else None
    """

    poses3d: np.ndarray
    best3d: np.ndarray
    poses2d: np.ndarray
    missing: np.ndarray
    candidates_per_frame: float
    turn: np.ndarray
    hidden: np.ndarray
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
    config: TrackerConfig | None = None,
    body: BodyProportions | None = None,
    fovy: float = 45.0,
    robot: Robot | None = None,
    floor: Floor | None = None,
    prior: PosePrior | None = None,
    **settings: Any,
) -> TrackResult:
    """Track a suit video (``frames``: an iterable of (H, W, 3) images) with ``config`` (:class:`TrackerConfig`,
    ``settings`` changing some of it, e.g. ``downsample=1``).

    Per frame: part and joint maps -> ``candidates`` 2-D poses (the peaks + samples), moved by the suit's
    calibrated joint offsets -> their 3-D ambiguity sets; the peaks are smoothed over time first (centred,
    so a frame waits ~3 frames, as the path search's commit does); the smoothest path over all candidates:
    over the ``robot``'s arm commands when given (see :func:`lift_sequence`), else over the 3-D poses.
    ``body``: the performer's proportions (default: the paper's); ``fovy``: the camera's vertical field of
    view (deg); ``floor`` (the camera's height and tilt, :class:`lfdkit.vision.lift.Floor`) lets a standing
    leg be behind the hip; ``prior`` (:class:`lfdkit.vision.pose_prior.PosePrior`) chooses the legs' and
    weighs the arms' front/back solutions (see :func:`lift_sequence`).
    """
    cfg = _config(config, settings)
    t0 = time.perf_counter()
    samples, lost, side, evidence = detect_sequence(frames, suit, config=cfg)
    w, h = suit.size
    out = lift_sequence(samples, body or BodyProportions(), focal_px(fovy, h), (w / 2, h / 2), config=cfg,
                        robot=robot, floor=floor, prior=prior, near_side=side, evidence=evidence)  # fmt: skip
    return TrackResult(**out, lost=lost, wall_s=time.perf_counter() - t0)


@dataclass(frozen=True)
class Detections:
    """A video's 2-D detections before the suit's joint offsets (:func:`detect_frames`), T frames, J =
    :data:`TRACKED`.

    peaks : per frame the candidates (N, J, 2) px, the map peaks first (NaN: out of view), or None = lost
    elbows : per frame, elbow -> its limbs' axes' crossing (2,) px where the arm is bent (the joint itself:
        no offset applies; :meth:`lfdkit.vision.detect.Detector.bent_elbows`)
    lost : the lost frames' indices; near_side : (T,) :meth:`lfdkit.vision.detect.Detector.near_side`, NaN
        where lost; evidence : (T, J) :attr:`lfdkit.vision.detect.JointMaps.evidence`, NaN where lost or for
        joints without one (the head, the patches)
    """

    peaks: list[np.ndarray | None]
    elbows: list[dict[str, np.ndarray]]
    lost: list[int]
    near_side: np.ndarray
    evidence: np.ndarray

    def placed(self, offsets: dict[str, tuple[float, float]]) -> list[np.ndarray | None]:
        """The candidates per frame moved by joint ``offsets`` (a suit's, :func:`lfdkit.vision.detect.apply_offsets`),
        bent elbows at their limbs' crossing (sampled candidates keep their spread around it); new arrays."""
        out: list[np.ndarray | None] = []
        for c, elbows in zip(self.peaks, self.elbows, strict=True):
            if c is None:
                out.append(None)
                continue
            c2 = apply_offsets(np.where(np.isnan(c), c[0:1], c), offsets, TRACKED)
            for name, x in elbows.items():
                e = TRACKED.index(name)
                c2[:, e] += x - c2[0, e]
            out.append(c2)
        return out


def detect_frames(frames, suit: SuitModel, *, config: TrackerConfig | None = None, **settings: Any) -> Detections:
    """Per frame (an iterable of (H, W, 3) images) the part and joint maps -> ``candidates`` 2-D poses of
    :data:`TRACKED` (the peaks first) before the joint offsets, the bent elbows' crossings, the near side and
    the joints' evidence (:class:`Detections`). :func:`detect_sequence` places them with the suit's offsets."""
    cfg = _config(config, settings)
    det = Detector(suit, elbow_axes=cfg.elbow_axes, downsample=int(cfg.downsample))
    rng = np.random.default_rng(cfg.seed)
    peaks: list[np.ndarray | None] = []
    elbows: list[dict[str, np.ndarray]] = []
    lost: list[int] = []
    side: list[float] = []
    evidence: list[np.ndarray] = []
    no_evidence = np.full(len(TRACKED), np.nan)
    idx = [TRACKED.index(n) for n in _NEED]
    n = len(frames) if hasattr(frames, "__len__") else None
    for t, frame in enumerate(bar(frames, total=n, desc="tracking", unit="frame")):
        parts = det.part_maps(frame)
        maps = det.joint_maps(parts)
        c2 = sample_candidates(maps, TRACKED, cfg.candidates, rng)
        if np.isnan(c2[0, idx]).any():
            lost.append(t)
            peaks.append(None)
            elbows.append({})
            side.append(float("nan"))
            evidence.append(no_evidence)
            continue
        peaks.append(c2)
        elbows.append(det.bent_elbows(parts, maps))
        side.append(det.near_side(parts))
        evidence.append(np.array([maps.evidence.get(j, np.nan) for j in TRACKED]))
    return Detections(peaks, elbows, lost, np.array(side, float), np.array(evidence, float).reshape(-1, len(TRACKED)))


def detect_sequence(
    frames, suit: SuitModel, *, config: TrackerConfig | None = None, **settings: Any
) -> tuple[list[np.ndarray | None], list[int], np.ndarray, np.ndarray]:
    """The first half of :func:`track`: :func:`detect_frames` placed with the suit's calibrated joint offsets
    -> (the candidates per frame, (N, J, 2) px of :data:`TRACKED`, the peaks first, None where the body is
    lost; the lost frames' indices; the near side per frame (T,); the joints' evidence (T, J): see
    :class:`Detections`); :func:`lift_sequence` takes the candidates, the near side and the evidence."""
    d = detect_frames(frames, suit, config=config, **settings)
    return d.placed(suit.offsets), d.lost, d.near_side, d.evidence


def lift_sequence(
    samples: list[np.ndarray | None],
    body: BodyProportions,
    focal: float,
    centre: tuple[float, float],
    *,
    config: TrackerConfig | None = None,
    robot: Robot | None = None,
    floor: Floor | None = None,
    prior: PosePrior | None = None,
    near_side: np.ndarray | None = None,
    evidence: np.ndarray | None = None,
    **settings: Any,
) -> dict[str, Any]:
    """2-D pose candidates per frame (list of (N, J, 2) pixels of :data:`TRACKED`, the peaks first; None =
    lost) -> the peaks smoothed over time -> 3-D ambiguity sets -> the smoothest path. The second half of
    :func:`track`, also usable on 2-D joints from elsewhere (e.g. the true ones, to measure the lifting).
    With ``evidence`` ((T, J), from :func:`detect_sequence`) the arm joints (:data:`lfdkit.vision.detect.HIDEABLE`)
    whose evidence is below ``hidden_evidence`` are hidden behind the body and bridged over time first
    (:func:`lfdkit.vision.lift.bridge_hidden`; returned as ``hidden`` (T, J)).

    Returns ``poses3d``, ``best3d`` (T, J+1, 3), ``poses2d`` (T, J, 2) the smoothed peaks (NaN where out of
    view), ``missing`` (T, J) joints out of view (their 3-D position is a stand-in: see
    :func:`_fill_missing`), ``candidates_per_frame``, ``turn`` (T,) the torso's turn (sin; 0 in the plane).

    With a ``robot``: each candidate's arm angle sets (:func:`candidate_commands`) within the joint limits
    (widened by ``limit_tolerance`` rad, then clipped) are the path's nodes, distances between motor
    commands its cost, as the paper. Also returns ``arm_joints`` (names), ``arm_commands`` (T, A) rad along
    the path and ``best_arm_commands`` for each frame's best candidate alone (lowest prior cost),
    ``commands_per_frame`` (after pruning), ``pruned_fraction`` (angle sets outside the limits) and
    ``frames_beyond_limits`` (frames where no set was within them: the nearest, clipped, is used).
    ``separate_arms`` (with a robot): one path per arm (:func:`arm_paths`), else one over both arms'
    combined commands (the paper's formulation; the sum of their steps vs the step of the concatenation).
    ``level_ankles``: see :func:`lfdkit.vision.lift.lift`. With a pose ``prior``: each leg's solution is the
    one the prior finds most likely (:func:`lfdkit.vision.lift.lift`) and each arm candidate's cost under
    the prior's marginal over that arm, times ``prior_weight``, joins its path cost. ``smooth3d``: the path's
    poses (relative to the pelvis) and arm commands smoothed over time (``best3d`` and ``best_arm_commands``
    stay each frame's own choice). ``near_side`` ((T,), from :func:`detect_sequence`; None: unknown, the
    torso parallel to the image plane) names the side nearer the camera, the hip line's foreshortening the
    size of the torso's turn (:func:`_turns`; with ``turn_torso`` set). The settings are ``config``'s (:class:`TrackerConfig`) with ``settings`` changed."""
    cfg = _config(config, settings)
    if prior is not None and list(prior.names) != _NAMES:
        raise InvalidArgument(f"the pose prior's joints {prior.names} are not the tracked ones {_NAMES}")
    paths, smooth, leg_depth, forearm_prior = cfg.paths, cfg.smooth, cfg.leg_depth, cfg.forearm_prior
    perspective, limit_tolerance, separate_arms, level_ankles = (
        cfg.perspective, cfg.limit_tolerance, cfg.separate_arms, cfg.level_ankles)  # fmt: skip

    samples = [None if c is None else np.array(c, float) for c in samples]
    ok = [t for t, c in enumerate(samples) if c is not None]
    hidden = np.zeros((len(samples), len(TRACKED)), bool)
    if evidence is not None and cfg.hidden_evidence is not None:
        ev = np.asarray(evidence, float)
        if ev.shape != hidden.shape:
            raise InvalidArgument(f"evidence must be (frames, joints) = {hidden.shape}, got {ev.shape}")
        arm = np.isin(TRACKED, HIDEABLE)
        hidden = bridge_hidden(samples, arm & (np.nan_to_num(ev, nan=np.inf) < cfg.hidden_evidence))
    peaks = smooth_peaks(samples, len(TRACKED), smooth)
    turn = _turns(samples, near_side, ok, cfg.turn_torso, cfg.turn_side)
    cands = [None if c is None else np.concatenate([lift(p, TRACKED, body, focal, centre, leg_depth=leg_depth,
                                                         perspective=perspective, floor=floor, level_ankles=level_ankles,
                                                         prior=prior, turn=turn[t])
                                                   for p in c]) for t, c in enumerate(samples)]  # fmt: skip
    poses = np.full((len(cands), len(TRACKED) + 1, 3), np.nan)
    best = np.full_like(poses, np.nan)
    names = TRACKED + ["pelvis"]
    arm_prior = _arm_prior([cands[t] for t in ok], body, prior, cfg, floor)  # per side, per tracked frame (K,)
    extra: dict[str, Any] = {}
    arms = arm_solvers(robot) if robot is not None else []
    if robot is not None and not ok:  # nothing tracked: the same keys, empty
        none = np.full((len(cands), 4 * len(arms)), np.nan)
        extra = {"arm_joints": [j for a in arms for j in a.joints], "arm_commands": none, "best_arm_commands": none,
                 "commands_per_frame": 0.0, "pruned_fraction": 0.0, "frames_beyond_limits": 0}  # fmt: skip
    elif ok and robot is None:
        unary = [forearm_cost(cands[t], names, body, forearm_prior) + arm_prior["l"][k] + arm_prior["r"][k]
                 for k, t in enumerate(ok)]  # fmt: skip
        choice, _ = smoothest_path([cands[t] for t in ok], paths, unary)
        for k, t in enumerate(ok):
            poses[t] = cands[t][choice[k]]
            best[t] = cands[t][0]
    elif ok and separate_arms:
        un = [[forearm_cost(cands[t], names, body, forearm_prior, side) + arm_prior[side][k] for k, t in enumerate(ok)]
              for side in "lr"]  # fmt: skip
        extra = _per_arm_paths(cands, ok, un, arms, robot, cfg, poses, best)
    elif ok:
        unary = [forearm_cost(cands[t], names, body, forearm_prior) + arm_prior["l"][k] + arm_prior["r"][k]
                 for k, t in enumerate(ok)]  # fmt: skip
        extra = _combined_arm_path(cands, ok, unary, arms, robot, cfg, poses, best)
    missing = np.zeros((len(cands), len(TRACKED)), bool)
    missing[ok] = np.isnan(peaks[ok]).any(axis=2)
    if missing.any():
        fill_missing(poses, missing, ok, body, peaks, focal, centre)
        fill_missing(best, missing, ok, body, peaks, focal, centre)
        if robot is not None:  # arm angles of the stand-ins, the set nearest the chosen one
            for key, P in (("arm_commands", poses), ("best_arm_commands", best)):
                refill_commands(extra[key], P, missing, arms, robot, limit_tolerance, names=_NAMES)
    if cfg.smooth3d > 0 and ok:  # after the stand-ins: they move with their parents; ``best`` stays each frame's own
        smooth_chosen([poses], [extra.get("arm_commands")], ok, cfg.smooth3d)
    return {
        "poses3d": poses,
        "best3d": best,
        "poses2d": peaks,
        "missing": missing,
        "candidates_per_frame": float(np.mean([len(cands[t]) for t in ok])) if ok else 0.0,
        "turn": turn,
        "hidden": hidden,
        **extra,
    }


#: frames (Gaussian sigma) over which the torso's turn and the near-side cue are smoothed: a walk's legs
#: cross for a few frames, when single frames can say the opposite side
TURN_FRAMES = 5.0
#: the percentile of a sequence's hip-line-to-torso image ratio taken as its width seen square on
SQUARE_ON_PERCENTILE = 95.0
#: frames of the median filters that keep short detection spikes out of the turn and its reference
SPIKE_FRAMES = 9


def _turns(samples: list[np.ndarray | None], near_side: np.ndarray | None, ok: list[int],
           turn_cos: float | None, turn_side: float = 0.0) -> np.ndarray:  # fmt: skip
    """Per frame (T,) the torso's turn for :func:`lfdkit.vision.lift.lift` (sin(phi), > 0 the left side
    nearer; 0: in the image plane). cos(phi) = the hip line's image length over the torso's, relative to
    the same ratio seen square on (its :data:`SQUARE_ON_PERCENTILE` percentile over the sequence; both
    lengths median-filtered over :data:`SPIKE_FRAMES` first: a hip line
    is never longer in the image than square on; relative, so the detector's bias on the hips' width, a
    tenth narrower, cancels); the turn's size and ``near_side`` each smoothed over :data:`TURN_FRAMES` within
    every unbroken run of the tracked frames ``ok``, the size with the near side's sign, and 0 where cos(phi)
    >= ``turn_cos`` (near square on a pixel of the hips' width is tens of degrees; None: never turned) or
    where the smoothed near side is weaker than ``turn_side`` (the second, independent sign of a turn: the
    far side's limbs hidden). A sequence that is never square on to the camera is read as square on where
    it is widest."""
    out = np.zeros(len(samples))
    if near_side is None or turn_cos is None or len(ok) < 2:
        return out
    side = np.asarray(near_side, float)
    if side.shape != (len(samples),):
        raise InvalidArgument(f"near_side must have one value per frame ({len(samples)}), got shape {side.shape}")
    from scipy.ndimage import median_filter

    P = np.array([samples[t][0] for t in ok])
    lh, rh = P[:, TRACKED.index("l_hip")], P[:, TRACKED.index("r_hip")]
    torso = body_axes(P, TRACKED)[2]  # the torso's image length
    good = np.isfinite(torso) & (torso > 0)
    if not good.any():
        return out
    # median-filtered over SPIKE_FRAMES: a few frames where the neck or a hip is misplaced (the neck's map
    # pulled up by a hand raised beside the head, seen through a video codec) would otherwise read as a turn
    # or set the square-on reference
    torso = median_filter(np.where(good, torso, np.median(torso[good])), size=SPIKE_FRAMES, mode="nearest")
    ratio = median_filter(np.linalg.norm(lh - rh, axis=1) / torso, size=SPIKE_FRAMES, mode="nearest")
    cos = np.minimum(ratio / np.percentile(ratio, SQUARE_ON_PERCENTILE), 1.0)
    for r in np.split(np.arange(len(ok)), np.flatnonzero(np.diff(ok) > 1) + 1):
        frames = np.array(ok)[r]
        c = np.clip(np.nan_to_num(_nan_gaussian(cos[r][:, None], TURN_FRAMES)[:, 0], nan=1.0), 0.0, 1.0)
        near = np.nan_to_num(_nan_gaussian(side[frames][:, None], TURN_FRAMES)[:, 0])
        turned = (c < turn_cos) & (np.abs(near) >= turn_side)  # no side (0) gives no sign, so no turn
        out[frames] = np.where(turned, np.sqrt(1.0 - c**2) * np.sign(near), 0.0)
    return out


def _arm_prior(cands: list[np.ndarray], body: BodyProportions, prior: PosePrior | None, cfg: TrackerConfig,
               floor: Floor | None) -> dict[str, list[np.ndarray]]:  # fmt: skip
    """Per side, per frame, each candidate's ((K, J', 3) per frame) cost under the prior's marginal over that
    arm, times ``prior_weight`` ((K,) per frame; zeros without a prior): one call over every frame."""
    if prior is None or cfg.prior_weight == 0 or not cands:
        return {side: [np.zeros(len(c)) for c in cands] for side in "lr"}
    up = (0.0, 1.0, 0.0) if floor is None else floor.up
    every, sizes = np.concatenate(cands), np.cumsum([len(c) for c in cands])[:-1]
    return {side: np.split(cfg.prior_weight * prior.cost(every, body.torso_m, up, joints=ARM_JOINTS[side]), sizes)
            for side in "lr"}  # fmt: skip


def smooth_chosen(poses: list[np.ndarray], commands: list[np.ndarray | None], ok: list[int], sigma: float) -> None:
    """Poses ((T, J', 3) each; relative to their pelvis, the last joint, which stays) and command arrays
    ((T, A) each, or None) smoothed over time by a Gaussian of ``sigma`` frames within each unbroken run of
    the tracked frames ``ok``, in place (the commands stay within the limits: a weighted mean of them). A
    NaN entry (a joint out of view, filled in later) stays NaN and takes no part in its neighbours' means."""
    for r in np.split(np.array(ok), np.flatnonzero(np.diff(ok) > 1) + 1):
        if len(r) < 2:
            continue
        for P in poses:
            P[r] = _nan_gaussian(P[r] - P[r, -1:], sigma) + P[r, -1:]
        for q in commands:
            if q is not None:
                q[r] = _nan_gaussian(q[r], sigma)


def _nan_gaussian(x: np.ndarray, sigma: float) -> np.ndarray:
    """A Gaussian filter along axis 0 over the finite entries only (normalised convolution); NaN stays NaN."""
    from scipy.ndimage import gaussian_filter1d

    good = np.isfinite(x)
    num = gaussian_filter1d(np.where(good, x, 0.0), sigma, axis=0, mode="nearest")
    den = gaussian_filter1d(good.astype(float), sigma, axis=0, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(good, num / den, np.nan)


def _per_arm_paths(cands, ok, unary_lr, arms, robot, cfg, poses, best) -> dict[str, Any]:
    """One smoothest path per arm over the candidates' arm-angle sets (fills ``poses``/``best`` in place)."""
    sizes = np.cumsum([len(cands[t]) for t in ok])[:-1]  # one vectorised solve for the whole sequence
    every = candidate_commands(np.concatenate([cands[t] for t in ok]), arms, robot, cfg.limit_tolerance,
                               names=_NAMES)[0]  # fmt: skip
    arm = arm_paths(np.split(every, sizes), unary_lr, arms, cfg.limit_tolerance, cfg.paths)
    n = len(arms[0].joints)
    chosen = np.full((len(cands), 2 * n), np.nan)
    alone = np.full_like(chosen, np.nan)
    for k, t in enumerate(ok):
        (kl, ql), (kr, qr) = arm["path"][0][k], arm["path"][1][k]
        poses[t], chosen[t] = cands[t][combined_candidate(kl, kr)], np.r_[ql, qr]
        (bl, al), (br, ar) = arm["alone"][0][k], arm["alone"][1][k]
        best[t], alone[t] = cands[t][combined_candidate(bl, br)], np.r_[al, ar]
    return {"arm_joints": [j for a in arms for j in a.joints], "arm_commands": chosen, "best_arm_commands": alone,
            "commands_per_frame": arm["commands_per_frame"], "pruned_fraction": arm["pruned_fraction"],
            "frames_beyond_limits": arm["frames_beyond_limits"]}  # fmt: skip


def _combined_arm_path(cands, ok, unary, arms, robot, cfg, poses, best) -> dict[str, Any]:
    """One smoothest path over both arms' combined commands (the paper's formulation), within the limits."""
    nodes, pruned, beyond = [], [], 0
    sizes = np.cumsum([len(cands[t]) for t in ok])[:-1]  # one vectorised solve for the whole sequence
    every = candidate_commands(np.concatenate([cands[t] for t in ok]), arms, robot, cfg.limit_tolerance, names=_NAMES)
    lo, hi = arm_limits(arms)
    for k, (cmd, _, excess) in enumerate(zip(*(np.split(x, sizes) for x in every), strict=True)):
        c, pose_of, kept, none_in = within_limits(cmd, np.arange(len(cmd)), excess, cfg.limit_tolerance, lo, hi)
        pruned.append(1.0 - kept)
        beyond += none_in
        nodes.append((c, pose_of, unary[k][pose_of]))
    choice, _ = smoothest_path([c for c, _, _ in nodes], cfg.paths, [u for _, _, u in nodes])
    n_arm = nodes[0][0].shape[1]
    chosen = np.full((len(cands), n_arm), np.nan)
    alone = np.full_like(chosen, np.nan)
    for k, t in enumerate(ok):
        cmd, pose_of, u = nodes[k]
        b = int(np.argmin(u))  # each frame's best candidate alone: the lowest prior cost, first on ties
        poses[t], chosen[t] = cands[t][pose_of[choice[k]]], cmd[choice[k]]
        best[t], alone[t] = cands[t][pose_of[b]], cmd[b]
    return {"arm_joints": [j for a in arms for j in a.joints], "arm_commands": chosen, "best_arm_commands": alone,
            "commands_per_frame": float(np.mean([len(c) for c, _, _ in nodes])), "pruned_fraction": float(np.mean(pruned)),
            "frames_beyond_limits": beyond}  # fmt: skip


def robot_trajectory(res: dict[str, Any], robot: Robot, fps: float = 30.0, which: str = "path"):
    """:func:`track`'s result -> the robot's ``JointTrajectory`` over the tracked (not lost) frames: the
    chosen poses retargeted (``full``: legs, torso, head by IK), the arms set to the path's closed-form
    angles when the result has them. ``which`` = ``path`` or ``best`` (each frame's best candidate)."""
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
