"""Inverse kinematics on MuJoCo models with mink (differential IK as a QP, solved by daqp).

``IKSolver`` holds one mink problem: position or pose tasks on named frames, a posture
regularisation towards the robot's neutral pose, the model's equality constraints (e.g. NAO's coupled
HipYawPitch), hard joint-position limits and joint-velocity limits; ``solve`` warm-starts from the
previous solution, so consecutive frames of a motion cost one or two QP iterations each.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mink
import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.robots.collision_limit import SelfCollisionLimit
from lfdkit.robots.frame_tasks import FrameTasks
from lfdkit.robots.robot import Robot

__all__ = ["IKSolver", "IKTask"]

_EYE3 = np.eye(3)


@dataclass(frozen=True)
class IKTask:
    """A task on one robot frame: ``position_cost`` (and ``orientation_cost`` for pose tasks)."""

    frame: str
    position_cost: float = 1.0
    orientation_cost: float = 0.0


class IKSolver:
    """Differential IK for a robot.

    Parameters
    ----------
    robot : Robot
    tasks : the frames to track
    joints : only these joints move (others, and a floating base unless ``move_base``, are frozen)
    posture_cost : weight of the pull towards ``robot.neutral``
    velocity_limits : enforce ``robot.velocity_limits`` (per frame time ``1 / fps``)
    iterations : QP iterations per :meth:`solve` call
    tol : stop iterating once every position error is below this (metres)
    collision_pairs : MuJoCo geom id pairs kept apart (:class:`~lfdkit.robots.collision_limit.SelfCollisionLimit`:
        a pair within ``collision_margin`` m closes at most to ``collision_gap``, one nearer is pushed out); a
        step whose QP has no solution so (targets, limits and pairs at odds) only keeps the pairs from closing,
        and if that has none either, is solved without them
    """

    def __init__(
        self,
        robot: Robot,
        tasks: Sequence[IKTask],
        *,
        joints: Sequence[str] | None = None,
        move_base: bool = True,
        posture_cost: float = 1e-3,
        velocity_limits: bool = True,
        iterations: int = 3,
        tol: float = 5e-4,
        damping: float = 1e-4,
        collision_pairs: Sequence[tuple[int, int]] = (),
        collision_margin: float = 0.025,
        collision_gap: float = 0.005,
    ) -> None:
        self.robot = robot
        model = robot.model
        self.configuration = mink.Configuration(model)
        self.tasks = list(tasks)
        self._frames = FrameTasks(model, [(t.frame, robot.frame_id(t.frame)[0]) for t in self.tasks],
                                  [t.position_cost for t in self.tasks], [t.orientation_cost for t in self.tasks],
                                  lm_damping=1.0)  # fmt: skip
        self._P = np.zeros((len(self.tasks), 3))
        self._R = np.tile(np.eye(3), (len(self.tasks), 1, 1))
        self.posture = mink.PostureTask(model, cost=posture_cost)
        self.posture.set_target(robot.qpos(robot.neutral))
        self.extra: list = [self.posture]
        if model.neq > 0 and self._equality_matters(robot, joints):
            self.extra.append(mink.EqualityConstraintTask(model, cost=100.0))
        self.limits: list = [mink.ConfigurationLimit(model, gain=0.95)]
        if velocity_limits:
            vel = {j: float(v) for j, v in zip(robot.joints, robot.velocity_limits, strict=True)}
            self.limits.append(mink.VelocityLimit(model, vel))
        self._collision = (
            [SelfCollisionLimit(model, collision_pairs, margin=collision_margin, gap=collision_gap)]
            if len(collision_pairs)
            else []
        )
        self.collision_fallbacks = 0  # QP iterations without a solution under the collision limit (then relaxed)
        frozen: list[int] = []
        if joints is not None:
            keep = set(robot.joint_index(list(joints)))
            frozen += [robot._dadr[i] for i in range(robot.n_joints) if i not in keep]
        if robot.floating and (joints is not None or not move_base):
            frozen += list(range(6))
        self.constraints = [mink.DofFreezingTask(model, dof_indices=sorted(frozen))] if frozen else []
        self.iterations = iterations
        self.tol = tol
        self.damping = damping
        self.qpos = robot.qpos(robot.neutral)

    @staticmethod
    def _equality_matters(robot: Robot, joints: Sequence[str] | None) -> bool:
        """Whether the model's equality constraints touch a moving joint. Joint couplings between frozen
        joints (NAO's HipYawPitch pair, when only an arm moves) are left out of the QP: their rows
        cannot change the solution and cost a large part of an arm solve."""
        import mujoco

        if joints is None:
            return True
        m = robot.model
        moving = {m.jnt_qposadr[m.joint(n).id] for n in joints}
        for e in range(m.neq):
            if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
                return True
            ids = [m.eq_obj1id[e], m.eq_obj2id[e]]
            if any(i >= 0 and m.jnt_qposadr[i] in moving for i in ids):
                return True
        return False

    def reset(self, qpos: np.ndarray | None = None) -> None:
        self.qpos = self.robot.qpos(self.robot.neutral) if qpos is None else np.asarray(qpos, float).copy()

    def solve(
        self,
        targets: Mapping[str, np.ndarray | tuple[np.ndarray, np.ndarray]],
        dt: float = 1 / 30,
        iterations: int | None = None,
    ) -> np.ndarray:
        """Track ``targets`` (frame -> position (3,) or (position, rotation matrix (3, 3))) from the last solution.

        Returns the full MuJoCo qpos; joint limits always hold.
        """
        rotated = False
        for i, t in enumerate(self.tasks):
            if t.frame not in targets:
                raise InvalidArgument(f"IK target for frame {t.frame!r} missing")
            v = targets[t.frame]
            if isinstance(v, tuple):
                self._P[i], self._R[i] = v
                rotated = True
            else:
                self._P[i], self._R[i] = v, _EYE3
        self._frames.set_targets(self._P, self._R if rotated else None)
        conf = self.configuration
        conf.update(self.qpos)
        n = self.iterations if iterations is None else iterations
        step = dt / n
        tasks = [self._frames, *self.extra]
        for i in range(n):
            vel = self._step(conf, tasks, step)
            conf.integrate_inplace(vel, step)
            if i < n - 1 and self.tol and self.max_error(targets) < self.tol:
                break
        q = conf.q.copy()
        lo, hi = self.robot.lower, self.robot.upper
        qa = self.robot._qadr_arr
        q[qa] = np.clip(q[qa], lo, hi)  # the QP keeps limits up to its tolerance; make them exact
        self.qpos = q
        return q

    def _step(self, conf: mink.Configuration, tasks: list, step: float) -> np.ndarray:
        kw = {"damping": self.damping, "constraints": self.constraints or None}
        for repel in (True, False) if self._collision else ():  # pushed out; else kept from closing; else free
            for lim in self._collision:
                lim.repel = repel
            try:
                return mink.solve_ik(conf, tasks, step, "daqp", limits=self.limits + self._collision, **kw)
            except mink.NoSolutionFound:
                self.collision_fallbacks += 1
        return mink.solve_ik(conf, tasks, step, "daqp", limits=self.limits, **kw)

    def max_error(self, targets: Mapping[str, np.ndarray | tuple]) -> float:
        d = self.configuration.data
        err = 0.0
        for t in self.tasks:
            kind, i = self.robot.frame_id(t.frame)
            p = d.site_xpos[i] if kind == "site" else d.xpos[i]
            v = targets[t.frame]
            tgt = v[0] if isinstance(v, tuple) else v
            if t.position_cost > 0:
                err = max(err, float(np.linalg.norm(p - tgt)))
        return err
