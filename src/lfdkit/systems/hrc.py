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
from lfdkit.robots import scenes
from lfdkit.robots.robot import Robot

__all__ = ["SCENARIOS", "Scene", "TaskResult", "build_scene", "run_task", "run_scenario"]

#: scenario -> (the action that closes it, compartment kind)
SCENARIOS: dict[str, tuple[str, str]] = {
    "drawer": ("push_forward", "slide"),
    "closet": ("reach_side", "hinge_vertical"),
    "cabinet": ("reach_top", "hinge_horizontal"),
}
PUSHER_RADIUS = scenes.PUSHER_RADIUS  # m
_TOL = {
    "slide": 0.015,  # m at JACO size (scaled with the furniture)
    "hinge_vertical": np.deg2rad(5.0),
    "hinge_horizontal": np.deg2rad(5.0),
}
# magnetic catches: within this distance of closed a small force pulls the compartment shut
_CATCH = {"slide": (0.015, 5.0), "hinge_vertical": (np.deg2rad(10.0), 0.5), "hinge_horizontal": (np.deg2rad(10.0), 0.5)}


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
    spec = scenes.mounted_arm_spec(robot)
    arm = robot.mapping["arms"].get("right") or next(iter(robot.mapping["arms"].values()))
    scenes.add_pusher(spec, arm["end_effector"], PUSHER_RADIUS, robot.name)
    bare = spec.compile()  # the robot as mounted in the scene: where do its actions go?
    # furniture sized to the arm (JACO's 0.75 m reach -> 1): NAO's 0.25 m arm gets a doll's-house cabinet
    chain = [arm[k] for k in ("shoulder", "elbow", "wrist", "end_effector")]
    pts = np.array([scenes.site_path(bare, robot.joints, robot.neutral[None], f)[0] for f in chain])
    sc_len = float(np.clip(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() / 0.75, 0.25, 1.0))
    up = np.array([0.0, 0.0, 1.0])
    left = np.asarray(robot.mapping.left, float)
    opening = dict(opening or {})
    comps: dict[str, dict[str, Any]] = {}
    for scen, (action, kind) in SCENARIOS.items():
        path = scenes.site_path(bare, robot.joints, joint_paths[action], arm["end_effector"])
        f = contact_frame(path, up, up if kind == "hinge_vertical" else left)
        u, a, v = f["u"], f["a"], f["v"]
        # closed face 1.5 cm short of where the pusher's front gets to (the push presses it shut), jittered
        face = f["e"] + u * (PUSHER_RADIUS - 0.015 + rng.uniform(-0.004, 0.004))
        face = face + (v * rng.uniform(-0.02, 0.02) + a * rng.uniform(-0.02, 0.02)) * sc_len
        frame = scenes.PropFrame(face, u, v, a)  # body x = push direction, y = v, z = hinge axis
        if kind == "slide":
            op = opening.setdefault(scen, float(rng.uniform(0.08, 0.14) * sc_len))
            obj_pos = scenes.add_drawer(spec, scen, frame, sc_len)
        else:
            op = opening.setdefault(scen, float(rng.uniform(np.deg2rad(25), np.deg2rad(40))))
            obj_pos = scenes.add_door(spec, scen, frame, sc_len, lid=kind == "hinge_horizontal")
        kp = 400.0 * sc_len if kind == "slide" else 20.0 * sc_len**2  # the human beats the catch
        scenes.add_position_actuator(spec, f"{scen}_human", f"{scen}_joint", kp)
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
    scenes.add_free_object(spec, "object")  # the object the human takes out (placed at run time)
    model = spec.compile()
    for scen, c in comps.items():
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{scen}_joint")
        c["qadr"], c["dadr"] = int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid])
        c["actuator"] = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{scen}_human")
    acts, cols = scenes.joint_actuators(model, robot.joints)
    oq = int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "object_joint")])
    qadr = np.array([model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in robot.joints])
    return Scene(model, robot, comps, acts, cols, qadr, oq), opening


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
        return _simulate(scene, scenario, joint_paths, rng, fps, human_s, detection_delay_s, detection_noise,
                         time_limit_s, press_s, frames_cb)  # fmt: skip
    finally:  # the human lets go by zeroing the compartments' actuator gains: give the scene back as it was
        m.actuator_gainprm[acts], m.actuator_biasprm[acts] = saved


def _simulate(scene: Scene, scenario: str, joint_paths: dict[str, np.ndarray], rng: np.random.Generator, fps: float,
              human_s: float, detection_delay_s: float | None, detection_noise: float, time_limit_s: float,
              press_s: float, frames_cb) -> TaskResult:  # fmt: skip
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
