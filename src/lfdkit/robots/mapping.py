"""Robot mapping files: which robot frames stand for which human landmarks (GMR-style JSON).

A new robot needs an MJCF/URDF model and one of these files, no code. Schema (every frame is a site
or body name of the model; see ``docs/robots.md``)::

    {
      "name": "nao",                        # robot name used in trajectories and reports
      "kind": "humanoid" | "arm",
      "model": "nao.xml",                   # relative to this file (ignored for built-ins with a builder)
      "base": "torso",                      # floating-base body (humanoids)
      "frames": {"pelvis": "torso_site", "head": "head_site", "l_shoulder": "l_shoulder", ...},
      "feet": {"left": "l_sole", "right": "r_sole"},       # humanoids: sole frames at the floor
      "arms": {"right": {"joints": [...], "shoulder": "...", "elbow": "...", "wrist": "...",
                         "end_effector": "...", "ik_start": [rad, ...]}},   # ik_start: optional
      "segments": {"left_leg": [joints], ...},             # paper 000's body segments (optional)
      "posture": {"joint": radians, ...},                 # neutral pose for IK regularisation
      "posture_cost": {"joint": weight, ...},             # stronger pull for redundant joints
      "velocity_limits": {"default": 5.0, "joint": rad/s, ...},
      "forward": [1, 0, 0], "left": [0, 1, 0],            # the robot's facing axes in its model frame
      "workspace_min_z": 0.08                             # arms: lowest reachable target height (optional)
    }

:func:`validate_mapping` returns a :class:`Mapping` (frozen, every optional field with its default here,
once); ``mapping["field"]`` and ``mapping.get("field", default)`` still read it as the JSON's keys.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lfdkit.errors import InvalidArgument, ParseError

__all__ = ["load_mapping", "validate_mapping", "HUMAN_FRAMES", "Mapping", "ArmMapping"]


class _Keyed:
    """``obj["field"]`` and ``obj.get("field", default)``: the JSON keys of the file a mapping came from."""

    def __getitem__(self, key: str) -> Any:
        if key not in self.__dataclass_fields__:  # type: ignore[attr-defined]
            raise KeyError(key)
        v = self.get(key)
        if v is None:
            raise KeyError(key)
        return v

    def get(self, key: str, default: Any = None) -> Any:
        """The field, or ``default`` where the file left it out (None or an empty collection)."""
        v = getattr(self, key, None) if key in self.__dataclass_fields__ else None  # type: ignore[attr-defined]
        return default if v is None or (isinstance(v, dict | list | tuple) and not v) else v

    def __contains__(self, key: object) -> bool:
        return self.get(str(key)) is not None


@dataclass(frozen=True)
class ArmMapping(_Keyed):
    """One arm: its joints and frames (site or body names), and how a human arm maps onto it.

    scale : end-effector / human wrist distance ratio (None: the reach ratio, computed by retargeting)
    shoulder_offset : (3,) m in the robot's (forward, left, up): a virtual human shoulder for fixed-base arms
    elbow_cost : weight of the elbow-direction IK task (0: the end effector only)
    ik_start : the arm's joint angles (rad) arm-mode IK starts from (None: the neutral pose)
    """

    joints: tuple[str, ...]
    shoulder: str
    elbow: str
    wrist: str
    end_effector: str
    scale: float | None = None
    shoulder_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    elbow_cost: float = 0.1
    ik_start: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Mapping(_Keyed):
    """A robot's mapping file, validated (see the module docstring for the JSON)."""

    name: str
    kind: str
    frames: dict[str, str]
    base: str | None = None
    feet: dict[str, str] = field(default_factory=dict)
    arms: dict[str, ArmMapping] = field(default_factory=dict)
    segments: dict[str, list[str]] = field(default_factory=dict)
    posture: dict[str, float] = field(default_factory=dict)
    posture_cost: dict[str, float] = field(default_factory=dict)
    velocity_limits: dict[str, float] = field(default_factory=dict)
    acceleration_limits: dict[str, float] = field(default_factory=dict)
    forward: tuple[float, float, float] = (1.0, 0.0, 0.0)
    left: tuple[float, float, float] = (0.0, 1.0, 0.0)
    workspace_min_z: float | None = None
    coupled: list[tuple[str, str]] = field(default_factory=list)
    model: str | None = None
    description: str = ""
    source: str = "mapping"

    def to_json(self) -> dict[str, Any]:
        """The mapping as the JSON object it was read from (defaults filled in)."""
        from dataclasses import asdict

        d = json.loads(json.dumps(asdict(self)))  # tuples -> lists, as in a file
        d.pop("source")
        for a in d["arms"].values():
            for k in [k for k, v in a.items() if v is None]:
                del a[k]
        return {k: v for k, v in d.items() if v is not None}


