"""C3D marker files through ``ezc3d`` (optional extra ``lfdkit[c3d]``).

Labelled marker trajectories become a marker-only :class:`Motion` (no skeleton): joints are the
``POINT:LABELS``, positions are converted to metres from ``POINT:UNITS`` and the rate is
``POINT:RATE``. C3D labs usually record z-up already; pass ``up="y"`` for y-up files.
Missing samples (residual < 0 or NaN) are filled by linear interpolation over time and counted in
``motion.source["filled_samples"]``; a marker that is never seen is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfdkit.errors import FormatError, ParseError, require
from lfdkit.motion.motion import Motion
from lfdkit.motion.rotations import Y_UP_TO_Z_UP

__all__ = ["load_c3d", "write_c3d"]

_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254, "inch": 0.0254}


def _ezc3d():
    return require("ezc3d", "reading and writing C3D files")


def load_c3d(path: str | Path, *, up: str = "z") -> Motion:
    """Load labelled markers from a C3D file.

    Returns
    -------
    Motion with ``positions`` shape (T, M, 3) metres and ``joints`` the marker labels
    """
    path = str(path)
    p = Path(path)
    if not p.exists():
        raise FormatError(f"{path}: no such file")
    if p.stat().st_size == 0:
        raise ParseError(path, "file is empty")
    ezc3d = _ezc3d()
    try:
        c = ezc3d.c3d(path)
    except Exception as e:  # ezc3d raises plain RuntimeError/ValueError on corrupt files
        raise ParseError(path, f"not a readable C3D file ({e})") from None
    try:
        pts = np.asarray(c["data"]["points"], dtype=float)  # (4, M, T)
        labels = [str(x) for x in c["parameters"]["POINT"]["LABELS"]["value"]]
        rate = float(np.ravel(c["parameters"]["POINT"]["RATE"]["value"])[0])
        units = (
            str(np.ravel(c["parameters"]["POINT"]["UNITS"]["value"])[0]).strip().lower()
            if "UNITS" in c["parameters"]["POINT"]
            else "mm"
        )
    except (KeyError, IndexError) as e:
        raise ParseError(path, f"C3D lacks POINT parameter {e}") from None
    if pts.ndim != 3 or pts.shape[1] == 0 or pts.shape[2] == 0:
        raise ParseError(path, "C3D holds no marker data")
    if len(labels) < pts.shape[1]:
        labels += [f"marker{i}" for i in range(len(labels), pts.shape[1])]
    labels = labels[: pts.shape[1]]
    if units not in _UNITS:
        raise ParseError(path, f"POINT:UNITS {units!r} not understood; expected one of {', '.join(_UNITS)}")
    xyz = np.transpose(pts[:3], (2, 1, 0)) * _UNITS[units]  # (T, M, 3)
    resid = c["data"]["meta_points"]["residuals"][0].T if "meta_points" in c["data"] else None
    missing = ~np.isfinite(xyz).all(axis=2)
    if resid is not None:
        missing |= np.asarray(resid) < 0
    filled = 0
    t = np.arange(xyz.shape[0])
    for m in range(xyz.shape[1]):
        bad = missing[:, m]
        if bad.all():
            raise ParseError(path, f"marker {labels[m]!r} has no valid sample")
        if bad.any():
            filled += int(bad.sum())
            for k in range(3):
                xyz[bad, m, k] = np.interp(t[bad], t[~bad], xyz[~bad, m, k])
    if up == "y":
        xyz = xyz @ Y_UP_TO_Z_UP.T
    elif up != "z":
        raise FormatError(f"up must be 'z' or 'y', got {up!r}")
    if not (np.isfinite(rate) and rate > 0):
        raise ParseError(path, f"POINT:RATE must be positive, found {rate}")
    return Motion(
        positions=xyz,
        joints=labels,
        fps=rate,
        source={"path": path, "format": "c3d", "units_in": units, "filled_samples": filled},
    )


def write_c3d(motion: Motion, path: str | Path) -> None:
    """Write the motion's joint positions as C3D markers in millimetres."""
    ezc3d = _ezc3d()
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [motion.fps]
    c["parameters"]["POINT"]["LABELS"]["value"] = list(motion.joints)
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    T, J = motion.positions.shape[:2]
    pts = np.ones((4, J, T))
    pts[:3] = np.transpose(motion.positions * 1000.0, (2, 1, 0))
    c["data"]["points"] = pts
    c.write(str(path))
