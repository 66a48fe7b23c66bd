"""Human motion: the :class:`Motion` type, file formats, operations and procedural demonstrations.

Notation: ``T`` frames, ``J`` joints; positions ``(T, J, 3)`` in metres in a z-up world frame;
rotations are 3x3 matrices acting on column vectors; angles in radians.
"""

from lfdkit.motion.io import load_motion, save_motion
from lfdkit.motion.motion import Motion, landmark_table, segment_table
from lfdkit.motion.ops import (
    SEGMENTS,
    arm_xyz,
    at_rate,
    body_frame,
    heading_align,
    joint_angles,
    markers,
    mirror,
    resample,
    root_relative,
    segment_channels,
    trim,
)
from lfdkit.motion.skeleton import Skeleton, forward_kinematics

__all__ = [
    "Motion",
    "Skeleton",
    "forward_kinematics",
    "load_motion",
    "save_motion",
    "landmark_table",
    "segment_table",
    "resample",
    "at_rate",
    "trim",
    "mirror",
    "root_relative",
    "heading_align",
    "body_frame",
    "arm_xyz",
    "markers",
    "joint_angles",
    "segment_channels",
    "SEGMENTS",
]
