"""Operations on motions: resampling, selection, mirroring, normalisation and feature views.

Every function returns a new :class:`Motion` or an array; inputs are never modified.
"""

from __future__ import annotations

import re

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from lfdkit.errors import InvalidArgument
from lfdkit.motion.motion import Motion, segment_table
from lfdkit.motion.skeleton import Skeleton, forward_kinematics

__all__ = [
    "resample",
    "at_rate",
    "trim",
    "mirror",
    "mirror_name",
    "root_relative",
    "heading_align",
    "body_frame",
    "arm_xyz",
    "markers",
    "joint_angles",
    "segment_channels",
    "SEGMENTS",
    "ARM_LANDMARKS",
]

SEGMENTS = ("left_leg", "right_leg", "torso", "left_arm", "right_arm")
ARM_LANDMARKS = ("shoulder", "elbow", "wrist")


# ---------------------------------------------------------------------------- time
def at_rate(motion: Motion, fps: float | None, rel_tol: float = 1e-9) -> Motion:
    """``motion`` at ``fps``: resampled (:func:`resample`) unless already within ``rel_tol`` of it (None:
    unchanged). Two-person recordings at a mean 29.9-30.0 Hz use ``rel_tol=0.02``: their frames are the
    sensor's, and resampling them would blur the partners' timing for nothing."""
    if fps is None or abs(motion.fps - fps) <= rel_tol * fps:
        return motion
    return resample(motion, fps)


