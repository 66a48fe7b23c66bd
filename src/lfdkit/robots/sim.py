"""Replay of joint trajectories: kinematic or in physics with position servos, and offscreen video.

Rendering uses MuJoCo's offscreen renderer; on a machine without a display set ``MUJOCO_GL=egl``
(software EGL, about 25 fps at 320 x 240) or ``MUJOCO_GL=osmesa``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from lfdkit.errors import InvalidArgument, LfdError, require
from lfdkit.progress import bar
from lfdkit.robots.robot import Robot
from lfdkit.robots.trajectory import JointTrajectory

__all__ = ["replay_physics", "render_trajectory", "trajectory_qpos", "write_video", "side_by_side"]


def _ctrl_map(robot: Robot, traj: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """(actuator index, trajectory column) pairs for joint-transmission actuators."""
    m = robot.model
    acts, cols = [], []
    for a in range(m.nu):
        if int(m.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            continue
        jname = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[a, 0]))
        if jname in traj.joints:
            acts.append(a)
            cols.append(traj.joints.index(jname))
    return np.array(acts, dtype=int), np.array(cols, dtype=int)


def replay_physics(
    robot: Robot,
    traj: JointTrajectory,
    *,
    settle_s: float = 0.0,
    record: bool = True,
    observe: Callable[[mujoco.MjData], np.ndarray] | None = None,
) -> dict[str, Any]:
    """Drive the position servos with the trajectory and simulate.

    ``observe`` : optional function of the live MjData called after every frame; its results are
    returned stacked as ``observed`` (T, ...).

    Returns
    -------
    dict with ``qpos`` (T, nq) sampled at the trajectory rate, ``fell`` (bool: torso dropped below
    half its start height or tilted beyond 60 degrees), ``sensordata`` (T, nsensor), ``time`` (T,),
    ``settled_base_z`` (floating-base height after ``settle_s``; 0 for fixed bases)
    """
    robot.check_trajectory(traj)
    m = robot.model
    d = mujoco.MjData(m)
    q0 = robot.qpos(robot.neutral)
    q0[robot._qadr_arr[robot.joint_index(traj.joints)]] = traj.positions[0]
    if robot.floating and traj.base_pos is not None:
        a = robot._free_qadr
        q0[a : a + 3] = traj.base_pos[0]
        q0[a + 3 : a + 7] = traj.base_quat[0]
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    acts, cols = _ctrl_map(robot, traj)
    if acts.size == 0:
        raise LfdError(f"robot {robot.name!r} has no joint actuators for the trajectory's joints")
    steps = max(1, int(round(1.0 / (traj.fps * m.opt.timestep))))
    base_z0 = d.qpos[robot._free_qadr + 2] if robot.floating else 0.0
    out_q, out_s, out_o = [], [], []
    fell = False
    d.ctrl[acts] = traj.positions[0, cols]
    for _ in range(int(settle_s / m.opt.timestep)):
        mujoco.mj_step(m, d)
    settled_z = float(d.qpos[robot._free_qadr + 2]) if robot.floating else 0.0
    for t in range(traj.n_frames):
        d.ctrl[acts] = traj.positions[t, cols]
        mujoco.mj_step(m, d, nstep=steps)
        if record:
            out_q.append(d.qpos.copy())
            out_s.append(d.sensordata.copy())
        if observe is not None:
            out_o.append(observe(d))
        if robot.floating and not fell:
            z = d.qpos[robot._free_qadr + 2]
            w = d.qpos[robot._free_qadr + 3 : robot._free_qadr + 7]
            tilt = 2 * np.arccos(np.clip(np.sqrt(w[0] ** 2 + w[3] ** 2), -1, 1))
            fell = bool(z < 0.5 * base_z0 or tilt > np.deg2rad(60))
    out = {
        "qpos": np.array(out_q),
        "sensordata": np.array(out_s),
        "fell": fell,
        "time": np.arange(traj.n_frames) / traj.fps,
        "settled_base_z": settled_z,
    }
    if observe is not None:
        out["observed"] = np.array(out_o)
    return out


def trajectory_qpos(robot: Robot, traj: JointTrajectory) -> np.ndarray:
    """The MuJoCo qpos (T, nq) of a trajectory: its joints (checked against the robot), the others at their
    neutral values, and its floating-base pose when it has one."""
    robot.check_trajectory(traj)
    return np.array(
        [
            robot.qpos(
                _full_q(robot, traj, t),
                None if traj.base_pos is None else traj.base_pos[t],
                None if traj.base_quat is None else traj.base_quat[t],
            )
            for t in range(traj.n_frames)
        ]
    )


def floor_contacts(robot: Robot, qpos: np.ndarray) -> np.ndarray:
    """The points (T, K, 3) m where the robot touches the floor (geoms of the world body) in each recorded
    pose ``qpos`` (T, nq), from MuJoCo's collision detection; NaN rows pad frames with fewer than K."""
    m = robot.model
    d = mujoco.MjData(m)
    world = {g for g in range(m.ngeom) if m.geom_bodyid[g] == 0}
    pts: list[list[np.ndarray]] = []
    for q in np.asarray(qpos, float):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        pts.append([d.contact[i].pos.copy() for i in range(d.ncon)
                    if (d.contact[i].geom1 in world) != (d.contact[i].geom2 in world)])  # fmt: skip
    out = np.full((len(pts), max([len(p) for p in pts] + [1]), 3), np.nan)
    for t, p in enumerate(pts):
        if p:
            out[t, : len(p)] = p
    return out


