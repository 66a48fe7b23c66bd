"""A load and fault test of a responder server (``bench/live_load.py``, and a short form in the tests).

``clients`` well-behaved clients stream poses at ``hz`` for ``seconds`` (each its own session), while a
garbage client sends every kind of bad message (and an oversized one, which closes its connection, after
which it reconnects) and a flaky client drops its connection mid-stream without a close handshake and
reconnects. A good session is *lost* if it ends early, gets an error reply or misses a reply.
"""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import dataclass, field

import numpy as np

from lfdkit.base import Result
from lfdkit.live.client import _connect as connect
from lfdkit.live.protocol import encode_pose_binary

__all__ = ["LoadReport", "run_load", "GARBAGE"]

#: (message, the error code the server must answer with); "oversized" is sent separately
GARBAGE: list[tuple[str | bytes, str]] = [
    ("{not json", "bad_json"),
    ('{"type": "pose", "t": 1e9, "markers": [[NaN, 0, 0]]}', "bad_pose"),
    ("[1, 2, 3]", "bad_message"),
    ('{"type": "dance"}', "bad_message"),
    ('{"type": "pose", "markers": []}', "bad_message"),
    (b"\x00\x01junk", "bad_message"),
]


@dataclass(frozen=True)
class LoadReport(Result):
    """``latency_ms``: every good client's round trips (ms); ``server_ms``: the server's time in the step of
    each (the rest of a round trip is the network stack and waiting for other sessions' steps); ``per_client``: frames sent, replies and errors
    per good client; ``lost_sessions``: good sessions that ended early, got an error or missed replies;
    ``garbage_replies``: error codes answered to the garbage client, ``garbage_expected`` what they should be;
    ``reconnects``: the flaky and garbage clients' successful reconnections."""

    latency_ms: np.ndarray = field(repr=False)
    server_ms: np.ndarray = field(repr=False)
    per_client: list[dict]
    lost_sessions: int
    garbage_replies: list[str]
    garbage_expected: list[str]
    oversized_closes: int
    reconnects: int
    seconds: float

    def metrics(self) -> dict:
        lat = self.latency_ms
        return {
            "clients": len(self.per_client),
            "frames_sent": int(sum(c["sent"] for c in self.per_client)),
            "replies": int(sum(c["replies"] for c in self.per_client)),
            "dropped": int(sum(c["dropped"] for c in self.per_client)),
            "latency_ms_p50": float(np.percentile(lat, 50)),
            "latency_ms_p99": float(np.percentile(lat, 99)),
            "latency_ms_max": float(lat.max()),
            "server_step_ms_p50": float(np.percentile(self.server_ms, 50)),
            "server_step_ms_p99": float(np.percentile(self.server_ms, 99)),
            "lost_sessions": self.lost_sessions,
            "garbage_answered_right": self.garbage_replies == self.garbage_expected,
            "oversized_closes": self.oversized_closes,
            "reconnects": self.reconnects,
            "seconds": self.seconds,
        }


async def _connect(url: str, token: str | None):
    """A session (the stream client's connection) and the server's hello."""
    ws = await connect(url, token)
    return ws, json.loads(await ws.recv())


async def _good(url: str, markers: np.ndarray, hz: float, seconds: float, token, k: int, clients: int, binary: bool) -> dict:
    ws, hello = await _connect(url, token)
    await ws.send(json.dumps({"type": "start", "frame": "pair"}))
    n = int(seconds * hz)
    sent: dict[float, float] = {}
    lat: list[float] = []
    step: list[float] = []
    out = {"sent": 0, "replies": 0, "errors": 0, "dropped": 0, "closed_early": False}

    async def receive() -> None:
        async for data in ws:
            msg = json.loads(data)
            if msg["type"] == "reply":
                lat.append((time.perf_counter() - sent.pop(msg["t"])) * 1e3)
                step.append(msg["server_ms"])
                out["replies"] += 1
                out["dropped"] = max(out["dropped"], msg["dropped"])
            else:
                out["errors"] += 1

    rx = asyncio.create_task(receive())
    await asyncio.sleep(k / (hz * clients))  # the clients' frames are not in phase
    first = k * len(markers) // clients  # nor at the same place in the recording
    t0 = time.perf_counter()
    try:
        for i in range(n):
            delay = t0 + i / hz - time.perf_counter()
            if delay > 0:
                await asyncio.sleep(delay)
            t = i / hz
            pose = markers[(first + i) % len(markers)]
            sent[t] = time.perf_counter()
            await ws.send(encode_pose_binary(t, pose) if binary else json.dumps({"t": t, "markers": pose.tolist()}))
            out["sent"] += 1
        end = time.perf_counter() + 2.0
        while out["replies"] + out["dropped"] < n and time.perf_counter() < end and not rx.done():
            await asyncio.sleep(0.01)
    except Exception:  # noqa: BLE001 - a closed connection is what is counted
        out["closed_early"] = True
    out["closed_early"] |= rx.done() and out["replies"] + out["dropped"] < n
    rx.cancel()
    await ws.close()
    out["latency_ms"], out["server_ms"] = lat, step
    return out


