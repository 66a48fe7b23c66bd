"""The wire protocol of ``lfdkit interact serve`` (one WebSocket connection = one session).

Server -> client, first: ``{"type": "hello", "protocol": 1, "session": ID, "markers": [8 names], "fps": 30,
"interactions": [...], "facing_sign": ±1, "robot": NAME, "joints": [...], "max_message_bytes": N}``.

Client -> server (text JSON, or the binary pose below):

* ``{"type": "start", "origin": [x, y, z], "R": [[3], [3], [3]]}`` — the pair frame in the client's
  coordinates (metres; rows of R are the frame's x, y, z axes), or ``{"type": "start", "frame": "pair"}`` when
  the poses are already in the pair frame. Without a start the frame is taken from the first pose (torso,
  facing direction). A start also resets the responder (a new person).
* ``{"type": "pose", "t": SECONDS, "markers": [[x, y, z] x 8]}`` (or ``"markers": {name: [x, y, z]}``),
  timestamps strictly increasing within a session;
* binary pose: ``b"LFP1"`` + little-endian float64 t + uint16 n + n x 3 float64 (metres).

Server -> client per answered pose: ``{"type": "reply", "t", "interaction", "posterior": [per interaction],
"partner_hand": [x, y, z] (client coordinates), "q": [rad per joint], "ik_error_m", "server_ms", "dropped"}``;
per refused message: ``{"type": "error", "code": CODE, "message": "...", "t"?}`` and the session goes on.
"""

from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PROTOCOL", "Pose", "Start", "Reset", "ProtocolError", "parse_message", "encode_pose_binary", "MAGIC"]

PROTOCOL = 1
MAGIC = b"LFP1"
_HEAD = struct.Struct("<4sdH")


class ProtocolError(Exception):
    """A message the session refuses; ``code`` is the error reply's code."""

    def __init__(self, code: str, message: str, t: float | None = None) -> None:
        super().__init__(message)
        self.code, self.t = code, t


@dataclass(frozen=True)
class Pose:
    """One observed pose: ``t`` s, ``markers`` (n, 3) m in the client's coordinates."""

    t: float
    markers: np.ndarray


@dataclass(frozen=True)
class Start:
    """A new person / the pair frame: ``origin`` (3,) m and ``R`` (3, 3), or None for poses in the pair frame."""

    origin: np.ndarray | None
    R: np.ndarray | None


@dataclass(frozen=True)
class Reset:
    """Forget the responder's history (same frame)."""


def _finite_array(v: Any, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ProtocolError("bad_message", f"{what} must be numbers of shape {shape}") from None
    if a.shape != shape:
        raise ProtocolError("bad_pose" if what == "markers" else "bad_message", f"{what} must have shape {shape}, got {a.shape}")
    if not np.isfinite(a).all():
        raise ProtocolError("non_finite", f"{what} holds NaN or infinity")
    return a


def _markers(v: Any, names: list[str]) -> np.ndarray:
    if isinstance(v, dict):
        missing = [n for n in names if n not in v]
        if missing:
            raise ProtocolError("bad_pose", f"markers miss {', '.join(missing)}; the model's are {', '.join(names)}")
        v = [v[n] for n in names]
    elif isinstance(v, list) and len(v) != len(names):
        raise ProtocolError("bad_pose", f"{len(v)} markers; the model has {len(names)} ({', '.join(names)})")
    return _finite_array(v, (len(names), 3), "markers")


def _time(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ProtocolError("bad_message", "a pose needs a finite timestamp 't' in seconds")
    return float(v)


def parse_message(data: str | bytes, markers: list[str]) -> Pose | Start | Reset:
    """One client message -> :class:`Pose`, :class:`Start` or :class:`Reset`; :class:`ProtocolError` otherwise."""
    if isinstance(data, (bytes, bytearray, memoryview)):
        data = bytes(data)
        if len(data) < _HEAD.size or data[:4] != MAGIC:
            raise ProtocolError("bad_message", "a binary message must start with b'LFP1' (see lfdkit.live.protocol)")
        _, t, n = _HEAD.unpack_from(data)
        if n != len(markers):
            raise ProtocolError("bad_pose", f"{n} markers; the model has {len(markers)} ({', '.join(markers)})")
        if len(data) != _HEAD.size + 24 * n:
            raise ProtocolError("bad_message", f"binary pose of {len(data)} bytes, expected {_HEAD.size + 24 * n}")
        return Pose(_time(t), _finite_array(np.frombuffer(data, "<f8", 3 * n, _HEAD.size).reshape(n, 3), (n, 3), "markers"))
    try:
        msg = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ProtocolError("bad_json", f"not JSON: {e}") from None
    if not isinstance(msg, dict):
        raise ProtocolError("bad_message", "a message must be a JSON object with a 'type'")
    kind = msg.get("type", "pose")
    if kind == "pose":
        if "markers" not in msg:
            raise ProtocolError("bad_message", "a pose needs 'markers'")
        t = _time(msg.get("t"))
        try:
            return Pose(t, _markers(msg["markers"], markers))
        except ProtocolError as e:
            raise ProtocolError(e.code, str(e), t) from None
    if kind == "start":
        if msg.get("frame") == "pair":
            return Start(None, None)
        origin = _finite_array(msg.get("origin"), (3,), "origin")
        R = _finite_array(msg.get("R"), (3, 3), "R")
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ProtocolError("bad_message", "R must be a rotation (orthonormal rows, det +1)")
        return Start(origin, R)
    if kind == "reset":
        return Reset()
    raise ProtocolError("bad_message", f"unknown message type {kind!r}; one of pose, start, reset")


def encode_pose_binary(t: float, markers: np.ndarray) -> bytes:
    """The compact binary pose: ``b"LFP1"``, float64 t, uint16 n, n x 3 float64 (little-endian)."""
    m = np.ascontiguousarray(markers, "<f8")
    return _HEAD.pack(MAGIC, float(t), len(m)) + m.tobytes()
