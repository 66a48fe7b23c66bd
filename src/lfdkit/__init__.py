"""lfdkit: teach robots motions and collaborative behaviours from human demonstrations.

Conventions used throughout: metres, radians, seconds; world frame z-up; arrays with time first,
``(T, ...)``. Human demonstrations are :class:`lfdkit.motion.Motion`; robot outputs are
:class:`lfdkit.robots.JointTrajectory`.
"""

from __future__ import annotations

import os

__version__ = "0.1.0"

# headless machines: MuJoCo's offscreen rendering through EGL. Set here, before any module imports
# mujoco, because MuJoCo reads the variable once, at import.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

from lfdkit.errors import LfdError  # noqa: E402

__all__ = ["__version__", "LfdError"]
