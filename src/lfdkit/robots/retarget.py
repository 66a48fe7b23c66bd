"""Reference retargeting: a human ``Motion`` to a robot ``JointTrajectory``.

``full`` (humanoids): the robot's key frames follow the human's *link directions* with the robot's own
link lengths. The pelvis moves like the human's, scaled by the leg-length ratio; hips and shoulders
sit at the robot's offsets rotated by the human pelvis and chest orientations; knees, ankles, elbows,
wrists and the head continue along the human's bone directions. Ankles of feet that the human has on
the floor are put on the robot's floor; after IK the base is lifted if a sole would go through it.

``arm`` (kinesthetic pairing, paper 001): shoulder-aligned; the robot end effector follows the human
wrist relative to the shoulder, scaled by the arm-length ratio and expressed in the robot's frame;
the elbow direction is a secondary task. The base (if any) stays fixed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.motion.motion import Motion
from lfdkit.motion.ops import at_rate
from lfdkit.progress import bar
from lfdkit.robots.footplant import floor_height, foot_contacts, pin_plants
from lfdkit.robots.ik import IKSolver, IKTask
from lfdkit.robots.mapping import HUMAN_FRAMES
from lfdkit.robots.quality import floor_geoms, robot_geoms, self_contact_pairs
from lfdkit.robots.robot import Robot
from lfdkit.robots.trajectory import JointTrajectory

__all__ = ["retarget", "RetargetResult", "ArmFrame", "human_body_axes", "robot_axes", "track_arm_targets",
           "clamp_to_workspace"]

_LEG_CHAIN = ("hip", "knee", "ankle")
_ARM_CHAIN = ("shoulder", "elbow", "wrist")


@dataclass
class RetargetResult:
    trajectory: JointTrajectory
    metrics: dict[str, Any]
    targets: dict[str, np.ndarray] = field(default_factory=dict)  # frame -> (T, 3) target positions


def human_body_axes(motion: Motion, a: str, b: str, up_from: str, up_to: str) -> np.ndarray:
    """Per-frame rotation (T, 3, 3) whose columns are the person's forward, left and up axes.

    ``a``/``b`` are the left/right landmarks giving the lateral axis, ``up_from``/``up_to`` the
    landmarks giving the up direction (orthogonalised against the lateral one).
    """
    left = motion.landmark(a) - motion.landmark(b)
    left /= np.linalg.norm(left, axis=1, keepdims=True)
    up = motion.landmark(up_to) - motion.landmark(up_from)
    up = up - np.sum(up * left, 1, keepdims=True) * left
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    fwd = np.cross(left, up)
    return np.stack([fwd, left, up], axis=2)


def robot_axes(robot: Robot) -> np.ndarray:
    """(3, 3) rotation with columns the robot's forward, left, up directions in its model frame."""
    f = np.asarray(robot.mapping.forward, float)
    lft = np.asarray(robot.mapping.left, float)
    f, lft = f / np.linalg.norm(f), lft / np.linalg.norm(lft)
    return np.stack([f, lft, np.cross(f, lft)], axis=1)


