"""The live responder server, the stream client, the wire protocol and ROS 2 bags (issue 26).

The server runs in a thread of the test process on a free loopback port, with a procedural model and NAO;
latency is not asserted here (bench/live_load.py measures it in its own process)."""

from __future__ import annotations

import asyncio
import json

import numpy as np
import pytest

pytest.importorskip("websockets", reason="the live extra (websockets) is not installed")

from lfdkit.live.protocol import ProtocolError, encode_pose_binary, parse_message  # noqa: E402
from lfdkit.motion.synth import synth  # noqa: E402


@pytest.fixture(scope="module")
def model():
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair

    return InteractionModel().fit([demo_from_pair(*synth(k, 0), k) for k in ("handover", "handshake", "high_five")])


@pytest.fixture(scope="module")
def robot():
    from lfdkit.robots import load_robot

    return load_robot("nao")


@pytest.fixture(scope="module")
def server(model, robot):
    from lfdkit.live.server import ResponderServer, ServerConfig

    with ResponderServer(model, robot, ServerConfig(port=0)) as srv:
        yield srv, srv.url


def _free_port() -> int:
    """A loopback port nothing listens on (bound once by the OS, then released)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pose(model, seed=4):
    from lfdkit.systems.interaction import prepare_observed

    return prepare_observed(model, *synth("handshake", seed))[0]


def test_protocol_parses_json_and_binary_and_names_every_bad_message():
    names = [f"m{i}" for i in range(8)]
    P = np.arange(24.0).reshape(8, 3) / 10
    a = parse_message(json.dumps({"type": "pose", "t": 0.5, "markers": P.tolist()}), names)
    b = parse_message(encode_pose_binary(0.5, P), names)
    c = parse_message(json.dumps({"t": 0.5, "markers": {n: p.tolist() for n, p in zip(names, P, strict=True)}}), names)
    for m in (a, b, c):
        assert m.t == 0.5 and np.array_equal(m.markers, P)
    nan = P.copy()
    nan[3, 1] = np.nan
    bad = {
        "{oops": "bad_json",
        "[1]": "bad_message",
        '{"type": "fly"}': "bad_message",
        json.dumps({"t": 1, "markers": P[:5].tolist()}): "bad_pose",
        json.dumps({"t": 1, "markers": nan.tolist()}): "non_finite",
        json.dumps({"t": "soon", "markers": P.tolist()}): "bad_message",
        json.dumps({"t": 1, "markers": {"m0": [0, 0, 0]}}): "bad_pose",
        json.dumps({"type": "start", "origin": [0, 0, 0], "R": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}): "bad_message",
        encode_pose_binary(1, P[:4]): "bad_pose",
        encode_pose_binary(1, P)[:-8]: "bad_message",
        b"\x00junk": "bad_message",
    }
    for msg, code in bad.items():
        with pytest.raises(ProtocolError) as e:
            parse_message(msg, names)
        assert e.value.code == code, msg


def test_streamed_recording_equals_the_offline_run(server, model, robot):
    """The replies of a streamed recording are those of ``interact run`` (same pair frame, same responder)."""
    from lfdkit.live.client import stream
    from lfdkit.systems.interaction import evaluate_run

    _, url = server
    obs, par = synth("handshake", 4)
    first = stream(url, obs, par, rate=0)
    rep = stream(url, obs, par, rate=0)  # a session on a reused (pooled) responder answers as a new one
    assert [r["q"] for r in rep.replies] == [r["q"] for r in first.replies]
    off = evaluate_run(model, obs, robot, partner=par)
    assert rep.frames_sent == off["trajectory"].n_frames == len(rep.replies)
    assert rep.dropped == 0 and not rep.errors
    assert [r["interaction"] for r in rep.replies] == off["trajectory"].meta["labels"]
    np.testing.assert_array_equal(np.array([r["q"] for r in rep.replies]), off["trajectory"].positions)
    # the predicted partner hand comes back in the recording's own coordinates (not the pair frame)
    frame = model.frame_for(obs, par)
    hand = model.markers_.index("r_hand")
    np.testing.assert_allclose(frame.apply(np.array([r["partner_hand"] for r in rep.replies])),
                               off["replay"]["controlled"][:, hand], atol=1e-9)  # fmt: skip


def test_load_with_a_garbage_and_a_flaky_client_loses_no_session(server, model):
    """Short form of bench/live_load.py: 8 clients at 30 Hz beside every kind of bad input."""
    from lfdkit.live.loadtest import run_load

    srv, url = server
    failed0 = srv.stats.failed_sessions
    rep = run_load(url, _pose(model), clients=8, hz=30, seconds=3.0, binary=True)
    m = rep.metrics()
    assert m["lost_sessions"] == 0, rep.per_client
    assert m["replies"] + m["dropped"] == m["frames_sent"] == 8 * 90
    assert rep.garbage_replies == rep.garbage_expected and len(rep.garbage_replies) >= 8
    assert rep.oversized_closes >= 1 and rep.reconnects >= 1
    assert srv.stats.failed_sessions == failed0
    assert srv.stats.active == 0  # every session (the aborted ones too) was cleaned up


def test_a_slow_server_drops_stale_poses_instead_of_queueing(server, model):
    """A client faster than the responder: poses superseded before their turn are dropped and counted."""
    from lfdkit.live.client import stream_markers

    _, url = server
    O = _pose(model)
    rep = asyncio.run(stream_markers(url, np.concatenate([O, O, O]), rate=100))  # 3000 poses/s
    served_dropped = rep.replies[-1]["dropped"]  # the server's own count
    assert served_dropped > 0 and len(rep.replies) + served_dropped == rep.frames_sent
    t = [r["t"] for r in rep.replies]
    assert t == sorted(t) and t[-1] == (rep.frames_sent - 1) / 30  # answered in order; the newest always


def test_token_out_of_order_and_oversized(model, robot):
    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed, InvalidStatus

    from lfdkit.live.server import ResponderServer, ServerConfig

    P = _pose(model)[0].tolist()

    async def go(url):
        with pytest.raises(InvalidStatus) as e:
            await connect(url)
        assert e.value.response.status_code == 401
        async with connect(url + "?token=s3cret") as ws:
            hello = json.loads(await ws.recv())
            assert hello["robot"] == robot.name and len(hello["joints"]) == len(robot.joints)
            await ws.send(json.dumps({"t": 1.0, "markers": P}))
            assert json.loads(await ws.recv())["type"] == "reply"
            await ws.send(json.dumps({"t": 0.5, "markers": P}))
            err = json.loads(await ws.recv())
            assert err["code"] == "out_of_order" and err["t"] == 0.5
            await ws.send("x" * 5000)
            with pytest.raises(ConnectionClosed) as c:
                await ws.recv()
            assert c.value.rcvd.code == 1009
        async with connect(url, additional_headers={"Authorization": "Bearer s3cret"}) as ws:  # still serving
            await ws.recv()
            await ws.send(json.dumps({"t": 0.0, "markers": P}))
            assert json.loads(await ws.recv())["type"] == "reply"

    with ResponderServer(model, robot, ServerConfig(port=0, token="s3cret", max_message_bytes=4096)) as srv:
        asyncio.run(go(srv.url))
    assert srv.stats.unauthorized == 1


def test_session_bag_and_trajectory_bag_round_trip(model, robot, tmp_path):
    pytest.importorskip("rosbags", reason="the ros extra (rosbags) is not installed")
    from lfdkit.live.client import stream
    from lfdkit.live.server import ResponderServer, ServerConfig
    from lfdkit.robots.rosbag import read_rosbag, write_rosbag
    from lfdkit.robots.trajectory import JointTrajectory

    obs, par = synth("high_five", 3)
    with ResponderServer(model, robot, ServerConfig(port=0, record_dir=str(tmp_path / "sessions"))) as srv:
        rep = stream(srv.url, obs, par, rate=0)
    bag = read_rosbag(tmp_path / "sessions" / "session-0001")
    np.testing.assert_array_equal(bag.positions, np.array([r["q"] for r in rep.replies]))
    assert bag.joints == robot.joints and bag.fps == pytest.approx(30.0)

    rng = np.random.default_rng(0)
    traj = JointTrajectory(rng.normal(size=(40, 3)), ["a", "b", "c"], 25.0, "nao",
                           rng.normal(size=(40, 3)), np.tile([1.0, 0, 0, 0], (40, 1)))  # fmt: skip
    write_rosbag(traj, tmp_path / "t.bag")
    back = JointTrajectory.load(tmp_path / "t.bag")  # load() knows a bag directory
    np.testing.assert_array_equal(back.positions, traj.positions)
    np.testing.assert_array_equal(back.base_pos, traj.base_pos)
    assert back.fps == 25.0 and back.joints == traj.joints
    from lfdkit.errors import FormatError

    with pytest.raises(FormatError, match="already exists"):
        write_rosbag(traj, tmp_path / "t.bag")


def test_cli_serve_stream_and_rosbag(tmp_path, model):
    """``interact serve`` in its own process, ``interact stream`` and ``interact run --rosbag`` from the CLI."""
    import subprocess
    import sys

    pytest.importorskip("rosbags", reason="the ros extra (rosbags) is not installed")
    from lfdkit.cli import main
    from lfdkit.motion.io import write_bvh
    from lfdkit.robots.trajectory import JointTrajectory

    model.save(tmp_path / "m.npz")
    obs, par = synth("handshake", 4)
    write_bvh(obs, tmp_path / "o.bvh")
    write_bvh(par, tmp_path / "p.bvh")
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "lfdkit", "interact", "serve", "--model", str(tmp_path / "m.npz"),
                             "--robot", "nao", "--port", str(port)])  # fmt: skip
    try:  # --wait: the client retries while the server is still starting
        rc = main(["interact", "stream", str(tmp_path / "o.bvh"), "--partner", str(tmp_path / "p.bvh"), "--wait", "60",
                   "--url", f"ws://127.0.0.1:{port}", "--rate", "0", "--out", str(tmp_path / "r.jsonl"),
                   "--rosbag", str(tmp_path / "stream.bag"), "--report", str(tmp_path / "r.json")])  # fmt: skip
        assert rc == 0
    finally:
        proc.terminate()
        proc.wait(10)
    m = json.loads((tmp_path / "r.json").read_text())["metrics"]
    lines = (tmp_path / "r.jsonl").read_text().splitlines()
    assert m["replies"] == m["frames_sent"] == len(lines) > 50 and m["dropped"] == 0 and m["errors"] == 0
    assert main(["interact", "run", "--model", str(tmp_path / "m.npz"), "--observed", str(tmp_path / "o.bvh"),
                 "--partner", str(tmp_path / "p.bvh"), "--robot", "nao", "--out", str(tmp_path / "run.npz"),
                 "--rosbag", str(tmp_path / "run.bag")]) == 0  # fmt: skip
    run, bag, streamed = (JointTrajectory.load(tmp_path / f) for f in ("run.npz", "run.bag", "stream.bag"))
    np.testing.assert_allclose(bag.positions, run.positions, atol=0)
    np.testing.assert_allclose(streamed.positions, run.positions, atol=1e-12)
    assert [json.loads(x)["interaction"] for x in lines] == run.meta["labels"]


def test_cli_errors_are_one_line(tmp_path, model, capsys):

    from lfdkit.cli import main

    model.save(tmp_path / "m.npz")
    port = _free_port()  # nothing listens on it
    assert main(["interact", "serve", "--model", str(tmp_path / "none.npz"), "--robot", "nao"]) == 2
    assert main(["interact", "serve", "--model", str(tmp_path / "m.npz"), "--robot", "nao", "--port", "70000"]) == 2
    assert main(["interact", "serve", "--model", str(tmp_path / "m.npz"), "--robot", "nao", "--cpus", "one"]) == 2
    assert main(["interact", "serve", "--model", str(tmp_path / "m.npz"), "--robot", "nao", "--cpus", "4096"]) == 2
    capsys.readouterr()
    synth_bvh = tmp_path / "o.bvh"
    from lfdkit.motion.io import write_bvh

    write_bvh(synth("handshake", 1)[0], synth_bvh)
    assert main(["interact", "stream", str(synth_bvh), "--url", f"ws://127.0.0.1:{port}"]) == 2
    assert "cannot reach" in capsys.readouterr().err
    assert main(["interact", "stream", str(synth_bvh), "--url", "http:/nope"]) == 2
    assert main(["interact", "stream", str(synth_bvh), "--url", f"ws://127.0.0.1:{port}", "--rate", "-1"]) == 2


def test_a_failing_responder_closes_only_its_own_session(model, robot, monkeypatch):
    """A failure inside one session's step closes that session (1011) and is counted; the server goes on."""
    from websockets.asyncio.client import connect
    from websockets.exceptions import ConnectionClosed

    from lfdkit.live.server import ResponderServer, ServerConfig
    from lfdkit.live.session import Session

    P = _pose(model)[0].tolist()
    answer = Session.answer

    def flaky(self, pose):
        if pose.t == 13.0:
            raise RuntimeError("boom")
        return answer(self, pose)

    monkeypatch.setattr(Session, "answer", flaky)

    async def go(url):
        async with connect(url) as bad, connect(url) as good:
            await bad.recv(), await good.recv()
            await bad.send(json.dumps({"t": 13.0, "markers": P}))
            with pytest.raises(ConnectionClosed) as c:
                await asyncio.wait_for(bad.recv(), 10)
            assert c.value.rcvd.code == 1011
            await good.send(json.dumps({"t": 1.0, "markers": P}))
            assert json.loads(await good.recv())["type"] == "reply"

    with ResponderServer(model, robot, ServerConfig(port=0)) as srv:
        asyncio.run(go(srv.url))
    assert srv.stats.failed_sessions == 1


