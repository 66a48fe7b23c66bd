"""The monocular tracker's settings (:class:`TrackerConfig`, with the paper's choices as :meth:`TrackerConfig.paper`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["TrackerConfig"]


@dataclass(frozen=True)
class TrackerConfig:
    """The tracker's settings (:func:`track`, :func:`lift_sequence`); :meth:`paper` gives the paper's choices.

    candidates : 2-D poses per frame, the map peaks + ``candidates - 1`` samples from the joint maps
    paths : partial paths kept by the smoothest-path beam search (the paper's M = 10)
    smooth : Gaussian smoothing of the 2-D peaks over time, frames (0 = off)
    leg_depth : a thigh's depth sign from the knee's bend prior (False: both signs kept)
    forearm_prior : weight of the forearm-direction prior in the path cost
    perspective : the pinhole lift (False: scaled orthographic)
    limit_tolerance : rad by which a robot angle set may exceed a joint limit before it is pruned
    elbow_axes : an arm bent by at least this many degrees in the image has its elbow where the upper arm's
        and the forearm's axes cross (None: the map peak always, the paper's)
    separate_arms : with a robot, one smoothest path per arm (False: one over both, the paper's)
    level_ankles : without a floor, a leg goes behind the hip when that levels the ankles by more than this
        many metres (None: every thigh forward, the prior alone: the paper's)
    turn_torso : with the near side seen (:meth:`lfdkit.vision.detect.Detector.near_side`), the torso is
        turned about its axis where its hip line's foreshortening puts the turn's cosine below this
        (:func:`lfdkit.vision.lift.turn_torso`; None: always parallel to the image plane, the paper's)
    turn_side : and only where the near side's cue (smoothed) is at least this strong (0..1: the left limbs'
        visible area minus the right's over their sum)
    prior_weight : with a pose prior (:class:`lfdkit.vision.pose_prior.PosePrior`), the weight of each arm
        candidate's prior cost in its path's cost (the legs are chosen by the prior alone)
    hidden_evidence : an arm joint whose two parts' blurred maps meet with at most this product
        (:attr:`lfdkit.vision.detect.JointMaps.evidence`; mostly 0.05-0.2 where they are seen to meet) is hidden
        behind the body and bridged over time from the frames where it is seen
        (:func:`lfdkit.vision.lift.bridge_hidden`; None: its map's peak, wherever the noise puts it: the paper's)
    smooth3d : Gaussian smoothing of the chosen 3-D poses (relative to the pelvis) and the arm commands over
        time, frames (0 = off)
    (``prior_weight``, ``turn_torso``, ``turn_side``, ``smooth3d`` and ``hidden_evidence``: what the inner
    leave-one-subject-out of ``bench/monocular_prior.py`` chose in most folds: 3 for the weight (flat from
    0.3 up), 0.9 and 0.1 for the turn, 3 frames, 0.02 for the hidden joints (18 of 19 folds))
    downsample : the part and joint maps at 1/downsample of the frame's resolution (1: full resolution,
        lower error on lossless frames at a fifth of the frame rate, docs/vision.md)
    seed : the candidates' sampling
    """

    candidates: int = 1
    paths: int = 10
    smooth: float = 1.0
    leg_depth: bool = True
    forearm_prior: float = 0.2
    perspective: bool = True
    limit_tolerance: float = 0.1
    elbow_axes: float | None = 60.0
    separate_arms: bool = True
    level_ankles: float | None = 0.02
    turn_torso: float | None = 0.9
    turn_side: float = 0.1
    prior_weight: float = 3.0
    smooth3d: float = 3.0
    hidden_evidence: float | None = 0.02
    downsample: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        from lfdkit.errors import InvalidArgument

        c = self
        if c.candidates < 1 or c.paths < 1 or c.smooth < 0 or c.forearm_prior < 0 or c.limit_tolerance < 0:
            raise InvalidArgument(
                f"need candidates >= 1, paths >= 1, smooth >= 0, forearm_prior >= 0, limit_tolerance >= 0; got "
                f"{c.candidates}, {c.paths}, {c.smooth}, {c.forearm_prior}, {c.limit_tolerance}"
            )
        if not (c.prior_weight >= 0 and c.smooth3d >= 0):
            raise InvalidArgument(f"need prior_weight >= 0 and smooth3d >= 0, got {c.prior_weight}, {c.smooth3d}")
        if c.elbow_axes is not None and not 0 <= c.elbow_axes <= 180:
            raise InvalidArgument(f"elbow_axes is a bend in degrees (0-180) or None, got {c.elbow_axes}")
        if c.level_ankles is not None and not c.level_ankles >= 0:
            raise InvalidArgument(f"level_ankles is a height tolerance in metres (>= 0) or None, got {c.level_ankles}")
        if c.hidden_evidence is not None and not 0 <= c.hidden_evidence < 1:
            raise InvalidArgument(f"hidden_evidence is a map product in [0, 1) or None, got {c.hidden_evidence}")
        if c.turn_torso is not None and not 0 < c.turn_torso <= 1:
            raise InvalidArgument(f"turn_torso is a cosine in (0, 1] or None, got {c.turn_torso}")
        if not 0 <= c.turn_side < 1:
            raise InvalidArgument(f"turn_side is a near-side strength in [0, 1), got {c.turn_side}")
        d = c.downsample
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or not 1 <= d <= 8:
            raise InvalidArgument(f"downsample is a whole factor 1-8 (1 = full-resolution maps), got {d!r}")

    @classmethod
    def paper(cls, **changes: Any) -> TrackerConfig:
        """The paper's choices: elbows at their map peaks, one path over both arms, no ankle levelling, no 3-D
        smoothing, the torso parallel to the image plane, hidden joints at their map peaks."""
        return cls(elbow_axes=None, separate_arms=False, level_ankles=None, smooth3d=0.0,
                   turn_torso=None, hidden_evidence=None).with_(**changes)  # fmt: skip

    def with_(self, **changes: Any) -> TrackerConfig:
        """A copy with some settings changed (unknown names raise, listing the valid ones)."""
        from lfdkit.errors import InvalidArgument

        names = [f.name for f in dataclasses.fields(self)]
        bad = [k for k in changes if k not in names]
        if bad:
            raise InvalidArgument(f"unknown tracker setting(s) {bad}; settings: {', '.join(names)}")
        return dataclasses.replace(self, **changes) if changes else self


def _config(config: TrackerConfig | None, changes: dict[str, Any]) -> TrackerConfig:
    return (config or TrackerConfig()).with_(**changes)
