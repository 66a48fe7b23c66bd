"""Suit calibration (paper 002, II-A): the parts' RGB Gaussians from labelled frames, and the joint
offsets (peak -> joint) from the joints clicked in them. Its own module: it needs both the suit model
(:mod:`lfdkit.vision.suit`) and the detector (:mod:`lfdkit.vision.detect`), which needs the suit."""

from __future__ import annotations

import numpy as np

from lfdkit.errors import DataError
from lfdkit.vision.detect import Detector, fit_joint_offsets
from lfdkit.vision.suit import JOINTS, PATCHES, SuitModel, SuitSpec

__all__ = ["calibrate"]


def calibrate(
    frame: np.ndarray,
    labels: np.ndarray,
    names: list[str] | None = None,
    min_pixels: int = 3,
    *,
    joints2d: np.ndarray | None = None,
    joint_names: list[str] | None = None,
) -> SuitModel:
    """Fit one RGB Gaussian per label from a frame (H, W, 3) and its label image (H, W) (0 = background,
    k = names[k-1]), or from several: frames (N, H, W, 3) and labels (N, H, W), pixels pooled. Every part
    must have at least ``min_pixels`` labelled pixels.

    With ``joints2d`` ((J, 2) or (N, J, 2) pixels of ``joint_names``, default the tracked joints; NaN =
    not labelled) the joints clicked in the same frames also calibrate the joint offsets (peak -> joint)."""
    names = names or SuitSpec().labels
    frame = np.asarray(frame)
    rgb = frame[..., :3].astype(float) / (255.0 if frame.dtype == np.uint8 else 1.0)
    labels = np.asarray(labels)
    if labels.shape != rgb.shape[:-1]:
        raise DataError(f"label image {labels.shape} does not match the frame {rgb.shape[:-1]}")
    if rgb.ndim not in (3, 4):
        raise DataError(f"a frame must be (H, W, 3) or a stack (N, H, W, 3), got {frame.shape}")
    means, covs = [], []
    for k in range(len(names) + 1):
        px = rgb[labels == k]
        if len(px) < min_pixels:
            what = "background" if k == 0 else f"part {names[k - 1]!r}"
            raise DataError(
                f"{what} has {len(px)} labelled pixels (need >= {min_pixels}): label every part in the frame"
            )
        means.append(px.mean(0))
        covs.append(np.cov(px.T) + 1e-4 * np.eye(3))
    suit = SuitModel(list(names), np.array(means), np.array(covs), (rgb.shape[-2], rgb.shape[-3]))
    if joints2d is not None:
        known = ["head", *JOINTS, *PATCHES]
        joint_names = list(joint_names or known)
        unknown = [n for n in joint_names if n not in known]
        if unknown:
            raise DataError(f"unknown joint name(s) {', '.join(unknown)}; the suit tracks {', '.join(known)}")
        frames = frame if frame.ndim == 4 else frame[None]
        J = np.asarray(joints2d, float)
        suit.offsets = fit_joint_offsets(Detector(suit), frames, J if J.ndim == 3 else J[None], joint_names)
    return suit
