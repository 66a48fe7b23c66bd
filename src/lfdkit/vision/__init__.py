"""Monocular colour-suit vision (paper 002, section II).

:mod:`~lfdkit.vision.suit` (the suit's colours; calibration of colours and joint offsets from labelled
frames), :mod:`~lfdkit.vision.render` (film any Motion wearing the suit with MuJoCo, with ground truth),
:mod:`~lfdkit.vision.detect` (per-pixel part maps, FFT-blurred joint maps with kinematic priors, 2-D
joints), :mod:`~lfdkit.vision.lift` (2-D candidates, foreshortening lift, smoothest path). The whole
pipeline to robot angles is :mod:`lfdkit.systems.monocular`.
"""

from lfdkit.vision.calibrate import calibrate
from lfdkit.vision.detect import Detector, joint_positions
from lfdkit.vision.render import Camera, SuitRenderer
from lfdkit.vision.suit import JOINTS, PARTS, SuitModel, SuitSpec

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
