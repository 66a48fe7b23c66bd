"""``lfdkit interact serve``: the online responder behind a WebSocket (the ``websockets`` package, extra ``live``).

Each connection is a :class:`~lfdkit.live.session.Session`. A reader task parses messages and keeps only the
newest unanswered pose (a one-slot mailbox: a pose superseded before its turn is dropped and counted), so no
queue grows with a slow server; websockets' own buffer is bounded (``max_queue``, then TCP back-pressure).
A bad message gets an error reply for its session only; an oversized one closes that connection (1009);
any other failure in a session closes that session (1011) and the server goes on.

The responder is CPU-bound and runs in the event loop's thread (one step at a time across sessions): at the
step's cost (about a millisecond with IK) that is what keeps the round trip short on two cores; threads would
only share the GIL.
"""

from __future__ import annotations

import asyncio
import gc
import hmac
import itertools
import json
import logging
import os
import threading
from dataclasses import dataclass, field
from http import HTTPStatus
from pathlib import Path

from lfdkit.errors import InvalidArgument, require
from lfdkit.live.protocol import Pose, ProtocolError, Start, parse_message
from lfdkit.live.session import Session
from lfdkit.systems.interaction_runtime import Responder

__all__ = ["ServerConfig", "ResponderServer", "ServerStats"]

log = logging.getLogger("lfdkit.live")

POOL_START, POOL_MAX = 4, 64  # responders built at start; kept for reuse at most


@dataclass(frozen=True)
class ServerConfig:
    """``host``/``port`` (0: any free port), ``token`` (clients must send it), ``record_dir`` (one ROS 2 bag
    per session), ``max_message_bytes`` (larger messages close the connection), ``side`` (the robot's arm)."""

    host: str = "127.0.0.1"
    port: int = 8765
    token: str | None = None
    record_dir: str | None = None
    max_message_bytes: int = 16384
    side: str = "right"
    fps: float = 30.0


@dataclass
class ServerStats:
    """Totals over the server's life (also logged per session)."""

    sessions: int = 0
    active: int = 0
    answered: int = 0
    dropped: int = 0
    errors: int = 0
    failed_sessions: int = 0
    unauthorized: int = 0
    closed: list[dict] = field(default_factory=list)


class _Latest:
    """A one-slot mailbox: ``put`` replaces an unanswered pose (counted in ``dropped``)."""

    def __init__(self) -> None:
        self.item: Pose | None = None
        self.ready = asyncio.Event()

    def put(self, pose: Pose) -> bool:
        replaced = self.item is not None
        self.item = pose
        self.ready.set()
        return replaced

    def clear(self) -> bool:
        had = self.item is not None
        self.item = None
        self.ready.clear()
        return had

    async def take(self) -> Pose:
        while self.item is None:
            self.ready.clear()
            await self.ready.wait()
        pose, self.item = self.item, None
        self.ready.clear()
        return pose


