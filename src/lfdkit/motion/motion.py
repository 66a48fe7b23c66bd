"""The one type for every human demonstration."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from lfdkit.errors import DataError, InvalidArgument
from lfdkit.motion.skeleton import Skeleton

__all__ = ["Motion", "landmark_table", "segment_table"]


@lru_cache(maxsize=1)
def _landmark_data() -> dict[str, Any]:
    return json.loads(resources.files("lfdkit").joinpath("data/landmarks.json").read_text())


def landmark_table() -> dict[str, dict[str, str]]:
    """Convention name -> {canonical landmark -> joint name} (from ``data/landmarks.json``)."""
    return _landmark_data()["conventions"]


def segment_table() -> dict[str, dict[str, list[str]]]:
    """Convention name -> {segment name -> joints whose rotation channels form it}."""
    return {k: v for k, v in _landmark_data()["segments"].items() if not k.startswith("_")}


@dataclass
class Motion:
    """A human demonstration: world joint positions plus, when known, the skeleton and its angles.

    Attributes
    ----------
    positions : array, shape (T, J, 3), metres, world frame z-up
    joints : list of str, length J
    fps : float, frames per second
    skeleton : Skeleton or None (marker-only motions such as C3D have none)
    local_rotations : array, shape (T, J, 3, 3), or None
    root_translation : array, shape (T, 3), metres, or None
    channels : array, shape (T, C), or None: the source's channel values (radians for rotations,
        metres for translations), e.g. AMC or BVH channels
    channel_names : list of str, length C, ``"joint.rx"`` style
    source : dict with at least ``path`` and ``format``
    """

    positions: np.ndarray
    joints: list[str]
    fps: float
    skeleton: Skeleton | None = None
    local_rotations: np.ndarray | None = None
    root_translation: np.ndarray | None = None
    channels: np.ndarray | None = None
    channel_names: list[str] = field(default_factory=list)
    source: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=float)
        self.joints = list(self.joints)
        if self.positions.ndim != 3 or self.positions.shape[2] != 3:
            raise DataError(f"positions must have shape (T, J, 3), got {self.positions.shape}")
        if self.positions.shape[1] != len(self.joints):
            raise DataError(f"positions have {self.positions.shape[1]} joints but {len(self.joints)} names were given")
        if not np.isfinite(self.positions).all():
            bad = np.argwhere(~np.isfinite(self.positions))[0]
            raise DataError(
                f"{self.source.get('path', 'motion')}: non-finite position at frame {bad[0]}, "
                f"joint {self.joints[bad[1]]!r}"
            )
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise DataError(f"fps must be positive, got {self.fps}")
        self.fps = float(self.fps)

    # ------------------------------------------------------------------ basic facts
    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def duration(self) -> float:
        """Seconds spanned by the frames: ``(T - 1) / fps``."""
        return (self.n_frames - 1) / self.fps

    @property
    def parents(self) -> np.ndarray:
        if self.skeleton is not None:
            return self.skeleton.parents
        return np.full(len(self.joints), -1, dtype=int)

    def joint_index(self, name: str) -> int:
        try:
            return self.joints.index(name)
        except ValueError:
            raise InvalidArgument(
                f"joint {name!r} not in motion {self.source.get('path', '')!r}; joints: {', '.join(self.joints)}"
            ) from None

    # ------------------------------------------------------------------ landmarks
    @property
    def convention(self) -> str | None:
        """Name of the landmark convention whose joint names this motion uses best."""
        best, score = None, 0
        names = set(self.joints)
        for conv, table in landmark_table().items():
            hit = sum(1 for j in set(table.values()) if j in names)
            if hit > score:
                best, score = conv, hit
        return best

    def landmark_name(self, landmark: str) -> str:
        """Joint name of a canonical landmark (``"r_wrist"``, ``"pelvis"``, ...)."""
        if landmark in self.joints:
            return landmark
        conv = self.convention
        table = landmark_table().get(conv or "", {})
        name = table.get(landmark)
        if name is None or name not in self.joints:
            valid = sorted(k for k, v in table.items() if v in self.joints)
            raise InvalidArgument(
                f"motion {self.source.get('path', '')!r} has no landmark {landmark!r}; "
                f"available: {', '.join(valid) or 'none'}"
            )
        return name

    def landmark(self, landmark: str) -> np.ndarray:
        """Positions of a canonical landmark, shape (T, 3), metres."""
        return self.positions[:, self.joint_index(self.landmark_name(landmark))]

    def has_landmarks(self, *landmarks: str) -> bool:
        try:
            for lm in landmarks:
                self.landmark_name(lm)
        except InvalidArgument:
            return False
        return True

    def height(self) -> float | None:
        """Standing height estimate in metres: head top above the lowest joint, 95th percentile over frames.

        The head landmark plus the convention's head-top allowance (``data/landmarks.json``: BVH
        head joints sit at the head base, ASF head bones end near the crown).
        """
        if self.skeleton is None and not self.has_landmarks("l_ankle"):
            return None  # upper-body markers only: no floor to measure from
        p = self.positions
        z = p[..., 2]
        if self.has_landmarks("head"):
            head = self.landmark("head")[:, 2]
        else:
            head = z.max(axis=1)
        if self.has_landmarks("head"):
            head = head + _landmark_data()["head_top_allowance_m"].get(self.convention or "", 0.0)
        floor = z.min(axis=1)
        return float(np.percentile(head - floor, 95))

    # ------------------------------------------------------------------ copies
    def copy(self, **changes: Any) -> Motion:
        """A deep copy with some fields replaced."""
        fields = dict(
            positions=self.positions.copy(),
            joints=list(self.joints),
            fps=self.fps,
            skeleton=self.skeleton,
            local_rotations=None if self.local_rotations is None else self.local_rotations.copy(),
            root_translation=None if self.root_translation is None else self.root_translation.copy(),
            channels=None if self.channels is None else self.channels.copy(),
            channel_names=list(self.channel_names),
            source=dict(self.source),
        )
        fields.update(changes)
        return Motion(**fields)

    def frames(self, index: slice | np.ndarray) -> Motion:
        """A copy holding only the frames ``index`` (a slice or integer array)."""

        def sel(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else np.ascontiguousarray(a[index])

        return self.copy(
            positions=sel(self.positions),
            local_rotations=sel(self.local_rotations),
            root_translation=sel(self.root_translation),
            channels=sel(self.channels),
        )

    def info(self) -> dict[str, Any]:
        """Summary used by ``lfdkit motion info``."""
        return {
            "path": self.source.get("path"),
            "format": self.source.get("format"),
            "frames": self.n_frames,
            "fps": self.fps,
            "duration_s": round(self.duration, 6),
            "joints": list(self.joints),
            "n_joints": len(self.joints),
            "channels": len(self.channel_names),
            "height_m": None if self.height() is None else round(self.height(), 4),
            "units": "m",
            "up": "z",
            "convention": self.convention,
            "has_skeleton": self.skeleton is not None,
        }
