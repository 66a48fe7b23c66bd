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
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from lfdkit.errors import InvalidArgument, ParseError

__all__ = ["load_mapping", "validate_mapping", "HUMAN_FRAMES"]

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


def validate_mapping(d: dict[str, Any], frames: set[str], joints: set[str]) -> dict[str, Any]:
    """Check a mapping against a model's frame (site/body) and joint names; raise naming the field."""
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
    for j, v in d.get("velocity_limits", {}).items():
        if (j != "default" and j not in joints) or not isinstance(v, (int, float)) or v <= 0:
            raise InvalidArgument(
                f"{src}: field 'velocity_limits.{j}' must map a joint (or 'default') to a positive number"
            )
    return d
