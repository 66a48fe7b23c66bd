"""The Unitree G1 (robots.g1): found where the user put it, fetched once, retargeted with its own limits.

Uses the shared copy (../shared/robots/unitree_g1, BSD-3) in place; the downloader is tested against a local
HTTP server that serves that folder (tests never use the internet)."""

from __future__ import annotations

import http.server
import threading

import numpy as np
import pytest

from lfdkit.cli import main
from lfdkit.errors import DownloadError, InvalidArgument
from lfdkit.robots import list_robots, load_robot
from lfdkit.robots.g1 import G1_ENV, fetch_g1, find_g1
from tests.conftest import CMU, SHARED

G1 = SHARED / "robots" / "unitree_g1"
pytestmark = pytest.mark.skipif(not (G1 / "g1_mocap_29dof.xml").exists(), reason="the shared G1 model is absent")


@pytest.fixture()
def nowhere(monkeypatch, tmp_path):
    """No G1 in the environment or the cache."""
    monkeypatch.delenv(G1_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def g1():
    return load_robot("g1", model_dir=G1)


def test_loads_with_soles_on_the_floor_and_the_urdf_speed_limits(g1):
    assert g1.n_joints == 29 and g1.floating and g1.kind == "humanoid"
    soles = g1.fk(g1.neutral, ["left_sole", "right_sole"])
    assert np.all(np.abs(soles[:, 2]) < 3e-3)  # the contact spheres' bottom, standing on the floor
    lim = dict(zip(g1.joints, g1.velocity_limits, strict=True))
    assert (
        lim["left_hip_roll_joint"] == 20.0 and lim["left_wrist_pitch_joint"] == 22.0 and lim["waist_roll_joint"] == 37.0
    )


def test_where_the_model_is_looked_for(nowhere, monkeypatch, tmp_path):
    with pytest.raises(InvalidArgument, match="lfdkit robots fetch g1"):
        find_g1()
    monkeypatch.setenv(G1_ENV, str(G1))
    assert find_g1() == G1
    assert find_g1(G1) == G1
    monkeypatch.setenv(G1_ENV, str(tmp_path / "empty"))
    with pytest.raises(InvalidArgument, match="empty"):
        load_robot("g1")
    assert main(["retarget", str(CMU / "bvh/141_16.bvh"), "--robot", "g1", "--out", str(tmp_path / "t.npz")]) == 2
    row = next(r for r in list_robots() if r["name"] == "g1")
    assert row["available"] is False and "fetch g1" in row["description"]


@pytest.mark.skipif(not (CMU / "asfamc/35/35_01.amc").exists(), reason="the shared CMU data (../shared) is absent")
def test_a_walk_within_the_g1s_limits(g1, tmp_path):
    from lfdkit.motion.io import load_motion
    from lfdkit.robots.retarget import retarget

    m = retarget(load_motion(CMU / "asfamc/35/35_01.amc"), g1).metrics
    assert m["joint_limit_violations"] == 0 and m["velocity_limit_violations"] == 0
    assert m["penetration_max_m"] < 0.01 and 0.0 <= m["stance_foot_height_median_m"] < 0.01
    assert m["key_position_error_m"] < 0.03
    # the IK's plants and self-collision limit: the hands swing past the hips, the stance feet stay put
    assert m["self_contact_frames"] == 0 and m["foot_sliding_share"] < 0.2
    arm = retarget(load_motion(CMU / "bvh/141_16.bvh"), g1, mode="arm", side="right").metrics
    assert arm["joint_limit_violations"] == 0 and arm["key_position_error_m"] < 0.05
    rc = main(
        [
            "retarget",
            str(CMU / "asfamc/35/35_01.amc"),
            "--robot",
            "g1",
            "--model-dir",
            str(G1),
            "--out",
            str(tmp_path / "walk_g1.npz"),
            "-q",
        ]
    )  # fmt: skip  (the README's command)
    assert rc == 0


@pytest.fixture()
def server():
    """The shared G1 folder over HTTP on loopback."""

    class Handler(http.server.SimpleHTTPRequestHandler):
        def __init__(self, *a, **k):
            super().__init__(*a, directory=str(G1), **k)

        def log_message(self, *a):
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


def test_fetch_downloads_what_the_model_names_and_checks_it(server, tmp_path, nowhere):
    d = fetch_g1(tmp_path / "g1", base_url=server, progress=False)
    assert (d / "g1_mocap_29dof.xml").exists() and len(list((d / "meshes").glob("*.STL"))) == 35
    assert load_robot("g1", model_dir=d).n_joints == 29
    with pytest.raises(DownloadError, match="404"):
        fetch_g1(tmp_path / "bad", base_url=server + "/nothing-here", progress=False)
    assert main(["robots", "fetch", "g1", "--dest", str(tmp_path / "cli"), "--url", server, "-q"]) == 0
    assert main(["robots", "fetch", "g1", "--dest", str(tmp_path / "x"), "--url", server + "/nope", "-q"]) == 2


def test_arm_angles_on_the_g1_are_close_not_exact(g1):
    """The paper's closed-form arm angles (II-E) assume the shoulder's axes meet and the elbow lies on the
    upper arm's roll axis (exact on HOAP-2 and NAO, test_arm_angles); the G1's arm axes are offset, so on
    its arms (shoulder pitch, roll, yaw, elbow; the wrists held) the best of the four sets reproduces the
    upper-arm and forearm directions to a few degrees, not to 1e-9 (a regression past that fails here)."""
    from lfdkit.robots.arm_angles import ArmAngles

    rng = np.random.default_rng(2)
    unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
    for side in ("left", "right"):
        arm, names = ArmAngles(g1, side), g1.mapping["arms"][side]
        links = [names["shoulder"], names["elbow"], names["wrist"]]
        q = rng.uniform(arm.lower, arm.upper, (200, 4))
        Q = np.tile(g1.neutral, (200, 1))
        Q[:, g1.joint_index(arm.joints)] = q
        s, e, w = np.moveaxis(g1.fk(Q, links), 1, 0)
        sets = arm.solve(e - s, w - e)
        worst = []
        for k in range(4):
            Q[:, g1.joint_index(arm.joints)] = sets[:, k]
            s2, e2, w2 = np.moveaxis(g1.fk(Q, links), 1, 0)
            cos = np.minimum((unit(e2 - s2) * unit(e - s)).sum(-1), (unit(w2 - e2) * unit(w - e)).sum(-1))
            worst.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
        err = np.min(worst, axis=0)
        assert np.median(err) < 4.0 and err.max() < 8.0, (side, np.median(err), err.max())


def test_a_suit_video_to_the_g1(g1):
    """Monocular imitation (paper 002, II) to the G1: a procedural wave filmed in the suit, tracked with the
    G1's arm angles; every command within its limits, the trajectory's arms = the path, and the robot waves
    with the person's hand."""
    from lfdkit.systems.monocular import robot_trajectory, track
    from lfdkit.vision.render import TRACKED
    from tests.conftest import suit_wave

    r, frames, suit = suit_wave()
    res = track(frames, suit, robot=g1)
    traj = robot_trajectory(res, g1)
    assert g1.limit_violations(traj.positions) == 0
    idx = [traj.joints.index(n) for n in res["arm_joints"]]
    np.testing.assert_allclose(traj.positions[:, idx], res["arm_commands"])
    J = r.truth()["joints3d"]
    person = J[:, TRACKED.index("r_wrist"), 2] > J[:, TRACKED.index("l_wrist"), 2] + 0.1
    q = np.tile(g1.neutral, (traj.n_frames, 1))
    q[:, g1.joint_index(traj.joints)] = traj.positions
    hands = g1.mapping["arms"]
    W = g1.fk(q, [hands["right"]["wrist"], hands["left"]["wrist"]])
    assert person.mean() > 0.5 and (W[person, 0, 2] > W[person, 1, 2]).mean() > 0.9
