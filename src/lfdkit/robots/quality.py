"""How physically plausible a retargeted motion is, measured on the robot model by FK (every retarget report).

Per frame the robot is posed (joint angles and, for a floating base, its pose) and MuJoCo's signed geom
distance is asked for: each robot geom against the floor (penetration) and each pair of geoms on bodies
that are not parent and child (self-contact). The soles give the stance figures: the lowest foot's height
(a robot whose feet never come down floats; one whose feet go below sinks) and the horizontal speed of a
foot within 2 cm of the floor (sliding). Joint-limit and joint-velocity violations complete it.

Pairs that already overlap in the robot's neutral pose (a capsule arm drawn into its shoulder block) are
part of the model's design, not of the motion, and are left out of the self-contact count.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from lfdkit.robots.robot import Robot

__all__ = ["RetargetQuality", "retarget_quality", "self_contact_pairs", "near_pairs", "floor_geoms", "robot_geoms", "DEEP_M", "NEAR_FLOOR_M", "SLIDING_M_PER_S"]

DEEP_M = 0.01  #: a contact deeper than this counts (penetration, self-contact)
NEAR_FLOOR_M = 0.02  #: a foot this close to the floor stands on it (sliding)
SLIDING_M_PER_S = 0.1  #: a standing foot faster than this slides


@dataclass(frozen=True)
class RetargetQuality:
    """The figures of :func:`retarget_quality` (m, m/s; None where the robot has no floor or no feet)."""

    penetration_max_m: float | None  # deepest robot geom below the floor surface
    penetration_frames_share: float | None  # frames with a geom deeper than DEEP_M
    stance_foot_height_median_m: float | None  # the lowest sole per frame: median (floating if > 0)
    stance_foot_height_p95_m: float | None
    foot_sliding_mean_m_per_s: float | None  # horizontal speed of a sole within NEAR_FLOOR_M of the floor
    foot_sliding_share: float | None  # of those sole-frames, the share faster than SLIDING_M_PER_S
    self_contact_frames: int  # frames with a contact deeper than DEEP_M between non-adjacent bodies
    self_contact_max_m: float  # the deepest such contact
    self_contact_pairs: list[str]  # the body pairs that touched ("a|b"), most frames first
    joint_limit_violations: int
    velocity_limit_violations: int

    def metrics(self) -> dict:
        return asdict(self)


def floor_geoms(m: mujoco.MjModel) -> list[int]:
    """The world's planes (the floor the penetration figures measure against)."""
    return [g for g in range(m.ngeom) if m.geom_bodyid[g] == 0 and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]


def robot_geoms(m: mujoco.MjModel) -> list[int]:
    """Geoms of the robot's bodies that collide (contype or conaffinity set), else all of them."""
    on_robot = [g for g in range(m.ngeom) if m.geom_bodyid[g] > 0]
    colliding = [g for g in on_robot if m.geom_contype[g] or m.geom_conaffinity[g]]
    return colliding or on_robot


def _self_pairs(m: mujoco.MjModel, geoms: list[int]) -> list[tuple[int, int]]:
    """Geom pairs on different bodies that are not parent and child."""
    out = []
    for i, a in enumerate(geoms):
        for b in geoms[i + 1 :]:
            ba, bb = int(m.geom_bodyid[a]), int(m.geom_bodyid[b])
            if ba != bb and m.body_parentid[ba] != bb and m.body_parentid[bb] != ba:
                out.append((a, b))
    return out