def _mapping(d: dict[str, Any]) -> Mapping:
    arms = {}
    for side, a in d.get("arms", {}).items():
        arms[side] = ArmMapping(
            tuple(a["joints"]), a["shoulder"], a["elbow"], a["wrist"], a["end_effector"],
            None if a.get("scale") is None else float(a["scale"]),
            tuple(float(x) for x in a.get("shoulder_offset", (0.0, 0.0, 0.0))),  # type: ignore[arg-type]
            float(a.get("elbow_cost", 0.1)),
            None if a.get("ik_start") is None else tuple(float(x) for x in a["ik_start"]),
        )  # fmt: skip
    return Mapping(
        name=d["name"], kind=d["kind"], frames=dict(d["frames"]), base=d.get("base"), feet=dict(d.get("feet", {})),
        arms=arms, segments={k: list(v) for k, v in d.get("segments", {}).items()},
        posture={k: float(v) for k, v in d.get("posture", {}).items()},
        posture_cost={k: float(v) for k, v in d.get("posture_cost", {}).items()},
        velocity_limits={k: float(v) for k, v in d.get("velocity_limits", {}).items()},
        acceleration_limits={k: float(v) for k, v in d.get("acceleration_limits", {}).items()},
        forward=tuple(float(x) for x in d.get("forward", (1, 0, 0))),  # type: ignore[arg-type]
        left=tuple(float(x) for x in d.get("left", (0, 1, 0))),  # type: ignore[arg-type]
        workspace_min_z=None if d.get("workspace_min_z") is None else float(d["workspace_min_z"]),
        coupled=[(str(a), str(b)) for a, b in d.get("coupled", [])], model=d.get("model"),
        description=str(d.get("description", "")), source=str(d.get("_path", "mapping")),
    )  # fmt: skip

#: Human landmarks a mapping may name (see lfdkit/data/landmarks.json).
HUMAN_FRAMES = (
    "pelvis",
    "torso",
    "neck",
    "head",
    "l_hip",
    "r_hip",
    "l_knee",
    "r_knee",
    "l_ankle",
    "r_ankle",
    "l_shoulder",
    "r_shoulder",
    "l_elbow",
    "r_elbow",
    "l_wrist",
    "r_wrist",
)
_KINDS = ("humanoid", "arm")


