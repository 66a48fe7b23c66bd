"""Paper 003, a run scored: a new recording as the responder sees it (:func:`prepare_observed`) and the
``lfdkit interact run`` metrics of a replay with a robot (:func:`evaluate_run`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.interact.demos import recording_pair
from lfdkit.motion.motion import Motion
from lfdkit.systems.interaction_runtime import replay

if TYPE_CHECKING:
    from lfdkit.systems.interaction import InteractionModel

__all__ = ["prepare_observed", "evaluate_run", "synth_segment", "hold_mask", "hold_metrics", "HOLD_MARGIN_M"]


def prepare_observed(
    model: InteractionModel,
    observed: Motion,
    partner: Motion | None = None,
    *,
    offset: np.ndarray | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
) -> tuple[np.ndarray, np.ndarray | None]:
    """A new recording as the responder sees it: markers (T, No, 3) in its pair frame at ``fps``, played
    ``speed`` times faster and shifted by ``offset`` (3,) metres in the pair frame; the partner's markers
    likewise (shifted too: the meeting point moves with the observed agent), or None."""
    if not (np.isfinite(speed) and 0.1 <= speed <= 10):
        raise InvalidArgument(f"speed must be within 0.1..10, got {speed}")
    O, P, frame = recording_pair(observed, partner, model.markers_, fps, facing_sign=model.facing_sign_, speed=speed)
    O = frame.apply(O)
    P = None if P is None else frame.apply(P)
    if offset is not None:
        O = O + np.asarray(offset, float)
        P = None if P is None else P + np.asarray(offset, float)
    return O, P


def _segment(spec: str | None, T: int) -> slice:
    if spec is None:
        return slice(0, T)
    try:
        a, b = (int(x) for x in spec.split(":"))
    except ValueError:
        raise InvalidArgument(f"segment must be START:END frames, got {spec!r}") from None
    if not 0 <= a < b <= T:
        raise InvalidArgument(f"segment {a}:{b} is outside the recording's {T} frames")
    return slice(a, b)


def synth_segment(motion: Motion, fps: float = 30.0) -> str:
    """A procedural pair's annotated segment (``source["synth"]["segment_s"]``) as ``START:END`` frames at
    ``fps``: the observed agent's first move to the end of both retractions."""
    a, b = motion.source["synth"]["segment_s"]
    return f"{int(round(a * fps))}:{int(round(b * fps)) + 1}"


HOLD_MARGIN_M = 0.05  # a frame is in the hold while the real hands are within this of their closest approach


