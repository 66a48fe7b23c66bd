"""Robots on MuJoCo: models, limits, kinematics, IK, retargeting, replay and trajectory export.

Conventions: joint positions in radians, arrays (T, n) time-first, world frame z-up, metres.
"""

import os

if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"  # headless machines: software/GPU EGL offscreen rendering

from lfdkit.robots.catalog import BUILTIN_ROBOTS, list_robots, load_robot
from lfdkit.robots.robot import Robot
from lfdkit.robots.trajectory import JointTrajectory

__all__ = ["Robot", "JointTrajectory", "load_robot", "list_robots", "BUILTIN_ROBOTS"]
