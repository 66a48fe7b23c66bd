"""``lfdkit interact stream``: play a recording of the observed person to a responder server, one pose per
frame at its real rate (or faster), and collect the replies with their round-trip times."""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import dataclass, field

import numpy as np

from lfdkit.base import Result
from lfdkit.errors import ConnectionFailed, DataError, InvalidArgument, require
from lfdkit.interact.demos import recording_pair
from lfdkit.live.protocol import encode_pose_binary
from lfdkit.motion.motion import Motion

__all__ = ["StreamReport", "stream", "stream_markers", "recording_markers"]


@dataclass(frozen=True)
class StreamReport(Result):
    """A streamed recording. ``replies``: the server's reply messages in frame order (dicts of
    :mod:`lfdkit.live.protocol`); ``errors``: its error messages; ``latency_ms``: (replies,) round trips."""

    frames_sent: int
    replies: list[dict] = field(repr=False)
    dropped: int
    errors: list[dict] = field(repr=False)
    latency_ms: np.ndarray = field(repr=False)
    hello: dict = field(repr=False)

    def metrics(self) -> dict:
        lat = self.latency_ms
        return {
            "frames_sent": self.frames_sent,
            "replies": len(self.replies),
            "dropped": self.dropped,
            "errors": len(self.errors),
            "latency_ms_p50": float(np.percentile(lat, 50)) if len(lat) else None,
            "latency_ms_p99": float(np.percentile(lat, 99)) if len(lat) else None,
            "interactions_selected": {k: sum(r["interaction"] == k for r in self.replies) for k in self.hello["interactions"]},
        }


def recording_markers(hello: dict, observed: Motion, partner: Motion | None = None) -> tuple[np.ndarray, dict]:
    """The observed person's markers (T, n, 3) m at the server's rate in the recording's coordinates, and the
    start message with the pair frame an offline ``lfdkit interact run`` of the same files would use."""
    O, _, frame = recording_pair(observed, partner, list(hello["markers"]), float(hello["fps"]),
                                 facing_sign=float(hello["facing_sign"]))  # fmt: skip
    return O, {"type": "start", "origin": frame.origin.tolist(), "R": frame.R.tolist()}


async def _connect_waiting(url: str, token: str | None, wait_s: float):
    """:func:`_connect`, retried for up to ``wait_s`` seconds while nothing listens (a server still starting)."""
    end = time.perf_counter() + wait_s
    while True:
        try:
            return await _connect(url, token)
        except ConnectionFailed as e:
            if "cannot reach" not in str(e) or time.perf_counter() >= end:
                raise
            await asyncio.sleep(0.25)


async def _connect(url: str, token: str | None):
    require("websockets", "the stream client")
    from websockets.asyncio.client import connect
    from websockets.exceptions import InvalidStatus, InvalidURI

    headers = {"Authorization": f"Bearer {token}"} if token else None
    try:
        return await connect(url, additional_headers=headers, compression=None, max_size=2**20, open_timeout=10)
    except InvalidStatus as e:
        code = e.response.status_code
        why = " (a wrong or missing --token)" if code == 401 else ""
        raise ConnectionFailed(f"{url} refused the session: HTTP {code}{why}") from None
    except InvalidURI:
        raise InvalidArgument(f"not a WebSocket URL: {url!r} (ws://HOST:PORT)") from None
    except (OSError, TimeoutError) as e:
        raise ConnectionFailed(f"cannot reach {url}: {e.strerror or e} (is lfdkit interact serve running?)") from None


class _Inbox:
    """The replies and errors of one stream as they arrive, with the round trip of each reply."""

    def __init__(self) -> None:
        self.sent: dict[float, float] = {}
        self.replies: list[dict] = []
        self.errors: list[dict] = []
        self.latency_ms: list[float] = []
        self.dropped = 0
        self.any = asyncio.Event()

    def settled(self, n: int) -> bool:
        return len(self.replies) + len(self.errors) + self.dropped >= n

    async def receive(self, ws) -> None:
        async for data in ws:
            now = time.perf_counter()
            msg = json.loads(data)
            if msg.get("type") == "reply":
                self.latency_ms.append((now - self.sent.pop(msg["t"], now)) * 1e3)
                self.replies.append(msg)
                self.dropped = max(self.dropped, int(msg.get("dropped", 0)))  # the server's count
            elif msg.get("type") == "error":
                self.errors.append(msg)
            self.any.set()