def render_trajectory(
    robot: Robot,
    traj: JointTrajectory | None = None,
    *,
    qpos: np.ndarray | None = None,
    size: tuple[int, int] = (320, 240),
    camera_distance: float | None = None,
    follow: str | None = None,
    azimuth: float = 135.0,
) -> np.ndarray:
    """RGB frames (T, H, W, 3) of a kinematic replay (``traj``) or of recorded ``qpos`` (T, nq); the camera
    at ``azimuth`` degrees (MuJoCo's free camera: 180 = facing a robot whose forward is +x)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    m = robot.model
    d = mujoco.MjData(m)
    if qpos is None:
        if traj is None:
            raise InvalidArgument("render_trajectory needs a trajectory or qpos")
        qpos = trajectory_qpos(robot, traj)
    w, h = size
    m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), w)
    m.vis.global_.offheight = max(int(m.vis.global_.offheight), h)
    try:
        renderer = mujoco.Renderer(m, height=h, width=w)
    except Exception as e:  # no GL backend available
        raise LfdError(f"offscreen rendering is not available ({e}); set MUJOCO_GL=egl or osmesa") from None
    cam = mujoco.MjvCamera()
    mujoco.mjv_defaultFreeCamera(m, cam)
    robot.forward(robot.neutral)
    height = float(max(robot.data.xpos[1:, 2].max(), 0.3))
    cam.distance = camera_distance or (3.0 if robot.floating else 1.8) * height
    cam.azimuth, cam.elevation = float(azimuth), -15.0
    frames = np.empty((len(qpos), h, w, 3), dtype=np.uint8)
    body = None
    if follow is not None:
        body = robot.frame_id(follow)
    try:
        for t, q in enumerate(bar(qpos, desc=f"rendering {robot.name}", unit="frame")):
            d.qpos[:] = q
            mujoco.mj_forward(m, d)
            if body is not None:
                kind, i = body
                cam.lookat[:] = d.site_xpos[i] if kind == "site" else d.xpos[i]
            else:
                cam.lookat[:] = d.subtree_com[0] if robot.floating else [0.0, 0.0, 0.5 * height]
            renderer.update_scene(d, cam)
            frames[t] = renderer.render()
    finally:
        renderer.close()
    return frames


def _full_q(robot: Robot, traj: JointTrajectory, t: int) -> np.ndarray:
    q = robot.neutral.copy()
    q[robot.joint_index(traj.joints)] = traj.positions[t]
    return q


def write_video(frames: np.ndarray, path: str | Path, fps: float) -> Path:
    """Write RGB frames (T, H, W, 3) as an H.264 ``.mp4`` (or ``.gif``) with imageio."""
    imageio = require("imageio.v2", "writing videos")
    require("imageio_ffmpeg", "writing videos")
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.suffix.lower() == ".gif":
        imageio.mimsave(p, list(frames), duration=1.0 / fps)
    else:
        with imageio.get_writer(
            p, fps=fps, codec="libx264", quality=7, macro_block_size=8, ffmpeg_log_level="error"
        ) as wr:
            for f in frames:
                wr.append_data(f)
    return p


def side_by_side(*videos: np.ndarray) -> np.ndarray:
    """Concatenate frame stacks horizontally (same T and H)."""
    T = min(v.shape[0] for v in videos)
    return np.concatenate([v[:T] for v in videos], axis=2)
