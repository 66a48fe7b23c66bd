"""Scene props for robot tasks in MuJoCo (``mujoco.MjSpec``), one builder per prop, dimensions named.

As dm_control composes scenes of small entities: a mounted arm (:func:`mounted_arm_spec`), a pusher
sphere at its end effector (:func:`add_pusher`), a drawer (:func:`add_drawer`), a hinged door or lid
(:func:`add_door`), a free object (:func:`add_free_object`) and a position actuator for whoever opens a
prop (:func:`add_position_actuator`). Props collide with the pusher only (contype 2, conaffinity 0 /
the pusher's conaffinity 2): not with the robot, not with each other. Every length is in metres at the
size of a 0.75 m-reach arm (JACO) and multiplied by ``scale`` for smaller arms.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.robots.robot import Robot

__all__ = ["PUSHER_RADIUS", "PropFrame", "mounted_arm_spec", "add_pusher", "add_drawer", "add_door",
           "add_free_object", "add_position_actuator", "site_path", "joint_actuators"]  # fmt: skip

PUSHER_RADIUS = 0.025  # m
_FURNITURE = {"contype": 2, "conaffinity": 0}  # felt by the pusher only
_PLAIN = {"contype": 0, "conaffinity": 0}  # visual only
_CARCASS_RGBA = [0.8, 0.75, 0.65, 0.5]
DRAWER_FRONT = (0.006, 0.12, 0.08)  # half sizes: thickness, half width, half height
DRAWER_BOX = (0.09, 0.1, 0.005)  # the drawer's bottom, behind the front
DRAWER_CARCASS = (0.1, 0.15, 0.09)
DOOR_WIDTH, DOOR_HALF_HEIGHT, DOOR_THICKNESS = 0.2, 0.1, 0.006
DOOR_HANDLE = 0.07  # the hand meets the door this far from the hinge


@dataclass(frozen=True)
class PropFrame:
    """Where a prop's closed face is: ``face`` (3,) m, ``u`` the direction that closes it (the push), ``v`` and
    ``a`` (the hinge axis) completing a right-handed frame (body x = u, y = v, z = a)."""

    face: np.ndarray
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray

    @property
    def quat(self) -> list[float]:
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, np.column_stack([self.u, self.v, self.a]).ravel())
        return q.tolist()


def mounted_arm_spec(robot: Robot) -> mujoco.MjSpec:
    """The robot's model as an arm mounted in a scene: no floating base (the body stands still, as the
    paper's posture control), gravity compensated (as JACO's and NAO's controllers do), and no collision
    geometry but the floor (it touches the world through the pusher only)."""
    from lfdkit.robots.catalog import _SPECS, _models_dir

    if robot.source in ("lfdkit", "dm_control") and robot.name in _SPECS:
        spec = _SPECS[robot.name]()
    elif robot.source == "lfdkit":
        spec = mujoco.MjSpec.from_file(str(_models_dir() / f"{robot.name}.xml"))
    else:
        spec = mujoco.MjSpec.from_file(robot.source)
    spec.option.timestep = min(spec.option.timestep, 0.002)
    if robot.floating:
        for j in list(spec.joints):
            if j.type == mujoco.mjtJoint.mjJNT_FREE:
                spec.delete(j)
    for b in spec.bodies:
        b.gravcomp = 1.0
    for g in spec.geoms:
        if g.name != "floor":
            g.contype, g.conaffinity = 0, 0
    return spec


def add_pusher(spec: mujoco.MjSpec, site: str, radius: float = PUSHER_RADIUS, robot: str = "robot") -> None:
    """A massless sphere of ``radius`` at the site ``site``: the robot geometry the props feel."""
    ee = spec.site(site)
    if ee is None:
        raise InvalidArgument(f"robot {robot!r}: end-effector site {site!r} not in the model")
    ee.parent.add_geom(name="pusher", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], pos=list(ee.pos),
                       contype=0, conaffinity=2, mass=0.0, density=0.0, rgba=[0.9, 0.6, 0.1, 1])  # fmt: skip


def add_drawer(spec: mujoco.MjSpec, name: str, frame: PropFrame, scale: float = 1.0) -> np.ndarray:
    """A drawer whose closed front is at ``frame.face``, sliding open along -u (joint ``{name}_joint``, 0-0.2 m),
    in a carcass behind the front (visual only). Returns where an object inside it sits (3,)."""
    u, a, face, quat = frame.u, frame.a, frame.face, frame.quat
    rgba = [0.55, 0.35, 0.2, 1]
    spec.worldbody.add_geom(name=f"{name}_carcass", type=mujoco.mjtGeom.mjGEOM_BOX,
                            size=(np.array(DRAWER_CARCASS) * scale).tolist(),
                            pos=(face + u * 0.105 * scale).tolist(), quat=quat, rgba=_CARCASS_RGBA, **_PLAIN)  # fmt: skip
    body = spec.worldbody.add_body(name=name, pos=face.tolist(), quat=quat, gravcomp=1.0)
    body.add_joint(name=f"{name}_joint", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[-1, 0, 0], range=[0.0, 0.2],
                   damping=8.0 * scale, frictionloss=0.5 * scale)  # fmt: skip
    t, w, h = DRAWER_FRONT
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[t, w * scale, h * scale], pos=[t, 0, 0], rgba=rgba,
                  mass=0.5 * scale, **_FURNITURE)  # fmt: skip
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=(np.array(DRAWER_BOX) * scale).tolist(),
                  pos=(np.array([0.1, 0, -0.07]) * scale).tolist(), rgba=rgba, mass=0.3 * scale, **_PLAIN)  # fmt: skip
    return face + (u * 0.1 - a * 0.05) * scale


def add_door(spec: mujoco.MjSpec, name: str, frame: PropFrame, scale: float = 1.0, *, lid: bool = False) -> np.ndarray:
    """A door (a lid with ``lid``) closed at ``frame.face``: it spans +v from a hinge about ``a`` placed
    :data:`DOOR_HANDLE` before the face, so the hand meets it there; opening (+angle, joint ``{name}_joint``,
    0-1.3 rad) swings it to -u. Returns where an object behind it sits (3,)."""
    u, v, quat = frame.u, frame.v, frame.quat
    rgba = [0.3, 0.6, 0.35, 1] if lid else [0.3, 0.45, 0.7, 1]
    width, height = DOOR_WIDTH * scale, DOOR_HALF_HEIGHT * scale
    hinge = frame.face - v * DOOR_HANDLE * scale
    body = spec.worldbody.add_body(name=name, pos=hinge.tolist(), quat=quat, gravcomp=1.0)
    body.add_joint(name=f"{name}_joint", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                   range=[0.0, 1.3 * (180.0 / np.pi if spec.compiler.degree else 1.0)],  # the model's angle unit
                   damping=1.0 * scale**2, frictionloss=0.1 * scale**2)  # fmt: skip
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[DOOR_THICKNESS, width / 2, height],
                  pos=[DOOR_THICKNESS, width / 2, 0], rgba=rgba, mass=0.4 * scale, **_FURNITURE)  # fmt: skip
    spec.worldbody.add_geom(name=f"{name}_carcass", type=mujoco.mjtGeom.mjGEOM_BOX,
                            size=[0.1 * scale, width / 2, height],
                            pos=(hinge + u * 0.11 * scale + v * width / 2).tolist(), quat=quat,
                            rgba=_CARCASS_RGBA, **_PLAIN)  # fmt: skip
    return hinge + (u * 0.1 + v * 0.1) * scale


def add_position_actuator(spec: mujoco.MjSpec, name: str, joint: str, kp: float) -> None:
    """A position servo on ``joint`` (gain ``kp``, damping kp / 10): the hand that opens a prop."""
    act = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.set_to_position(kp=kp, kv=kp / 10.0)


def add_free_object(spec: mujoco.MjSpec, name: str, half_size: float = 0.02) -> None:
    """A small free box (joint ``{name}_joint``) parked out of sight, gravity compensated (it is held)."""
    ob = spec.worldbody.add_body(name=name, pos=[0, 0, -1.0])
    ob.add_freejoint(name=f"{name}_joint")
    ob.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[half_size] * 3, rgba=[0.85, 0.2, 0.2, 1], **_PLAIN)
    ob.gravcomp = 1.0


def site_path(model: mujoco.MjModel, joints: list[str], q: np.ndarray, site: str) -> np.ndarray:
    """Joint positions (T, n) of ``joints`` -> world positions (T, 3) of ``site`` in a scene (kinematics only)."""
    d = mujoco.MjData(model)
    qadr = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in joints]
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    out = np.empty((len(q), 3))
    for t, qt in enumerate(q):
        d.qpos[qadr] = qt
        mujoco.mj_kinematics(model, d)
        out[t] = d.site_xpos[sid]
    return out


def joint_actuators(model: mujoco.MjModel, joints: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The actuators driving ``joints`` (ids) and the index in ``joints`` of each one's joint."""
    acts, cols = [], []
    for aid in range(model.nu):
        jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[aid, 0]))
        if jname in joints:
            acts.append(aid)
            cols.append(joints.index(jname))
    return np.array(acts), np.array(cols)
