"""The one type for every robot output: joint positions over time."""

from __future__ import annotations

import csv
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lfdkit.errors import DataError, FormatError, ParseError

__all__ = ["JointTrajectory", "TRAJ_FORMAT_VERSION"]

TRAJ_FORMAT_VERSION = 1


@dataclass
class JointTrajectory:
    """Joint positions of a robot over time.

    Attributes
    ----------
    positions : array, shape (T, n), radians (metres for slide joints)
    joints : list of str, length n, the robot's joint names
    fps : float
    robot : name of the robot the trajectory is for (checked when it is replayed)
    base_pos : array, shape (T, 3), metres, or None: floating-base position (humanoids)
    base_quat : array, shape (T, 4), (w, x, y, z), or None: floating-base orientation
    meta : free-form metadata (source motion, mode, metrics)
    """

    positions: np.ndarray
    joints: list[str]
    fps: float
    robot: str | None = None
    base_pos: np.ndarray | None = None
    base_quat: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.positions = np.asarray(self.positions, dtype=float)
        self.joints = [str(j) for j in self.joints]
        if self.positions.ndim != 2 or self.positions.shape[1] != len(self.joints):
            raise DataError(
                f"positions must be (T, {len(self.joints)}) for {len(self.joints)} joints, got {self.positions.shape}"
            )
        if not np.isfinite(self.positions).all():
            t = int(np.argwhere(~np.isfinite(self.positions))[0, 0])
            raise DataError(f"trajectory has non-finite joint positions at frame {t}")
        for name in ("base_pos", "base_quat"):
            v = getattr(self, name)
            if v is not None:
                v = np.asarray(v, dtype=float)
                k = 3 if name == "base_pos" else 4
                if v.shape != (self.n_frames, k):
                    raise DataError(f"{name} must be ({self.n_frames}, {k}), got {v.shape}")
                setattr(self, name, v)
        if not (np.isfinite(self.fps) and self.fps > 0):
            raise DataError(f"fps must be positive, got {self.fps}")
        self.fps = float(self.fps)

    @property
    def n_frames(self) -> int:
        return int(self.positions.shape[0])

    @property
    def duration(self) -> float:
        return (self.n_frames - 1) / self.fps

    def velocities(self) -> np.ndarray:
        """Finite-difference joint velocities, shape (T, n), rad/s (first row zero)."""
        v = np.zeros_like(self.positions)
        v[1:] = np.diff(self.positions, axis=0) * self.fps
        return v

    def column(self, joint: str) -> np.ndarray:
        try:
            return self.positions[:, self.joints.index(joint)]
        except ValueError:
            raise DataError(f"joint {joint!r} not in trajectory; joints: {', '.join(self.joints)}") from None

    def select(self, joints: list[str]) -> JointTrajectory:
        idx = [self.joints.index(j) for j in joints]
        return JointTrajectory(
            self.positions[:, idx], joints, self.fps, self.robot, self.base_pos, self.base_quat, dict(self.meta)
        )

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> None:
        """Write by extension: ``.npz`` (lossless), ``.csv``, ``.json``, ``.yaml`` (ROS 2 JointTrajectory)."""
        p = Path(path)
        ext = p.suffix.lower()
        if ext == ".npz":
            arrays = {
                "positions": self.positions,
                "joints": np.array(self.joints, dtype=str),
                "fps": np.array(self.fps),
            }
            if self.base_pos is not None:
                arrays["base_pos"] = self.base_pos
                arrays["base_quat"] = self.base_quat
            from lfdkit.report import to_jsonable

            meta = {
                "format": "lfdkit.trajectory",
                "version": TRAJ_FORMAT_VERSION,
                "robot": self.robot,
                "meta": to_jsonable(self.meta),
            }
            with open(p, "wb") as f:
                np.savez_compressed(f, meta=np.array(json.dumps(meta)), **arrays)
        elif ext == ".csv":
            with open(p, "w", newline="") as f:
                w = csv.writer(f)
                extra = []
                if self.base_pos is not None:
                    extra = ["base_x", "base_y", "base_z", "base_qw", "base_qx", "base_qy", "base_qz"]
                w.writerow(["time_s"] + self.joints + extra)
                for t in range(self.n_frames):
                    row = [f"{t / self.fps:.6f}"] + [f"{v:.6f}" for v in self.positions[t]]
                    if extra:
                        row += [f"{v:.6f}" for v in np.concatenate([self.base_pos[t], self.base_quat[t]])]
                    w.writerow(row)
        elif ext == ".json":
            from lfdkit.report import to_jsonable

            d = {
                "format": "lfdkit.trajectory",
                "version": TRAJ_FORMAT_VERSION,
                "robot": self.robot,
                "fps": self.fps,
                "joints": self.joints,
                "positions": self.positions.tolist(),
                "meta": to_jsonable(self.meta),
            }
            if self.base_pos is not None:
                d["base_pos"], d["base_quat"] = self.base_pos.tolist(), self.base_quat.tolist()
            p.write_text(json.dumps(d))
        elif ext in (".yaml", ".yml"):
            p.write_text(f"# lfdkit.trajectory robot={self.robot or ''} fps={self.fps:.9g}\n" + self.to_ros2_yaml())
            base = _base_path(p)
            if self.base_pos is not None:
                base.write_text(self.base_to_ros2_yaml())
            elif base.exists():  # a stale base of an earlier trajectory would be read back with this one
                base.unlink()
        else:
            raise FormatError(
                f"{p}: cannot write a trajectory as {ext or '(no extension)'!r}; use .npz, .csv, .json or .yaml"
            )

    def to_ros2_yaml(self) -> str:
        """A ``trajectory_msgs/msg/JointTrajectory`` message as YAML (``ros2 topic pub --once`` ready)."""
        lines = ["header:", "  stamp: {sec: 0, nanosec: 0}", "  frame_id: ''", "joint_names:"]
        lines += [f"- {j}" for j in self.joints]
        lines.append("points:")
        vel = self.velocities()
        for t in range(self.n_frames):
            lines.append("- positions: [" + ", ".join(f"{v:.6f}" for v in self.positions[t]) + "]")
            lines.append("  velocities: [" + ", ".join(f"{v:.6f}" for v in vel[t]) + "]")
            lines.append(f"  time_from_start: {_stamp(t / self.fps)}")
        return "\n".join(lines) + "\n"

    def base_to_ros2_yaml(self) -> str:
        """The floating base as a ``trajectory_msgs/msg/MultiDOFJointTrajectory`` YAML (one joint, ``base``).

        ROS 2's JointTrajectory has no floating base; :meth:`save` writes this beside a ``.yaml`` file
        as ``NAME.base.yaml`` and :meth:`load` reads it back."""
        if self.base_pos is None:
            raise DataError("the trajectory has no floating base")
        lines = ["header:", "  stamp: {sec: 0, nanosec: 0}", "  frame_id: 'world'", "joint_names:", "- base", "points:"]
        for t in range(self.n_frames):
            (x, y, z), (qw, qx, qy, qz) = self.base_pos[t], self.base_quat[t]
            lines.append(f"- transforms: [{{translation: {{x: {x:.6f}, y: {y:.6f}, z: {z:.6f}}}, "
                         f"rotation: {{x: {qx:.7f}, y: {qy:.7f}, z: {qz:.7f}, w: {qw:.7f}}}}}]")  # fmt: skip
            lines.append("  velocities: []")
            lines.append("  accelerations: []")
            lines.append(f"  time_from_start: {_stamp(t / self.fps)}")
        return "\n".join(lines) + "\n"

    @classmethod
    def load(cls, path: str | Path) -> JointTrajectory:
        """Read ``.npz``, ``.json``, ``.csv`` or ROS 2 ``.yaml`` (a JointTrajectory message, with the floating
        base from ``NAME.base.yaml`` when present), as written by :meth:`save`, or a ROS 2 bag directory
        (``--rosbag``, :func:`lfdkit.robots.rosbag.read_rosbag`)."""
        p = Path(path)
        if not p.exists():
            raise FormatError(f"{p}: no such file")
        from lfdkit.robots.rosbag import is_rosbag, read_rosbag

        if is_rosbag(p):
            return read_rosbag(p)
        ext = p.suffix.lower()
        try:
            if ext == ".npz":
                with np.load(p, allow_pickle=False) as z:
                    keys = set(z.files)
                    for k in ("positions", "joints", "fps"):
                        if k not in keys:
                            raise ParseError(str(p), f"missing array {k!r}: not a joint trajectory")
                    meta = json.loads(str(z["meta"])) if "meta" in keys else {}
                    if meta.get("version", 1) > TRAJ_FORMAT_VERSION:
                        raise FormatError(f"{p}: trajectory format version {meta['version']} is newer than this lfdkit")
                    return cls(
                        z["positions"],
                        [str(j) for j in z["joints"]],
                        float(z["fps"]),
                        meta.get("robot"),
                        z["base_pos"] if "base_pos" in keys else None,
                        z["base_quat"] if "base_quat" in keys else None,
                        meta.get("meta", {}),
                    )
            if ext == ".json":
                d = json.loads(p.read_text())
                return cls(
                    np.array(d["positions"], float),
                    d["joints"],
                    float(d["fps"]),
                    d.get("robot"),
                    None if "base_pos" not in d else np.array(d["base_pos"]),
                    None if "base_quat" not in d else np.array(d["base_quat"]),
                    d.get("meta", {}),
                )
            if ext == ".csv":
                with open(p, newline="") as f:
                    rows = list(csv.reader(f))
                head, data = rows[0], np.array(rows[1:], dtype=float)
                base = [c for c in head if c.startswith("base_")]
                nj = len(head) - 1 - len(base)
                t = data[:, 0]
                fps = 1.0 / float(np.mean(np.diff(t))) if len(t) > 1 else 30.0
                bp = data[:, 1 + nj : 4 + nj] if base else None
                bq = data[:, 4 + nj : 8 + nj] if base else None
                return cls(data[:, 1 : 1 + nj], head[1 : 1 + nj], round(fps, 6), None, bp, bq)
            if ext in (".yaml", ".yml"):
                return _load_ros2_yaml(cls, p)
        except (KeyError, ValueError, IndexError, TypeError, zipfile.BadZipFile, OSError, json.JSONDecodeError) as e:
            raise ParseError(str(p), f"not a readable joint trajectory ({type(e).__name__}: {e})") from None
        raise FormatError(f"{p}: unknown trajectory format {ext!r}; readable: .npz, .json, .csv, .yaml")


