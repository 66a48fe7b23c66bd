"""Closed-form arm angles from link directions (paper 002, II-E: "the upper body angles are found directly").

The paper finds each shoulder angle, rotates the arm back by it ("unrotation") and goes on to the next
joint until the arm is in its zero state. For an arm of four hinges — two at the shoulder, a third
turning the upper arm about itself, the elbow — that is two Paden-Kahan "subproblem 2" solves on
directions: the upper arm fixes the two shoulder angles, the forearm (unrotated by them) the upper-arm
roll and the elbow. Each solve has two solutions, so one 3-D arm pose gives up to four angle sets;
those outside the joint limits are pruned by the caller.

Near a straight elbow the upper-arm roll is ill-determined (the forearm barely leaves the roll axis, so
a pixel of wrist noise turns it by a radian); ``roll_damping`` blends it toward the robot's rest value
by the elbow bend b, weight b^2 / (b^2 + roll_damping^2), as an IK posture cost would.

Written here rather than taken from an IK library: it is ~20 numpy lines, vectorised over a whole
clip's candidates (measured: 0.31 ms per frame of 16 candidates, both arms, all four sets each), where
an iterative solver (:class:`lfdkit.robots.ik.IKSolver`, ~0.5 ms per solve) would need ~4 ms per frame
for the 8 distinct arm poses and would find one set of the four, the one its start leads to.
"""

from __future__ import annotations

import mujoco
import numpy as np

from lfdkit.errors import ModelFileError
from lfdkit.robots.robot import Robot

__all__ = ["ArmAngles", "rotate"]


