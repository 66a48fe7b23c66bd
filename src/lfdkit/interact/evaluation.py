"""Scoring interaction learning on people the model has not seen (paper 003 under leave-one-pair-out).

Folds hold out whole groups (pairs of people); selection is scored per frame of the annotated segment and by
when the choice settles; partner prediction by the field's metric on the two-person recordings (MoVEInt,
MILD): the predicted partner's gesture arm (shoulder, elbow, hand) against the real partner's, each relative
to its own gesture shoulder at the segment's first frame, as a per-frame mean squared error (m^2), and the
hand's absolute error in the pair frame (m). Two reference predictors: the nearest training demonstration's
partner aligned by DTW (offline: it sees the whole segment) and the mean training partner of the true
interaction (an oracle for the label).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lfdkit.base import Result
from lfdkit.errors import DataError
from lfdkit.splits import leave_one_group_out  # re-exported: the folds every interaction bench uses

__all__ = ["ARM", "leave_one_group_out", "Decision", "decision", "confusion", "relative_arm", "partner_arm_mse",
           "hand_error", "contact_hand_error", "nearest_demo_partner", "mean_partner", "select_labels"]  # fmt: skip

#: the gesture arm's markers that partner prediction is scored on
ARM = ("r_shoulder", "r_elbow", "r_hand")


@dataclass(frozen=True)
class Decision(Result):
    """When the choice over a segment settles.

    time_to_decision : fraction of the segment (0..1) after which the choice is correct and stays correct
        (0: right from the first frame; 1: wrong at the segment's end, never settled)
    accuracy : fraction of the segment's frames with the correct choice
    flips : number of changes of choice within the segment
    """

    time_to_decision: float
    accuracy: float
    flips: int


def decision(labels: np.ndarray, truth: int, segment: slice) -> Decision:
    """Per-frame choices (T,) scored over ``segment`` against the true interaction index."""
    seg = np.asarray(labels)[segment]
    if seg.size == 0:
        raise DataError(f"the segment {segment.start}:{segment.stop} is empty")
    wrong = np.flatnonzero(seg != truth)
    settle = 0.0 if wrong.size == 0 else (wrong[-1] + 1) / seg.size
    return Decision(float(settle), float(np.mean(seg == truth)), int(np.sum(seg[1:] != seg[:-1])))


def confusion(truth: Sequence[int], labels: Sequence[np.ndarray], n: int) -> np.ndarray:
    """(n, n) row-normalised confusion: row i = the mean over recordings of interaction i of the fraction
    of their scored frames given to each interaction (``labels``: each recording's scored per-frame choices)."""
    C = np.zeros((n, n))
    count = np.zeros(n)
    for t, lab in zip(truth, labels, strict=True):
        lab = np.asarray(lab, int)
        C[t] += np.bincount(lab, minlength=n)[:n] / max(lab.size, 1)
        count[t] += 1
    return C / np.maximum(count, 1)[:, None]


def _arm_index(markers: Sequence[str]) -> list[int]:
    missing = [m for m in ARM if m not in markers]
    if missing:
        raise DataError(f"partner prediction needs markers {missing}; the marker set is {list(markers)}")
    return [list(markers).index(m) for m in ARM]


def relative_arm(P: np.ndarray, markers: Sequence[str], segment: slice) -> np.ndarray:
    """Markers (T, N, 3) m -> the gesture arm over the segment relative to its shoulder at the segment's
    first frame, (S, 3, 3) m."""
    idx = _arm_index(markers)
    seg = np.asarray(P, float)[segment][:, idx]
    return seg - seg[:1, :1]


def partner_arm_mse(pred: np.ndarray, true: np.ndarray, markers: Sequence[str], segment: slice) -> float:
    """Mean over the segment's frames and the arm's three markers of the squared distance (m^2) between the
    predicted and the real partner, each relative to its own shoulder at the segment's first frame."""
    d = relative_arm(pred, markers, segment) - relative_arm(true, markers, segment)
    return float(np.mean(np.sum(d * d, axis=2)))


def hand_error(pred: np.ndarray, true: np.ndarray, markers: Sequence[str], segment: slice) -> float:
    """Mean per-frame distance (m) of the gesture hands over the segment, in the shared (pair) frame."""
    h = list(markers).index(ARM[2])
    return float(np.mean(np.linalg.norm(np.asarray(pred)[segment, h] - np.asarray(true)[segment, h], axis=1)))


def contact_hand_error(
    pred: np.ndarray, true: np.ndarray, observed: np.ndarray, markers: Sequence[str], segment: slice
) -> float:
    """The gesture hands' distance (m, pair frame) at contact: the segment's frame where the real partner's
    hand is closest to the observed person's (the shake, the bump, the hand-over)."""
    h = list(markers).index(ARM[2])
    a = segment.start or 0
    f = a + int(np.argmin(np.linalg.norm(np.asarray(true)[segment, h] - np.asarray(observed)[segment, h], axis=1)))
    return float(np.linalg.norm(np.asarray(pred)[f, h] - np.asarray(true)[f, h]))


def nearest_demo_partner(
    observed: np.ndarray, demos: Sequence[tuple[np.ndarray, np.ndarray]], features
) -> tuple[int, np.ndarray]:
    """The nearest-demonstration baseline: the training demonstration whose observed agent is nearest to
    ``observed`` (S, N, 3) by multivariate DTW on ``features`` (a function (T, N, 3) -> (T, d)), and its
    partner's markers (S, N, 3) at the frames DTW aligns to each observed frame (the last one where several
    are). ``demos``: (observed, partner) marker arrays of each training segment. Offline: it sees the whole
    segment, which the online responder does not."""
    from dtaidistance import dtw_ndim

    q = np.ascontiguousarray(features(observed), dtype=float)
    feats = [np.ascontiguousarray(features(o), dtype=float) for o, _ in demos]
    dist = [dtw_ndim.distance(q, f, use_c=True) for f in feats]
    best = int(np.argmin(dist))
    path = dtw_ndim.warping_path(q, feats[best])
    match = np.zeros(len(q), dtype=int)
    for i, j in path:
        match[i] = j
    return best, np.asarray(demos[best][1])[match]


def mean_partner(partners: Sequence[np.ndarray], length: int) -> np.ndarray:
    """The mean of several partner segments (T_i, N, 3), each linearly time-normalised to ``length`` frames."""
    from scipy.interpolate import interp1d

    return np.mean([interp1d(np.linspace(0, 1, len(P)), np.asarray(P, float), axis=0)(np.linspace(0, 1, length))
                    for P in partners], axis=0)  # fmt: skip


def select_labels(model, observed: np.ndarray, selector: str | None = None) -> np.ndarray:
    """Per-frame interaction choices (T,) on pair-frame markers (T, No, 3) of ``selector`` (``moments`` or
    ``phase``; default the model's own, which must then be one of those two): what
    :class:`~lfdkit.systems.interaction.Responder` chooses (tested), without the mesh and IK, for
    cross-validation."""
    from lfdkit.interact.demos import phase_features, posture_features

    selector = selector or model.selector
    F = posture_features(observed, model.markers_, model._use)
    if selector == "moments":
        return np.argmax(model.moments_selector_.filter(F), axis=1)
    if selector != "phase":
        raise DataError(f"select_labels scores the moments or phase selector, got {selector!r}")
    post = model.phase_hmm_.filter(phase_features(model.G_.transform(F)))
    return np.array([model.choose(p)[0] for p in post], dtype=int)
