"""Two-person demonstrations as paper 003's model reads them: the eight upper-body markers of each
person (:data:`MARKERS`, found in any skeleton by synonyms), both partners at one rate, in the pair frame
(:mod:`lfdkit.interact.frames`), and the feature views of the observed agent's poses."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.errors import DataError
from lfdkit.interact.frames import PairFrame, pair_frame, recording_frame
from lfdkit.interact.selection import causal_velocity
from lfdkit.motion.motion import Motion
from lfdkit.motion.ops import at_rate

__all__ = ["MARKERS", "VELOCITY_LAG", "Demo", "demo_from_pair", "marker_positions", "align_rates", "at_pair_rate",
           "recording_pair", "posture_features", "phase_features"]  # fmt: skip

#: frames over which the phase HMM's velocity feature is taken (0.1 s at 30 Hz)
VELOCITY_LAG = 3
#: the eight upper-body markers of each person (paper: six to eight per person)
MARKERS = ["torso", "head", "r_shoulder", "l_shoulder", "r_elbow", "l_elbow", "r_hand", "l_hand"]
_SYNONYMS = {
    "torso": ["torso", "thorax", "pelvis", "root"],
    "r_hand": ["r_hand", "r_wrist"],
    "l_hand": ["l_hand", "l_wrist"],
}


def marker_positions(m: Motion, markers: list[str], who: str) -> np.ndarray:
    idx = []
    for name in markers:
        found = None
        for cand in _SYNONYMS.get(name, [name]):
            try:
                found = m.joint_index(m.landmark_name(cand))
                break
            except Exception:  # noqa: BLE001 - try the next synonym
                continue
        if found is None:
            raise DataError(
                f"the {who} motion has no {name!r} marker (needs {', '.join(markers)}; joints: {', '.join(m.joints[:12])} ...)"
            )
        idx.append(found)
    return m.positions[:, idx]


@dataclass
class Demo:
    """One two-person demonstration in its pair frame: observed (T, No, 3), controlled (T, Nc, 3), metres."""

    label: str
    observed: np.ndarray
    controlled: np.ndarray
    fps: float
    frame: PairFrame | None = None
    meta: dict[str, Any] = field(default_factory=dict)


def at_pair_rate(m: Motion, fps: float | None) -> Motion:
    """The recordings' mean rate varies by 0.3 % around 30 Hz: within 2 % they are used as recorded."""
    return at_rate(m, fps, rel_tol=0.02)


def align_rates(observed: Motion, controlled: Motion, fps: float | None) -> tuple[Motion, Motion]:
    observed = at_pair_rate(observed, fps)
    controlled = at_pair_rate(controlled, observed.fps)
    if observed.n_frames != controlled.n_frames:
        names = " and ".join(str(m.source.get("path", "(in memory)")) for m in (observed, controlled))
        raise DataError(
            f"the partners' recordings {names} differ in length ({observed.n_frames} vs {controlled.n_frames} "
            f"frames at {observed.fps:.1f} Hz): two-person demonstrations must be recorded together"
        )
    return observed, controlled


def recording_pair(
    observed: Motion,
    partner: Motion | None,
    markers: list[str],
    fps: float,
    *,
    facing_sign: float = 1.0,
    speed: float = 1.0,
) -> tuple[np.ndarray, np.ndarray | None, PairFrame]:
    """A new recording as the responder reads it: the observed agent's markers (T, J, 3) m in the recording's
    coordinates at ``fps`` (both partners aligned when ``partner`` is given), played ``speed`` times faster,
    the partner's likewise (or None), and the recording's pair frame (:func:`recording_frame`). The offline
    run (``prepare_observed``) and the stream client both read recordings through this, so a streamed
    recording gets the offline run's frame."""
    from lfdkit.motion.ops import resample

    if partner is not None:
        observed, partner = align_rates(observed, partner, fps)
    else:
        observed = at_pair_rate(observed, fps)
    if abs(speed - 1.0) > 1e-9:
        observed = resample(observed, observed.fps / speed).copy(fps=observed.fps)
        partner = None if partner is None else resample(partner, partner.fps / speed).copy(fps=partner.fps)
    O = marker_positions(observed, markers, "observed")
    P = None if partner is None else marker_positions(partner, markers, "partner")
    return O, P, recording_frame(O, markers, P, facing_sign=facing_sign)


def demo_from_pair(
    observed: Motion, controlled: Motion, label: str, markers: list[str] | None = None, fps: float | None = 30.0
) -> Demo:
    """A demonstration from two simultaneous recordings (any formats): markers in the pair frame, both
    partners resampled to ``fps`` (the paper's 30 Hz; the window H counts frames at this rate)."""
    markers = markers or MARKERS
    observed, controlled = align_rates(observed, controlled, fps)
    O = marker_positions(observed, markers, "observed")
    C = marker_positions(controlled, markers, "controlled")
    f = pair_frame(O, markers.index("torso"), C)
    filled = list(controlled.source.get("filled_joints", []))
    return Demo(label, f.apply(O), f.apply(C), float(observed.fps), f, {"filled_controlled": filled})


def posture_features(P: np.ndarray, markers: list[str], use: list[str] | None = None) -> np.ndarray:
    """Observed poses (T, N, 3) -> (T, 3N) features for the posture spaces: markers relative to the torso
    in units of the person's arm length (both arms' shoulder-elbow-hand, per frame), so that people of
    different sizes standing at different distances share one posture space."""
    P = np.asarray(P, float)
    if P.ndim == 2:
        P = P[None]
    ti = markers.index("torso")
    length = np.zeros(len(P))
    for s in "rl":
        sh, el, ha = (markers.index(f"{s}_{n}") for n in ("shoulder", "elbow", "hand"))
        length += np.linalg.norm(P[:, el] - P[:, sh], axis=1) + np.linalg.norm(P[:, ha] - P[:, el], axis=1)
    rel = (P - P[:, ti : ti + 1]) / np.maximum(0.5 * length, 1e-6)[:, None, None]
    if use is not None:
        rel = rel[:, [markers.index(n) for n in use]]
    return rel.reshape(len(P), -1)


def phase_features(Z: np.ndarray) -> np.ndarray:
    """Global-posture-space points (T, g) -> the phase HMM's features (T, 2g): position and causal velocity."""
    return np.hstack([Z, causal_velocity(Z, VELOCITY_LAG)])