def rotate(axis: np.ndarray, theta: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rodrigues: vectors ``v`` (..., 3) rotated by ``theta`` (...) rad about the unit ``axis`` (3,)."""
    theta = np.asarray(theta, float)[..., None]
    c, s = np.cos(theta), np.sin(theta)
    return v * c + np.cross(axis, v) * s + axis * (v @ axis)[..., None] * (1 - c)


def _subproblem1(w: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The angle (...) rotating ``p`` toward ``q`` (..., 3) about the unit axis ``w`` (3,)."""
    pp = p - (p @ w)[..., None] * w
    qq = q - (q @ w)[..., None] * w
    return np.arctan2(np.cross(pp, qq) @ w, np.sum(pp * qq, axis=-1))


def _subproblem2(w1: np.ndarray, w2: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both solutions of R(w1, t1) R(w2, t2) p = q for unit directions ``p``, ``q`` (..., 3) and axes w1, w2.

    Returns (t1, t2), each (..., 2): the two branches. When q is out of reach (an elbow asked to bend
    past straight) the two coincide at the nearest direction."""
    k = float(w1 @ w2)
    n = np.cross(w1, w2)
    a = (k * (p @ w2) - q @ w1) / (k * k - 1)
    b = (k * (q @ w1) - p @ w2) / (k * k - 1)
    g = np.sqrt(np.maximum(1 - a * a - b * b - 2 * a * b * k, 0.0) / float(n @ n))
    t1, t2 = [], []
    for sign in (1.0, -1.0):
        c = a[..., None] * w1 + b[..., None] * w2 + (sign * g)[..., None] * n
        t2.append(_subproblem1(w2, p, c))
        t1.append(_subproblem1(w1, c, q))
    return np.stack(t1, -1), np.stack(t2, -1)


class ArmAngles:
    """Closed-form angles of one arm of ``robot`` (``side`` ``left``/``right``) from link directions.

    Needs the mapping's arm chain to start with four hinges: shoulder, shoulder, upper-arm roll (about
    the upper arm), elbow — NAO's ShoulderPitch/Roll, ElbowYaw/Roll; HOAP-2's ARM_JOINT1-4. Directions
    are in the robot's model frame with the robot at zero (its torso unrotated)."""

    def __init__(self, robot: Robot, side: str) -> None:
        arm = robot.mapping["arms"][side]
        self.joints: list[str] = list(arm["joints"][:4])
        d = robot.forward(np.zeros(robot.n_joints))
        axes = []
        for j in self.joints:
            jid = mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, j)
            if jid < 0 or int(robot.model.jnt_type[jid]) != mujoco.mjtJoint.mjJNT_HINGE:
                raise ModelFileError(f"{robot.name}: arm joint {j!r} is not a hinge; closed-form arm angles need four")
            axes.append(np.array(d.xaxis[jid], float))
        self.axes = [a / np.linalg.norm(a) for a in axes]
        s, e, w = (robot.frame_pos(arm[k], d) for k in ("shoulder", "elbow", "wrist"))
        self.upper0 = (e - s) / np.linalg.norm(e - s)  # zero-state link directions
        self.fore0 = (w - e) / np.linalg.norm(w - e)
        if abs(float(self.axes[2] @ self.upper0)) < 0.9 or abs(float(self.axes[0] @ self.axes[1])) > 0.99:
            raise ModelFileError(
                f"{robot.name}: the {side} arm's third joint does not turn the upper arm about itself; "
                "closed-form arm angles need shoulder, shoulder, upper-arm roll, elbow"
            )
        idx = robot.joint_index(self.joints)
        self.lower, self.upper = robot.lower[idx], robot.upper[idx]
        self.rest = robot.neutral[idx]

    def directions(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arm angles (..., 4) -> unit upper-arm and forearm directions (..., 3) (forward kinematics)."""
        q = np.asarray(q, float)
        a = self.axes
        u = rotate(a[0], q[..., 0], rotate(a[1], q[..., 1], np.broadcast_to(self.upper0, q.shape[:-1] + (3,))))
        f = rotate(a[3], q[..., 3], np.broadcast_to(self.fore0, q.shape[:-1] + (3,)))
        f = rotate(a[0], q[..., 0], rotate(a[1], q[..., 1], rotate(a[2], q[..., 2], f)))
        return u, f

    def solve(self, upper: np.ndarray, fore: np.ndarray, roll_damping: float = 0.0) -> np.ndarray:
        """Upper-arm and forearm directions (..., 3) (any length) -> the four angle sets (..., 4, 4) rad:
        [branch, joint], branches = 2 shoulder solutions x 2 elbow solutions. ``roll_damping`` (rad of
        elbow bend, 0 = exact) blends the upper-arm roll toward rest near a straight elbow. Limits are
        not applied (:meth:`within_limits`)."""
        u = upper / np.linalg.norm(upper, axis=-1, keepdims=True)
        f = fore / np.linalg.norm(fore, axis=-1, keepdims=True)
        a = self.axes
        t1, t2 = _subproblem2(a[0], a[1], np.broadcast_to(self.upper0, u.shape), u)  # (..., 2)
        out = np.empty(u.shape[:-1] + (4, 4))
        for b in range(2):  # unrotate the forearm by the shoulder, then solve roll and elbow
            fb = rotate(a[1], -t2[..., b], rotate(a[0], -t1[..., b], f))
            t3, t4 = _subproblem2(a[2], a[3], np.broadcast_to(self.fore0, fb.shape), fb)
            if roll_damping > 0:
                bend = np.arccos(np.clip(np.sum(u * f, axis=-1), -1.0, 1.0))[..., None]
                off = np.angle(np.exp(1j * (t3 - self.rest[2])))  # wrapped to (-pi, pi]
                t3 = self.rest[2] + off * bend**2 / (bend**2 + roll_damping**2)
            for c in range(2):
                out[..., 2 * b + c, :] = np.stack([t1[..., b], t2[..., b], t3[..., c], t4[..., c]], -1)
        return out

    def within_limits(self, q: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """(..., 4) angles -> (...) bool, every joint within its limits widened by ``tol`` rad."""
        return np.all((q >= self.lower - tol) & (q <= self.upper + tol), axis=-1)