def load_mapping(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    if not p.exists():
        raise InvalidArgument(f"{p}: no such mapping file")
    try:
        d = json.loads(p.read_text())
    except json.JSONDecodeError as e:
        raise ParseError(str(p), f"not valid JSON: {e.msg}", e.lineno) from None
    if not isinstance(d, dict):
        raise ParseError(str(p), "a mapping must be a JSON object")
    d["_path"] = str(p)
    return d


def validate_mapping(d: dict[str, Any] | Mapping, frames: set[str], joints: set[str]) -> Mapping:
    """Check a mapping against a model's frame (site/body) and joint names (raise naming the field) and
    return it typed."""
    if isinstance(d, Mapping):
        d = {**d.to_json(), "_path": d.source}
    src = d.get("_path", "mapping")

    def need(key: str, typ: type) -> Any:
        if key not in d:
            raise InvalidArgument(f"{src}: field {key!r} is missing")
        if not isinstance(d[key], typ):
            raise InvalidArgument(f"{src}: field {key!r} must be a {typ.__name__}")
        return d[key]

    def frame(field: str, name: Any) -> None:
        if not isinstance(name, str):
            raise InvalidArgument(f"{src}: field {field!r} must name a site or body, got {name!r}")
        if name not in frames:
            near = sorted(frames)[:40]
            raise InvalidArgument(
                f"{src}: field {field!r} names {name!r}, which is not a site or body of the model; "
                f"available: {', '.join(near)}{' ...' if len(frames) > 40 else ''}"
            )

    def joint_list(field: str, names: Any) -> None:
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise InvalidArgument(f"{src}: field {field!r} must be a list of joint names")
        for n in names:
            if n not in joints:
                raise InvalidArgument(
                    f"{src}: field {field!r} names joint {n!r}, not in the model; joints: {', '.join(sorted(joints))}"
                )

    need("name", str)
    kind = need("kind", str)
    if kind not in _KINDS:
        raise InvalidArgument(f"{src}: field 'kind' must be one of {', '.join(_KINDS)}, got {kind!r}")
    fr = need("frames", dict)
    for k, v in fr.items():
        if k not in HUMAN_FRAMES:
            raise InvalidArgument(
                f"{src}: field 'frames.{k}' is not a human landmark; valid: {', '.join(HUMAN_FRAMES)}"
            )
        frame(f"frames.{k}", v)
    if kind == "humanoid":
        base = need("base", str)
        frame("base", base)
        feet = need("feet", dict)
        for side in ("left", "right"):
            if side not in feet:
                raise InvalidArgument(f"{src}: field 'feet.{side}' is missing")
            frame(f"feet.{side}", feet[side])
        for k in ("pelvis", "l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle"):
            if k not in fr:
                raise InvalidArgument(f"{src}: a humanoid mapping needs 'frames.{k}'")
    arms = d.get("arms", {})
    if not isinstance(arms, dict):
        raise InvalidArgument(f"{src}: field 'arms' must be an object")
    if kind == "arm" and not arms:
        raise InvalidArgument(f"{src}: an arm mapping needs 'arms' with at least one side")
    for side, arm in arms.items():
        if side not in ("left", "right"):
            raise InvalidArgument(f"{src}: field 'arms.{side}': side must be 'left' or 'right'")
        if not isinstance(arm, dict):
            raise InvalidArgument(f"{src}: field 'arms.{side}' must be an object")
        for k in ("shoulder", "elbow", "wrist", "end_effector"):
            if k not in arm:
                raise InvalidArgument(f"{src}: field 'arms.{side}.{k}' is missing")
            frame(f"arms.{side}.{k}", arm[k])
        joint_list(f"arms.{side}.joints", arm.get("joints"))
        start = arm.get("ik_start")
        if start is not None and not (
            isinstance(start, list)
            and len(start) == len(arm["joints"])
            and all(isinstance(x, (int, float)) for x in start)
        ):
            raise InvalidArgument(
                f"{src}: field 'arms.{side}.ik_start' must list one angle (rad) per joint of 'arms.{side}.joints'"
            )
    for seg, js in d.get("segments", {}).items():
        joint_list(f"segments.{seg}", js)
    for j, v in d.get("posture", {}).items():
        if j not in joints or not isinstance(v, (int, float)):
            raise InvalidArgument(f"{src}: field 'posture.{j}' must map a model joint to a number")
    for j, v in d.get("posture_cost", {}).items():
        if j not in joints or not isinstance(v, (int, float)) or v < 0:
            raise InvalidArgument(f"{src}: field 'posture_cost.{j}' must map a model joint to a non-negative number")
    for key in ("velocity_limits", "acceleration_limits"):
        for j, v in d.get(key, {}).items():
            if (j != "default" and j not in joints) or not isinstance(v, (int, float)) or v <= 0:
                raise InvalidArgument(f"{src}: field '{key}.{j}' must map a joint (or 'default') to a positive number")
    for k in ("forward", "left"):
        v = d.get(k, [0, 0, 1])
        if not (isinstance(v, list | tuple) and len(v) == 3 and all(isinstance(x, int | float) for x in v)):
            raise InvalidArgument(f"{src}: field {k!r} must be 3 numbers (a direction in the model frame)")
    for pair in d.get("coupled", []):
        joint_list("coupled", list(pair))
    return _mapping(d)