def resample(motion: Motion, fps: float) -> Motion:
    """Resample to ``fps`` frames per second over the same duration.

    Rotations are interpolated by slerp and positions recomputed by forward kinematics (so bone
    lengths stay exact); channels are interpolated linearly after unwrapping; marker-only motions
    are interpolated linearly. The new frame count is ``round(duration * fps) + 1``.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidArgument(f"fps must be positive, got {fps}")
    T = motion.n_frames
    t_old = np.arange(T) / motion.fps
    n_new = int(round(motion.duration * fps)) + 1
    t_new = np.minimum(np.arange(n_new) / fps, t_old[-1])
    if T == 1:
        idx = np.zeros(n_new, dtype=int)
        return motion.frames(idx).copy(fps=fps)

    def lin(a: np.ndarray) -> np.ndarray:
        flat = a.reshape(T, -1)
        out = np.empty((n_new, flat.shape[1]))
        for k in range(flat.shape[1]):
            out[:, k] = np.interp(t_new, t_old, flat[:, k])
        return out.reshape((n_new,) + a.shape[1:])

    channels = None
    if motion.channels is not None:
        ch = motion.channels.copy()
        rot = [i for i, n in enumerate(motion.channel_names) if n.split(".")[-1].startswith("r")]
        ch[:, rot] = np.unwrap(ch[:, rot], axis=0)
        channels = lin(ch)
    if motion.skeleton is not None and motion.local_rotations is not None and motion.root_translation is not None:
        J = motion.skeleton.n_joints
        L = np.empty((n_new, J, 3, 3))
        for j in range(J):
            R = Rotation.from_matrix(motion.local_rotations[:, j])
            L[:, j] = Slerp(t_old, R)(t_new).as_matrix()
        root = lin(motion.root_translation)
        pos, _ = forward_kinematics(motion.skeleton, L, root)
        return motion.copy(positions=pos, local_rotations=L, root_translation=root, channels=channels, fps=float(fps))
    return motion.copy(
        positions=lin(motion.positions), channels=channels, fps=float(fps), local_rotations=None, root_translation=None
    )


def trim(motion: Motion, start: int = 0, stop: int | None = None, step: int = 1) -> Motion:
    """Frames ``start:stop:step`` (Python slice semantics, checked against the clip length)."""
    T = motion.n_frames
    stop = T if stop is None else stop
    if not (0 <= start < T) or not (start < stop <= T) or step < 1:
        raise InvalidArgument(f"frames {start}:{stop}:{step} are outside the clip of {T} frames")
    return motion.frames(slice(start, stop, step))


# ---------------------------------------------------------------------------- mirror
_PAIRS = [
    (r"^Left", "Right"),
    (r"^Right", "Left"),
    (r"^l_", "r_"),
    (r"^r_", "l_"),
    (r"^L(?=[A-Z])", "R"),
    (r"^R(?=[A-Z])", "L"),
    (r"^l(?=[a-z])", "r"),
    (r"^r(?=[a-z])", "l"),
]


def mirror_name(name: str, names: set[str] | list[str]) -> str:
    """The left/right counterpart of ``name`` among ``names`` (``name`` itself when none exists)."""
    names = set(names)
    for pat, rep in _PAIRS:
        other = re.sub(pat, rep, name, count=1)
        if other != name and other in names:
            return other
    return name


def _lateral(motion: Motion) -> np.ndarray:
    for a, b in (("l_hip", "r_hip"), ("l_shoulder", "r_shoulder")):
        if motion.has_landmarks(a, b):
            v = (motion.landmark(a) - motion.landmark(b)).mean(axis=0)
            v[2] = 0.0
            if np.linalg.norm(v) > 1e-9:
                return v / np.linalg.norm(v)
    return np.array([0.0, 1.0, 0.0])


def mirror(motion: Motion) -> Motion:
    """Swap left and right: reflect about the person's mean sagittal plane and swap L/R joint names.

    The plane passes through the mean root position, its normal is the mean horizontal left-right
    direction (hips, else shoulders, else world y). Mirroring twice gives the original motion.
    Source channels are dropped (their mirrored values depend on each bone's axes).
    """
    n = _lateral(motion)
    c = motion.positions[:, 0].mean(axis=0)
    M = np.eye(3) - 2.0 * np.outer(n, n)
    names = motion.joints
    perm = np.array([names.index(mirror_name(j, names)) for j in names])
    pos = ((motion.positions - c) @ M.T + c)[:, perm]
    skel = None
    L = None
    root = None
    if motion.skeleton is not None:
        sk = motion.skeleton
        parents = np.array([-1 if sk.parents[perm[i]] < 0 else perm[sk.parents[perm[i]]] for i in range(len(names))])
        skel = Skeleton(
            list(names),
            parents,
            sk.offsets[perm] @ M.T,
            sk.convention,
            dof={mirror_name(k, names): v for k, v in sk.dof.items()},
            limits={},
        )
        if motion.local_rotations is not None:
            L = M @ motion.local_rotations[:, perm] @ M
        if motion.root_translation is not None:
            root = (motion.root_translation - c) @ M.T + c
    src = dict(motion.source)
    src["mirrored"] = not src.get("mirrored", False)
    return motion.copy(
        positions=pos,
        skeleton=skel,
        local_rotations=L,
        root_translation=root,
        channels=None,
        channel_names=[],
        source=src,
    )


# ---------------------------------------------------------------------------- normalisation
def _heading_angle(motion: Motion) -> np.ndarray:
    """Per-frame yaw (radians) of the person's forward direction ``lateral x up``."""
    for a, b in (("l_hip", "r_hip"), ("l_shoulder", "r_shoulder")):
        if motion.has_landmarks(a, b):
            lat = motion.landmark(a) - motion.landmark(b)
            fwd = np.stack([lat[:, 1], -lat[:, 0]], axis=1)  # cross(lat, z) projected
            return np.arctan2(fwd[:, 1], fwd[:, 0])
    raise InvalidArgument("heading needs hip or shoulder landmarks (l_hip/r_hip or l_shoulder/r_shoulder)")


def root_relative(motion: Motion, origin: str = "pelvis") -> Motion:
    """Subtract the ``origin`` landmark's position in every frame (positions only)."""
    o = motion.landmark(origin) if origin not in motion.joints else motion.positions[:, motion.joints.index(origin)]
    return motion.copy(
        positions=motion.positions - o[:, None, :],
        local_rotations=None,
        root_translation=None,
        skeleton=motion.skeleton,
    )


def heading_align(motion: Motion, mode: str = "first") -> Motion:
    """Rotate about z (through the root) so the person faces +x.

    mode : ``"first"`` uses the first frame's heading for the whole clip (keeps turning motion);
        ``"frame"`` removes the heading of every frame.
    """
    yaw = _heading_angle(motion)
    if mode == "first":
        yaw = np.full_like(yaw, yaw[0])
    elif mode != "frame":
        raise InvalidArgument(f"heading mode must be 'first' or 'frame', got {mode!r}")
    c, s = np.cos(-yaw), np.sin(-yaw)
    Rz = np.zeros((len(yaw), 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    o = motion.positions[:, :1, :].copy()
    o[..., 2] = 0.0
    pos = np.einsum("tij,tkj->tki", Rz, motion.positions - o) + o
    return motion.copy(positions=pos, local_rotations=None, root_translation=None)


def body_frame(motion: Motion, origin: str = "pelvis") -> np.ndarray:
    """Positions in the person's own frame: origin at ``origin``, x forward, z up, per frame.

    Returns
    -------
    array, shape (T, J, 3), metres
    """
    yaw = _heading_angle(motion)
    o = motion.landmark(origin) if origin not in motion.joints else motion.positions[:, motion.joints.index(origin)]
    c, s = np.cos(-yaw), np.sin(-yaw)
    d = motion.positions - o[:, None, :]
    x = c[:, None] * d[..., 0] - s[:, None] * d[..., 1]
    y = s[:, None] * d[..., 0] + c[:, None] * d[..., 1]
    return np.stack([x, y, d[..., 2]], axis=-1)


# ---------------------------------------------------------------------------- feature views
def arm_xyz(motion: Motion, side: str = "right", *, frame: str = "body") -> np.ndarray:
    """Paper 001's 9-D arm observation: shoulder, elbow and wrist positions.

    Parameters
    ----------
    side : "right" or "left"
    frame : "body" (pelvis origin, heading removed per frame; torso when there is no pelvis) or "world"

    Returns
    -------
    array, shape (T, 9), metres: ``[shoulder xyz, elbow xyz, wrist xyz]``
    """
    if side not in ("right", "left"):
        raise InvalidArgument(f"side must be 'right' or 'left', got {side!r}")
    s = side[0]
    names = [f"{s}_{p}" for p in ARM_LANDMARKS]
    missing = [n for n in names if not motion.has_landmarks(n)]
    if missing:
        raise InvalidArgument(
            f"motion {motion.source.get('path', '')!r} lacks the {side} arm joints {', '.join(missing)} "
            f"needed for arm_xyz"
        )
    return markers(motion, names, frame=frame)


def markers(motion: Motion, names: list[str] | tuple[str, ...], *, frame: str = "world") -> np.ndarray:
    """Selected landmarks (or joint names) flattened per frame.

    Returns
    -------
    array, shape (T, 3 * len(names)), metres
    """
    idx = [motion.joint_index(motion.landmark_name(n)) for n in names]
    if frame == "world":
        p = motion.positions
    elif frame == "body":
        origin = "pelvis" if motion.has_landmarks("pelvis") else "torso"
        p = body_frame(motion, origin)
    else:
        raise InvalidArgument(f"frame must be 'world' or 'body', got {frame!r}")
    return p[:, idx].reshape(motion.n_frames, -1)


def joint_angles(motion: Motion, *, drop_root: bool = True) -> tuple[np.ndarray, list[str]]:
    """The source's rotation channels, radians.

    Returns
    -------
    values : array, shape (T, D)
    names : list of str, length D (``"lfemur.rx"`` ...)
    """
    if motion.channels is None:
        raise InvalidArgument(f"motion {motion.source.get('path', '')!r} has no joint angles (marker-only data)")
    root = motion.joints[0]
    keep = [
        i
        for i, n in enumerate(motion.channel_names)
        if n.split(".")[-1].startswith("r") and not (drop_root and n.split(".")[0] == root)
    ]
    return motion.channels[:, keep], [motion.channel_names[i] for i in keep]


def segment_channels(motion: Motion, segment: str, names: list[str] | None = None, *, chain: bool = False) -> list[int]:
    """Column indices in ``joint_angles(motion)[1]`` (or ``names``) of one of paper 000's body segments.

    With ``chain`` the segment also takes the channels of its joints' ancestors up to the root (the
    spine for an arm): the pose of the limb relative to the pelvis, which is what the robot's limb
    angles follow when retargeting aligns the robot's torso with the human pelvis.
    """
    if segment not in SEGMENTS:
        raise InvalidArgument(f"unknown segment {segment!r}; valid: {', '.join(SEGMENTS)}")
    conv = motion.convention
    table = segment_table().get(conv or "")
    if table is None:
        raise InvalidArgument(f"no body-segment table for skeleton convention {conv!r}")
    joints = set(table[segment])
    sk = motion.skeleton
    if chain and sk is not None:
        for j in list(joints):
            if j in sk.joints:
                p = int(sk.parents[sk.index(j)])
                while p > 0:  # stop before the root: its channels are not in joint_angles
                    joints.add(sk.joints[p])
                    p = int(sk.parents[p])
    names = joint_angles(motion)[1] if names is None else names
    return [i for i, n in enumerate(names) if n.split(".")[0] in joints]