@dataclass(frozen=True)
class ArmFrame:
    """Where a human arm lands on a robot arm: shoulder-aligned and scaled by the reach ratio (paper 001's
    kinesthetic pairing; also the interaction responder's robot hand).

    axes : (3, 3) the robot's forward, left, up directions (columns) in the world, at its neutral pose
    shoulder : (3,) m the robot's shoulder frame; virtual_shoulder : (3,) m where the human shoulder is put
        (``shoulder_offset`` of the mapping, for fixed-base arms)
    upper_arm : m shoulder -> elbow; scale : end-effector / human-hand distance ratio (the mapping's ``scale``
        or the reach ratio: the robot's straightened reach over the human's)
    """

    axes: np.ndarray
    shoulder: np.ndarray
    virtual_shoulder: np.ndarray
    upper_arm: float
    scale: float

    @classmethod
    def of(cls, robot: Robot, arm, human_reach: float) -> ArmFrame:
        """The frame of ``arm`` (:class:`~lfdkit.robots.mapping.ArmMapping`) for a human reach (m)."""
        robot.forward(robot.neutral)
        R = robot_axes(robot)
        sh = robot.frame_pos(arm.shoulder)
        upper = float(np.linalg.norm(robot.frame_pos(arm.elbow) - sh))
        k = arm.scale if arm.scale is not None else (upper + _straight_forearm(robot, arm)) / max(human_reach, 1e-6)
        return cls(R, sh, sh + R @ np.asarray(arm.shoulder_offset, float), upper, float(k))

    def hand_target(self, rel: np.ndarray) -> np.ndarray:
        """Human hand - shoulder (..., 3) m in the (forward, left, up) body frame -> world targets (..., 3)."""
        return self.virtual_shoulder + (self.scale * np.asarray(rel, float)) @ self.axes.T

    def hand_offset(self, target: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`hand_target`: world targets (..., 3) -> human-scale offsets (..., 3)."""
        return (np.asarray(target, float) - self.virtual_shoulder) @ self.axes / self.scale


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def _check_motion(motion: Motion, landmarks: list[str]) -> None:
    missing = [lm for lm in landmarks if not motion.has_landmarks(lm)]
    if missing:
        raise InvalidArgument(
            f"motion {motion.source.get('path', '')!r} lacks landmarks the mapping needs: {', '.join(missing)}"
        )


def _metrics(
    robot: Robot, traj: JointTrajectory, targets: dict[str, np.ndarray], wall: float, feet: list[str] | None
) -> dict[str, Any]:
    Q = traj.positions
    frames = list(targets)
    P = np.empty((traj.n_frames, len(frames) + (len(feet) if feet else 0), 3))
    allf = frames + (feet or [])
    for t in range(traj.n_frames):
        robot.forward(
            Q[t],
            None if traj.base_pos is None else traj.base_pos[t],
            None if traj.base_quat is None else traj.base_quat[t],
        )
        for k, f in enumerate(allf):
            P[t, k] = robot.frame_pos(f)
    err = np.linalg.norm(P[:, : len(frames)] - np.stack([targets[f] for f in frames], 1), axis=-1)
    vel = np.abs(np.diff(Q, axis=0)) * traj.fps if traj.n_frames > 1 else np.zeros((1, Q.shape[1]))
    m = {
        "frames": traj.n_frames,
        "fps": round(traj.n_frames / wall, 1) if wall > 0 else None,
        "wall_s": round(wall, 3),
        "joint_limit_violations": robot.limit_violations(Q),
        "max_joint_velocity": float(vel.max()) if vel.size else 0.0,
        "velocity_limit_violations": int(np.sum(vel > robot.velocity_limits * 1.001)),
        "required_time_scale": float(max(1.0, (vel / robot.velocity_limits).max())) if vel.size else 1.0,
        "key_position_error_m": float(err.mean()),
        "key_position_error_max_m": float(err.max()),
    }
    if feet:
        soles = P[:, len(frames) :]
        m["foot_penetration_m"] = float(max(0.0, -soles[..., 2].min()))
        contact = soles[..., 2] < 0.01
        sp = np.linalg.norm(np.diff(soles[..., :2], axis=0), axis=-1) * traj.fps
        both = contact[1:] & contact[:-1]
        m["foot_sliding_m_per_s"] = float(sp[both].mean()) if both.any() else 0.0
        m["foot_contact_fraction"] = [float(contact[:, 0].mean()), float(contact[:, 1].mean())]
    from lfdkit.robots.quality import retarget_quality
    from lfdkit.robots.sim import trajectory_qpos

    q = retarget_quality(robot, trajectory_qpos(robot, traj), traj.fps, feet).metrics()
    for k in ("joint_limit_violations", "velocity_limit_violations"):  # the same counts as above
        q.pop(k)
    return {**m, **q}


def retarget(
    motion: Motion,
    robot: Robot,
    *,
    mode: str | None = None,
    side: str = "right",
    fps: float = 30.0,
    iterations: int | None = None,
    velocity_limits: bool | None = None,
) -> RetargetResult:
    """Retarget a human motion to a robot.

    Parameters
    ----------
    motion : Motion with a skeleton (or markers) whose landmarks the mapping names
    robot : Robot
    mode : "full" (humanoids, default) or "arm" (default for arm robots)
    side : arm used in "arm" mode
    fps : output frame rate (the motion is resampled first)
    iterations : IK iterations per frame (warm-started); default one per 1/60 s of frame interval (2 at
        30 Hz, 1 at 60 Hz and above: at 120 Hz a second iteration changes the key-position error by < 1 mm)
    velocity_limits : enforce the robot's joint-velocity limits; default True in "full" mode and False
        in "arm" mode (kinesthetic pairing moves the arm at the human's pace, as when a person guides a
        back-driven arm; ``required_time_scale`` in the metrics says how much slower it must be executed)
    """
    mode = mode or ("full" if robot.kind == "humanoid" else "arm")
    if mode not in ("full", "arm"):
        raise InvalidArgument(f"mode must be 'full' or 'arm', got {mode!r}")
    if mode == "full" and robot.kind != "humanoid":
        raise InvalidArgument(f"robot {robot.name!r} is an arm; use --mode arm")
    if side not in ("right", "left"):
        raise InvalidArgument(f"side must be 'right' or 'left', got {side!r}")
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidArgument(f"fps must be positive, got {fps}")
    m = at_rate(motion, fps)
    if iterations is None:
        iterations = max(1, round(60.0 / fps))
    t0 = time.perf_counter()
    vlim = (mode == "full") if velocity_limits is None else bool(velocity_limits)
    if mode == "full":
        traj, targets, feet = _full(m, robot, iterations, vlim)
    else:
        traj, targets = _arm(m, robot, side, iterations, vlim)
        feet = None
    wall = time.perf_counter() - t0
    traj.meta.update({"mode": mode, "side": side if mode == "arm" else None, "source": motion.source.get("path")})
    return RetargetResult(traj, _metrics(robot, traj, targets, wall, feet), targets)


# ---------------------------------------------------------------------------- full body
@dataclass(frozen=True)
class _RobotBody:
    """A humanoid's standing geometry from its mapping: axes ``Rr`` (model frame <- fwd, left, up), frame
    positions ``rpos`` at the neutral pose, offsets ``off`` (fwd, left, up) from the pelvis (shoulders and
    head: from the chest), limb lengths ``L``, the soles and their height, the ankle's height above them."""

    fr: dict[str, str]
    Rr: np.ndarray
    base0: np.ndarray
    rpos: dict[str, np.ndarray]
    soles: list[str]
    sole_z0: float
    ankle_h: float
    off: dict[str, np.ndarray]
    chest_key: str
    L: dict[str, float]

    @classmethod
    def of(cls, robot: Robot) -> _RobotBody:
        mp = robot.mapping
        fr = mp["frames"]
        Rr = robot_axes(robot)
        robot.forward(robot.neutral)
        base0 = robot.frame_pos(mp["base"])
        rpos = {k: robot.frame_pos(v) for k, v in fr.items()}
        soles = [mp["feet"]["left"], mp["feet"]["right"]]
        sole_z0 = min(robot.frame_pos(s)[2] for s in soles)
        ankle_h = float(np.mean([rpos["l_ankle"][2], rpos["r_ankle"][2]]) - sole_z0)
        off = {k: Rr.T @ (rpos[k] - rpos["pelvis"]) for k in rpos}
        chest_key = "torso" if "torso" in rpos else "neck"
        for k in ("l_shoulder", "r_shoulder", "head"):
            off[k] = Rr.T @ (rpos[k] - rpos[chest_key])
        L = {
            f"{s}_{a}-{b}": np.linalg.norm(rpos[f"{s}_{b}"] - rpos[f"{s}_{a}"])
            for s in "lr"
            for a, b in (("hip", "knee"), ("knee", "ankle"), ("shoulder", "elbow"), ("elbow", "wrist"))
        }
        return cls(fr, Rr, base0, rpos, soles, sole_z0, ankle_h, off, chest_key, L)


def _full(
    m: Motion, robot: Robot, iterations: int, vlim: bool
) -> tuple[JointTrajectory, dict[str, np.ndarray], list[str]]:
    need = [lm for lm in HUMAN_FRAMES if lm not in ("torso", "neck")]  # torso/neck are optional
    _check_motion(m, need)
    body = _RobotBody.of(robot)
    tg, s, R_pel, R_chest, plants = _full_targets(m, body, need)
    traj = _full_ik(m, robot, body, tg, R_pel, R_chest, plants, iterations, vlim)
    traj.meta["scale"] = s
    fr = body.fr
    return traj, {fr[k]: tg[k] for k in tg if k in fr}, body.soles


def _full_targets(
    m: Motion, body: _RobotBody, need: list[str]
) -> tuple[dict[str, np.ndarray], float, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The robot's frame targets (T, 3) per mapping key, the leg-length scale, the human pelvis and chest
    axes (T, 3, 3) and the feet's plants ("l", "r" -> (T,) bool): the human's limb directions at the robot's
    limb lengths, the pelvis path scaled by the leg ratio, an ankle on the floor and held still (xy) while
    the human's foot is planted (:mod:`lfdkit.robots.footplant`)."""
    rpos, off, L, Rr = body.rpos, body.off, body.L, body.Rr
    H = {k: m.landmark(k) for k in need + (["torso"] if m.has_landmarks("torso") else [])}
    R_pel = human_body_axes(m, "l_hip", "r_hip", "pelvis", "torso" if "torso" in H else "head")
    chest_src = "torso" if "torso" in H else "pelvis"
    R_chest = human_body_axes(m, "l_shoulder", "r_shoulder", chest_src, "head")
    human_leg = float(
        np.median(np.linalg.norm(H["l_hip"] - H["l_knee"], axis=1) + np.linalg.norm(H["l_knee"] - H["l_ankle"], axis=1))
    )
    robot_leg = L["l_hip-knee"] + L["l_knee-ankle"]
    s = robot_leg / human_leg
    floor_h = floor_height(H["l_ankle"], H["r_ankle"])
    T = m.n_frames
    sole_z0, ankle_h = body.sole_z0, body.ankle_h
    tg: dict[str, np.ndarray] = {}
    plants: dict[str, np.ndarray] = {}
    pel = np.empty((T, 3))
    pel[:, :2] = rpos["pelvis"][:2] + s * (H["pelvis"][:, :2] - H["pelvis"][0, :2])
    # pelvis height: keep the robot's standing hip-to-floor distance when the human stands straight
    human_stand = float(np.percentile(H["pelvis"][:, 2] - floor_h, 95))
    pel[:, 2] = (rpos["pelvis"][2] - sole_z0) * (H["pelvis"][:, 2] - floor_h) / human_stand + sole_z0
    tg["pelvis"] = pel
    for sd in "lr":
        hip = pel + np.einsum("tij,j->ti", R_pel, off[f"{sd}_hip"])
        knee = hip + L[f"{sd}_hip-knee"] * _unit(H[f"{sd}_knee"] - H[f"{sd}_hip"])
        ankle = knee + L[f"{sd}_knee-ankle"] * _unit(H[f"{sd}_ankle"] - H[f"{sd}_knee"])
        plant, flat = foot_contacts(H[f"{sd}_ankle"], floor_h, m.fps)
        ankle[:, 2] = np.maximum(ankle[:, 2], sole_z0 + ankle_h)
        ankle[plant, 2] = sole_z0 + ankle_h
        tg[f"{sd}_knee"], tg[f"{sd}_ankle"] = knee, pin_plants(ankle, plant, m.fps, anchor=flat)
        plants[sd] = (plant, flat)
    chest = pel + np.einsum("tij,j->ti", R_pel, Rr.T @ (rpos[body.chest_key] - rpos["pelvis"]))
    tg["chest"] = chest
    if "torso" in body.fr:
        tg["torso"] = chest
    for sd in "lr":
        sh = chest + np.einsum("tij,j->ti", R_chest, off[f"{sd}_shoulder"])
        el = sh + L[f"{sd}_shoulder-elbow"] * _unit(H[f"{sd}_elbow"] - H[f"{sd}_shoulder"])
        wr = el + L[f"{sd}_elbow-wrist"] * _unit(H[f"{sd}_wrist"] - H[f"{sd}_elbow"])
        tg[f"{sd}_elbow"], tg[f"{sd}_wrist"] = el, wr
    tg["head"] = chest + np.einsum("tij,j->ti", R_chest, off["head"])
    return tg, s, R_pel, R_chest, plants


def _full_ik(m: Motion, robot: Robot, body: _RobotBody, tg: dict[str, np.ndarray], R_pel: np.ndarray,
             R_chest: np.ndarray, plants: dict[str, np.ndarray], iterations: int,
             vlim: bool) -> JointTrajectory:  # fmt: skip
    """Track the targets frame by frame: pelvis pose, chest orientation, limb positions, soles flat along the
    pelvis heading (a planted sole's heading held), the robot's self-contact pairs kept apart; the first frame
    starts facing the person's heading; the base lifted by any sole penetration."""
    fr, Rr, soles = body.fr, body.Rr, body.soles
    pel, chest = tg["pelvis"], tg["chest"]
    Rw_pel = R_pel @ Rr.T  # rotates robot model-frame vectors into the world, following the human pelvis
    Rw_chest = R_chest @ Rr.T
    tasks = [IKTask(fr["pelvis"], 5.0, 1.0)]
    if "torso" in fr:
        tasks.append(IKTask(fr["torso"], 0.0, 0.5))
    weights = {"knee": 0.5, "ankle": 3.0, "elbow": 0.5, "wrist": 1.0}
    for sd in "lr":
        for part, w in weights.items():
            tasks.append(IKTask(fr[f"{sd}_{part}"], w, 0.0))
    tasks.append(IKTask(fr["head"], 0.3, 0.0))
    for sole in soles:
        tasks.append(IKTask(sole, 0.0, 0.5))
    ik = IKSolver(robot, tasks, iterations=iterations, posture_cost=_posture_costs(robot, 1e-2), velocity_limits=vlim,
                  collision_pairs=self_contact_pairs(robot, min_chain_joints=3))  # fmt: skip
    heading = np.unwrap(np.arctan2(R_pel[:, 1, 0], R_pel[:, 0, 0]))  # the pelvis's forward axis, about z (rad)
    ik.reset(_facing(robot, body, pel[0], heading[0]))
    feet = _FootGeoms.of(robot, soles)
    dt = 1.0 / m.fps
    T = m.n_frames
    Q = np.empty((T, robot.n_joints))
    BP = np.empty((T, 3))
    BQ = np.empty((T, 4))
    sole_rot = {
        sole: _yaw_matrix(pin_plants(heading[:, None], *plants[sd][:1], m.fps, anchor=plants[sd][1])[:, 0]) @ Rr.T
        for sole, sd in zip(soles, "lr", strict=True)
    }
    for t in bar(range(T), desc=f"retarget -> {robot.name}", unit="frame"):
        targets: dict[str, Any] = {fr["pelvis"]: (pel[t], Rw_pel[t])}
        if "torso" in fr:
            targets[fr["torso"]] = (chest[t], Rw_chest[t])
        for sd in "lr":
            for part in weights:
                targets[fr[f"{sd}_{part}"]] = tg[f"{sd}_{part}"][t]
        targets[fr["head"]] = tg["head"][t]
        for sole in soles:
            targets[sole] = (np.zeros(3), sole_rot[sole][t])
        # first frame: converge from the neutral pose without the velocity limit (dt = 1 s)
        qpos = ik.solve(targets, dt if t else 1.0, iterations=iterations if t else max(30, iterations))
        # never through the floor: lift the base by the deepest sole or foot geom (a toe pitched down)
        robot.forward(robot.joints_of(qpos), *robot.base_of(qpos))
        zmin = min(min(robot.frame_pos(sole)[2] for sole in soles), feet.lowest(robot.data))
        if zmin < 0:
            qpos[robot._free_qadr + 2] -= zmin
            ik.qpos = qpos
        Q[t] = robot.joints_of(qpos)
        BP[t], BQ[t] = robot.base_of(qpos)
    return JointTrajectory(Q, robot.joints, m.fps, robot.name, BP, BQ, {})


@dataclass
class _FootGeoms:
    """The colliding geoms of the bodies that carry the soles, and the floor plane they must stay above."""

    model: mujoco.MjModel
    floor: int | None
    geoms: list[int]

    @classmethod
    def of(cls, robot: Robot, soles: list[str]) -> _FootGeoms:
        m = robot.model
        bodies = set()
        for sole in soles:
            kind, i = robot.frame_id(sole)
            bodies.add(int(m.site_bodyid[i]) if kind == "site" else i)
        floor = floor_geoms(m)
        geoms = [g for g in robot_geoms(m) if int(m.geom_bodyid[g]) in bodies]
        return cls(m, floor[0] if floor else None, geoms)

    def lowest(self, data: mujoco.MjData, horizon: float = 0.05) -> float:
        """Signed distance (m) of the lowest foot geom to the floor (``horizon`` when none is nearer)."""
        if self.floor is None:
            return horizon
        # a geom whose world box is above the floor by more than ``horizon`` needs no distance query
        g = np.asarray(self.geoms, int)
        R = data.geom_xmat[g].reshape(-1, 3, 3)
        box = self.model.geom_aabb[g]
        bottom = data.geom_xpos[g, 2] + np.einsum("nj,nj->n", R[:, 2], box[:, :3]) - np.einsum("nj,nj->n", np.abs(R[:, 2]), box[:, 3:])
        near = g[bottom - data.geom_xpos[self.floor, 2] < horizon]
        ft = np.empty(6)
        return min((mujoco.mj_geomDistance(self.model, data, self.floor, int(k), horizon, ft) for k in near), default=horizon)


def _yaw_matrix(yaw: np.ndarray) -> np.ndarray:
    """Rotations (T, 3, 3) about the world's z by ``yaw`` (T,) rad."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def _facing(robot: Robot, body: _RobotBody, pelvis: np.ndarray, yaw: float) -> np.ndarray:
    """The neutral pose turned about z by ``yaw`` (rad, the person's heading) with the pelvis frame at
    ``pelvis`` (3,): where the first frame's IK starts (from the model's own facing, a person who starts
    facing away would be half a turn from the start, where the IK's orientation error has no direction)."""
    q = robot.qpos(robot.neutral)
    if not robot.floating:
        return q
    a = robot._free_qadr
    Rz = _yaw_matrix(np.array([yaw]))[0] @ body.Rr.T
    R0 = np.empty(9)
    mujoco.mju_quat2Mat(R0, q[a + 3 : a + 7])
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (Rz @ R0.reshape(3, 3)).ravel())
    q[a : a + 3] = pelvis + Rz @ (body.base0 - body.rpos["pelvis"])
    q[a + 3 : a + 7] = quat
    return q


# ---------------------------------------------------------------------------- arm
def _arm(
    m: Motion, robot: Robot, side: str, iterations: int, vlim: bool
) -> tuple[JointTrajectory, dict[str, np.ndarray]]:
    arms = robot.mapping.get("arms", {})
    if side not in arms:
        raise InvalidArgument(f"robot {robot.name!r} has no {side} arm in its mapping; arms: {', '.join(arms)}")
    arm = arms[side]
    sd = side[0]
    _check_motion(m, [f"{sd}_shoulder", f"{sd}_elbow", f"{sd}_wrist"])
    from lfdkit.motion.ops import arm_xyz

    X = arm_xyz(m, side)  # body frame: (fwd, left, up)
    sh_h, el_h, wr_h = X[:, :3], X[:, 3:6], X[:, 6:]
    reach_h = float(np.median(np.linalg.norm(el_h - sh_h, axis=1)) + np.median(np.linalg.norm(wr_h - el_h, axis=1)))
    # a fixed-base arm may put the human shoulder at a virtual point above its own (mapping "shoulder_offset",
    # metres in the robot's fwd/left/up axes) so the hanging-arm workspace lands in front of it
    af = ArmFrame.of(robot, arm, reach_h)
    k, sh_r, Rr = af.scale, af.shoulder, af.axes
    ee_t = af.hand_target(wr_h - sh_h)
    el_t = sh_r + (af.upper_arm * _unit(el_h - sh_h)) @ Rr.T
    clamped = clamp_to_workspace(robot, ee_t, el_t)
    Q, resolved = track_arm_targets(robot, side, ee_t, el_t, fps=m.fps, iterations=iterations, velocity_limits=vlim)
    T = m.n_frames
    bp, bq = robot.base_of(robot.qpos(robot.neutral))
    BP = None if bp is None else np.tile(bp, (T, 1))
    BQ = None if bq is None else np.tile(bq, (T, 1))
    traj = JointTrajectory(
        Q, robot.joints, m.fps, robot.name, BP, BQ,
        {"arm_scale": k, "arm": side, "targets_clamped": clamped, "branch_resolves": resolved},
    )
    tracked = {arm["end_effector"]: ee_t}
    if arm.elbow_cost > 0:
        tracked[arm["elbow"]] = el_t
    return traj, tracked


def clamp_to_workspace(robot: Robot, ee_targets: np.ndarray, elbow_targets: np.ndarray | None = None) -> int:
    """Raise hand (and elbow) targets (T, 3) m, in place, to the mapping's ``workspace_min_z``: a fixed-base arm
    cannot reach below its mounting surface. Returns the number of hand targets raised (0 without a floor)."""
    zmin = robot.mapping.workspace_min_z
    if zmin is None:
        return 0
    low = ee_targets[:, 2] < zmin
    ee_targets[low, 2] = zmin
    if elbow_targets is not None:
        elbow_targets[:, 2] = np.maximum(elbow_targets[:, 2], zmin)
    return int(low.sum())


def track_arm_targets(
    robot: Robot,
    side: str,
    ee_targets: np.ndarray,
    elbow_targets: np.ndarray | None,
    *,
    fps: float = 30.0,
    iterations: int | None = None,
    velocity_limits: bool = False,
    escape: bool = False,
) -> tuple[np.ndarray, int]:
    """Follow end-effector and elbow targets (T, 3) m (world frame) with one arm, frame by frame: the IK of
    ``arm`` retargeting (kinesthetic pairing). Warm-started from the mapping's ``ik_start`` (the elbow branch
    for the whole motion), the elbow task weighted by the mapping's ``elbow_cost``, and a frame whose solution
    jumps by more than ``BRANCH_JUMP_RAD`` re-solved along the branch it came from. ``elbow_targets`` None:
    the end effector only. ``escape``: a frame left more than ``ESCAPE_ERROR`` from its hand target with an arm
    joint at a limit is also solved from the start pose, and the better solution kept (a warm-started IK
    caught in a corner of the joint box stays there while the target moves on). Off in the pairing itself, whose
    figures were all measured without it; the task decoder of :class:`lfdkit.systems.hyperspace.Hyperspace`
    turns it on.

    Returns the robot's whole joint vector (T, n) rad and the number of frames re-solved onto the branch."""
    arms = robot.mapping.get("arms", {})
    if side not in arms:
        raise InvalidArgument(f"robot {robot.name!r} has no {side} arm in its mapping; arms: {', '.join(arms)}")
    arm = arms[side]
    ee_t = np.asarray(ee_targets, float)
    el_t = None if elbow_targets is None else np.asarray(elbow_targets, float)
    if ee_t.ndim != 2 or ee_t.shape[1] != 3 or (el_t is not None and el_t.shape != ee_t.shape):
        raise InvalidArgument(
            f"need end-effector (and elbow) targets (T, 3), got {ee_t.shape}{'' if el_t is None else f' and {el_t.shape}'}"
        )
    if iterations is None:
        iterations = max(1, round(60.0 / fps))
    tasks = [IKTask(arm.end_effector, 1.0, 0.0)] + ([] if el_t is None else [IKTask(arm.elbow, arm.elbow_cost, 0.0)])
    ik = IKSolver(
        robot, tasks, joints=arm["joints"], iterations=iterations, posture_cost=1e-3, velocity_limits=velocity_limits
    )
    # warm-started IK stays on the elbow branch it starts on: an "ik_start" in the arm mapping (its joint
    # angles) picks the branch for the whole motion (JACO from its folded neutral pose cannot reach from
    # the top; from JACO's ik_start every procedural kind tracks within 1 cm, tests/test_robots.py)
    q0 = robot.neutral.copy()
    if arm.ik_start is not None:  # one angle per arm joint: checked when the mapping was validated
        q0[[robot.joints.index(j) for j in arm.joints]] = np.asarray(arm.ik_start, float)
    ik.reset(robot.qpos(q0))
    start = ik.qpos.copy()
    arm_idx = robot.joint_index(arm["joints"])
    lo, hi = robot.lower[arm_idx], robot.upper[arm_idx]
    T = len(ee_t)
    Q = np.empty((T, robot.n_joints))
    dt = 1.0 / fps
    resolved = 0
    prev = ik.qpos.copy()
    for t in range(T):
        tgt = {arm["end_effector"]: ee_t[t]} | ({} if el_t is None else {arm["elbow"]: el_t[t]})
        qpos = ik.solve(tgt, dt if t else 1.0, iterations=iterations if t else max(30, iterations))
        if escape and t:
            qpos = _escape_corner(ik, robot, arm, tgt, qpos, start, arm_idx, lo, hi)
        if t and np.abs(robot.joints_of(qpos) - Q[t - 1]).max() > BRANCH_JUMP_RAD:
            before = {arm["end_effector"]: ee_t[t - 1]} | ({} if el_t is None else {arm["elbow"]: el_t[t - 1]})
            qpos, better = _resolve_on_branch(ik, robot, prev, before, tgt, qpos, dt, iterations)
            resolved += better
        Q[t] = robot.joints_of(qpos)
        prev = qpos.copy()
    return Q, resolved


#: a hand this far (m) from its target with an arm joint at a limit is taken for an IK caught in a corner
ESCAPE_ERROR = 0.05


def _hand_error(ik, frame: str, target: np.ndarray) -> float:
    kind, i = ik.robot.frame_id(frame)
    d = ik.configuration.data
    return float(np.linalg.norm((d.site_xpos[i] if kind == "site" else d.xpos[i]) - target))


def _escape_corner(ik, robot: Robot, arm, tgt: dict, qpos: np.ndarray, start: np.ndarray, arm_idx: list[int],
                   lo: np.ndarray, hi: np.ndarray) -> np.ndarray:  # fmt: skip
    """``qpos`` of a warm-started solve, or, when it left the hand more than ``ESCAPE_ERROR`` from its target
    with an arm joint at a limit, the solve from ``start`` if that is at least 1 cm closer (the IK left there)."""
    ee = arm["end_effector"]
    err = _hand_error(ik, ee, tgt[ee])
    if err <= ESCAPE_ERROR:
        return qpos
    qa = robot.joints_of(qpos)[arm_idx]
    if not np.any((qa - lo < 1e-3) | (hi - qa < 1e-3)):
        return qpos  # no joint at a limit: the target is out of reach, not a corner
    ik.qpos = start.copy()
    q2 = ik.solve(tgt, 1.0, iterations=60)
    if _hand_error(ik, ee, tgt[ee]) < err - 0.01:
        return q2
    ik.qpos = qpos
    ik.configuration.update(qpos)  # the kinematics of the kept solution (the branch check reads them)
    return qpos


#: a joint moving more than this between two frames (rad) is taken for an IK branch flip (elbow, wrist)
BRANCH_JUMP_RAD = 0.5


def _resolve_on_branch(ik, robot: Robot, prev: np.ndarray, tgt_prev: dict, tgt: dict, q_jump: np.ndarray,
                       dt: float, iterations: int, steps: int = 4) -> tuple[np.ndarray, bool]:
    """Re-solve a frame whose solution jumped from the previous one: from the previous solution, follow the
    targets from the previous frame's to this one's in ``steps`` warm-started solves (a continuation
    stays on the branch it starts on). The continuation is kept when it moves less and reaches the targets
    within 1 cm of the jump's error; else the jump (the branch change was needed to reach)."""
    err_jump = ik.max_error(tgt)
    q_prev = robot.joints_of(prev)
    ik.qpos = prev.copy()
    for a in np.linspace(1.0 / steps, 1.0, steps):
        qpos = ik.solve({k: (1 - a) * tgt_prev[k] + a * tgt[k] for k in tgt}, dt / steps, iterations=iterations)
    q_new = robot.joints_of(qpos)
    if (np.abs(q_new - q_prev).max() < np.abs(robot.joints_of(q_jump) - q_prev).max()
            and ik.max_error(tgt) <= err_jump + 0.01):  # fmt: skip
        return qpos, True
    ik.qpos = q_jump
    return q_jump, False


def _posture_costs(robot: Robot, default: float) -> np.ndarray:
    """Per-DOF posture weights (nv,): ``default`` unless the mapping's ``posture_cost`` names the joint.

    Redundant joints (an arm's twist with a straight elbow, the head's yaw with a position-only head
    target) are otherwise free to drift; a stronger pull keeps the reference poses well defined.
    """
    cost = np.full(robot.model.nv, default)
    if robot.floating:
        cost[:6] = 0.0  # the base follows the pelvis task
    for j, c in robot.mapping.posture_cost.items():
        cost[robot._dadr[robot.joints.index(j)]] = float(c)
    return cost


def _straight_forearm(robot: Robot, arm: dict) -> float:
    """Distance elbow -> end effector with the elbow straightened as far as its limits allow."""
    best = 0.0
    q = robot.neutral.copy()
    idx = robot.joint_index(arm["joints"])
    for j in idx:
        for v in np.linspace(max(robot.lower[j], -np.pi), min(robot.upper[j], np.pi), 13):
            qq = q.copy()
            qq[j] = v
            robot.forward(qq)
            d = np.linalg.norm(robot.frame_pos(arm["end_effector"]) - robot.frame_pos(arm["elbow"]))
            best = max(best, d)
    return float(best)
