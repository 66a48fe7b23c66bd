"""CMU/Acclaim ASF skeletons and AMC motions.

ASF conventions implemented (Acclaim spec as used by CMU):

* ``:units length L`` — lengths are in "inches times L" (CMU: ``length 0.45``), so one unit is
  ``0.0254 / L`` metres; ``angle deg|rad`` applies to ``axis``, ``orientation`` and ``limits``.
* a bone's local frame is ``C = euler(axis, order)``; its motion ``M = euler(dof values, dof order)``;
  ``L = C M C^-1``; ``G_child = G_parent L``; bone end = bone start + ``G_child (direction * length)``.
* an order string lists rotations in the order they are applied (``XYZ`` -> ``Rz Ry Rx``).
* the data are y-up; lfdkit rotates them to z-up (``Y_UP_TO_Z_UP``).

Joints of the resulting :class:`~lfdkit.motion.Motion`: ``root`` then one joint per bone, located at
the bone's *end* (so ``lfemur`` is the knee; see ``data/landmarks.json`` for the named landmarks).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lfdkit.errors import FormatError, ParseError
from lfdkit.motion.io._text import floats, read_text, to_float
from lfdkit.motion.motion import Motion
from lfdkit.motion.rotations import Y_UP_TO_Z_UP, euler_to_matrix
from lfdkit.motion.skeleton import Skeleton, forward_kinematics

__all__ = ["AsfBone", "AsfSkeleton", "parse_asf", "load_asf", "load_amc", "find_asf", "write_asf", "write_amc"]

INCH = 0.0254
_ROT = ("rx", "ry", "rz")
_TRANS = ("tx", "ty", "tz")


@dataclass
class AsfBone:
    """One ASF bone; ``direction`` is a unit vector in the (y-up) ASF world frame at rest."""

    name: str
    direction: np.ndarray
    length: float  # file units
    axis: np.ndarray  # radians
    axis_order: str  # e.g. "xyz"
    dof: list[str] = field(default_factory=list)
    limits: np.ndarray | None = None  # (n_dof, 2) radians


@dataclass
class AsfSkeleton:
    """A parsed ASF file (y-up, file units); :meth:`skeleton` gives lfdkit's z-up metric form."""

    path: str
    bones: dict[str, AsfBone]
    parents: dict[str, str]  # bone -> parent bone or "root"
    order: list[str]  # bones, parents first
    root_order: list[str]  # e.g. ["tx", "ty", "tz", "rx", "ry", "rz"]
    root_axis_order: str
    root_orientation: np.ndarray  # radians
    root_position: np.ndarray  # file units
    length_unit_m: float  # metres per file length unit
    angle_unit: str  # "deg" or "rad"
    name: str = ""

    def skeleton(self) -> Skeleton:
        """Metric z-up :class:`Skeleton` in the ``asf`` convention."""
        joints = ["root"] + list(self.order)
        idx = {n: i for i, n in enumerate(joints)}
        parents = [-1] + [idx[self.parents[b]] for b in self.order]
        offsets = np.zeros((len(joints), 3))
        for i, b in enumerate(self.order, start=1):
            bone = self.bones[b]
            offsets[i] = Y_UP_TO_Z_UP @ (bone.direction * bone.length * self.length_unit_m)
        dof = {"root": list(self.root_order)}
        limits = {}
        for b in self.order:
            if self.bones[b].dof:
                dof[b] = list(self.bones[b].dof)
            if self.bones[b].limits is not None:
                limits[b] = self.bones[b].limits
        return Skeleton(joints, np.array(parents), offsets, convention="asf", dof=dof, limits=limits)

    def channel_names(self) -> list[str]:
        names = [f"root.{c}" for c in self.root_order]
        for b in self.order:
            names += [f"{b}.{c}" for c in self.bones[b].dof]
        return names

    def motion_from_channels(self, channels: np.ndarray, fps: float, source: dict) -> Motion:
        """Forward kinematics of channel values.

        Parameters
        ----------
        channels : array, shape (T, C), in ``channel_names()`` order; rotations in radians,
            root translation in metres along the ASF (y-up) axes, as in ``Motion.channels``
        """
        T = channels.shape[0]
        skel = self.skeleton()
        J = skel.n_joints
        A = Y_UP_TO_Z_UP
        L = np.empty((T, J, 3, 3))
        names = self.channel_names()
        col = {n: i for i, n in enumerate(names)}
        # root
        rot_order = "".join(c[1] for c in self.root_order if c in _ROT)
        rot_cols = [col[f"root.{c}"] for c in self.root_order if c in _ROT]
        M = euler_to_matrix(rot_order, channels[:, rot_cols]) if rot_cols else np.broadcast_to(np.eye(3), (T, 3, 3))
        C = euler_to_matrix(self.root_axis_order, self.root_orientation[None])[0]
        L[:, 0] = A @ C @ M @ C.T @ A.T
        trans = np.zeros((T, 3))
        for k, c in enumerate(_TRANS):
            if f"root.{c}" in col:
                trans[:, k] = channels[:, col[f"root.{c}"]]
        root_t = trans @ A.T
        for j, b in enumerate(self.order, start=1):
            bone = self.bones[b]
            C = euler_to_matrix(bone.axis_order, bone.axis[None])[0]
            if bone.dof:
                cols = [col[f"{b}.{c}"] for c in bone.dof]
                M = euler_to_matrix("".join(c[1] for c in bone.dof), channels[:, cols])
                L[:, j] = (A @ C) @ M @ (C.T @ A.T)
            else:
                L[:, j] = np.eye(3)
        positions, _ = forward_kinematics(skel, L, root_t)
        ch = channels.copy()
        return Motion(
            positions=positions,
            joints=skel.joints,
            fps=fps,
            skeleton=skel,
            local_rotations=L,
            root_translation=root_t,
            channels=ch,
            channel_names=names,
            source=source,
        )


