"""Robots on MuJoCo: models, limits, kinematics, IK, retargeting, replay and trajectory export.

Conventions: joint positions in radians, arrays (T, n) time-first, world frame z-up, metres.
"""

from lfdkit.robots.catalog import BUILTIN_ROBOTS, list_robots, load_robot
from lfdkit.robots.robot import Robot
from lfdkit.robots.trajectory import JointTrajectory

__all__ = ["Robot", "JointTrajectory", "load_robot", "list_robots", "BUILTIN_ROBOTS"]
