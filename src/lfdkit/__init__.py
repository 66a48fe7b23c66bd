"""lfdkit: teach robots motions and collaborative behaviours from human demonstrations.

Conventions used throughout: metres, radians, seconds; world frame z-up; arrays with time first,
``(T, ...)``. Human demonstrations are :class:`lfdkit.motion.Motion`; robot outputs are
:class:`lfdkit.robots.JointTrajectory`.
"""

from __future__ import annotations

__version__ = "0.1.0"

from lfdkit.errors import LfdError  # noqa: E402

__all__ = ["__version__", "LfdError"]