# ---------------------------------------------------------------------------- ASF
def _angle(v: float, unit: str) -> float:
    return np.deg2rad(v) if unit == "deg" else v


def _order(tok: str, path: str, line: int) -> str:
    o = tok.lower()
    if len(o) != 3 or sorted(o) != ["x", "y", "z"]:
        raise ParseError(path, f"axis order must be a permutation of XYZ, found {tok!r}", line)
    return o


def breadth_first(bones: list[str], parents: dict[str, str]) -> list[str]:
    """Bones reachable from ``root`` in breadth-first order (parents before children, file order among siblings)."""
    order: list[str] = []
    frontier = ["root"]
    while frontier:
        p = frontier.pop(0)
        kids = [b for b in bones if parents[b] == p]
        order += kids
        frontier += kids
    return order


def parse_asf(path: str | Path, *, scale: float | None = None) -> AsfSkeleton:
    """Parse an ASF file.

    Parameters
    ----------
    path : ASF file
    scale : metres per file length unit; default from ``:units length`` (``0.0254 / length``)
    """
    path = str(path)
    lines = read_text(path).splitlines()
    section = None
    units: dict = {"length": 1.0, "angle": "deg", "mass": 1.0}
    root: dict = {"order": ["tx", "ty", "tz", "rx", "ry", "rz"], "axis": "xyz", "position": [0.0] * 3,
                  "orientation": [0.0] * 3}  # fmt: skip
    bonedata = _BoneReader(path)
    hierarchy: list[tuple[int, list[str]]] = []
    name = ""
    seen_sections = set()
    for ln, raw in enumerate(lines, start=1):
        s = raw.split("#", 1)[0].strip()
        if not s:
            continue
        if s.startswith(":"):
            key, *rest = s.split(None, 1)
            section = key[1:].lower()
            seen_sections.add(section)
            if section == "name" and rest:
                name = rest[0].strip()
            if section in ("units", "root", "bonedata", "hierarchy", "documentation", "version", "name"):
                continue
            raise ParseError(path, f"unknown ASF section {key!r}", ln)
        tok = s.split()
        if section == "units":
            _units_field(units, tok, s, path, ln)
        elif section == "root":
            _root_field(root, tok, s, path, ln)
        elif section == "bonedata":
            bonedata.feed(tok, s, ln)
        elif section == "hierarchy":
            if tok[0].lower() not in ("begin", "end"):
                hierarchy.append((ln, tok))
        elif section in ("documentation", "version", "name"):
            continue
        else:
            raise ParseError(path, f"unexpected content before any section: {s!r}", ln)
    bonedata.finish()
    for sec in ("bonedata", "hierarchy"):
        if sec not in seen_sections:
            raise ParseError(path, f"missing :{sec} section")
    ang = units["angle"]
    bones: dict[str, AsfBone] = {}
    for ln, b in bonedata.bones:
        if b.get("name") in bones or b.get("name") == "root":
            raise ParseError(path, f"bone {b['name']!r} defined twice", ln)
        bone = _bone(b, ang, path, ln)
        bones[bone.name] = bone
    parents, order = _parent_map(hierarchy, bones, path)
    unit_m = scale if scale is not None else INCH / units["length"]
    return AsfSkeleton(
        path=path,
        bones=bones,
        parents=parents,
        order=order,
        root_order=root["order"],
        root_axis_order=root["axis"],
        root_orientation=np.array([_angle(v, ang) for v in root["orientation"]]),
        root_position=np.array(root["position"]),
        length_unit_m=float(unit_m),
        angle_unit=ang,
        name=name,
    )


