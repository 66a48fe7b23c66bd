"""Position IK of one arm frame, as a small box-constrained QP solved by daqp directly.

This is the online responder's IK (paper 003, :class:`lfdkit.interact.robot_arm.RobotArm`), which runs once
per observed frame for every live session. It poses the same problem as :class:`lfdkit.robots.ik.IKSolver`
for one position task on a fixed set of arm joints -- a least-squares pull of the frame towards its target,
a weak pull towards the neutral posture, Levenberg-Marquardt damping, joint-position and joint-velocity
limits -- but in the arm's joints only, with the limits as variable bounds, so the QP is built from a few
small arrays and handed to daqp (the solver mink uses) without mink's general task and constraint
assembly. ``bench/live_load.py`` times both on the same targets (``arm_ik_ms``): mink's assembly is most of
the step's IK time, and the step's cost is what the live server's tail latency is made of.

Its error is the world-frame position error (mink's frame task measures it through the SE(3) logarithm);
both reach the same point when the target is reachable. Everything more general (several frames,
orientations, a moving base, equality constraints) stays with :class:`~lfdkit.robots.ik.IKSolver`.
"""

from __future__ import annotations

from collections.abc import Sequence

import daqp
import mujoco
import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.robots.ik import IKSolver
from lfdkit.robots.robot import Robot

__all__ = ["ArmPositionIK"]

_INF = 1e30  # daqp's "no bound"