async def _play(ws, O: np.ndarray, fps: float, rate: float, binary: bool, inbox: _Inbox) -> None:
    """Send the poses (T, n, 3) at ``rate`` times their real rate, or each after the last answer (0)."""
    t0 = time.perf_counter()
    for i, pose in enumerate(O):
        t = i / fps
        if rate > 0:
            delay = t0 + t / rate - time.perf_counter()
            if delay > 0:
                await asyncio.sleep(delay)
        inbox.any.clear()
        inbox.sent[t] = time.perf_counter()
        await ws.send(encode_pose_binary(t, pose) if binary else json.dumps({"type": "pose", "t": t, "markers": pose.tolist()}))
        if rate == 0:
            await asyncio.wait_for(inbox.any.wait(), 30)


async def _start(ws, url: str, markers, observed, partner) -> tuple[dict, np.ndarray]:
    """Read the server's hello, send the start (the pair frame); the hello and the poses to send."""
    hello = json.loads(await ws.recv())
    if hello.get("type") != "hello":
        raise DataError(f"{url} is not an lfdkit responder (first message {str(hello)[:80]!r})")
    if observed is not None:
        O, start = recording_markers(hello, observed, partner)
    elif markers is not None:
        O, start = np.asarray(markers, float), {"type": "start", "frame": "pair"}
    else:
        raise InvalidArgument("give markers or a recording")
    if O.ndim != 3 or O.shape[1:] != (len(hello["markers"]), 3):
        raise DataError(f"markers must be (T, {len(hello['markers'])}, 3), got {O.shape}")
    await ws.send(json.dumps(start))
    return hello, O


async def stream_markers(
    url: str,
    markers: np.ndarray | None = None,
    *,
    observed: Motion | None = None,
    partner: Motion | None = None,
    rate: float = 1.0,
    token: str | None = None,
    binary: bool = False,
    settle_s: float = 2.0,
    wait_s: float = 0.0,
) -> StreamReport:
    """Stream poses to ``url``: ``markers`` (T, n, 3) in the pair frame, or a recording (``observed``, with the
    pair frame computed from it as offline, ``partner`` optional). ``rate`` 1: the real rate, 2: twice as fast,
    0: lock-step (each pose after the previous reply; nothing can be dropped). ``wait_s``: keep trying to
    connect that long while nothing listens yet."""
    if not (rate == 0 or 0.05 <= rate <= 100):
        raise InvalidArgument(f"rate must be 0 (lock-step) or within 0.05..100, got {rate}")
    from websockets.exceptions import ConnectionClosed

    ws = await _connect_waiting(url, token, wait_s)
    inbox = _Inbox()
    try:
        hello, O = await _start(ws, url, markers, observed, partner)
        rx = asyncio.create_task(inbox.receive(ws))
        await _play(ws, O, float(hello["fps"]), rate, binary, inbox)
        end = time.perf_counter() + settle_s  # the last replies
        while not inbox.settled(len(O)) and time.perf_counter() < end:
            await asyncio.sleep(0.005)
        rx.cancel()
    except ConnectionClosed as e:
        why = f"{e.rcvd.code} {e.rcvd.reason}" if e.rcvd else "no close frame"
        raise ConnectionFailed(f"{url} closed the session ({why})") from None
    finally:
        await ws.close()
    dropped = max(inbox.dropped, len(O) - len(inbox.replies) - len(inbox.errors))
    return StreamReport(len(O), inbox.replies, dropped, inbox.errors, np.array(inbox.latency_ms), hello)


def stream(url: str, observed: Motion, partner: Motion | None = None, **kw) -> StreamReport:
    """:func:`stream_markers` of a recording, from synchronous code."""
    return asyncio.run(stream_markers(url, observed=observed, partner=partner, **kw))