def _units_field(units: dict, tok: list[str], s: str, path: str, ln: int) -> None:
    if len(tok) != 2:
        raise ParseError(path, f":units line must be 'key value', found {s!r}", ln)
    if tok[0] == "angle":
        if tok[1].lower() not in ("deg", "rad"):
            raise ParseError(path, f":units angle must be deg or rad, found {tok[1]!r}", ln)
        units["angle"] = tok[1].lower()
        return
    units[tok[0]] = to_float(tok[1], path, ln, f":units {tok[0]}")
    if units[tok[0]] <= 0:
        raise ParseError(path, f":units {tok[0]} must be positive", ln)


def _root_field(root: dict, tok: list[str], s: str, path: str, ln: int) -> None:
    key = tok[0].lower()
    if key == "order":
        order = [t.lower() for t in tok[1:]]
        if not order or any(o not in _ROT + _TRANS for o in order) or len(set(order)) != len(order):
            raise ParseError(path, f"root order must list distinct TX TY TZ RX RY RZ, found {s!r}", ln)
        root["order"] = order
    elif key == "axis":
        if len(tok) != 2:
            raise ParseError(path, "root axis: expected one order such as XYZ", ln)
        root["axis"] = _order(tok[1], path, ln)
    elif key in ("position", "orientation"):
        root[key] = floats(tok[1:], 3, path, ln, f"root {key}")
    else:
        raise ParseError(path, f"unknown root field {tok[0]!r}", ln)


