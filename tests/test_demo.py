"""`lfdkit demo`: the main job on embedded data writes every part's files, a summary report and an
index page that a real browser shows whole (images, videos, metrics equal to their JSON, no errors)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from lfdkit.cli import main

pytestmark = pytest.mark.xdist_group("demo")  # one demo run per worker: both tests on the same one


@pytest.fixture(scope="module")
def demo_out(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    return out


def test_demo_runs_end_to_end(demo_out):
    out = demo_out
    rep = json.loads((out / "demo.json").read_text())
    assert rep["system"] == "demo" and "motions" in rep["parts"]
    info = json.loads((out / "motions/info.json").read_text())
    assert {"walk", "wave", "handshake", "handshake_partner", "one_leg_balance"} <= set(info)
    assert all(1.5 < v["height_m"] < 2.0 for v in info.values())
    assert (out / "motions/walk.png").read_bytes()[:4] == b"\x89PNG"
    walk = json.loads((out / "robots/walk_nao.json").read_text())["metrics"]
    assert walk["joint_limit_violations"] == 0 and walk["foot_penetration_m"] < 0.01
    assert (out / "robots/push_forward_jaco.npz").exists()
    g = json.loads((out / "gpcca/report.json").read_text())["metrics"]
    assert g["joint_limit_violations"] == 0 and g["joint_rmse_deg"] < 6
    assert (out / "gpcca/latent.png").exists()
    h = json.loads((out / "hyperspace/report.json").read_text())["metrics"]
    assert h["error_traj_m"] < 0.15 and all(t["success"] for t in h["hrc"].values())
    assert (out / "hyperspace/latent.png").exists() and (out / "hyperspace/model.npz").exists()
    i = json.loads((out / "interaction/report.json").read_text())["metrics"]
    assert i["hand_error_m"] < 0.2 and i["joint_limit_violations"] == 0
    # at the hand-over itself the answer is closer than on average: the rest of the mean is where the
    # (unobserved) partner stands, which the responder cannot know; over the hold the answer meets the
    # person's raised hand about as near as the real partner does
    assert i["contact_hand_error_m"] < 0.12 and i["partner_placement_error_m"] > 0.1
    assert i["selection_accuracy"] > 0.5 and i["hold_hand_error_m"] < 0.12
    assert i["hold_answer_gap_m"] < i["hold_partner_gap_m"] + 0.03
    assert (out / "interaction/meshes.png").exists() and (out / "interaction/hand_heights.png").exists()
    b = json.loads((out / "balance/report.json").read_text())["metrics"]
    assert b["naive_fell"] and not b["fell"] and b["tracking_rmse_deg"] < 8
    v = json.loads((out / "monocular/report.json").read_text())["metrics"]
    assert v["frames"] == 90 and v["joint_limit_violations"] == 0 and v["mpjpe_m"] < 0.06  # calibrated body and the procedural prior (issue 27: <= 0.06; average proportions: 0.14)
    from lfdkit.vision.calibrate import CALIB_FRAMES

    assert len(v["calibration_frames"]) >= CALIB_FRAMES  # the paper's protocol: a few frames of the performer


def _lookup(metrics: dict, key: str):
    v = metrics
    for part in key.split("."):
        v = v[part]
    return v


def test_demo_index_in_a_real_browser(demo_out, tmp_path):
    """The first screen answers "did it work?": a row per part with its key figure and thumbnail; every image
    decodes, every video plays with the duration of its file, every metric shown equals its report's JSON."""
    from lfdkit.html_report import format_value
    from tests.browser import find_browser, view

    browser = find_browser()
    if browser is None:
        pytest.skip("no chromium here (.ci/run installs Debian's chromium package when missing)")
    index = demo_out / "index.html"
    page = view(index, tmp_path / "index.png", browser, size=(1280, 1000))
    assert page.errors == []
    assert page.screenshot.read_bytes()[:4] == b"\x89PNG"
    assert len(page.images) >= 7 + 7  # a thumbnail per part, then the runs' figures
    assert all(i["naturalWidth"] > 0 for i in page.images), [i for i in page.images if not i["naturalWidth"]]
    import imageio.v2 as imageio

    assert len(page.videos) >= 3
    for v in page.videos:
        assert v["error"] is None and v["readyState"] >= 2, v
        meta = imageio.get_reader(demo_out / v["src"]).get_meta_data()
        assert v["duration"] == pytest.approx(meta["duration"], abs=0.1), v
    overview = [m for m in page.metrics if m["overview"]]
    assert len(page.metrics) > 100
    for m in page.metrics:
        value = _lookup(json.loads((demo_out / m["report"]).read_text())["metrics"], m["key"])
        shown = json.loads(m["value"])
        if isinstance(value, float) and not isinstance(shown, bool):
            assert shown == value or (math.isnan(value) and shown is None), m
        else:
            assert shown == value, m
        assert m["text"] == format_value(value), m
    assert len(overview) >= 7
    html = index.read_text()
    for part in ("motions", "robots", "gpcca", "hyperspace", "interaction", "balance", "monocular"):
        assert f'href="#part-{part}"' in html and f'id="part-{part}"' in html
