"""Paper 001's training data: each demonstration paired with the robot's poses for the same frames by
kinesthetic pairing (``arm`` retargeting), and the arm normalisation of the human observations."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.motion.motion import Motion
from lfdkit.motion.ops import arm_xyz, at_rate
from lfdkit.progress import bar
from lfdkit.robots.retarget import retarget
from lfdkit.robots.robot import Robot

__all__ = ["Action", "paired_actions", "normalized_arm", "task_features"]


def normalized_arm(X: np.ndarray) -> np.ndarray:
    """(T, 9) shoulder/elbow/wrist -> (T, 9) relative to the shoulder, in units of the median arm length."""
    sh, el, wr = X[:, :3], X[:, 3:6], X[:, 6:]
    length = float(np.median(np.linalg.norm(el - sh, axis=1) + np.linalg.norm(wr - el, axis=1)))
    rel = np.concatenate([np.zeros_like(sh), el - sh, wr - sh], axis=1)
    return rel / max(length, 1e-9)


def task_features(X: np.ndarray) -> np.ndarray:
    """(T, 9) shoulder/elbow/wrist -> (T, 12): elbow and wrist relative to the shoulder in metres, then the same
    in units of the median arm length: the inputs of the task-space decoder. Both, because a robot mapping
    scales the hand either by a fixed factor (JACO: the human's metres) or by the reach ratio (NAO: arm lengths),
    and the decoder is not told which."""
    rel = normalized_arm(X)[:, 3:]
    metres = X[:, 3:] - np.tile(X[:, :3], 2)
    return np.concatenate([metres, rel], axis=1)


@dataclass
class Action:
    """One demonstration: human arm (T, 9) metres, robot arm joints (T, k) rad, end-effector target (T, 3)."""

    name: str
    human: np.ndarray
    robot: np.ndarray
    ee_target: np.ndarray


def paired_actions(
    motions: list[Motion], robot: Robot, *, side: str = "right", fps: float = 30.0, names: list[str] | None = None
) -> list[Action]:
    """Kinesthetic pairing of each motion (``arm`` mode retargeting) into training actions."""
    arm = robot.mapping.get("arms", {}).get(side)
    if arm is None:
        raise InvalidArgument(f"robot {robot.name!r} has no {side} arm in its mapping")
    idx = robot.joint_index(arm["joints"])
    out = []
    for i, m in enumerate(bar(motions, desc=f"kinesthetic pairing -> {robot.name}", unit="demo")):
        mm = at_rate(m, fps)
        res = retarget(mm, robot, mode="arm", side=side, fps=fps)
        out.append(
            Action(
                names[i] if names else m.source.get("synth", {}).get("kind", f"action{i}"),
                arm_xyz(mm, side),
                res.trajectory.positions[:, idx],
                res.targets[arm["end_effector"]],
            )
        )
    return out
