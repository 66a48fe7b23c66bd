"""Paper 002's detection figures: part probability maps (Fig. 3), joint maps (Fig. 4), sampled 2-D poses
(Fig. 5), 3-D candidates (Fig. 7), and an overlay video of the tracked pose."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lfdkit.viz._figure import save_figure  # noqa: E402

__all__ = ["plot_detection", "plot_candidates3d", "overlay_frames", "overlay_with_robot", "joint_bones"]

_EDGES = [("head", "neck"), ("neck", "l_shoulder"), ("neck", "r_shoulder"), ("l_shoulder", "l_elbow"),
          ("l_elbow", "l_wrist"), ("r_shoulder", "r_elbow"), ("r_elbow", "r_wrist"), ("neck", "l_hip"),
          ("neck", "r_hip"), ("l_hip", "l_knee"), ("l_knee", "l_ankle"), ("r_hip", "r_knee"), ("r_knee", "r_ankle")]  # fmt: skip


def joint_bones(names: list[str]) -> list[tuple[int, int]]:
    """The bones (index pairs) between the tracked joints ``names`` that are present."""
    idx = {n: i for i, n in enumerate(names)}
    return [(idx[a], idx[b]) for a, b in _EDGES if a in idx and b in idx]


def plot_detection(frame: np.ndarray, parts: np.ndarray, joints: dict, names: list[str], samples: np.ndarray,
                   labels: list[str], out: str | Path) -> Path:  # fmt: skip
    """Frame | max part probability (Fig. 3) | summed joint maps (Fig. 4) | sampled 2-D poses (Fig. 5)."""
    fig, ax = plt.subplots(1, 4, figsize=(13, 2.9))
    ax[0].imshow(frame)
    ax[0].set_title("suit video frame", fontsize=9)
    ax[1].imshow(parts[1:].max(0), cmap="magma")
    ax[1].set_title(f"part probability (max over {len(labels)} labels)", fontsize=9)
    J = sum(joints[n] / max(joints[n].max(), 1e-12) for n in names)
    ax[2].imshow(J, cmap="magma")
    ax[2].set_title("joint maps (normalised, summed)", fontsize=9)
    ax[3].imshow(frame)
    i = {n: k for k, n in enumerate(names)}
    for s in samples:
        for a, b in _EDGES:
            ax[3].plot(*s[[i[a], i[b]]].T, "-", color="yellow", lw=0.6, alpha=0.6)
    for a, b in _EDGES:
        ax[3].plot(*samples[0][[i[a], i[b]]].T, "-", color="red", lw=1.5)
    ax[3].set_title(f"{len(samples)} sampled 2-D poses (red: map peaks)", fontsize=9)
    for x in ax:
        x.set_xticks([])
        x.set_yticks([])
    return save_figure(fig, out)


def plot_candidates3d(cands: np.ndarray, names: list[str], out: str | Path, chosen: int = 0) -> Path:
    """A frame's 3-D ambiguity set (S, J+1, 3) seen from above and from the side (Fig. 7)."""
    allnames = names + ["pelvis"]
    i = {n: k for k, n in enumerate(allnames)}
    fig, ax = plt.subplots(1, 2, figsize=(8, 3.6))
    for k, c in enumerate(cands):
        col, lw, al = ("red", 2.0, 1.0) if k == chosen else ("0.5", 0.8, 0.5)
        for a, b in _EDGES:
            ax[0].plot(c[[i[a], i[b]], 0], c[[i[a], i[b]], 2], "-", color=col, lw=lw, alpha=al)
            ax[1].plot(c[[i[a], i[b]], 2], c[[i[a], i[b]], 1], "-", color=col, lw=lw, alpha=al)
    ax[0].set_title("from above (x, depth)", fontsize=9)
    ax[1].set_title("from the side (depth, y)", fontsize=9)
    for x in ax:
        x.set_aspect("equal")
    fig.suptitle(
        f"{len(cands)} 3-D candidates of one 2-D pose: the front/back ambiguity set (red: candidate {chosen})",
        fontsize=9,
    )
    return save_figure(fig, out)


def overlay_frames(frames: np.ndarray, poses2d: np.ndarray, names: list[str]) -> np.ndarray:
    """The video with the tracked 2-D skeleton drawn over it, (T, H, W, 3) uint8 (no extra dependency)."""
    out = np.array(frames, copy=True)
    i = {n: k for k, n in enumerate(names)}
    for t, p in enumerate(poses2d):
        for a, b in _EDGES:
            if not (np.isfinite(p[i[a]]).all() and np.isfinite(p[i[b]]).all()):  # lost frame, joint out of view
                continue
            (x0, y0), (x1, y1) = p[i[a]], p[i[b]]
            n = int(max(abs(x1 - x0), abs(y1 - y0))) + 1
            xs = np.clip(np.round(np.linspace(x0, x1, n)).astype(int), 0, out.shape[2] - 1)
            ys = np.clip(np.round(np.linspace(y0, y1, n)).astype(int), 0, out.shape[1] - 1)
            out[t, ys, xs] = (255, 40, 40)
    return out


def overlay_with_robot(frames: np.ndarray, poses2d: np.ndarray, names: list[str], robot, traj) -> np.ndarray:
    """:func:`overlay_frames` with the robot performing ``traj`` beside it (facing the viewer, as the person
    faces the camera), (T, H, 2W, 3) uint8. ``traj`` has one row per tracked frame (``meta["lost_frames"]``
    are left out); during a lost frame the robot holds its last command."""
    from lfdkit.robots.sim import render_trajectory
    from lfdkit.viz.frames import captioned_side_by_side

    T, h, w = frames.shape[:3]
    lost = set(traj.meta.get("lost_frames", []))
    row = np.cumsum([t not in lost for t in range(T)]) - 1  # the trajectory row shown at each video frame
    fwd = np.asarray(robot.mapping.forward, float)
    if traj.base_quat is not None:  # the base turned as the person's pelvis: face the robot's first heading
        import mujoco

        R = np.empty(9)
        mujoco.mju_quat2Mat(R, np.asarray(traj.base_quat[0], float))
        fwd = R.reshape(3, 3) @ fwd
    azimuth = float(np.degrees(np.arctan2(fwd[1], fwd[0]))) + 180.0  # MuJoCo's camera looks along its azimuth
    robot_frames = render_trajectory(robot, traj, size=(w, h), azimuth=azimuth)
    shown = robot_frames[np.clip(row, 0, len(robot_frames) - 1)]
    return captioned_side_by_side([overlay_frames(frames, poses2d, names), shown], ["tracked 2-D joints", robot.name])
