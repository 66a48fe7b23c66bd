"""The robot's answer in paper 003: the controlled agent's gesture hand, shoulder-aligned and scaled to the
robot's reach (:class:`lfdkit.robots.retarget.ArmFrame`), tracked by position IK on the robot's arm
(:class:`lfdkit.robots.arm_ik.ArmPositionIK`: it runs per frame for every live session)."""

from __future__ import annotations

import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.robots.arm_ik import ArmPositionIK
from lfdkit.robots.retarget import ArmFrame

__all__ = ["RobotArm"]


class RobotArm:
    """The controlled agent's gesture hand -> robot end-effector target (shoulder-aligned, scaled) -> IK."""

    def __init__(self, robot, model, side: str = "right", fps: float = 30.0) -> None:
        arm = robot.mapping.arms.get(side)
        if arm is None:
            raise InvalidArgument(f"robot {robot.name!r} has no {side} arm in its mapping")
        self.robot, self.arm = robot, arm
        s = side[0]
        mk = model.markers_
        self.i_sh, self.i_el, self.i_ha = mk.index(f"{s}_shoulder"), mk.index(f"{s}_elbow"), mk.index(f"{s}_hand")
        C = np.concatenate([d.controlled for d in model.demos_])
        reach_h = float(
            np.median(np.linalg.norm(C[:, self.i_el] - C[:, self.i_sh], axis=1))
            + np.median(np.linalg.norm(C[:, self.i_ha] - C[:, self.i_el], axis=1))
        )
        self.frame = ArmFrame.of(robot, arm, reach_h)
        self.ik = ArmPositionIK(robot, arm["end_effector"], arm["joints"], iterations=2, posture_cost=1e-3)
        from lfdkit.robots.feasibility import Limits, RateLimiter

        self.limiter = RateLimiter(Limits.of(robot), fps)  # the online command within every joint limit

    def target(self, controlled: np.ndarray) -> np.ndarray:
        """Controlled markers (Nc, 3) in the pair frame -> robot-world end-effector target (3,).

        The robot stands where the controlled agent stands, facing the observed agent (-x of the pair
        frame): pair (x, y, z) -> robot (forward, left, up) = (-x, -y, z), scaled by the reach ratio."""
        v = controlled[self.i_ha] - controlled[self.i_sh]
        f = self.frame
        return f.virtual_shoulder + f.scale * (f.axes @ np.array([-v[0], -v[1], v[2]]))

    def to_pair(self, ee: np.ndarray, controlled: np.ndarray) -> np.ndarray:
        """Robot end-effector positions (T, 3) back in the pair frame, at the controlled agent's shoulder
        (T, Nc, 3): the inverse of :meth:`target`, so the robot's hand can be drawn beside the human's."""
        return controlled[:, self.i_sh] + self.frame.hand_offset(np.atleast_2d(ee)) * np.array([-1.0, -1.0, 1.0])

    def solve(self, target: np.ndarray, dt: float) -> tuple[np.ndarray, float]:
        qpos = self.ik.solve(target, dt)
        q = self.limiter.step(self.robot.joints_of(qpos))
        return q, self.ik.error(target)

    def reset(self) -> None:
        self.ik.reset()
        self.limiter.reset()