def _stamp(sec: float) -> str:
    s, ns = int(sec), int(round((sec - int(sec)) * 1e9))
    if ns >= 1_000_000_000:
        s, ns = s + 1, ns - 1_000_000_000
    return f"{{sec: {s}, nanosec: {ns}}}"


def _base_path(p: Path) -> Path:
    return p.with_name(p.stem + ".base" + p.suffix)


def _ros_points(p: Path) -> tuple[dict, np.ndarray]:
    """A ROS 2 trajectory message read from YAML (PyYAML) and its points' times (s)."""
    import yaml

    try:
        msg = yaml.safe_load(p.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise ParseError(str(p), f"not valid YAML: {getattr(e, 'problem', e)}", None if mark is None else mark.line + 1) from None
    if not isinstance(msg, dict) or "points" not in msg or "joint_names" not in msg:
        raise ParseError(str(p), "not a ROS 2 trajectory message (needs 'joint_names' and 'points')")
    pts = msg["points"] or []
    if not pts:
        raise ParseError(str(p), "the trajectory has no points")
    t = np.array([float(q["time_from_start"]["sec"]) + 1e-9 * float(q["time_from_start"]["nanosec"]) for q in pts])
    return msg, t


def _rate(p: Path, t: np.ndarray, text: str) -> float:
    import re

    m = re.search(r"^# lfdkit\.trajectory .*fps=([0-9.eE+-]+)", text, re.M)
    if m:
        return float(m.group(1))
    if len(t) < 2 or not np.all(np.diff(t) > 0):
        raise ParseError(str(p), "time_from_start must increase from point to point")
    return float(round(1.0 / float(np.median(np.diff(t))), 6))


def _load_ros2_yaml(cls, p: Path) -> JointTrajectory:
    import re

    text = p.read_text()
    msg, t = _ros_points(p)
    joints = [str(j) for j in msg["joint_names"]]
    Q = np.array([[float(v) for v in q["positions"]] for q in msg["points"]])
    m = re.search(r"^# lfdkit\.trajectory robot=(\S*)", text, re.M)
    robot = (m.group(1) or None) if m else None
    bp = bq = None
    base = _base_path(p)
    if base.exists():
        bmsg, bt = _ros_points(base)
        if len(bt) != len(t):
            raise ParseError(str(base), f"{len(bt)} base points for {len(t)} joint points")
        tf = [q["transforms"][0] for q in bmsg["points"]]
        bp = np.array([[float(x["translation"][k]) for k in "xyz"] for x in tf])
        bq = np.array([[float(x["rotation"][k]) for k in "wxyz"] for x in tf])
    return cls(Q, joints, _rate(p, t, text), robot, bp, bq, {"source": str(p)})
