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
    assert lim["left_hip_roll_joint"] == 20.0 and lim["left_wrist_pitch_joint"] == 22.0 and lim["waist_roll_joint"] == 37.0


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
    arm = retarget(load_motion(CMU / "bvh/141_16.bvh"), g1, mode="arm", side="right").metrics
    assert arm["joint_limit_violations"] == 0 and arm["key_position_error_m"] < 0.05
    rc = main(["retarget", str(CMU / "asfamc/35/35_01.amc"), "--robot", "g1", "--model-dir", str(G1), "--out",
               str(tmp_path / "walk_g1.npz"), "-q"])  # fmt: skip  (the README's command)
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