def hold_mask(O: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(T,) bool: the frames where the real hands O and P (T, 3) m are within ``HOLD_MARGIN_M`` of their
    closest approach."""
    gap = np.linalg.norm(O - P, axis=1)
    return gap <= gap.min() + HOLD_MARGIN_M


def hold_metrics(O: np.ndarray, P: np.ndarray, C: np.ndarray) -> dict[str, float]:
    """The answer over the hold (the frames where the real hands are within ``HOLD_MARGIN_M`` of their closest
    approach): hands (T, 3) m of the observed agent ``O``, the real partner ``P`` and the answer ``C``.

    ``hold_hand_error_m``: mean |C - P| (the answer against the real partner's hand); ``hold_answer_gap_m``
    and ``hold_partner_gap_m``: mean |C - O| and |P - O|, how near the observed hand the answer and the real
    partner came (a single contact frame is one sample of a hold that lasts a second, and the partner at rest
    is another body standing elsewhere: neither says whether the answer met the hand)."""
    hold = hold_mask(O, P)
    return {
        "hold_frames": int(hold.sum()),
        "hold_hand_error_m": float(np.mean(np.linalg.norm(C[hold] - P[hold], axis=1))),
        "hold_answer_gap_m": float(np.mean(np.linalg.norm(C[hold] - O[hold], axis=1))),
        "hold_partner_gap_m": float(np.mean(np.linalg.norm(P[hold] - O[hold], axis=1))),
    }


def evaluate_run(
    model: InteractionModel,
    observed: Motion,
    robot,
    *,
    partner: Motion | None = None,
    truth_label: str | None = None,
    segment: str | None = None,
    offset: np.ndarray | None = None,
    speed: float = 1.0,
    side: str = "right",
    topology: str | None = None,
) -> dict[str, Any]:
    """Respond to a recording with a robot and score it (the ``lfdkit interact run`` metrics).

    Returns ``metrics``, ``trajectory`` (robot JointTrajectory), ``replay`` (per-frame arrays),
    ``observed`` / ``partner`` (pair-frame markers), ``segment`` (the scored frames, a slice).
    """
    from lfdkit.robots.trajectory import JointTrajectory

    if truth_label is not None and truth_label not in model.interactions_:
        raise InvalidArgument(
            f"--truth-label {truth_label!r} is not one of the model's interactions {model.interactions_}"
        )
    O, P = prepare_observed(model, observed, partner, offset=offset, speed=speed)
    rep = replay(model, O, robot=robot, side=side, topology=topology)
    sl = _segment(segment, len(O))
    lat = rep["latency_ms"][5:] if len(O) > 10 else rep["latency_ms"]
    hand = model.markers_.index(f"{side[0]}_hand")
    metrics: dict[str, Any] = {"frames": int(len(O))}
    if truth_label is not None:
        k = model.interactions_.index(truth_label)
        metrics["selection_accuracy"] = float(np.mean(rep["labels"][sl] == k))
        metrics["baseline_accuracy"] = float(np.mean(rep["baseline"][sl] == k))
        metrics["moments_accuracy"] = float(np.mean(rep["moments"][sl] == k))
        metrics["phase_hmm_accuracy"] = float(np.mean(rep["phase"][sl] == k))
        metrics["paper_hmm_accuracy"] = float(np.mean(rep["paper"][sl] == k))
    if P is not None:
        C = rep["controlled"]
        metrics["hand_error_m"] = float(np.mean(np.linalg.norm(C[sl, hand] - P[sl, hand], axis=1)))
        # at the real hands' closest approach (the hand-over, the shake, the bump): what the answer is for
        t = sl.start + int(np.argmin(np.linalg.norm(O[sl, hand] - P[sl, hand], axis=1)))
        metrics["contact_hand_error_m"] = float(np.linalg.norm(C[t, hand] - P[t, hand]))
        metrics.update(hold_metrics(O[sl, hand], P[sl, hand], C[sl, hand]))
        # where the partner stands is not in the observed person's motion: the adapted agent keeps the
        # demonstration's placement, and at rest this offset is most of hand_error_m
        ti = model.markers_.index("torso")
        metrics["partner_placement_error_m"] = float(np.mean(np.linalg.norm(C[sl, ti] - P[sl, ti], axis=1)))
    metrics.update(
        robot_hand_error_m=float(np.mean(np.linalg.norm(rep["ee"][sl] - rep["ee_target"][sl], axis=1))),
        deformation_energy_before=float(np.mean(rep["energy_before"][sl])),
        deformation_energy_after=float(np.mean(rep["energy_after"][sl])),
        latency_ms_p50=float(np.percentile(lat, 50)),
        latency_ms_p99=float(np.percentile(lat, 99)),
        joint_limit_violations=int(robot.limit_violations(rep["q"])),
        interactions_selected={
            model.interactions_[i]: int(n)
            for i, n in enumerate(np.bincount(rep["labels"][sl], minlength=model.n_interactions))
        },
    )
    traj = JointTrajectory(
        rep["q"],
        robot.joints,
        30.0,
        robot.name,
        meta={"system": "interaction", "labels": [model.interactions_[i] for i in rep["labels"]]},
    )
    return {
        "metrics": metrics,
        "trajectory": traj,
        "replay": rep,
        "observed": O,
        "partner": P,
        "segment": sl,
        "hand": hand,
        "model": model,
    }