async def _garbage(url: str, markers: np.ndarray, seconds: float, token, max_bytes: int) -> tuple[list[str], list[str], int, int]:
    from websockets.exceptions import ConnectionClosed

    got: list[str] = []
    expected: list[str] = []
    closes = reconnects = 0
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        ws, _ = await _connect(url, token)
        try:
            await ws.send(json.dumps({"type": "start", "frame": "pair"}))
            nan = markers[0].copy()
            nan[0, 0] = np.nan
            bad = GARBAGE + [(json.dumps({"t": 1.0, "markers": nan.tolist()}), "non_finite")]
            for msg, code in bad:
                await ws.send(msg)
                got.append(json.loads(await ws.recv())["code"])
                expected.append(code)
            good = {"t": 5.0, "markers": markers[0].tolist()}
            await ws.send(json.dumps(good))
            json.loads(await ws.recv())  # a reply: the session survived its garbage
            await ws.send(json.dumps({**good, "t": 4.0}))  # out of order
            got.append(json.loads(await ws.recv())["code"])
            expected.append("out_of_order")
            await ws.send("x" * (max_bytes + 1))  # oversized: the server closes this connection
            await ws.recv()
        except ConnectionClosed as e:
            closes += int(e.rcvd is not None and e.rcvd.code == 1009)
        await asyncio.sleep(1.0)
        reconnects += 1
    return got, expected, closes, reconnects - 1


async def _flaky(url: str, markers: np.ndarray, hz: float, seconds: float, token) -> int:
    reconnects = 0
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        ws, _ = await _connect(url, token)
        await ws.send(json.dumps({"type": "start", "frame": "pair"}))
        for i in range(int(hz)):  # one second of poses, then gone mid-stream
            await ws.send(json.dumps({"t": i / hz, "markers": markers[i % len(markers)].tolist()}))
            await asyncio.sleep(1 / hz)
        ws.transport.abort()  # no close handshake
        await asyncio.sleep(0.3)
        reconnects += 1
    return reconnects - 1


async def _run(url, markers, clients, hz, seconds, token, max_bytes, faults, binary) -> LoadReport:
    t0 = time.perf_counter()
    tasks = [_good(url, markers, hz, seconds, token, k, clients, binary and k % 2 == 1) for k in range(clients)]
    if faults:
        tasks += [_garbage(url, markers, seconds, token, max_bytes), _flaky(url, markers, hz, seconds, token)]
    res = await asyncio.gather(*tasks)
    good = res[:clients]
    lost = sum(int(c["closed_early"] or c["errors"] > 0 or c["replies"] + c["dropped"] < c["sent"]) for c in good)
    lat = np.concatenate([np.array(c.pop("latency_ms")) for c in good])
    step = np.concatenate([np.array(c.pop("server_ms")) for c in good])
    got, expected, closes, rec = res[clients] if faults else ([], [], 0, 0)
    rec += res[clients + 1] if faults else 0
    return LoadReport(lat, step, good, lost, got, expected, closes, rec, time.perf_counter() - t0)


def run_load(
    url: str,
    markers: np.ndarray,
    *,
    clients: int = 8,
    hz: float = 30.0,
    seconds: float = 60.0,
    token: str | None = None,
    max_message_bytes: int = 16384,
    faults: bool = True,
    binary: bool = False,
) -> LoadReport:
    """Load ``url`` with ``clients`` sessions streaming ``markers`` (T, n, 3, pair frame; looped, client k from
    frame k T / clients) at ``hz`` for
    ``seconds``, plus a garbage and a flaky client when ``faults``; ``binary``: half the clients send binary poses."""
    return asyncio.run(_run(url, np.asarray(markers, float), clients, hz, seconds, token, max_message_bytes, faults, binary))
