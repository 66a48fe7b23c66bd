"""``lfdkit interact serve|stream``: the responder behind a WebSocket and a client that plays a recording to it."""

from __future__ import annotations

import argparse
import json

from lfdkit.cli.common import add_report_args, finish_report
from lfdkit.progress import log


def register(s: argparse._SubParsersAction) -> None:
    """Adds ``serve`` and ``stream`` to the ``interact`` sub-commands ``s``."""
    q = s.add_parser("serve", help="answer observed poses online over a WebSocket (one session per connection)")
    q.add_argument("--model", required=True)
    q.add_argument("--robot", required=True, help="jaco or nao (or a model with --mapping)")
    q.add_argument("--mapping")
    q.add_argument("--side", choices=("right", "left"), default="right")
    q.add_argument("--host", default="127.0.0.1", help="address to bind (default loopback only)")
    q.add_argument("--port", type=int, default=8765, help="0: any free port (printed)")
    q.add_argument("--token", help="clients must send it (Authorization: Bearer TOKEN, or ?token=TOKEN)")
    q.add_argument("--record", metavar="DIR", help="write each session as a ROS 2 bag DIR/session-NNNN (lfdkit[ros])")
    q.add_argument("--max-message-bytes", type=int, default=16384, help="larger messages close the connection")
    q.add_argument("--fps", type=float, default=30.0, help="the rate the responder assumes (the model's)")
    q.add_argument("--cpus", help="run on these CPUs only, e.g. 1 or 2,3 (Linux): a core of its own shortens the "
                   "round trip's tail when other work shares the machine")  # fmt: skip
    q.set_defaults(func=_serve)
    q = s.add_parser("stream", help="play a recording of the observed person to a responder server")
    q.add_argument("recording", help="the observed person's file (any motion format)")
    q.add_argument("--url", required=True, help="ws://HOST:PORT of lfdkit interact serve")
    q.add_argument("--partner", help="the partner's file of the same recording: the pair frame as interact run takes it")
    q.add_argument("--rate", type=float, default=1.0, help="1: real time, 2: twice as fast, 0: lock-step")
    q.add_argument("--token")
    q.add_argument("--wait", type=float, default=0.0, metavar="S", help="keep trying to connect for S seconds")
    q.add_argument("--binary", action="store_true", help="send the compact binary pose instead of JSON")
    q.add_argument("--asf")
    q.add_argument("--out", help="the replies, one JSON line per frame")
    q.add_argument("--rosbag", metavar="DIR", help="the robot commands as a ROS 2 bag (/joint_states)")
    add_report_args(q)
    q.set_defaults(func=_stream)


def _serve(args: argparse.Namespace) -> int:
    import asyncio

    from lfdkit.errors import InvalidArgument
    from lfdkit.live.server import ResponderServer, ServerConfig
    from lfdkit.robots import load_robot
    from lfdkit.systems.interaction import InteractionModel

    if not 0 <= args.port <= 65535:
        raise InvalidArgument(f"--port must be 0..65535, got {args.port}")
    if args.cpus:
        _pin(args.cpus)
    model = InteractionModel.load(args.model)
    robot = load_robot(args.robot, args.mapping)
    cfg = ServerConfig(args.host, args.port, args.token, args.record, args.max_message_bytes, args.side, args.fps)
    server = ResponderServer(model, robot, cfg)
    if args.host not in ("127.0.0.1", "localhost", "::1") and not args.token:
        log.warning(f"serving on {args.host} without --token: anyone who can reach the port can connect")
    try:
        asyncio.run(server.serve_forever())
    except KeyboardInterrupt:
        pass
    except OSError as e:  # the port is taken, the address is not this machine's
        raise InvalidArgument(f"cannot listen on {args.host}:{args.port}: {e.strerror or e}") from None
    st = server.stats
    log.info(f"stopped: {st.sessions} sessions, {st.answered} poses answered, {st.dropped} dropped, {st.errors} refused")
    return 0


def _pin(spec: str) -> None:
    import os

    from lfdkit.errors import InvalidArgument

    try:
        cpus = {int(c) for c in spec.split(",")}
    except ValueError:
        raise InvalidArgument(f"--cpus must be CPU numbers like 1 or 2,3, got {spec!r}") from None
    if not hasattr(os, "sched_setaffinity"):
        raise InvalidArgument("--cpus needs Linux (os.sched_setaffinity)")
    try:
        os.sched_setaffinity(0, cpus)
    except (OSError, ValueError) as e:
        raise InvalidArgument(f"--cpus {spec}: {e}; this machine has CPUs {sorted(os.sched_getaffinity(0))}") from None


def _stream(args: argparse.Namespace) -> int:
    from pathlib import Path

    from lfdkit.live.client import stream
    from lfdkit.motion.io import load_motion

    observed = load_motion(args.recording, asf=args.asf)
    partner = load_motion(args.partner, asf=args.asf) if args.partner else None
    rep = stream(args.url, observed, partner, rate=args.rate, token=args.token, binary=args.binary, wait_s=args.wait)
    if args.out:
        Path(args.out).write_text("".join(json.dumps(r) + "\n" for r in rep.replies))
    if args.rosbag:
        from lfdkit.robots.rosbag import BagRecorder

        bag = BagRecorder(args.rosbag, rep.hello["joints"])
        for r in rep.replies:
            if r["q"] is not None:
                bag.joint_state(int(round(r["t"] * 1e9)), r["q"])
        bag.close()
    m = rep.metrics()
    inputs = {"recording": args.recording, "partner": args.partner, "url": args.url, "rate": args.rate,
              "robot": rep.hello["robot"], "session": rep.hello["session"]}  # fmt: skip
    finish_report(args, "interaction-stream", inputs, m, [args.out])
    p50, p99 = m["latency_ms_p50"], m["latency_ms_p99"]
    lat = f", round trip p50 {p50:.2f} / p99 {p99:.2f} ms" if p50 is not None else ""
    log.info(f"sent {m['frames_sent']} poses: {m['replies']} replies, {m['dropped']} dropped, {m['errors']} errors{lat}")
    return 0