def near_pairs(m: mujoco.MjModel, d: mujoco.MjData, a: np.ndarray, b: np.ndarray, margin: float) -> np.ndarray:
    """Which geom pairs ``a[k]``, ``b[k]`` (int arrays) may be within ``margin`` m at the current pose (bool
    (n,)): their bounding spheres and their world boxes (each geom's oriented box ``geom_aabb``, boxed in
    world axes) both come that close. Conservative: a pair it rules out is farther than ``margin``; a mesh's
    bounding sphere is loose (a G1 hip link's reaches 10 cm), the box rules out most of what it lets by.
    Geoms without a bounding sphere (planes, height fields) are always kept."""
    a, b = np.asarray(a, int), np.asarray(b, int)
    rb = m.geom_rbound
    xpos = d.geom_xpos
    diff = xpos[a] - xpos[b]
    near = np.einsum("ij,ij->i", diff, diff) <= (rb[a] + rb[b] + margin) ** 2
    k = np.flatnonzero(near)
    box = m.geom_aabb  # (ngeom, 6): centre, half-sizes in the geom's frame

    def world(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        R = d.geom_xmat[g].reshape(-1, 3, 3)
        return xpos[g] + np.einsum("nij,nj->ni", R, box[g, :3]), np.einsum("nij,nj->ni", np.abs(R), box[g, 3:])

    ca, ha = world(a[k])
    cb, hb = world(b[k])
    near[k] = np.all(np.abs(ca - cb) <= ha + hb + margin, axis=1)
    return near | (rb[a] <= 0) | (rb[b] <= 0)


def _depths(m: mujoco.MjModel, d: mujoco.MjData, pairs: list[tuple[int, int]]) -> np.ndarray:
    """Penetration depth (m, >= 0) of each pair at the current pose (:func:`near_pairs` first)."""
    out = np.zeros(len(pairs))
    if not pairs:
        return out
    ab = np.asarray(pairs, int)
    for k in np.flatnonzero(near_pairs(m, d, ab[:, 0], ab[:, 1], 0.0)):
        out[k] = max(0.0, -mujoco.mj_geomDistance(m, d, int(ab[k, 0]), int(ab[k, 1]), 0.0, None))
    return out


def self_contact_pairs(robot: Robot, min_chain_joints: int = 0) -> list[tuple[int, int]]:
    """The geom id pairs whose contact counts as self-contact: colliding geoms (contype or conaffinity set,
    else every geom) on bodies that are not parent and child, less the pairs that already overlap in the
    neutral pose (the model's design).

    ``min_chain_joints``: also leave out pairs of a body and its descendant with fewer joints than this
    between them (a wrist link and the link two joints up the arm: their joint limits keep them apart; the
    retargeting IK leaves these to the limits, a third of its distance queries on the G1)."""
    m = robot.model
    d = mujoco.MjData(m)
    pairs = _self_pairs(m, robot_geoms(m))
    d.qpos[:] = robot.qpos(robot.neutral)
    mujoco.mj_kinematics(m, d)
    designed = _depths(m, d, pairs) > 0.0
    out = [p for p, skip in zip(pairs, designed, strict=True) if not skip]
    if min_chain_joints > 0:
        out = [p for p in out if _chain_joints(m, *map(int, m.geom_bodyid[list(p)])) >= min_chain_joints]
    return out


def _chain_joints(m: mujoco.MjModel, a: int, b: int) -> int | float:
    """Joints between body ``a`` and body ``b`` when one descends from the other, else infinity."""
    for lo, hi in ((a, b), (b, a)):
        n, x = 0, hi
        while x > 0 and x != lo:
            n += int(m.body_jntnum[x])
            x = int(m.body_parentid[x])
        if x == lo:
            return n
    return float("inf")


def retarget_quality(robot: Robot, qpos: np.ndarray, fps: float, feet: list[str] | None = None) -> RetargetQuality:
    """Figures of the motion ``qpos`` (T, nq) MuJoCo positions at ``fps`` on ``robot``; ``feet``: the sole
    frames (sites or bodies) whose heights give the stance figures."""
    m = robot.model
    d = mujoco.MjData(m)
    Q = np.asarray(qpos, float)
    floor = floor_geoms(m)
    geoms = robot_geoms(m)
    pairs = self_contact_pairs(robot)
    floor_pairs = [(f, g) for f in floor for g in geoms]
    ids = [robot.frame_id(f) for f in feet or []]
    T = len(Q)
    pen = np.zeros(T)
    selfd = np.zeros((T, len(pairs)))
    soles = np.zeros((T, len(ids), 3))
    for t in range(T):
        d.qpos[:] = Q[t]
        mujoco.mj_kinematics(m, d)
        if floor_pairs:
            pen[t] = _depths(m, d, floor_pairs).max(initial=0.0)
        selfd[t] = _depths(m, d, pairs)
        for k, (kind, i) in enumerate(ids):
            soles[t, k] = d.site_xpos[i] if kind == "site" else d.xpos[i]
    deep = selfd > DEEP_M
    count = deep.sum(0)
    names = [f"{_body(m, a)}|{_body(m, b)}" for a, b in pairs]
    touched = [names[k] for k in np.argsort(-count, kind="stable") if count[k] > 0]
    stance = slide_mean = slide_share = None
    if ids:
        low = soles[..., 2].min(axis=1)
        stance = (float(np.median(low)), float(np.percentile(low, 95)))
        near = soles[..., 2] < NEAR_FLOOR_M
        both = near[1:] & near[:-1]
        speed = np.linalg.norm(np.diff(soles[..., :2], axis=0), axis=-1) * fps
        if both.any():
            slide_mean, slide_share = float(speed[both].mean()), float((speed[both] > SLIDING_M_PER_S).mean())
        else:
            slide_mean, slide_share = 0.0, 0.0
    q = robot.joints_of(Q)
    vel = np.abs(np.diff(q, axis=0)) * fps if T > 1 else np.zeros((0, q.shape[1]))
    return RetargetQuality(
        penetration_max_m=float(pen.max()) if floor_pairs else None,
        penetration_frames_share=float((pen > DEEP_M).mean()) if floor_pairs else None,
        stance_foot_height_median_m=None if stance is None else stance[0],
        stance_foot_height_p95_m=None if stance is None else stance[1],
        foot_sliding_mean_m_per_s=slide_mean,
        foot_sliding_share=slide_share,
        self_contact_frames=int(deep.any(axis=1).sum()),
        self_contact_max_m=float(selfd.max(initial=0.0)),
        self_contact_pairs=touched,
        joint_limit_violations=int(robot.limit_violations(q)),
        velocity_limit_violations=int(np.sum(vel > robot.velocity_limits * 1.001)),
    )


def _body(m: mujoco.MjModel, g: int) -> str:
    b = int(m.geom_bodyid[g])
    return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body_{b}"
