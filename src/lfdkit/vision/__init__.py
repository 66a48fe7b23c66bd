"""Monocular colour-suit vision (paper 002, section II), work in progress (issue 7).

Done: :mod:`~lfdkit.vision.suit` (the suit's colours, calibration from labelled pixels),
:mod:`~lfdkit.vision.render` (film any Motion wearing the suit with MuJoCo, with ground truth),
:mod:`~lfdkit.vision.detect` (per-pixel part maps and FFT-blurred joint maps, 2-D joints).
Not yet: pose candidates, 3-D lifting, robot angles, smoothest-path search, ``video imitate``.
"""

from lfdkit.vision.detect import Detector, joint_positions
from lfdkit.vision.render import Camera, SuitRenderer
from lfdkit.vision.suit import JOINTS, PARTS, SuitModel, SuitSpec, calibrate

__all__ = [
    "PARTS",
    "JOINTS",
    "SuitSpec",
    "SuitModel",
    "calibrate",
    "Camera",
    "SuitRenderer",
    "Detector",
    "joint_positions",
]
