"""Suit calibration (paper 002, II-A): the parts' RGB Gaussians from labelled frames, and the joint
offsets (peak -> joint) from the joints clicked in them. Its own module: it needs both the suit model
(:mod:`lfdkit.vision.suit`) and the detector (:mod:`lfdkit.vision.detect`), which needs the suit."""

from __future__ import annotations

import numpy as np

from lfdkit.errors import DataError
from lfdkit.vision.detect import Detector, joint_positions, offsets_from_peaks
from lfdkit.vision.lift import BodyProportions
from lfdkit.vision.offset_prior import OFFSET_SCALE, OffsetPrior, shrink_offsets
from lfdkit.vision.suit import JOINTS, PATCHES, SuitModel, SuitSpec

__all__ = ["CALIB_CANDIDATES", "CALIB_FRAMES", "calibrate", "part_pixels", "choose_calibration_frames"]

#: Frames the suit is calibrated on by default (``video render --calib-out``, the demo, the benches): "a few
#: frames of the performer" (paper 002 gives no count). Four, set by the labelling a user is asked to do, not
#: by the held-out scores; more frames show more views of each part (a performer turning round shows its
#: colours under other light), which lowered the held-out mean and worst-subject error on the shared clips
#: (docs/vision.md, "How many calibration frames"; a frame that calibrates badly still costs its clip).
CALIB_FRAMES = 4
#: Frames of the clip, spread over it, the calibration frames are chosen among (a label image rendered for each).
CALIB_CANDIDATES = 40


def calibrate(
    frame: np.ndarray,
    labels: np.ndarray,
    names: list[str] | None = None,
    min_pixels: int = 3,
    *,
    joints2d: np.ndarray | None = None,
    joint_names: list[str] | None = None,
    offset_prior: OffsetPrior | None = None,
    offset_scale: float = OFFSET_SCALE,
) -> SuitModel:
    """Fit one RGB Gaussian per label from a frame (H, W, 3) and its label image (H, W) (0 = background,
    k = names[k-1]), or from several: frames (N, H, W, 3) and labels (N, H, W), pixels pooled. Every part
    must have at least ``min_pixels`` labelled pixels.

    With ``joints2d`` ((J, 2) or (N, J, 2) pixels of ``joint_names``, default the tracked joints; NaN =
    not labelled) the joints clicked in the same frames also calibrate the joint offsets (peak -> joint) and
    the performer's bone ratios (``body_ratios``); with an ``offset_prior`` (other performers' offsets,
    :mod:`lfdkit.vision.offset_prior`) the offsets are shrunk toward it
    (:func:`lfdkit.vision.offset_prior.shrink_offsets` with ``offset_scale``)."""
    names = names or SuitSpec().labels
    frame = np.asarray(frame)
    rgb = frame[..., :3].astype(float) / (255.0 if frame.dtype == np.uint8 else 1.0)
    labels = np.asarray(labels)
    if labels.shape != rgb.shape[:-1]:
        raise DataError(f"label image {labels.shape} does not match the frame {rgb.shape[:-1]}")
    if rgb.ndim not in (3, 4):
        raise DataError(f"a frame must be (H, W, 3) or a stack (N, H, W, 3), got {frame.shape}")
    means, covs = [], []
    per_frame = part_pixels(labels if labels.ndim == 3 else labels[None], len(names))
    for k in range(len(names) + 1):
        px = rgb[labels == k]
        if len(px) < min_pixels:
            what = "background" if k == 0 else f"part {names[k - 1]!r}"
            seen = ", ".join(f"frame {i}: {c}" for i, c in enumerate(per_frame[:, k]))
            raise DataError(
                f"{what} has {len(px)} labelled pixels in the {len(per_frame)} frame(s) given ({seen}; need >= "
                f"{min_pixels}): add a frame where it is visible (`lfdkit video render --calib-out` chooses "
                "frames that together show every part)"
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
        J = J if J.ndim == 3 else J[None]
        det = Detector(suit)
        peaks = np.array([joint_positions(det.joint_maps(det.part_maps(f)), joint_names) for f in frames])
        own = offsets_from_peaks(peaks, J, joint_names)
        suit.offset_frames = own.frames
        suit.offsets = shrink_offsets(own.mean, own.frames, offset_prior, offset_scale)
        if {"neck", "l_hip", "r_hip"} <= set(joint_names):
            suit.body_ratios = BodyProportions.from_image_joints(J, joint_names).ratios
    return suit


def part_pixels(labels: np.ndarray, n_parts: int) -> np.ndarray:
    """Labelled pixels per frame and label: label images (N, H, W) (0 = background, k = part k) ->
    counts (N, n_parts + 1); labels above ``n_parts`` are ignored."""
    lab = np.asarray(labels).reshape(len(labels), -1)
    return np.stack([np.bincount(x[x <= n_parts], minlength=n_parts + 1) for x in lab])


def choose_calibration_frames(
    counts: np.ndarray,
    n: int = 1,
    *,
    well: int = 30,
    min_pixels: int = 3,
    max_cover: int = 3,
    names: list[str] | None = None,
) -> list[int]:
    """Rows of ``counts`` (N, K): labelled pixels per candidate frame and label, from :func:`part_pixels`)
    to calibrate from: at least ``n`` frames that together show every label with ``well`` pixels where the
    candidates allow it (greedy cover: first the frame that shows every part best, then the frames that add
    the most of the parts still short; beyond ``max_cover`` frames only while a part has fewer than
    ``min_pixels``), the rest spread in time over frames that show every part. Raises
    DataError naming the labels no candidate shows with ``min_pixels`` (``names``: of labels 1..K-1)."""
    counts = np.asarray(counts, float)
    if counts.ndim != 2 or len(counts) == 0:
        raise DataError(f"pixel counts must be (frames, labels) with frames >= 1, got {counts.shape}")
    pooled = counts.sum(0)
    if (pooled < min_pixels).any():
        label = ["background", *(names or [])]
        short = [label[k] if k < len(label) else f"label {k}" for k in np.flatnonzero(pooled < min_pixels)]
        raise DataError(f"{', '.join(short)}: fewer than {min_pixels} pixels in all {len(counts)} candidate frames "
                        "together, never visible from this camera (film from another --azimuth or --distance)")  # fmt: skip
    chosen: list[int] = []
    have = np.zeros(counts.shape[1])
    while not (have >= well).all() and len(chosen) < len(counts):
        if len(chosen) >= max_cover and (have >= min_pixels).all():
            break  # a part that is small in every frame (a far ankle): more copies of it add little
        gain = np.minimum(have + counts, well).sum(1) - np.minimum(have, well).sum()
        gap = np.abs(np.arange(len(counts))[:, None] - np.array(chosen or [-len(counts)])[None]).min(1)
        # ties: the frame whose least visible part is seen best, then the one farthest from those chosen
        score = gain * 1e9 + counts.min(1) * 1e4 + np.minimum(gap, 9999)
        score[chosen] = -np.inf
        best = int(np.argmax(score))
        if gain[best] <= 0:
            break
        chosen.append(best)
        have += counts[best]
    full = np.flatnonzero((counts >= min_pixels).all(1))
    pool = full if len(full) >= n else np.arange(len(counts))
    while len(chosen) < min(n, len(counts)):
        rest = np.setdiff1d(pool, chosen)
        if len(rest) == 0:
            rest = np.setdiff1d(np.arange(len(counts)), chosen)
        gap = np.abs(rest[:, None] - np.array(chosen)[None]).min(1)
        chosen.append(int(rest[np.argmax(gap)]))
    return sorted(chosen)
