"""One live session (a connection of ``lfdkit interact serve``): a :class:`~lfdkit.systems.interaction.Responder`
with its own state, the pair frame, ordering and drop counters, and an optional ROS 2 bag. No networking here:
:mod:`lfdkit.live.server` feeds it parsed messages (:mod:`lfdkit.live.protocol`)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import numpy as np

from lfdkit.interact.frames import PairFrame, recording_frame
from lfdkit.live.protocol import PROTOCOL, Pose, ProtocolError, Reset, Start
from lfdkit.systems.interaction_runtime import Responder

__all__ = ["Session", "SessionStats"]


@dataclass
class SessionStats:
    """Counts of one session: poses answered, dropped (superseded before their turn), refused (error replies)."""

    answered: int = 0
    dropped: int = 0
    errors: int = 0


class Session:
    """The server side of one client. ``hello()`` is the first message; ``control(msg)`` applies a start or a
    reset; ``accept(pose)`` checks a pose's order; ``answer(pose)`` runs the responder and returns the reply.

    ``responder``: reuse one (it is reset) instead of building one (a few ms: the IK's MuJoCo data).
    The responder runs at the model's rate (``fps``) whatever the client's timestamps say: its joint-rate
    limiter assumes one frame per 1/fps s, which is conservative when frames are dropped.
    """

    def __init__(self, model, robot, *, side: str = "right", session_id: str = "0", recorder=None, fps: float = 30.0,
                 responder: Responder | None = None):  # fmt: skip
        self.model, self.robot, self.side, self.id = model, robot, side, session_id
        if responder is None:
            responder = Responder(model, robot, side=side, fps=fps)
        else:  # one of an earlier session (the server's pool): as new after a reset
            responder.reset()
        self.responder = responder
        self.fps = fps
        self.hand = model.markers_.index(f"{side[0]}_hand")
        self.frame: PairFrame | None = None
        self.in_pair_frame = False
        self.last_t: float | None = None
        self.stats = SessionStats()
        self.recorder = recorder

    def hello(self) -> dict:
        m = self.model
        return {
            "type": "hello",
            "protocol": PROTOCOL,
            "session": self.id,
            "markers": list(m.markers_),
            "fps": self.fps,
            "interactions": list(m.interactions_),
            "facing_sign": float(m.facing_sign_),
            "robot": self.robot.name,
            "joints": list(self.robot.joints),
            "side": self.side,
        }

    def control(self, msg: Start | Reset) -> None:
        """A start (new pair frame, new person) or a reset (new person): the responder forgets its history."""
        if isinstance(msg, Start):
            self.in_pair_frame = msg.R is None
            self.frame = None if msg.R is None else PairFrame(msg.origin, msg.R)
            self.last_t = None
        self.responder.reset()

    def accept(self, pose: Pose) -> None:
        """Refuse a pose whose timestamp is not after the last accepted one (:class:`ProtocolError`)."""
        if self.last_t is not None and pose.t <= self.last_t:
            raise ProtocolError("out_of_order", f"timestamp {pose.t} is not after the last one ({self.last_t})", pose.t)
        self.last_t = pose.t

    def refused(self, err: ProtocolError) -> dict:
        out = {"type": "error", "code": err.code, "message": str(err)}
        if err.t is not None:
            out["t"] = err.t
        return out

    def answer(self, pose: Pose) -> dict:
        """The reply to one accepted pose (see :mod:`lfdkit.live.protocol`)."""
        t0 = time.perf_counter()
        if self.frame is None and not self.in_pair_frame:  # no start: the frame of the first pose
            self.frame = recording_frame(pose.markers[None], self.model.markers_, facing_sign=self.model.facing_sign_, frames=1)
        P = pose.markers if self.in_pair_frame else self.frame.apply(pose.markers)
        s = self.responder.step(P)
        hand = s.controlled[self.hand]
        if self.frame is not None:
            hand = self.frame.inverse(hand)
        self.stats.answered += 1
        reply = {
            "type": "reply",
            "t": pose.t,
            "interaction": s.label,
            "posterior": [float(p) for p in s.posterior],
            "partner_hand": [float(v) for v in hand],
            "q": None if s.q is None else [float(v) for v in s.q],
            "ik_error_m": None if s.ik_error_m is None else float(s.ik_error_m),
            "dropped": self.stats.dropped,
            "server_ms": (time.perf_counter() - t0) * 1e3,
        }
        return reply

    def answer_text(self, pose: Pose) -> str:
        """:meth:`answer` as the JSON text sent, encoded once (and recorded, with a recorder)."""
        reply = self.answer(pose)
        text = json.dumps(reply)
        if self.recorder is not None and reply["q"] is not None:
            ns = max(int(round(pose.t * 1e9)), 0)
            self.recorder.joint_state(ns, np.asarray(reply["q"]))
            self.recorder.text("/lfdkit/reply", ns, text)
        return text

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
