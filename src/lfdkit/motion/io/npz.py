"""lfdkit's own lossless motion file (``.npz`` arrays + JSON metadata, never pickle)."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from lfdkit.errors import FormatError, ParseError
from lfdkit.motion.motion import Motion
from lfdkit.motion.skeleton import Skeleton

__all__ = ["save_motion_npz", "load_motion_npz", "MOTION_FORMAT_VERSION"]

MOTION_FORMAT_VERSION = 1


def save_motion_npz(motion: Motion, path: str | Path) -> None:
    """Save every field of ``motion``; keys: ``positions`` (T, J, 3) m, ``joints``, ``parents``, ``fps``, ...

    Arrays of strings are stored as unicode arrays, metadata as a JSON string, so ``np.load`` with
    ``allow_pickle=False`` reads everything.
    """
    arrays: dict[str, np.ndarray] = {
        "positions": motion.positions,
        "joints": np.array(motion.joints, dtype=str),
        "parents": motion.parents,
        "fps": np.array(motion.fps),
    }
    meta = {"format": "lfdkit.motion", "version": MOTION_FORMAT_VERSION, "source": motion.source}
    if motion.skeleton is not None:
        sk = motion.skeleton
        arrays["offsets"] = sk.offsets
        meta["skeleton"] = {"convention": sk.convention, "dof": sk.dof}
        for j, lim in sk.limits.items():
            arrays[f"limits/{j}"] = lim
    if motion.local_rotations is not None:
        arrays["local_rotations"] = motion.local_rotations
    if motion.root_translation is not None:
        arrays["root_translation"] = motion.root_translation
    if motion.channels is not None:
        arrays["channels"] = motion.channels
        arrays["channel_names"] = np.array(motion.channel_names, dtype=str)
    arrays["meta"] = np.array(json.dumps(meta, default=str))
    with open(path, "wb") as f:
        np.savez_compressed(f, **arrays)


def load_motion_npz(path: str | Path) -> Motion:
    """Load a motion written by :func:`save_motion_npz` (or any npz with ``positions``, ``joints``, ``fps``)."""
    path = str(path)
    try:
        z = np.load(path, allow_pickle=False)
        keys = set(z.files)
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise ParseError(path, f"not a readable .npz file ({e})") from None
    try:
        for k in ("positions", "joints", "fps"):
            if k not in keys:
                raise ParseError(path, f"missing array {k!r}; found {', '.join(sorted(keys)) or 'none'}")
        meta = json.loads(str(z["meta"])) if "meta" in keys else {}
        if meta and meta.get("format") != "lfdkit.motion":
            raise FormatError(f"{path}: holds {meta.get('format')!r}, not a motion")
        if meta.get("version", MOTION_FORMAT_VERSION) > MOTION_FORMAT_VERSION:
            raise FormatError(
                f"{path}: motion format version {meta['version']} is newer than this lfdkit "
                f"({MOTION_FORMAT_VERSION}); upgrade lfdkit"
            )
        joints = [str(j) for j in z["joints"]]
        skel = None
        if "offsets" in keys and "parents" in keys:
            sm = meta.get("skeleton", {})
            limits = {k.split("/", 1)[1]: z[k] for k in keys if k.startswith("limits/")}
            skel = Skeleton(
                joints,
                z["parents"],
                z["offsets"],
                convention=sm.get("convention", "bvh"),
                dof=sm.get("dof", {}),
                limits=limits,
            )
        src = dict(meta.get("source", {}))
        src.setdefault("format", "npz")
        src["path"] = path
        return Motion(
            positions=z["positions"],
            joints=joints,
            fps=float(z["fps"]),
            skeleton=skel,
            local_rotations=z["local_rotations"] if "local_rotations" in keys else None,
            root_translation=z["root_translation"] if "root_translation" in keys else None,
            channels=z["channels"] if "channels" in keys else None,
            channel_names=[str(c) for c in z["channel_names"]] if "channel_names" in keys else [],
            source=src,
        )
    except (ValueError, KeyError, zipfile.BadZipFile, EOFError, json.JSONDecodeError, OSError) as e:
        raise ParseError(path, f"corrupt motion file ({type(e).__name__}: {e})") from None