class _BoneReader:
    """The :bonedata section line by line: ``bones`` collects (first line, raw fields) per begin/end block."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.bones: list[tuple[int, dict]] = []
        self.cur: dict | None = None
        self.cur_line = 0
        self.in_limits = False

    def feed(self, tok: list[str], s: str, ln: int) -> None:
        path, key = self.path, tok[0].lower()
        if key == "begin":
            if self.cur is not None:
                raise ParseError(path, "'begin' inside a bone that was not ended", ln)
            self.cur, self.cur_line, self.in_limits = {"limits": []}, ln, False
            return
        cur = self.cur
        if cur is None:
            raise ParseError(path, f"bone field {tok[0]!r} outside begin/end", ln)
        if key == "end":
            self.bones.append((self.cur_line, cur))
            self.cur = None
            return
        if s.startswith("("):
            if not self.in_limits:
                raise ParseError(path, "limit interval outside a 'limits' field", ln)
            cur["limits"].append((ln, s))
            return
        self.in_limits = False
        if key in ("id", "bodymass", "cofmass"):
            return
        if key == "name":
            if len(tok) != 2:
                raise ParseError(path, "bone name: expected one word", ln)
            cur["name"] = tok[1]
        elif key == "direction":
            cur["direction"] = floats(tok[1:], 3, path, ln, "bone direction")
        elif key == "length":
            cur["length"] = floats(tok[1:], 1, path, ln, "bone length")[0]
        elif key == "axis":
            if len(tok) != 5:
                raise ParseError(path, "bone axis: expected 3 angles and an order", ln)
            cur["axis"] = floats(tok[1:4], 3, path, ln, "bone axis")
            cur["axis_order"] = _order(tok[4], path, ln)
        elif key == "dof":
            dof = [t.lower() for t in tok[1:]]
            for d in dof:
                if d not in _ROT:
                    raise ParseError(path, f"dof {d!r} is not supported (rx, ry, rz only)", ln)
            if len(set(dof)) != len(dof):
                raise ParseError(path, "dof repeats a channel", ln)
            cur["dof"] = dof
        elif key == "limits":
            self.in_limits = True
            rest = s[len(tok[0]) :].strip()
            if rest:
                cur["limits"].append((ln, rest))
        else:
            raise ParseError(path, f"unknown bone field {tok[0]!r}", ln)

    def finish(self) -> None:
        if self.cur is not None:
            raise ParseError(self.path, "file ends inside a bone (missing 'end')", self.cur_line)


def _bone(b: dict, ang: str, path: str, ln: int) -> AsfBone:
    """One bone's raw fields (from :class:`_BoneReader`) checked and converted (angles to radians)."""
    for req in ("name", "direction", "length"):
        if req not in b:
            raise ParseError(path, f"bone has no {req!r}", ln)
    d = np.array(b["direction"])
    nrm = np.linalg.norm(d)
    if b["length"] < 0:
        raise ParseError(path, f"bone {b['name']!r}: negative length", ln)
    d = d / nrm if nrm > 0 else d
    dof = b.get("dof", [])
    limits = None
    if b["limits"]:
        if len(b["limits"]) != len(dof):
            raise ParseError(path, f"bone {b['name']!r}: {len(b['limits'])} limits for {len(dof)} dof", ln)
        lim = []
        for lln, txt in b["limits"]:
            t = txt.replace("(", " ").replace(")", " ").split()
            lim.append([_angle(v, ang) for v in floats(t, 2, path, lln, "limits")])
        limits = np.array(lim)
    return AsfBone(name=b["name"], direction=d, length=float(b["length"]),
                   axis=np.array([_angle(v, ang) for v in b.get("axis", [0.0, 0.0, 0.0])]),
                   axis_order=b.get("axis_order", "xyz"), dof=dof, limits=limits)  # fmt: skip


def _parent_map(
    hierarchy: list[tuple[int, list[str]]], bones: dict[str, AsfBone], path: str
) -> tuple[dict[str, str], list[str]]:
    """The :hierarchy lines -> each bone's parent, and the bones in breadth-first order from the root."""
    parents: dict[str, str] = {}
    for ln, tok in hierarchy:
        par = tok[0]
        if par != "root" and par not in bones:
            raise ParseError(path, f"hierarchy names bone {par!r}, which :bonedata does not define", ln)
        for child in tok[1:]:
            if child not in bones:
                raise ParseError(path, f"hierarchy names bone {child!r}, which :bonedata does not define", ln)
            if child in parents:
                raise ParseError(path, f"bone {child!r} has two parents in the hierarchy", ln)
            parents[child] = par
    missing = [b for b in bones if b not in parents]
    if missing:
        raise ParseError(path, f"bone(s) missing from the :hierarchy: {', '.join(missing)}")
    order = breadth_first(list(bones), parents)
    if len(order) != len(bones):
        cyc = [b for b in bones if b not in order]
        raise ParseError(path, f"hierarchy has a cycle or is not connected to root: {', '.join(cyc)}")
    return parents, order