def test_any_message_is_a_pose_a_control_or_a_protocol_error():
    """Fuzz: no text or bytes a client sends makes the parser raise anything but a ProtocolError."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from lfdkit.live.protocol import MAGIC, Pose, Reset, Start

    names = [f"m{i}" for i in range(8)]
    num = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-(10**6), 10**6), st.text(max_size=3),
                    st.none(), st.booleans())  # fmt: skip
    value = st.recursive(num, lambda c: st.lists(c, max_size=9) | st.dictionaries(st.text(max_size=6), c, max_size=4),
                         max_leaves=30)  # fmt: skip
    message = st.one_of(
        st.binary(max_size=300),
        st.binary(max_size=250).map(lambda b: MAGIC + b),
        st.text(max_size=200),
        st.builds(lambda v: json.dumps(v), value),
        st.builds(lambda t, m: json.dumps({"type": "pose", "t": t, "markers": m}), num, value),
        st.builds(lambda o, r: json.dumps({"type": "start", "origin": o, "R": r}), value, value),
    )

    @settings(max_examples=400, deadline=None, derandomize=True)
    @given(message)
    def check(msg):
        try:
            out = parse_message(msg, names)
        except ProtocolError as e:
            assert e.code in {"bad_json", "bad_message", "bad_pose", "non_finite"}
            return
        assert isinstance(out, (Pose, Start, Reset))
        if isinstance(out, Pose):
            assert out.markers.shape == (8, 3) and np.isfinite(out.markers).all() and np.isfinite(out.t)

    check()