class ArmPositionIK:
    """Track a position target (3,) m with one frame (site or body) by moving ``joints`` only.

    Per iteration, with the arm's Jacobian ``J`` (3, n), error ``e = target - p`` and posture error ``e0 =
    neutral - q``: minimise ``|c J dq - c e|^2 + w^2 |dq - e0|^2 + (damping + lm |c e|^2) |dq|^2`` over
    ``dq`` (rad) subject to ``gain (lower - q) <= dq <= gain (upper - q)`` and, with ``velocity_limits``,
    ``|dq| <= v_max dt / iterations``; ``c`` = ``position_cost``, ``w`` = ``posture_cost``, ``lm`` =
    ``lm_damping``. Stops early once the error is below ``tol`` (m). Joint limits always hold exactly.
    """

    def __init__(
        self,
        robot: Robot,
        frame: str,
        joints: Sequence[str],
        *,
        position_cost: float = 1.0,
        posture_cost: float = 1e-3,
        lm_damping: float = 1.0,
        damping: float = 1e-4,
        gain: float = 0.95,
        velocity_limits: bool = True,
        iterations: int = 2,
        tol: float = 5e-4,
        escape_error: float | None = 0.05,
        escape_iterations: int = 10,
    ) -> None:
        if iterations < 1:
            raise InvalidArgument(f"iterations must be >= 1, got {iterations}")
        if not joints:
            raise InvalidArgument("the arm needs at least one joint")
        if robot.model.neq > 0 and IKSolver._equality_matters(robot, joints):
            raise InvalidArgument(f"{robot.name}: an equality constraint couples a joint of the arm; use IKSolver")
        self.robot, self.frame = robot, frame
        self.kind, self._fid = robot.frame_id(frame)
        idx = robot.joint_index(list(joints))
        self._dofs = np.array([robot._dadr[i] for i in idx])
        self._qadr = np.array([robot._qadr[i] for i in idx])
        self.lower, self.upper = robot.lower[idx].copy(), robot.upper[idx].copy()
        self.vmax = robot.velocity_limits[idx].copy() if velocity_limits else np.full(len(idx), np.inf)
        self.neutral = robot.neutral[idx].copy()
        self.position_cost, self.posture_cost = float(position_cost), float(posture_cost)
        self.lm_damping, self.damping, self.gain = float(lm_damping), float(damping), float(gain)
        self.iterations, self.tol = int(iterations), float(tol)
        self.escape_error, self.escape_iterations = escape_error, int(escape_iterations)
        self.escapes = 0  # how often a corner was left by the restart from the neutral pose
        self._data = mujoco.MjData(robot.model)
        self._jac = np.zeros((3, robot.model.nv))
        self._A = np.zeros((0, len(idx)))  # bounds only: daqp takes the first len(bounds) rows as simple bounds
        self._sense = np.zeros(len(idx), dtype=np.intc)
        self.reset()

    def reset(self, qpos: np.ndarray | None = None) -> None:
        """Start the next :meth:`solve` from ``qpos`` (full MuJoCo qpos; the robot's neutral pose by default)."""
        self.qpos = self.robot.qpos(self.robot.neutral) if qpos is None else np.asarray(qpos, float).copy()

    def _position(self, q: np.ndarray) -> np.ndarray:
        d = self._data
        d.qpos[:] = q
        mujoco.mj_kinematics(self.robot.model, d)
        return d.site_xpos[self._fid] if self.kind == "site" else d.xpos[self._fid]

    def solve(self, target: np.ndarray, dt: float = 1 / 30) -> np.ndarray:
        """Move towards ``target`` (3,) m from the last solution over one frame of ``dt`` s; the full qpos.

        A descent can end in a corner of the joint box (several joints at their limits, the target still far)
        from which no step within the limits gets closer. When the error stays above ``escape_error`` (m)
        with two or more joints at a limit, the target is also solved from the neutral pose
        (``escape_iterations`` iterations, no per-frame velocity bound) and the better solution is kept:
        the solution jumps, the command does not (the responder's rate limiter moves the robot there)."""
        target = np.asarray(target, float)
        q, err = self._descend(self.qpos.copy(), target, dt / self.iterations, self.iterations)
        if self.escape_error is not None and err > self.escape_error:
            qa = q[self._qadr]
            at_limit = np.sum((qa - self.lower < 1e-3) | (self.upper - qa < 1e-3))
            if at_limit >= 2:
                q2, err2 = self._descend(self.robot.qpos(self.robot.neutral), target, None, self.escape_iterations)
                if err2 < err - 0.01:
                    q, self.escapes = q2, self.escapes + 1
        self.qpos = q
        return q.copy()

    def _descend(self, q: np.ndarray, target: np.ndarray, step: float | None, iterations: int) -> tuple[np.ndarray, float]:
        """``iterations`` QP steps from qpos ``q`` (each bounded by the velocity limits over ``step`` s; None:
        by the joint limits only) -> (qpos, error m)."""
        m, d = self.robot.model, self._data
        qa = q[self._qadr]
        c, w = self.position_cost, self.posture_cost
        n = len(qa)
        vstep = self.vmax * step if step is not None else np.full(n, np.inf)
        p = self._position(q)
        for _ in range(iterations):
            mujoco.mj_comPos(m, d)  # the Jacobian needs the kinematics of q and the com-based motion dofs
            if self.kind == "site":
                mujoco.mj_jacSite(m, d, self._jac, None, self._fid)
            else:
                mujoco.mj_jacBody(m, d, self._jac, None, self._fid)
            J = c * self._jac[:, self._dofs]
            e = c * (target - p)
            H = J.T @ J
            H.flat[:: n + 1] += w * w + self.damping + self.lm_damping * float(e @ e)
            f = -(J.T @ e + w * w * (self.neutral - qa))
            hi = np.minimum(self.gain * (self.upper - qa), vstep)
            lo = np.maximum(self.gain * (self.lower - qa), -vstep)
            dq, _, flag, _ = daqp.solve(H, f, self._A, np.minimum(hi, _INF), np.maximum(lo, -_INF), self._sense)
            if flag <= 0:  # box bounds around the current q are always feasible: a failure is numerical
                raise RuntimeError(f"daqp failed on the arm IK (exit flag {flag})")
            qa = np.clip(qa + dq, self.lower, self.upper)
            q[self._qadr] = qa
            p = self._position(q)
            if self.tol and float(np.linalg.norm(p - target)) < self.tol:
                break
        return q, float(np.linalg.norm(p - target))

    def error(self, target: np.ndarray) -> float:
        """Distance (m) of the frame at the last solution from ``target`` (3,)."""
        return float(np.linalg.norm(self._position(self.qpos) - np.asarray(target, float)))