def load_asf(path: str | Path, *, scale: float | None = None) -> Motion:
    """The ASF rest pose as a one-frame :class:`Motion` (all channels zero)."""
    asf = parse_asf(path, scale=scale)
    ch = np.zeros((1, len(asf.channel_names())))
    return asf.motion_from_channels(ch, 120.0, {"path": str(path), "format": "asf"})


# ---------------------------------------------------------------------------- AMC
def find_asf(amc_path: str | Path) -> Path:
    """The ASF beside an AMC: ``35_01.amc`` -> ``35.asf`` (or the only ``*.asf`` in the folder)."""
    p = Path(amc_path)
    subject = p.stem.split("_")[0]
    cands = [p.with_name(subject + ".asf"), p.with_name(subject + ".ASF"), p.with_suffix(".asf")]
    for c in cands:
        if c.exists():
            return c
    others = sorted(p.parent.glob("*.asf")) + sorted(p.parent.glob("*.ASF"))
    if len(others) == 1:
        return others[0]
    raise FormatError(f"{p}: no ASF skeleton found (looked for {cands[0].name} beside it); pass it with --asf FILE")


def _amc_fast(text: str, skel: AsfSkeleton, col_of: dict[str, int]) -> tuple[bool, np.ndarray | None]:
    """Vectorised AMC parser for well-formed files (one bulk split per bone); None when anything is unusual."""
    lines = text.split("\n")
    deg = True
    h = 0
    while h < len(lines) and (not lines[h].strip() or lines[h].lstrip().startswith(("#", ":"))):
        key = lines[h].strip().upper()
        if key.startswith(":RADIANS"):
            deg = False
        h += 1
    body = lines[h:]
    while body and not body[-1].strip():
        body.pop()
    if len(body) < 2 or not body[0].strip().isdigit():
        return deg, None
    block = 1
    while block < len(body) and not body[block].strip().isdigit():
        block += 1
    if len(body) % block:
        return deg, None
    T = len(body) // block
    try:
        nums = np.array(" ".join(body[0::block]).split(), dtype=np.int64)
    except ValueError:
        return deg, None
    if nums.size != T or np.any(nums != np.arange(nums[0], nums[0] + T)):
        return deg, None
    channels = np.zeros((T, len(col_of)))
    seen = set()
    for k in range(1, block):
        toks = " ".join(body[k::block]).split()
        if not toks:
            return deg, None
        name = toks[0]
        if name == "root":
            dof = skel.root_order
        elif name in skel.bones:
            dof = skel.bones[name].dof
        else:
            return deg, None
        n = len(dof)
        if name in seen or len(toks) != T * (n + 1) or toks[0 :: n + 1].count(name) != T:
            return deg, None
        seen.add(name)
        if n == 0:
            continue
        del toks[0 :: n + 1]
        try:
            vals = np.array(toks, dtype=float).reshape(T, n)
        except ValueError:
            return deg, None
        if not np.isfinite(vals).all():
            return deg, None
        channels[:, [col_of[f"{name}.{c}"] for c in dof]] = vals
    if "root" not in seen:
        return deg, None
    return deg, channels


