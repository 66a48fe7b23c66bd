"""BVH (Biovision hierarchy) motions: any channel order, End Sites, position channels on any joint.

Conventions: a joint's rotation is the product of its rotation channels in the order listed
(``Zrotation Yrotation Xrotation`` -> ``Rz @ Ry @ Rx``); a joint sits at its parent's position plus
the parent's world rotation times its ``OFFSET`` (plus its own position channels, when present).
End Sites become joints named ``<parent>_End``. Data are taken as y-up and rotated to z-up.

Units: ``scale`` is metres per file unit. ``"auto"`` picks one from the skeleton's height
(CMU BVH conversions use the ASF's units, about 0.0564 m; centimetre, inch, millimetre and metre files
are recognised the same way) and records the choice in ``motion.source["scale"]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lfdkit.errors import InvalidArgument, ParseError
from lfdkit.motion.io._text import floats, read_text, to_float
from lfdkit.motion.motion import Motion
from lfdkit.motion.rotations import Y_UP_TO_Z_UP, axis_rotation
from lfdkit.motion.skeleton import Skeleton, forward_kinematics

__all__ = ["load_bvh", "write_bvh", "guess_scale"]

_CHANNELS = {"xposition", "yposition", "zposition", "xrotation", "yrotation", "zrotation"}
CMU_UNIT = 0.0254 / 0.45

#: (name, metres per unit, plausible standing height range in file units)
_UNIT_GUESSES = [
    ("m", 1.0, (0.8, 2.5)),
    ("cmu", CMU_UNIT, (15.0, 44.0)),
    ("inch", 0.0254, (44.0, 100.0)),
    ("cm", 0.01, (100.0, 250.0)),
    ("mm", 0.001, (800.0, 2500.0)),
]


def guess_scale(height_units: float) -> tuple[str, float]:
    """Unit name and metres per unit for a skeleton whose rest height is ``height_units``."""
    for name, s, (lo, hi) in _UNIT_GUESSES:
        if lo <= height_units < hi:
            return name, s
    return "m", 1.0


def load_bvh(path: str | Path, *, scale: float | str = "auto") -> Motion:
    """Load a BVH file.

    Parameters
    ----------
    path : BVH file
    scale : metres per file unit, or ``"auto"`` (see module docs), or a unit name
        (``"m"``, ``"cm"``, ``"mm"``, ``"inch"``, ``"cmu"``)
    """
    path = str(path)
    lines = read_text(path).splitlines()
    h, i = _parse_hierarchy(lines, path)
    data, dt = _parse_motion(lines, i, path, sum(len(c) for c in h.chans))
    off = np.array(h.offsets)
    par = np.array(h.parents)
    unit, s = _scale(off, par, scale)
    names, chans = h.names, h.chans
    J = len(names)
    A = Y_UP_TO_Z_UP
    L, channels, chan_names, extra_pos = _local_rotations(data, names, chans, s)
    offsets_m = (off * s) @ A.T
    root_t = offsets_m[0] + extra_pos[:, 0] @ A.T
    skel_offsets = offsets_m.copy()
    skel_offsets[0] = 0.0
    dof = {names[j]: [c[0] + ("r" if c.endswith("rotation") else "t") for c in chans[j]] for j in range(J) if chans[j]}
    skel = Skeleton(names, par, skel_offsets, convention="bvh", dof=dof)
    if np.any(extra_pos[:, 1:] != 0):
        positions = _positions_with_joint_translations(par, chans, L, root_t, skel_offsets, extra_pos)
    else:
        positions, _ = forward_kinematics(skel, L, root_t)
    src = {"path": path, "format": "bvh", "scale": s, "unit": unit, "channel_order": [c for c in chans]}
    fps = 1.0 / dt
    if abs(fps - round(fps)) < 0.01 * fps / 100:  # "0.008333" means 120 Hz
        fps = float(round(fps))
    return Motion(positions=positions, joints=names, fps=fps, skeleton=skel, local_rotations=L, root_translation=root_t,
                  channels=channels, channel_names=chan_names, source=src)  # fmt: skip


@dataclass
class _Hierarchy:
    """The HIERARCHY section: per joint its name, parent index (-1: root), OFFSET (3,) and channel names."""

    names: list[str] = field(default_factory=list)
    parents: list[int] = field(default_factory=list)
    offsets: list[list[float]] = field(default_factory=list)
    chans: list[list[str]] = field(default_factory=list)


def _channels(tok: list[str], joint: str, path: str, ln: int) -> list[str]:
    if len(tok) < 2:
        raise ParseError(path, "CHANNELS needs a count", ln)
    try:
        cnt = int(tok[1])
    except ValueError:
        raise ParseError(path, f"CHANNELS count must be an integer, found {tok[1]!r}", ln) from None
    cl = [t.lower() for t in tok[2:]]
    if cnt != len(cl):
        raise ParseError(path, f"CHANNELS of {joint!r} says {cnt} but lists {len(cl)}", ln)
    for c in cl:
        if c not in _CHANNELS:
            raise ParseError(path, f"unknown channel {c!r}", ln)
    if len(set(cl)) != len(cl):
        raise ParseError(path, "channel repeated", ln)
    return cl


def _parse_hierarchy(lines: list[str], path: str) -> tuple[_Hierarchy, int]:
    """The joints of the HIERARCHY section, and the index of the line after ``MOTION``."""
    h = _Hierarchy()
    stack: list[int] = []
    pending: tuple[str, bool] | None = None  # (name, is_end_site) awaiting "{"
    i, n = 0, len(lines)
    while i < n and not lines[i].strip():
        i += 1
    if i >= n or lines[i].strip().upper() != "HIERARCHY":
        raise ParseError(path, "expected 'HIERARCHY' on the first line", i + 1)
    i += 1
    current = -1
    while i < n:
        s = lines[i].strip()
        ln = i + 1
        i += 1
        if not s:
            continue
        tok = s.split()
        key = tok[0].upper()
        if key in ("ROOT", "JOINT"):
            if key == "ROOT" and (h.names and not stack and current == -1) is False and stack:
                raise ParseError(path, "ROOT inside another joint", ln)
            if key == "JOINT" and not stack:
                raise ParseError(path, "JOINT outside ROOT", ln)
            if len(tok) < 2:
                raise ParseError(path, f"{tok[0]} needs a name", ln)
            pending = (" ".join(tok[1:]), False)
        elif key == "END":
            if not stack:
                raise ParseError(path, "End Site outside a joint", ln)
            pending = (h.names[stack[-1]] + "_End", True)
        elif key == "{":
            if pending is None:
                raise ParseError(path, "'{' without a joint", ln)
            nm, _ = pending
            if nm in h.names:
                raise ParseError(path, f"joint name {nm!r} used twice", ln)
            h.names.append(nm)
            h.parents.append(stack[-1] if stack else -1)
            h.offsets.append([])
            h.chans.append([])
            stack.append(len(h.names) - 1)
            current = len(h.names) - 1
            pending = None
        elif key == "}":
            if not stack:
                raise ParseError(path, "unbalanced '}'", ln)
            stack.pop()
            current = stack[-1] if stack else -1
        elif key == "OFFSET":
            if current < 0:
                raise ParseError(path, "OFFSET outside a joint", ln)
            h.offsets[current] = floats(tok[1:], 3, path, ln, f"OFFSET of {h.names[current]!r}")
        elif key == "CHANNELS":
            if current < 0:
                raise ParseError(path, "CHANNELS outside a joint", ln)
            h.chans[current] = _channels(tok, h.names[current], path, ln)
        elif key == "MOTION":
            if stack:
                raise ParseError(path, "MOTION before the hierarchy is closed (missing '}')", ln)
            break
        else:
            raise ParseError(path, f"unexpected {tok[0]!r} in HIERARCHY", ln)
    else:
        raise ParseError(path, "no MOTION section", n)
    if not h.names:
        raise ParseError(path, "no joints in HIERARCHY")
    if pending is not None:
        raise ParseError(path, "joint declared without a '{' block")
    for j, o in enumerate(h.offsets):
        if len(o) != 3:
            raise ParseError(path, f"joint {h.names[j]!r} has no OFFSET")
    if sum(1 for p in h.parents if p < 0) != 1:
        raise ParseError(path, "BVH must have exactly one ROOT")
    return h, i


def _parse_motion(lines: list[str], i: int, path: str, C: int) -> tuple[np.ndarray, float]:
    """The MOTION section from line index ``i``: channel values (T, C) in file units, and the frame time (s)."""
    n = len(lines)

    def header(prefix: str) -> tuple[str, int]:
        nonlocal i
        while i < n and not lines[i].strip():
            i += 1
        if i >= n:
            raise ParseError(path, f"missing '{prefix}' line", n)
        s = lines[i].strip()
        i += 1
        if not s.lower().startswith(prefix.lower()):
            raise ParseError(path, f"expected '{prefix}', found {s!r}", i)
        return s[len(prefix) :].strip(), i

    v, ln = header("Frames:")
    try:
        T = int(v)
    except ValueError:
        raise ParseError(path, f"Frames: expected an integer, found {v!r}", ln) from None
    if T < 1:
        raise ParseError(path, f"Frames: must be at least 1, found {T}", ln)
    v, ln = header("Frame Time:")
    dt = to_float(v, path, ln, "Frame Time")
    if dt <= 0:
        raise ParseError(path, "Frame Time must be positive", ln)
    data_lines = [(k + 1, lines[k]) for k in range(i, n) if lines[k].strip()]
    if len(data_lines) < T:
        raise ParseError(path, f"Frames: says {T} but only {len(data_lines)} data lines follow (truncated file)", n)
    if len(data_lines) > T:
        raise ParseError(path, f"Frames: says {T} but {len(data_lines)} data lines follow", data_lines[T][0])
    try:
        data = np.array(" ".join(s for _, s in data_lines).split(), dtype=float)
        ok = data.size == T * C and np.isfinite(data).all()
    except ValueError:
        ok = False
    if not ok:
        for lnk, s in data_lines:
            floats(s.split(), C, path, lnk, "MOTION frame")
        raise ParseError(path, "malformed MOTION data")  # pragma: no cover
    return data.reshape(T, C), dt


def _scale(off: np.ndarray, par: np.ndarray, scale: float | str) -> tuple[str, float]:
    """(unit name, metres per file unit) from the ``scale`` argument; ``"auto"`` guesses from the rest pose's
    height in file units."""
    J = len(off)
    rest = np.zeros((J, 3))
    for j in range(J):
        rest[j] = off[j] + (rest[par[j]] if par[j] >= 0 else 0.0)
    height_units = float(np.ptp(rest[:, 1])) if J > 1 else 0.0
    if isinstance(scale, str):
        if scale == "auto":
            return guess_scale(height_units)
        table = {u: f for u, f, _ in _UNIT_GUESSES}
        if scale not in table:
            raise InvalidArgument(f"unknown BVH unit {scale!r}; valid: auto, {', '.join(table)}, or a number")
        return scale, table[scale]
    s = float(scale)
    if not (np.isfinite(s) and s > 0):
        raise InvalidArgument(f"BVH scale must be a positive number, got {scale}")
    return "custom", s


def _local_rotations(
    data: np.ndarray, names: list[str], chans: list[list[str]], s: float
) -> tuple[np.ndarray, np.ndarray, list[str], np.ndarray]:
    """Channel values (T, C) -> local rotations (T, J, 3, 3) in the z-up frame, channels (T, C) in radians and
    metres with their names, and per-joint position channels (T, J, 3) in metres (file axes)."""
    T, J = len(data), len(names)
    A = Y_UP_TO_Z_UP
    L = np.broadcast_to(np.eye(3), (T, J, 3, 3)).copy()
    chan_names: list[str] = []
    channels = np.empty_like(data)
    extra_pos = np.zeros((T, J, 3))
    col = 0
    for j in range(J):
        R = np.broadcast_to(np.eye(3), (T, 3, 3))
        for c in chans[j]:
            v = data[:, col]
            ax = c[0]
            if c.endswith("rotation"):
                rad = np.deg2rad(v)
                R = R @ axis_rotation(ax, rad)
                channels[:, col] = rad
                chan_names.append(f"{names[j]}.r{ax}")
            else:
                extra_pos[:, j, "xyz".index(ax)] = v * s
                channels[:, col] = v * s
                chan_names.append(f"{names[j]}.t{ax}")
            col += 1
        L[:, j] = A @ R @ A.T
    return L, channels, chan_names, extra_pos


def _positions_with_joint_translations(
    par: np.ndarray, chans: list[list[str]], L: np.ndarray, root_t: np.ndarray, skel_offsets: np.ndarray,
    extra_pos: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """Forward kinematics (T, J, 3) when non-root joints have position channels (per-frame offsets)."""
    A = Y_UP_TO_Z_UP
    T, J = L.shape[:2]
    G = np.empty((T, J, 3, 3))
    P = np.empty((T, J, 3))
    for j in range(J):
        p = par[j]
        if p < 0:
            G[:, j] = L[:, j]
            P[:, j] = root_t
            continue
        G[:, j] = G[:, p] @ L[:, j]
        moves = chans[j] and any(c.endswith("position") for c in chans[j])
        o = skel_offsets[j] + extra_pos[:, j] @ A.T if moves else skel_offsets[j]
        P[:, j] = P[:, p] + np.einsum("tij,tj->ti", G[:, p], np.broadcast_to(o, (T, 3)))
    return P


def _matrix_to_zyx(R: np.ndarray) -> np.ndarray:
    """Angles (z, y, x) in degrees with ``R = Rz @ Ry @ Rx``; R shape (T, 3, 3)."""
    y = np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0))
    z = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    x = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    return np.rad2deg(np.stack([z, y, x], axis=1))


def write_bvh(motion: Motion, path: str | Path, *, scale: float = 0.01) -> None:
    """Write a motion with a skeleton as BVH (y-up, ``ZYX`` rotation channels, units = metres / scale).

    ASF-convention skeletons are converted exactly: each ASF bone becomes a BVH joint at the bone
    start carrying the bone's rotation, and bone ends become End Sites where nothing follows.
    """
    if motion.skeleton is None or motion.local_rotations is None:
        raise InvalidArgument(
            "BVH export needs a motion with a skeleton (marker-only motions cannot be written as BVH)"
        )
    sk = motion.skeleton
    A = Y_UP_TO_Z_UP
    T, J = motion.n_frames, sk.n_joints
    L = A.T @ motion.local_rotations @ A  # back to y-up
    off = (sk.offsets @ A) / scale  # y-up file units
    kids = {j: sk.children(j) for j in range(J)}
    out = ["HIERARCHY"]
    cols: list[np.ndarray] = []
    root_pos = (motion.root_translation @ A) / scale

    if sk.convention == "bvh":

        def emit(j: int, depth: int) -> None:
            ind = "\t" * depth
            is_end = not kids[j] and sk.joints[j].endswith("_End")
            if is_end:
                out.extend(
                    [f"{ind}End Site", f"{ind}{{", f"{ind}\tOFFSET " + " ".join(f"{v:.6f}" for v in off[j]), f"{ind}}}"]
                )
                return
            out.append(f"{ind}{'ROOT' if depth == 0 else 'JOINT'} {sk.joints[j]}")
            out.append(f"{ind}{{")
            out.append(f"{ind}\tOFFSET " + " ".join(f"{v:.6f}" for v in off[j]))
            if depth == 0:
                out.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
                cols.append(root_pos)
            else:
                out.append(f"{ind}\tCHANNELS 3 Zrotation Yrotation Xrotation")
            cols.append(_matrix_to_zyx(L[:, j]))
            for c in kids[j]:
                emit(c, depth + 1)
            out.append(f"{ind}}}")

        emit(0, 0)
    else:  # asf: joint j (bone end) -> BVH joint at bone start named after the bone

        def emit_asf(j: int, depth: int) -> None:
            ind = "\t" * depth
            name = sk.joints[j]
            out.append(f"{ind}{'ROOT' if depth == 0 else 'JOINT'} {name}")
            out.append(f"{ind}{{")
            # bone start = parent's end: BVH offset = parent bone's vector
            o = off[sk.parents[j]] if depth > 0 else np.zeros(3)
            out.append(f"{ind}\tOFFSET " + " ".join(f"{v:.6f}" for v in o))
            if depth == 0:
                out.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
                cols.append(root_pos)
            else:
                out.append(f"{ind}\tCHANNELS 3 Zrotation Yrotation Xrotation")
            cols.append(_matrix_to_zyx(L[:, j]))
            if kids[j]:
                for c in kids[j]:
                    emit_asf(c, depth + 1)
            if depth > 0 and not kids[j]:
                out.extend(
                    [
                        f"{ind}\tEnd Site",
                        f"{ind}\t{{",
                        f"{ind}\t\tOFFSET " + " ".join(f"{v:.6f}" for v in off[j]),
                        f"{ind}\t}}",
                    ]
                )
            out.append(f"{ind}}}")

        emit_asf(0, 0)
    data = np.concatenate(cols, axis=1)
    out += ["MOTION", f"Frames: {T}", f"Frame Time: {1.0 / motion.fps:.6f}"]
    out += [" ".join(f"{v:.6f}" for v in row) for row in data]
    out.append("")
    Path(path).write_text("\n".join(out))
