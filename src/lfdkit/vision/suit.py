"""The colour suit: one colour per body part, colour patches on the lower-body joints, and the per-part
RGB Gaussians fitted from labelled pixels (the paper's labelling step)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lfdkit.errors import DataError, FormatError, InvalidArgument

__all__ = ["PARTS", "JOINTS", "PATCHES", "SuitSpec", "SuitModel"]

#: body part -> (start landmark, end landmark, capsule radius in metres)
PARTS: dict[str, tuple[str, str, float]] = {
    "head": ("neck", "head", 0.09),
    "torso": ("pelvis", "neck", 0.13),
    "l_upper_arm": ("l_shoulder", "l_elbow", 0.045),
    "r_upper_arm": ("r_shoulder", "r_elbow", 0.045),
    "l_forearm": ("l_elbow", "l_wrist", 0.04),
    "r_forearm": ("r_elbow", "r_wrist", 0.04),
    "l_hand": ("l_wrist", "l_hand", 0.04),
    "r_hand": ("r_wrist", "r_hand", 0.04),
    "l_thigh": ("l_hip", "l_knee", 0.07),
    "r_thigh": ("r_hip", "r_knee", 0.07),
    "l_shin": ("l_knee", "l_ankle", 0.055),
    "r_shin": ("r_knee", "r_ankle", 0.055),
    "l_foot": ("l_ankle", "l_toe", 0.04),
    "r_foot": ("r_ankle", "r_toe", 0.04),
}
#: lower-body joints carry their own colour patch (detected directly, as the paper)
PATCHES: dict[str, float] = {"l_knee": 0.075, "r_knee": 0.075, "l_ankle": 0.06, "r_ankle": 0.06}
#: upper-body joint -> the two parts that meet there (its map is the product of theirs)
JOINTS: dict[str, tuple[str, str]] = {
    "neck": ("head", "torso"),
    "l_shoulder": ("torso", "l_upper_arm"),
    "r_shoulder": ("torso", "r_upper_arm"),
    "l_elbow": ("l_upper_arm", "l_forearm"),
    "r_elbow": ("r_upper_arm", "r_forearm"),
    "l_wrist": ("l_forearm", "l_hand"),
    "r_wrist": ("r_forearm", "r_hand"),
    "l_hip": ("torso", "l_thigh"),
    "r_hip": ("torso", "r_thigh"),
}

_DEFAULT_COLOURS = {
    "head": (0.95, 0.85, 0.2), "torso": (0.15, 0.2, 0.8), "l_upper_arm": (0.9, 0.1, 0.1), "r_upper_arm": (0.1, 0.75, 0.2),
    "l_forearm": (0.95, 0.5, 0.05), "r_forearm": (0.1, 0.8, 0.8), "l_hand": (0.9, 0.2, 0.8), "r_hand": (0.55, 0.25, 0.05),
    "l_thigh": (0.5, 0.1, 0.6), "r_thigh": (0.85, 0.85, 0.85), "l_shin": (0.3, 0.5, 0.1), "r_shin": (0.95, 0.6, 0.6),
    "l_foot": (0.2, 0.2, 0.2), "r_foot": (0.4, 0.4, 0.75),
    "l_knee": (1.0, 1.0, 0.0), "r_knee": (0.0, 1.0, 1.0), "l_ankle": (1.0, 0.0, 1.0), "r_ankle": (0.0, 0.45, 0.0),
}  # fmt: skip


@dataclass
class SuitSpec:
    """Colours (RGB in 0..1) of the suit's parts and joint patches."""

    colours: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(_DEFAULT_COLOURS))

    @property
    def labels(self) -> list[str]:
        """Label order: parts, then patches (label image value = index + 1, 0 = background)."""
        return list(PARTS) + list(PATCHES)


@dataclass
class SuitModel:
    """Fitted RGB Gaussians per label (suit.json): ``means`` (L+1, 3), ``covs`` (L+1, 3, 3), index 0 = background;
    ``offsets``: joint -> (a, b), the calibrated move from its map peak to the joint in torso lengths along
    the body's image axes (:func:`lfdkit.vision.detect.apply_offsets`; empty without labelled joints);
    ``body_ratios``: the performer's bone ratios measured from the same clicked joints
    (:meth:`lfdkit.vision.lift.BodyProportions.from_image_joints`; empty without them); ``offset_frames``:
    joint -> the clicked frames its offset was measured on (shrunk toward an offset prior by
    :func:`lfdkit.vision.calibrate`, when one was given)."""

    labels: list[str]
    means: np.ndarray
    covs: np.ndarray
    size: tuple[int, int]  # (width, height) of the calibration frame
    offsets: dict[str, tuple[float, float]] = field(default_factory=dict)
    body_ratios: dict[str, float] = field(default_factory=dict)
    offset_frames: dict[str, int] = field(default_factory=dict)

    def save(self, path) -> None:
        d = {"format": "lfdkit-suit", "version": 1, "labels": self.labels, "size": list(self.size),
             "means": self.means.tolist(), "covs": self.covs.tolist(),
             "joint_offsets": {k: list(v) for k, v in self.offsets.items()}, "body_ratios": self.body_ratios, "offset_frames": self.offset_frames}  # fmt: skip
        Path(path).write_text(json.dumps(d, indent=1) + "\n")

    @classmethod
    def load(cls, path) -> SuitModel:
        try:
            d = json.loads(Path(path).read_text())
        except FileNotFoundError:
            raise InvalidArgument(f"{path}: no such suit file") from None
        except (ValueError, UnicodeDecodeError) as e:
            raise FormatError(f"{path}: not a suit JSON file ({e})") from None
        if not isinstance(d, dict) or d.get("format") != "lfdkit-suit":
            raise FormatError(f"{path}: not an lfdkit suit file (run `lfdkit video calibrate`)")
        missing = [p for p in list(PARTS) + list(PATCHES) if p not in d.get("labels", [])]
        if missing:
            raise DataError(f"{path}: the suit lacks part(s) {', '.join(missing)}")
        try:
            offsets = {str(k): (float(v[0]), float(v[1])) for k, v in d.get("joint_offsets", {}).items()}
        except (TypeError, ValueError, IndexError, AttributeError):
            raise FormatError(f"{path}: joint_offsets must map joint names to [a, b]") from None
        try:
            ratios = {str(k): float(v) for k, v in d.get("body_ratios", {}).items()}
        except (TypeError, ValueError, AttributeError):
            raise FormatError(f"{path}: body_ratios must map bones ('neck-head', ...) to numbers") from None
        try:
            counts = {str(k): int(v) for k, v in d.get("offset_frames", {}).items()}
        except (TypeError, ValueError, AttributeError):
            raise FormatError(f"{path}: offset_frames must map joint names to frame counts") from None
        m = cls(list(d["labels"]), np.array(d["means"], float), np.array(d["covs"], float), tuple(d["size"]), offsets,
                ratios, counts)  # fmt: skip
        if m.means.shape != (len(m.labels) + 1, 3) or m.covs.shape != (len(m.labels) + 1, 3, 3):
            raise FormatError(f"{path}: means/covs do not match {len(m.labels)} labels + background")
        return m