class ResponderServer:
    """The server: ``await serve_forever()``, or ``start_in_thread()`` / ``stop()`` (tests, notebooks)."""

    def __init__(self, model, robot, config: ServerConfig | None = None) -> None:
        require("websockets", "the live responder server")
        self.model, self.robot = model, robot
        self.config = config or ServerConfig()
        if self.config.record_dir is not None:
            require("rosbags", "recording sessions as ROS 2 bags")
            Path(self.config.record_dir).mkdir(parents=True, exist_ok=True)
        if not 1024 <= self.config.max_message_bytes <= 2**24:
            raise InvalidArgument(f"max message size must be 1 KiB..16 MiB, got {self.config.max_message_bytes}")
        model.warm_edges()  # every session shares them: computed once, before the first client
        # responders of closed sessions, reset and reused: building one takes a few ms (the IK's MuJoCo
        # data), during which every other session would wait
        c = self.config
        self._pool = [Responder(model, robot, side=c.side, fps=c.fps) for _ in range(POOL_START)]
        self.stats = ServerStats()
        self._ids = itertools.count(1)
        self._server = None
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self.port: int | None = None

    # ------------------------------------------------------------------ http
    def _check_token(self, connection, request):
        tok = self.config.token
        if tok is None:
            return None
        from urllib.parse import parse_qs, urlsplit

        given = request.headers.get("Authorization", "").removeprefix("Bearer ").strip()
        given = given or (parse_qs(urlsplit(request.path).query).get("token") or [""])[0]
        if hmac.compare_digest(given.encode(), tok.encode()):
            return None
        self.stats.unauthorized += 1
        return connection.respond(HTTPStatus.UNAUTHORIZED, "a valid token is required (Authorization: Bearer TOKEN or ?token=)\n")

    # ------------------------------------------------------------------ sessions
    def _session(self, sid: str) -> Session:
        rec = None
        if self.config.record_dir is not None:
            from lfdkit.robots.rosbag import BagRecorder

            rec = BagRecorder(Path(self.config.record_dir) / f"session-{sid}", self.robot.joints)
        c = self.config
        pooled = self._pool.pop() if self._pool else None
        return Session(self.model, self.robot, side=c.side, session_id=sid, recorder=rec, fps=c.fps, responder=pooled)

    async def _handler(self, ws) -> None:
        from websockets.exceptions import ConnectionClosed

        sid = f"{next(self._ids):04d}"
        st = self.stats
        st.sessions += 1
        st.active += 1
        session = self._session(sid)
        box = _Latest()
        lock = asyncio.Lock()

        async def send(msg: dict | str) -> None:
            async with lock:
                await ws.send(msg if isinstance(msg, str) else json.dumps(msg))

        failure: list[BaseException] = []

        async def work() -> None:
            try:
                while True:
                    pose = await box.take()
                    reply = session.answer_text(pose)
                    st.answered += 1
                    await send(reply)
            except ConnectionClosed:
                pass
            except Exception as e:  # noqa: BLE001 - whatever broke this session's responder ends this session only
                failure.append(e)
                await ws.close(1011, "responder failed")

        worker = asyncio.create_task(work())
        reason = "client closed"
        try:
            await send(session.hello())
            async for data in ws:
                try:
                    msg = parse_message(data, session.model.markers_)
                    if isinstance(msg, Pose):
                        session.accept(msg)
                        if box.put(msg):
                            session.stats.dropped += 1
                            st.dropped += 1
                    else:
                        if isinstance(msg, Start) and box.clear():  # a pose of the previous person
                            session.stats.dropped += 1
                            st.dropped += 1
                        session.control(msg)
                except ProtocolError as e:
                    session.stats.errors += 1
                    st.errors += 1
                    await send(session.refused(e))
        except ConnectionClosed as e:
            reason = f"connection closed ({e.rcvd.code if e.rcvd else 'no close frame'})"
        finally:
            failed = bool(failure)
            if failed:
                st.failed_sessions += 1
                reason = f"session failed: {type(failure[0]).__name__}: {failure[0]}"
                log.error("session %s: %s", sid, reason)
            worker.cancel()
            session.close()
            if not failed and len(self._pool) < POOL_MAX:
                self._pool.append(session.responder)
            st.active -= 1
            s = session.stats
            st.closed.append({"session": sid, "answered": s.answered, "dropped": s.dropped, "errors": s.errors, "reason": reason})
            if len(st.closed) > 1000:  # bounded: the server may run for days
                del st.closed[:-1000]
            log.info("session %s: %d answered, %d dropped, %d refused; %s", sid, s.answered, s.dropped, s.errors, reason)

    # ------------------------------------------------------------------ running
    async def _run(self, started: threading.Event | None = None) -> None:
        from websockets.asyncio.server import serve

        c = self.config
        if os.environ.get("LFDKIT_GCFREEZE", "1") == "1":
            gc.collect()
            gc.freeze()  # the model and the robot are never garbage: full collections skip them (shorter pauses)
        self._stop = asyncio.Event()
        self._loop = asyncio.get_running_loop()
        async with serve(self._handler, c.host, c.port, max_size=c.max_message_bytes, max_queue=8,
                         compression=None, process_request=self._check_token) as server:  # fmt: skip
            self._server = server
            self.port = next(iter(server.sockets)).getsockname()[1]
            log.info("serving %s on ws://%s:%d (%d markers at %g Hz, robot %s)", ", ".join(self.model.interactions_),
                     c.host, self.port, len(self.model.markers_), c.fps, self.robot.name)  # fmt: skip
            if started is not None:
                started.set()
            trim = asyncio.create_task(self._trim_memory())
            await self._stop.wait()
            trim.cancel()

    async def _trim_memory(self, every_s: float = 10.0) -> None:
        """Give freed heap back to the OS now and then (glibc's ``malloc_trim``): the network path frees what
        it allocates, but glibc keeps the pages, so the resident size would creep up under load for hours.
        A trim takes well under a millisecond here (the heap is small and not fragmented)."""
        import ctypes
        import ctypes.util

        name = ctypes.util.find_library("c")
        try:
            libc = ctypes.CDLL(name) if name else None
            trim = None if libc is None else libc.malloc_trim
        except (OSError, AttributeError):  # not glibc (macOS, musl): nothing to do
            return
        if trim is None:
            return
        while True:
            await asyncio.sleep(every_s)
            trim(0)

    async def serve_forever(self) -> None:
        """Serve until cancelled (Ctrl-C) or :meth:`stop`."""
        await self._run()

    @property
    def url(self) -> str:
        """``ws://HOST:PORT`` of the listening server (loopback when bound to every address)."""
        host = self.config.host if self.config.host not in ("", "0.0.0.0", "::") else "127.0.0.1"
        return f"ws://{host}:{self.port}"

    def __enter__(self) -> ResponderServer:
        """``with ResponderServer(...) as srv:`` serves from a background thread until the block ends."""
        self.start_in_thread()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start_in_thread(self, timeout: float = 30.0) -> int:
        """Serve from a background thread; returns the port once it listens."""
        started = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run(started)), daemon=True)
        self._thread.start()
        if not started.wait(timeout):
            raise RuntimeError("the server did not start")
        return int(self.port)

    def stop(self) -> None:
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(10)