def _amc_checked(path: str, text: str, skel: AsfSkeleton, col_of: dict[str, int]) -> tuple[bool, np.ndarray]:
    """Line-by-line AMC parser that validates everything and reports the offending line."""
    raw = text.splitlines()
    deg = True
    body: list[str] = []
    body_ln: list[int] = []
    header = True
    for ln, line in enumerate(raw, start=1):
        s = line.strip()
        if not s:
            continue
        if header:
            if s.startswith("#"):
                continue
            if s.startswith(":"):
                key = s.split()[0].upper()
                if key == ":RADIANS":
                    deg = False
                elif key == ":DEGREES":
                    deg = True
                continue
            header = False
        body.append(s)
        body_ln.append(ln)
    if not body:
        raise ParseError(path, "AMC has no frames")
    is_frame = [s[0].isdigit() for s in body]
    starts = [i for i, f in enumerate(is_frame) if f]
    if not starts or starts[0] != 0:
        raise ParseError(path, "expected a frame number before bone lines", body_ln[0])
    block = starts[1] - starts[0] if len(starts) > 1 else len(body)
    nb = block - 1
    # validate frame numbers and block structure
    first = []
    for i in range(1, block):
        nm = body[i].split(None, 1)[0]
        first.append(nm)
    counts = {b: len(skel.bones[b].dof) for b in skel.order}
    counts["root"] = len(skel.root_order)
    for i, nm in enumerate(first):
        if nm not in counts:
            raise ParseError(path, f"AMC bone {nm!r} is not in the ASF skeleton {skel.path}", body_ln[1 + i])
    if len(set(first)) != len(first):
        raise ParseError(path, "a bone appears twice in one frame", body_ln[0])
    if "root" not in first:
        raise ParseError(path, "frames have no root line", body_ln[0])
    T = len(starts)
    if len(body) != T * block or any(starts[k] != k * block for k in range(T)):
        k = next((k for k in range(T) if starts[k] != k * block), T - 1)
        found = (starts[k] - starts[k - 1] - 1) if k > 0 and starts[k] != k * block else (len(body) - starts[-1] - 1)
        bad = k - 1 if starts[k] != k * block else k
        raise ParseError(
            path,
            f"frame {body[starts[bad]]!r} has {found} bone lines, expected {nb} (truncated or malformed file)",
            body_ln[starts[bad]],
        )
    try:
        nums = np.array([body[s] for s in starts], dtype=float)
    except ValueError:
        bad = next(s for s in starts if not body[s].isdigit())
        raise ParseError(path, f"expected an integer frame number, found {body[bad]!r}", body_ln[bad]) from None
    if nums.size > 1 and not np.all(np.diff(nums) == 1):
        k = int(np.flatnonzero(np.diff(nums) != 1)[0]) + 1
        raise ParseError(
            path, f"frame numbers not contiguous: {int(nums[k - 1])} then {body[starts[k]]!r}", body_ln[starts[k]]
        )
    channels = np.zeros((T, len(col_of)))
    split = [s.split(None, 1) for s in body]
    for pos, nm in enumerate(first, start=1):
        idx = range(pos, T * block, block)
        names = [split[i][0] for i in idx]
        if names.count(nm) != T:
            i = next(i for i in idx if split[i][0] != nm)
            raise ParseError(
                path, f"expected bone {nm!r} at this position of the frame, found {split[i][0]!r}", body_ln[i]
            )
        n = counts[nm]
        if n == 0:
            continue
        cols = [col_of[f"{nm}.{c}"] for c in (skel.root_order if nm == "root" else skel.bones[nm].dof)]
        try:
            vals = np.array(" ".join(split[i][1] if len(split[i]) > 1 else "" for i in idx).split(), dtype=float)
            ok = vals.size == T * n and np.isfinite(vals).all()
        except ValueError:
            ok = False
        if not ok:
            for i in idx:
                toks = split[i][1].split() if len(split[i]) > 1 else []
                floats(toks, n, path, body_ln[i], f"bone {nm!r}")
            raise ParseError(path, f"bone {nm!r}: malformed values")  # pragma: no cover
        channels[:, cols] = vals.reshape(T, n)
    return deg, channels
    raise ParseError(path, "malformed AMC file")  # pragma: no cover - the fast parser would have succeeded


