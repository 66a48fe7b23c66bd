"""The people's own frame: origin at the observed agent's torso, x horizontal toward the partner, z up.

Recordings of the same interaction from opposite sides of a sensor (or with the robot anywhere) map to
the same coordinates, so one demonstration generalises across placements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfdkit.errors import DataError

__all__ = ["PairFrame", "pair_frame", "facing", "recording_frame"]


@dataclass(frozen=True)
class PairFrame:
    """``apply(P)``: world points (..., 3) -> pair-frame points ``R @ (p - origin)``."""

    origin: np.ndarray  # (3,)
    R: np.ndarray  # (3, 3), rows = the frame's x, y, z axes in world coordinates

    def apply(self, P: np.ndarray) -> np.ndarray:
        return (np.asarray(P, float) - self.origin) @ self.R.T

    def inverse(self, P: np.ndarray) -> np.ndarray:
        return np.asarray(P, float) @ self.R + self.origin


def _frame(origin: np.ndarray, x: np.ndarray) -> PairFrame:
    x = np.array([x[0], x[1], 0.0])
    n = float(np.linalg.norm(x))
    if n < 1e-6:
        raise DataError("cannot define the pair frame: the direction toward the partner is vertical or zero")
    x /= n
    z = np.array([0.0, 0.0, 1.0])
    return PairFrame(np.asarray(origin, float), np.array([x, np.cross(z, x), z]))


def facing(observed: np.ndarray, torso: int, r_shoulder: int, l_shoulder: int) -> np.ndarray:
    """Horizontal facing direction (3,) from the shoulder line of poses (T, J, 3): ``(l - r) x up``."""
    left = np.mean(observed[:, l_shoulder] - observed[:, r_shoulder], axis=0)
    return np.cross(np.array([left[0], left[1], 0.0]), [0.0, 0.0, 1.0])


def pair_frame(
    observed: np.ndarray,
    torso: int,
    partner: np.ndarray | None = None,
    *,
    direction: np.ndarray | None = None,
    frames: int = 10,
) -> PairFrame:
    """The pair frame from the first ``frames`` poses of the observed agent (T, J, 3).

    x points toward the partner's torso (``partner`` (T, J, 3)), or along ``direction`` (e.g. the robot's
    placement, or the observed agent's facing direction) when there is no partner recording.
    """
    o = np.asarray(observed, float)[:frames, torso].mean(0)
    if partner is not None:
        x = np.asarray(partner, float)[:frames, torso].mean(0) - o
    elif direction is not None:
        x = np.asarray(direction, float)
    else:
        raise DataError("pair_frame needs the partner's poses or a direction toward the partner")
    return _frame(o, x)


def recording_frame(
    observed: np.ndarray,
    markers: list[str],
    partner: np.ndarray | None = None,
    *,
    facing_sign: float = 1.0,
    frames: int = 10,
) -> PairFrame:
    """The pair frame of a recording's markers (T, J, 3) named ``markers``: toward the partner's torso when
    ``partner`` (T, J, 3) is given, else along the observed agent's facing direction times ``facing_sign``
    (the side the demonstrations' partners stood on, learned by the interaction model)."""
    ti = markers.index("torso")
    if partner is not None:
        return pair_frame(observed, ti, partner, frames=frames)
    f = facing(np.asarray(observed, float)[:frames], ti, markers.index("r_shoulder"), markers.index("l_shoulder"))
    return pair_frame(observed, ti, direction=facing_sign * f, frames=frames)
