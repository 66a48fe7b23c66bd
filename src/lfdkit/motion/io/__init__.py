"""Readers and writers for human motion files; :func:`load_motion` picks one by extension."""

from __future__ import annotations

from pathlib import Path

from lfdkit.errors import FormatError
from lfdkit.motion.io.asf_amc import find_asf, load_amc, load_asf, parse_asf, write_amc, write_asf
from lfdkit.motion.io.bvh import load_bvh, write_bvh
from lfdkit.motion.io.c3d import load_c3d, write_c3d
from lfdkit.motion.io.csv_io import write_motion_csv
from lfdkit.motion.io.npz import load_motion_npz, save_motion_npz
from lfdkit.motion.motion import Motion

__all__ = [
    "load_motion",
    "save_motion",
    "load_amc",
    "load_asf",
    "parse_asf",
    "find_asf",
    "load_bvh",
    "load_c3d",
    "load_motion_npz",
    "save_motion_npz",
    "write_bvh",
    "write_amc",
    "write_asf",
    "write_c3d",
    "write_motion_csv",
    "READ_FORMATS",
    "WRITE_FORMATS",
]

READ_FORMATS = (".amc", ".asf", ".bvh", ".c3d", ".npz", ".txt")
WRITE_FORMATS = (".npz", ".csv", ".bvh", ".c3d")


def load_motion(
    path: str | Path,
    *,
    asf: str | Path | None = None,
    scale: float | str | None = None,
    fps: float | None = None,
    fmt: str | None = None,
) -> Motion:
    """Load any supported motion file.

    Parameters
    ----------
    path : .amc (with its .asf beside it or given), .asf (rest pose), .bvh, .c3d, .npz, or a
        two-person interaction recording (.txt, see :mod:`lfdkit.motion.io.interaction_txt`)
    asf : ASF skeleton for an AMC file
    scale : metres per file unit (ASF/BVH); BVH also accepts ``"auto"`` or a unit name
    fps : frame rate for AMC files (default 120 Hz, CMU's)
    fmt : force a format (``"amc"``, ``"bvh"``, ...) instead of the extension
    """
    p = Path(path)
    if not p.exists():
        raise FormatError(f"{p}: no such file")
    if p.is_dir():
        raise FormatError(f"{p}: is a directory, expected a motion file")
    ext = ("." + fmt.lower().lstrip(".")) if fmt else p.suffix.lower()
    if ext == ".amc":
        return load_amc(p, asf, fps=fps or 120.0, scale=scale if isinstance(scale, (int, float)) else None)
    if ext == ".asf":
        return load_asf(p, scale=scale if isinstance(scale, (int, float)) else None)
    if ext == ".bvh":
        return load_bvh(p, scale="auto" if scale is None else scale)
    if ext == ".c3d":
        return load_c3d(p)
    if ext == ".npz":
        return load_motion_npz(p)
    if ext in (".txt", ".interaction"):
        from lfdkit.motion.io.interaction_txt import load_interaction_txt

        return load_interaction_txt(p)
    raise FormatError(
        f"{p}: unknown motion format {p.suffix or '(no extension)'!r}; readable: {', '.join(READ_FORMATS)}"
    )


def save_motion(motion: Motion, path: str | Path) -> None:
    """Write a motion; the format follows the extension (``.npz``, ``.csv``, ``.bvh``, ``.c3d``)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".npz":
        save_motion_npz(motion, p)
    elif ext == ".csv":
        write_motion_csv(motion, p)
    elif ext == ".bvh":
        write_bvh(motion, p)
    elif ext == ".c3d":
        write_c3d(motion, p)
    else:
        raise FormatError(f"{p}: cannot write {ext or '(no extension)'!r}; writable: {', '.join(WRITE_FORMATS)}")