def load_amc(
    path: str | Path,
    asf: str | Path | AsfSkeleton | None = None,
    *,
    fps: float = 120.0,
    scale: float | None = None,
) -> Motion:
    """Load an AMC motion with its ASF skeleton.

    Parameters
    ----------
    path : AMC file
    asf : ASF file or parsed skeleton; found beside the AMC by subject prefix when None
    fps : frame rate (AMC files do not store it; CMU captures at 120 Hz)
    scale : metres per ASF length unit (default from the ASF ``:units``)
    """
    path = str(path)
    skel = asf if isinstance(asf, AsfSkeleton) else parse_asf(asf if asf is not None else find_asf(path), scale=scale)
    text = read_text(path)
    col_of = {n: i for i, n in enumerate(skel.channel_names())}
    deg, channels = _amc_fast(text, skel, col_of)
    if channels is None:  # something is off: the careful parser finds and names the line
        deg, channels = _amc_checked(path, text, skel, col_of)
    rot_cols = [i for n, i in col_of.items() if n.split(".")[1] in _ROT]
    if deg:
        channels[:, rot_cols] = np.deg2rad(channels[:, rot_cols])
    trans_cols = [i for n, i in col_of.items() if n.split(".")[1] in _TRANS]
    channels[:, trans_cols] *= skel.length_unit_m
    src = {
        "path": path,
        "format": "amc",
        "asf": skel.path,
        "units_in": f"{skel.length_unit_m:.6g} m per unit",
        "angles_in": "deg" if deg else "rad",
    }
    return skel.motion_from_channels(channels, fps, src)


# ---------------------------------------------------------------------------- writers
def _fmt(v: float) -> str:
    return f"{v:.6g}"


def write_asf(skel: AsfSkeleton, path: str | Path) -> None:
    """Write an ASF file (degrees; ``:units length`` from ``length_unit_m``)."""
    d = np.rad2deg
    out = [
        ":version 1.10",
        f":name {skel.name or 'lfdkit'}",
        ":units",
        "  mass 1.0",
        f"  length {_fmt(INCH / skel.length_unit_m)}",
        "  angle deg",
        ":documentation",
        "  written by lfdkit",
        ":root",
        "   order " + " ".join(c.upper() for c in skel.root_order),
        "   axis " + skel.root_axis_order.upper(),
        "   position " + " ".join(_fmt(v) for v in skel.root_position),
        "   orientation " + " ".join(_fmt(v) for v in d(skel.root_orientation)),
        ":bonedata",
    ]
    for i, b in enumerate(skel.order, start=1):
        bone = skel.bones[b]
        out += [
            "  begin",
            f"     id {i}",
            f"     name {b}",
            "     direction " + " ".join(_fmt(v) for v in bone.direction),
            f"     length {_fmt(bone.length)}",
            "     axis " + " ".join(_fmt(v) for v in d(bone.axis)) + " " + bone.axis_order.upper(),
        ]
        if bone.dof:
            out.append("    dof " + " ".join(bone.dof))
            if bone.limits is not None:
                lim = [f"({_fmt(lo)} {_fmt(hi)})" for lo, hi in d(bone.limits)]
                out.append("    limits " + lim[0])
                out += ["           " + x for x in lim[1:]]
        out.append("  end")
    out += [":hierarchy", "  begin"]
    for p in ["root"] + skel.order:
        kids = [b for b in skel.order if skel.parents[b] == p]
        if kids:
            out.append(f"    {p} " + " ".join(kids))
    out += ["  end", ""]
    Path(path).write_text("\n".join(out))


def write_amc(motion: Motion, skel: AsfSkeleton, path: str | Path) -> None:
    """Write ``motion.channels`` (in ``skel.channel_names()`` order) as an AMC file in degrees."""
    names = skel.channel_names()
    if motion.channels is None or motion.channel_names != names:
        raise FormatError("AMC export needs a motion whose channels follow the ASF skeleton")
    ch = motion.channels.copy()
    for j, n in enumerate(names):
        if n.split(".")[1] in _ROT:
            ch[:, j] = np.rad2deg(ch[:, j])
        else:
            ch[:, j] = ch[:, j] / skel.length_unit_m
    groups: list[tuple[str, list[int]]] = [("root", [i for i, n in enumerate(names) if n.startswith("root.")])]
    for b in skel.order:
        cols = [i for i, n in enumerate(names) if n.split(".")[0] == b]
        if cols:
            groups.append((b, cols))
    out = ["# written by lfdkit", ":FULLY-SPECIFIED", ":DEGREES"]
    for t in range(ch.shape[0]):
        out.append(str(t + 1))
        for b, cols in groups:
            out.append(b + " " + " ".join(_fmt(v) for v in ch[t, cols]))
    out.append("")
    Path(path).write_text("\n".join(out))
