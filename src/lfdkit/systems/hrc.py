"""Paper 001, section IV-B: human-robot collaborative task execution in MuJoCo physics.

A scene holds three compartments within the robot arm's reach: a drawer (slide joint), a closet door
(vertical hinge) and a cabinet lid (horizontal hinge). A scripted human opens one of them and takes
the object out; the open compartment is recognised from the scene (simulated detection: the
compartment joints read with noise after a delay); the robot retrieves the matching action from its
learned repertoire (a robot-latent trajectory per action kind, stored in the :class:`Hyperspace`
model), maps it to joints with INV-Tr and executes it with its position servos. Success: the
compartment is back within tolerance of closed before the time limit.

Each compartment is placed where its action goes: at the farthest point of the action's end-effector
path (forward kinematics of the INV-Tr joints), with the closed face perpendicular to the direction
the hand moves there, so that the push closes it. The robot touches the furniture through a sphere
at its end-effector site (the only robot geometry that collides with the furniture).
Each compartment has a magnetic catch (within 1.5 cm / 10 degrees of closed a small force pulls it
shut), as real furniture does. Seeds vary the compartment placement (lateral 2 cm, depth 5 mm), how far the human opens it,
the detection noise and the detection delay.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.progress import bar
from lfdkit.robots.robot import Robot

__all__ = ["SCENARIOS", "Scene", "TaskResult", "build_scene", "run_task", "run_scenario"]

#: scenario -> (the action that closes it, compartment kind)
SCENARIOS: dict[str, tuple[str, str]] = {
    "drawer": ("push_forward", "slide"),
    "closet": ("reach_side", "hinge_vertical"),
    "cabinet": ("reach_top", "hinge_horizontal"),
}
PUSHER_RADIUS = 0.025  # m
_TOL = {
    "slide": 0.015,  # m at JACO size (scaled with the furniture)
    "hinge_vertical": np.deg2rad(5.0),
    "hinge_horizontal": np.deg2rad(5.0),
}
# magnetic catches: within this distance of closed a small force pulls the compartment shut
_CATCH = {"slide": (0.015, 5.0), "hinge_vertical": (np.deg2rad(10.0), 0.5), "hinge_horizontal": (np.deg2rad(10.0), 0.5)}
_FURNITURE = {"contype": 2, "conaffinity": 0}  # collides with the pusher only (not the robot, not each other)


@dataclass
class Scene:
    """A compiled MuJoCo scene: robot (fixed base) + compartments + pusher sphere."""

    model: mujoco.MjModel
    robot: Robot
    compartments: dict[str, dict[str, Any]]  # scenario -> {joint qadr, open value, tolerance, actuator}
    robot_actuators: np.ndarray  # (n_act,) actuator ids driving the robot joints
    robot_columns: np.ndarray  # (n_act,) robot joint index of each actuator
    robot_qadr: np.ndarray  # (n,) scene qpos address of each robot joint
    object_qadr: int  # qpos address of the free object's joint


@dataclass
class TaskResult:
    success: bool
    action: str
    detected: str
    close_error: float  # final |joint - closed| (m for the drawer, rad for the doors)
    time_to_close_s: float | None
    timeline: dict[str, np.ndarray] = field(default_factory=dict)  # "t", "opening" (T, 3), "ee" (T, 3)

    def metrics(self) -> dict[str, Any]:
        return {
            "success": self.success,
            "action": self.action,
            "detected": self.detected,
            "close_error": self.close_error,
            "time_to_close_s": self.time_to_close_s,
        }


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def contact_frame(ee_path: np.ndarray, up: np.ndarray, axis_hint: np.ndarray) -> dict[str, np.ndarray]:
    """Where an action pushes: the farthest point ``e`` of the (T, 3) path from its start, the push
    direction ``u`` (motion over the 8 cm before ``e``), a hinge axis ``a`` perpendicular to ``u``
    (from ``axis_hint``) and ``v = a x u`` (so that ``(u, v, a)`` is right-handed)."""
    d0 = np.linalg.norm(ee_path - ee_path[0], axis=1)
    k = int(np.argmax(d0))
    e = ee_path[k]
    back = np.linalg.norm(ee_path[: k + 1] - e, axis=1)
    j = np.flatnonzero(back >= 0.08)
    start = ee_path[j[-1]] if j.size else ee_path[0]
    u = _unit(e - start)
    a = axis_hint - u * float(axis_hint @ u)
    if np.linalg.norm(a) < 1e-6:
        a = up - u * float(up @ u)
    a = _unit(a)
    return {"e": e, "u": u, "a": a, "v": np.cross(a, u), "index": np.array(k)}


def _robot_spec(robot: Robot) -> mujoco.MjSpec:
    from lfdkit.robots.catalog import _SPECS, _models_dir

    if robot.source in ("lfdkit", "dm_control") and robot.name in _SPECS:
        return _SPECS[robot.name]()
    if robot.source == "lfdkit":
        return mujoco.MjSpec.from_file(str(_models_dir() / f"{robot.name}.xml"))
    return mujoco.MjSpec.from_file(robot.source)


def _quat_from_axes(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.column_stack([x, y, z]).ravel())
    return q.tolist()


def _site_path(model: mujoco.MjModel, robot: Robot, q: np.ndarray, site: str) -> np.ndarray:
    """(T, n) robot joints -> (T, 3) world positions of ``site`` in a scene model (kinematics only)."""
    d = mujoco.MjData(model)
    qadr = [model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in robot.joints]
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    out = np.empty((len(q), 3))
    for t, qt in enumerate(q):
        d.qpos[qadr] = qt
        mujoco.mj_kinematics(model, d)
        out[t] = d.site_xpos[sid]
    return out


def build_scene(
    robot: Robot,
    joint_paths: dict[str, np.ndarray],
    *,
    rng: np.random.Generator,
    opening: dict[str, float] | None = None,
) -> tuple[Scene, dict[str, float]]:
    """Compile the robot with the three compartments placed for the actions that close them.

    joint_paths : action name -> (T, n) robot joint trajectory (the repertoire, see
        :meth:`Hyperspace.action_joints`); must hold the three actions of :data:`SCENARIOS`
    opening : scenario -> how far the human opens it (m / rad); default drawn from ``rng``
    Returns the scene and the opening used per scenario.
    """
    missing = [a for a, _ in SCENARIOS.values() if a not in joint_paths]
    if missing:
        raise InvalidArgument(f"the repertoire lacks the action(s) {', '.join(missing)} the HRC scenarios need")
    spec = _robot_spec(robot)
    spec.option.timestep = min(spec.option.timestep, 0.002)
    if robot.floating:  # the arm works; the body stands still (paper: posture control as in [28])
        for j in list(spec.joints):
            if j.type == mujoco.mjtJoint.mjJNT_FREE:
                spec.delete(j)
    for b in spec.bodies:  # the robot's controller compensates gravity (as JACO's and NAO's do)
        b.gravcomp = 1.0
    for g in spec.geoms:  # the robot is mounted; it touches the world through the pusher only
        if g.name != "floor":
            g.contype, g.conaffinity = 0, 0
    arm = robot.mapping["arms"].get("right") or next(iter(robot.mapping["arms"].values()))
    ee = spec.site(arm["end_effector"])
    if ee is None:
        raise InvalidArgument(f"robot {robot.name!r}: end-effector site {arm['end_effector']!r} not in the model")
    # the pusher: a sphere at the end-effector site, the only robot geometry the furniture feels
    ee.parent.add_geom(
        name="pusher",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[PUSHER_RADIUS, 0, 0],
        pos=list(ee.pos),
        contype=0,
        conaffinity=2,
        mass=0.0,
        density=0.0,
        rgba=[0.9, 0.6, 0.1, 1],
    )
    bare = spec.compile()  # the robot as mounted in the scene: where do its actions go?
    # furniture sized to the arm (JACO's 0.75 m reach -> 1): NAO's 0.25 m arm gets a doll's-house cabinet
    chain = [arm[k] for k in ("shoulder", "elbow", "wrist", "end_effector")]
    pts = np.array([_site_path(bare, robot, robot.neutral[None], f)[0] for f in chain])
    sc_len = float(np.clip(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() / 0.75, 0.25, 1.0))
    up = np.array([0.0, 0.0, 1.0])
    left = np.asarray(robot.mapping.left, float)
    opening = dict(opening or {})
    comps: dict[str, dict[str, Any]] = {}
    for scen, (action, kind) in SCENARIOS.items():
        path = _site_path(bare, robot, joint_paths[action], arm["end_effector"])
        f = contact_frame(path, up, up if kind == "hinge_vertical" else left)
        u, a, v = f["u"], f["a"], f["v"]
        # closed face 1.5 cm short of where the pusher's front gets to (the push presses it shut), jittered
        face = f["e"] + u * (PUSHER_RADIUS - 0.015 + rng.uniform(-0.004, 0.004))
        face = face + (v * rng.uniform(-0.02, 0.02) + a * rng.uniform(-0.02, 0.02)) * sc_len
        quat = _quat_from_axes(u, v, a)  # body x = push direction, y = v, z = hinge axis
        rgba = {"slide": [0.55, 0.35, 0.2, 1], "hinge_vertical": [0.3, 0.45, 0.7, 1]}.get(kind, [0.3, 0.6, 0.35, 1])
        plain = {"contype": 0, "conaffinity": 0}
        if kind == "slide":
            op = opening.setdefault(scen, float(rng.uniform(0.08, 0.14) * sc_len))
            # carcass behind the face (visual only) and the drawer: front plate + box, sliding along -u
            spec.worldbody.add_geom(
                name=f"{scen}_carcass",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=(np.array([0.1, 0.15, 0.09]) * sc_len).tolist(),
                pos=(face + u * 0.105 * sc_len).tolist(),
                quat=quat,
                rgba=[0.8, 0.75, 0.65, 0.5],
                **plain,
            )
            body = spec.worldbody.add_body(name=scen, pos=face.tolist(), quat=quat, gravcomp=1.0)
            body.add_joint(
                name=f"{scen}_joint",
                type=mujoco.mjtJoint.mjJNT_SLIDE,
                axis=[-1, 0, 0],
                range=[0.0, 0.2],
                damping=8.0 * sc_len,
                frictionloss=0.5 * sc_len,
            )
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.006, 0.12 * sc_len, 0.08 * sc_len],
                pos=[0.006, 0, 0],
                rgba=rgba,
                mass=0.5 * sc_len,
                **_FURNITURE,
            )
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=(np.array([0.09, 0.1, 0.005]) * sc_len).tolist(),
                pos=(np.array([0.1, 0, -0.07]) * sc_len).tolist(),
                rgba=rgba,
                mass=0.3 * sc_len,
                **plain,
            )
            obj_pos = face + (u * 0.1 - a * 0.05) * sc_len
        else:
            op = opening.setdefault(scen, float(rng.uniform(np.deg2rad(25), np.deg2rad(40))))
            # body frame (u, v, a): the door spans +v from the hinge, opening (+angle about a) swings it to -u,
            # toward the robot; the hand's line meets the door 7 cm (JACO size) from the hinge
            width, height = 0.2 * sc_len, 0.1 * sc_len
            hinge = face - v * 0.07 * sc_len
            body = spec.worldbody.add_body(name=scen, pos=hinge.tolist(), quat=quat, gravcomp=1.0)
            body.add_joint(
                name=f"{scen}_joint",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=[0, 0, 1],
                range=[0.0, 1.3 * (180.0 / np.pi if spec.compiler.degree else 1.0)],  # the model's angle unit
                damping=1.0 * sc_len**2,
                frictionloss=0.1 * sc_len**2,
            )
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.006, width / 2, height],
                pos=[0.006, width / 2, 0],
                rgba=rgba,
                mass=0.4 * sc_len,
                **_FURNITURE,
            )
            spec.worldbody.add_geom(
                name=f"{scen}_carcass",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.1 * sc_len, width / 2, height],
                pos=(hinge + u * 0.11 * sc_len + v * width / 2).tolist(),
                quat=quat,
                rgba=[0.8, 0.75, 0.65, 0.5],
                **plain,
            )
            obj_pos = hinge + (u * 0.1 + v * 0.1) * sc_len
        act = spec.add_actuator(name=f"{scen}_human", target=f"{scen}_joint", trntype=mujoco.mjtTrn.mjTRN_JOINT)
        kp = 400.0 * sc_len if kind == "slide" else 20.0 * sc_len**2  # the human beats the catch
        act.set_to_position(kp=kp, kv=kp / 10.0)
        lin = sc_len if kind == "slide" else 1.0
        catch = (_CATCH[kind][0] * lin, _CATCH[kind][1] * (sc_len if kind == "slide" else sc_len**2))
        comps[scen] = {
            "action": action,
            "kind": kind,
            "open": op,
            "tol": float(_TOL[kind] * lin),
            "catch": catch,
            "obj_pos": obj_pos,
            "press_index": int(f["index"]),  # the path frame that reaches farthest: where it pushes
        }
    # the object the human takes out (put in the scenario's compartment at run time)
    ob = spec.worldbody.add_body(name="object", pos=[0, 0, -1.0])
    ob.add_freejoint(name="object_joint")
    ob.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.02, 0.02, 0.02], rgba=[0.85, 0.2, 0.2, 1], contype=0, conaffinity=0
    )
    ob.gravcomp = 1.0
    model = spec.compile()
    for scen, c in comps.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{scen}_joint")
        c["qadr"], c["dadr"] = int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid])
        c["actuator"] = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{scen}_human")
    acts, cols = [], []
    for aid in range(model.nu):
        jid = int(model.actuator_trnid[aid, 0])
        jname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, jid)
        if jname in robot.joints:
            acts.append(aid)
            cols.append(robot.joints.index(jname))
    oq = int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "object_joint")])
    qadr = np.array([model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in robot.joints])
    return Scene(model, robot, comps, np.array(acts), np.array(cols), qadr, oq), opening


def run_task(
    scene: Scene,
    scenario: str,
    joint_paths: dict[str, np.ndarray],
    *,
    rng: np.random.Generator,
    fps: float = 30.0,
    human_s: float = 1.0,
    detection_delay_s: float | None = None,
    detection_noise: float = 0.01,
    time_limit_s: float = 12.0,
    press_s: float = 0.4,
    frames_cb=None,
) -> TaskResult:
    """Simulate: the human opens ``scenario``'s compartment and takes the object; detection picks the
    open compartment; the robot executes the repertoire action for it.

    joint_paths : action name -> (T, n) full robot joint trajectories at ``fps``
    press_s : the command holds this long at the path's farthest point (it presses the compartment
        shut, as a person does): the position servos lag at that turnaround, by 1-2.3 cm on JACO
    frames_cb : optional callable(model, data) called at ``fps`` (video recording)
    """
    m = scene.model
    acts = [c["actuator"] for c in scene.compartments.values()]
    saved = m.actuator_gainprm[acts].copy(), m.actuator_biasprm[acts].copy()
    try:
        return _simulate(scene, scenario, joint_paths, rng=rng, fps=fps, human_s=human_s,
                         detection_delay_s=detection_delay_s, detection_noise=detection_noise,
                         time_limit_s=time_limit_s, press_s=press_s, frames_cb=frames_cb)  # fmt: skip
    finally:  # the human lets go by zeroing the compartments' actuator gains: give the scene back as it was
        m.actuator_gainprm[acts], m.actuator_biasprm[acts] = saved


def _simulate(
    scene: Scene,
    scenario: str,
    joint_paths: dict[str, np.ndarray],
    *,
    rng: np.random.Generator,
    fps: float = 30.0,
    human_s: float = 1.0,
    detection_delay_s: float | None = None,
    detection_noise: float = 0.01,
    time_limit_s: float = 12.0,
    press_s: float = 0.4,
    frames_cb=None,
) -> TaskResult:
    """The trial itself (:func:`run_task` restores the scene's actuator gains afterwards)."""
    if not (np.isfinite(press_s) and press_s >= 0):
        raise InvalidArgument(f"press_s must be >= 0 seconds, got {press_s}")
    if scenario not in scene.compartments:
        raise InvalidArgument(f"unknown scenario {scenario!r}; choose from {', '.join(scene.compartments)}")
    m, robot = scene.model, scene.robot
    d = mujoco.MjData(m)
    comps = scene.compartments
    first = next(iter(joint_paths.values()))[0]
    cols, acts = scene.robot_columns, scene.robot_actuators
    d.qpos[scene.robot_qadr] = first
    d.ctrl[acts] = first[cols]
    target = comps[scenario]
    oq = scene.object_qadr
    d.qpos[oq : oq + 3] = target["obj_pos"]
    d.qpos[oq + 3 : oq + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(m, d)
    steps = max(1, int(round(1.0 / (fps * m.opt.timestep))))
    delay = float(rng.uniform(0.1, 0.4)) if detection_delay_s is None else float(detection_delay_s)
    t_detect = human_s + delay
    names = list(comps)
    log_t, log_open, log_ee = [], [], []
    ee_sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, (robot.mapping["arms"].get("right") or {})["end_effector"])
    detected, action, t_start, closed_at = "", "", None, None
    n_total = int(time_limit_s * fps)
    path = None
    for k in bar(range(n_total), desc=f"{scenario} trial", unit="frame"):
        t = k / fps
        # the human: open the compartment over human_s, take the object out, let go
        if t < human_s:
            d.ctrl[target["actuator"]] = target["open"] * min(1.0, t / (0.8 * human_s))
        elif m.actuator_gainprm[target["actuator"], 0] != 0.0:
            for c in comps.values():
                m.actuator_gainprm[c["actuator"], 0] = 0.0
                m.actuator_biasprm[c["actuator"], 1:3] = 0.0
            d.qpos[oq : oq + 3] = target["obj_pos"] + np.array([0.0, 0.0, 2.0])  # in the human's hand, away
        # the robot: detect after the delay, then execute the retrieved action
        if t >= t_detect and not detected:
            frac = np.array([d.qpos[comps[n]["qadr"]] / comps[n]["open"] for n in names])
            frac = frac + rng.normal(0, detection_noise / 0.1, len(frac))
            detected = names[int(np.argmax(frac))] if frac.max() > 0.3 else "none"
            if detected != "none":
                action = comps[detected]["action"]
                path = joint_paths[action]
                k = comps[detected].get("press_index")
                if k is not None and press_s > 0:
                    hold = np.repeat(path[k : k + 1], int(round(press_s * fps)), axis=0)
                    path = np.concatenate([path[: k + 1], hold, path[k + 1 :]])
                t_start = t
        for c in comps.values():  # the catches
            c_q = float(d.qpos[c["qadr"]])
            d.qfrc_applied[c["dadr"]] = -c["catch"][1] if 0.0 < c_q < c["catch"][0] else 0.0
        if path is not None and t_start is not None:
            i = min(int(round((t - t_start) * fps)), len(path) - 1)
            d.ctrl[acts] = path[i, cols]
        else:
            d.ctrl[acts] = first[cols]
        mujoco.mj_step(m, d, nstep=steps)
        err = abs(float(d.qpos[target["qadr"]]))
        if t_start is not None and closed_at is None and err <= target["tol"]:
            closed_at = t + 1.0 / fps - t_start
        log_t.append(t)
        log_open.append([d.qpos[comps[n]["qadr"]] for n in names])
        log_ee.append(d.site_xpos[ee_sid].copy())
        if frames_cb is not None:
            frames_cb(m, d)
    final = abs(float(d.qpos[target["qadr"]]))
    ok = bool(detected == scenario and final <= target["tol"])
    return TaskResult(
        ok,
        action,
        detected,
        final,
        closed_at if ok else None,
        {"t": np.array(log_t), "opening": np.array(log_open), "ee": np.array(log_ee), "names": np.array(names)},
    )


def run_scenario(
    hs,
    robot: Robot,
    scenario: str,
    *,
    seed: int = 0,
    detection_noise: float = 0.01,
    detection_delay_s: float | None = None,
    time_limit_s: float = 12.0,
    press_s: float = 0.4,
    video_size: tuple[int, int] | None = None,
) -> tuple[TaskResult, np.ndarray | None]:
    """One HRC trial with a fitted :class:`~lfdkit.systems.hyperspace.Hyperspace` (its repertoire).

    Returns the result and, when ``video_size`` (width, height) is given, the RGB frames (T, H, W, 3) at 30 fps.
    """
    if scenario not in SCENARIOS:
        raise InvalidArgument(f"unknown scenario {scenario!r}; choose from {', '.join(SCENARIOS)}")
    hs.check_robot(robot)
    paths = {name: hs.action_joints(name, robot) for name in hs.repertoire_}
    rng = np.random.default_rng(seed)
    scene, _ = build_scene(robot, paths, rng=rng)
    frames: list[np.ndarray] = []
    cb = None
    renderer = None
    if video_size is not None:
        import os

        os.environ.setdefault("MUJOCO_GL", "egl")
        w, h = video_size
        m = scene.model
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), w)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), h)
        renderer = mujoco.Renderer(m, height=h, width=w)
        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(m, cam)
        d0 = mujoco.MjData(m)
        mujoco.mj_forward(m, d0)
        pts = np.array([d0.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, s)] for s in SCENARIOS])
        centre = pts.mean(0)
        cam.lookat[:] = centre
        cam.distance = max(0.5, 4.0 * float(np.linalg.norm(pts - centre, axis=1).max()))
        cam.azimuth, cam.elevation = 210.0, -25.0

        def cb(model, data):
            renderer.update_scene(data, cam)
            frames.append(renderer.render())

    try:
        res = run_task(
            scene,
            scenario,
            paths,
            rng=rng,
            detection_noise=detection_noise,
            detection_delay_s=detection_delay_s,
            time_limit_s=time_limit_s,
            press_s=press_s,
            frames_cb=cb,
        )
    finally:
        if renderer is not None:
            renderer.close()
    return res, (np.array(frames) if frames else None)
