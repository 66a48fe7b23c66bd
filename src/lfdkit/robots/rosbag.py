"""ROS 2 bags without a ROS install (the ``rosbags`` package, extra ``ros``): a robot trajectory as a rosbag2
directory with MCAP storage, readable by ``ros2 bag play``, Foxglove and :func:`read_rosbag`.

Topics (stamps from ``start_ns``, one per frame at the trajectory's rate):

* ``/joint_states`` — ``sensor_msgs/msg/JointState`` per frame (position rad, velocity rad/s);
* ``/joint_trajectory`` — one ``trajectory_msgs/msg/JointTrajectory`` with every point;
* ``/base_pose`` — ``geometry_msgs/msg/PoseStamped`` per frame for a floating-base humanoid (frame ``world``).

:class:`BagRecorder` writes ``/joint_states`` (and any string topic) message by message, for a live session.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfdkit.errors import FormatError, ParseError, require
from lfdkit.robots.trajectory import JointTrajectory

__all__ = ["write_rosbag", "read_rosbag", "BagRecorder", "is_rosbag"]

JOINT_STATES, JOINT_TRAJECTORY, BASE_POSE = "/joint_states", "/joint_trajectory", "/base_pose"
_JS, _JT, _JTP = "sensor_msgs/msg/JointState", "trajectory_msgs/msg/JointTrajectory", "trajectory_msgs/msg/JointTrajectoryPoint"
_POSE, _STRING = "geometry_msgs/msg/PoseStamped", "std_msgs/msg/String"


def _store():
    require("rosbags", "ROS 2 bags")
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _time(ts, ns: int):
    return ts.types["builtin_interfaces/msg/Time"](sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _duration(ts, ns: int):
    return ts.types["builtin_interfaces/msg/Duration"](sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _header(ts, ns: int, frame_id: str = ""):
    return ts.types["std_msgs/msg/Header"](stamp=_time(ts, ns), frame_id=frame_id)


def _joint_state(ts, ns: int, joints: list[str], q: np.ndarray, v: np.ndarray):
    return ts.types[_JS](header=_header(ts, ns), name=list(joints), position=np.asarray(q, np.float64),
                         velocity=np.asarray(v, np.float64), effort=np.zeros(0))  # fmt: skip


def is_rosbag(path: str | Path) -> bool:
    """A rosbag2 directory (``metadata.yaml`` inside)."""
    p = Path(path)
    return p.is_dir() and (p / "metadata.yaml").exists()


def _writer(path: Path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    if path.exists():
        raise FormatError(f"{path}: already exists; a ROS 2 bag is written to a new directory")
    return Writer(path, version=8, storage_plugin=StoragePlugin.MCAP)


def write_rosbag(traj: JointTrajectory, path: str | Path, *, start_ns: int = 0) -> Path:
    """Write ``traj`` as a rosbag2 (MCAP) directory at ``path`` (which must not exist); returns the path."""
    ts = _store()
    p = Path(path)
    vel = traj.velocities()
    step = 1e9 / traj.fps
    stamps = [start_ns + int(round(t * step)) for t in range(traj.n_frames)]
    with _writer(p) as w:
        js = w.add_connection(JOINT_STATES, _JS, typestore=ts)
        jt = w.add_connection(JOINT_TRAJECTORY, _JT, typestore=ts)
        bp = w.add_connection(BASE_POSE, _POSE, typestore=ts) if traj.base_pos is not None else None
        points = [
            ts.types[_JTP](positions=traj.positions[t].astype(np.float64), velocities=vel[t].astype(np.float64),
                           accelerations=np.zeros(0), effort=np.zeros(0), time_from_start=_duration(ts, stamps[t] - start_ns))
            for t in range(traj.n_frames)
        ]  # fmt: skip
        msg = ts.types[_JT](header=_header(ts, start_ns), joint_names=list(traj.joints), points=points)
        w.write(jt, start_ns, ts.serialize_cdr(msg, _JT))
        for t, ns in enumerate(stamps):
            w.write(js, ns, ts.serialize_cdr(_joint_state(ts, ns, traj.joints, traj.positions[t], vel[t]), _JS))
            if bp is not None:
                (x, y, z), (qw, qx, qy, qz) = traj.base_pos[t], traj.base_quat[t]
                pose = ts.types["geometry_msgs/msg/Pose"](
                    position=ts.types["geometry_msgs/msg/Point"](x=x, y=y, z=z),
                    orientation=ts.types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
                )
                w.write(bp, ns, ts.serialize_cdr(ts.types[_POSE](header=_header(ts, ns, "world"), pose=pose), _POSE))
    return p


def read_rosbag(path: str | Path) -> JointTrajectory:
    """The trajectory in a bag written by :func:`write_rosbag` (or any bag with ``/joint_states``): positions
    from ``/joint_states`` (the first message's joint order), rate from the stamps, base from ``/base_pose``."""
    ts = _store()
    from rosbags.rosbag2 import Reader

    p = Path(path)
    if not is_rosbag(p):
        raise FormatError(f"{p}: not a ROS 2 bag (a directory with metadata.yaml)")
    try:
        with Reader(p) as r:
            conns = {c.topic: c for c in r.connections}
            if JOINT_STATES not in conns:
                raise ParseError(str(p), f"no {JOINT_STATES} topic; topics: {', '.join(sorted(conns)) or 'none'}")
            joints: list[str] | None = None
            Q, stamps, base = [], [], []
            for c, ns, raw in r.messages(connections=[conns[JOINT_STATES]]):
                m = ts.deserialize_cdr(raw, c.msgtype)
                names = list(m.name)
                joints = joints or names
                order = [names.index(j) for j in joints]
                Q.append(np.asarray(m.position, float)[order])
                stamps.append(ns)
            if BASE_POSE in conns:
                for c, _, raw in r.messages(connections=[conns[BASE_POSE]]):
                    m = ts.deserialize_cdr(raw, c.msgtype).pose
                    base.append([m.position.x, m.position.y, m.position.z,
                                 m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z])  # fmt: skip
    except (ValueError, KeyError) as e:
        raise ParseError(str(p), f"not a readable ROS 2 bag ({type(e).__name__}: {e})") from None
    if not Q:
        raise ParseError(str(p), f"{JOINT_STATES} has no messages")
    dt = np.diff(np.array(stamps, float)) / 1e9
    fps = float(round(1.0 / float(np.median(dt)), 6)) if len(dt) and np.median(dt) > 0 else 30.0
    B = np.array(base) if len(base) == len(Q) else None
    return JointTrajectory(np.array(Q), joints, fps, None, None if B is None else B[:, :3],
                           None if B is None else B[:, 3:], {"source": str(p)})  # fmt: skip


class BagRecorder:
    """A bag written message by message: ``/joint_states`` per :meth:`joint_state`, and string topics
    (``std_msgs/msg/String``, e.g. a live session's JSON replies) per :meth:`text`. Close it to finish."""

    def __init__(self, path: str | Path, joints: list[str]) -> None:
        self.ts = _store()
        self.path = Path(path)
        self.joints = list(joints)
        self._w = _writer(self.path)
        self._w.open()
        self._js = self._w.add_connection(JOINT_STATES, _JS, typestore=self.ts)
        self._topics: dict[str, object] = {}
        self._last: tuple[int, np.ndarray] | None = None
        self.messages = 0

    def joint_state(self, ns: int, q: np.ndarray) -> None:
        q = np.asarray(q, np.float64)
        v = np.zeros_like(q) if self._last is None or ns <= self._last[0] else (q - self._last[1]) / ((ns - self._last[0]) / 1e9)
        self._w.write(self._js, ns, self.ts.serialize_cdr(_joint_state(self.ts, ns, self.joints, q, v), _JS))
        self._last = (ns, q)
        self.messages += 1

    def text(self, topic: str, ns: int, data: str) -> None:
        if topic not in self._topics:
            self._topics[topic] = self._w.add_connection(topic, _STRING, typestore=self.ts)
        msg = self.ts.types[_STRING](data=data)
        self._w.write(self._topics[topic], ns, self.ts.serialize_cdr(msg, _STRING))
        self.messages += 1

    def close(self) -> None:
        if self._w is not None:
            self._w.close()
            self._w = None
