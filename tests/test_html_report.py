"""``lfdkit report`` and ``--html``: the page shows each run's headline metrics against the goals, its
figures (copied beside the page when they live elsewhere), every metric with the JSON value it came from,
and refuses what is not a report. The demo's page is checked in a real browser in test_demo.py."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from PIL import Image

from lfdkit.cli import main
from lfdkit.errors import InvalidArgument, ParseError
from lfdkit.html_report import format_value, load_runs, write_html
from lfdkit.report import write_report


def _cells(page: str) -> dict[str, str]:
    return dict(re.findall(r'data-key="([^"]+)" data-value="([^"]*)"', page))


@pytest.fixture
def runs_dir(tmp_path):
    d = tmp_path / "runs" / "a"
    d.mkdir(parents=True)
    Image.fromarray(np.full((20, 30, 3), 200, np.uint8)).save(d / "plot.png")
    write_report(d / "gpcca.json", "gpcca", {"robot": "nao"},
                 {"joint_rmse_deg": 5.25, "latency_ms_p99": 0.125, "parts": {"arm": 1.5, "ok": True}},
                 [d / "plot.png", d / "missing.mp4"])  # fmt: skip
    write_report(d / "mono.json", "monocular", {"robot": "hoap2"}, {"fps": 75.0, "mpjpe_m": 0.04})
    (d / "not_a_report.json").write_text('{"hello": 1}')
    return tmp_path / "runs"


def test_page_shows_headlines_against_goals_and_every_metric(runs_dir, tmp_path):
    runs = load_runs([runs_dir])
    assert [r.system for r in runs] == ["gpcca", "monocular"]  # the JSON that is not a report is skipped
    assert [p.name for p in runs[0].outputs] == ["plot.png"]  # a named output that does not exist is left out
    page_path = write_html(runs, tmp_path / "out" / "page.html")
    page = page_path.read_text()
    # gpcca at 5.25 deg misses the 4 deg goal; the monocular run meets both of its goals
    rows = re.findall(r"<tr><th>([^<]+)</th><td[^>]*>[^<]*</td><td>[^<]*</td><td>[^<]*</td><td[^>]*>([^<]+)</td>", page)
    assert ("joint RMSE (deg)", "not met") in rows
    assert ("frames/s end to end", "met") in rows and ("MPJPE (m)", "met") in rows
    cells = _cells(page)
    assert json.loads(cells["parts.arm"].replace("&quot;", '"')) == 1.5
    assert cells["parts.ok"] == "true"
    assert format_value(0.125) in page and format_value(True) == "yes"
    # the figure lives outside the page's folder: copied into page_files/ and referenced there
    src = re.search(r'<img src="([^"]+)"', page).group(1)
    assert src.startswith("page_files/") and (page_path.parent / src).read_bytes()[:4] == b"\x89PNG"
    assert "http://" not in page and "https://" not in page  # nothing from the network


def test_what_is_not_a_report_is_refused(runs_dir, tmp_path):
    with pytest.raises(ParseError, match="not a run report"):
        load_runs([runs_dir / "a" / "not_a_report.json"])
    bad = tmp_path / "bad.json"
    bad.write_text("{broken")
    with pytest.raises(ParseError, match="not a JSON report"):
        load_runs([bad])
    with pytest.raises(InvalidArgument, match="no such file"):
        load_runs([tmp_path / "nowhere"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(InvalidArgument, match="no run reports"):
        load_runs([tmp_path / "empty"])
    with pytest.raises(InvalidArgument, match=r"\.html"):
        write_html(load_runs([runs_dir]), tmp_path / "page.pdf")


def test_report_command(runs_dir, tmp_path, capsys):
    out = tmp_path / "r.html"
    assert main(["report", str(runs_dir), "--out", str(out), "--title", "my runs", "--quiet"]) == 0
    assert "<title>my runs</title>" in out.read_text()
    assert main(["report", str(tmp_path / "nowhere"), "--out", str(out)]) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_system_command_writes_its_page(tmp_path):
    """``--html`` on a command: its page holds the report's metrics exactly and names what it wrote."""
    from lfdkit.motion.io import save_motion
    from lfdkit.motion.synth import synth

    save_motion(synth("walk", 0, duration=1.0), tmp_path / "walk.npz")
    rep, page = tmp_path / "r.json", tmp_path / "run.html"
    argv = ["retarget", str(tmp_path / "walk.npz"), "--robot", "nao", "--out", str(tmp_path / "t.npz"),
            "--report", str(rep), "--html", str(page), "--quiet", "--rerun", str(tmp_path / "w.rrd")]  # fmt: skip
    assert main(argv) == 0
    data = json.loads(rep.read_text())
    assert data["outputs"] == ["t.npz", "w.rrd"]  # relative to the report: the folder can move
    from lfdkit.robots import JointTrajectory
    from tests.rrd import check_replay

    n = JointTrajectory.load(tmp_path / "t.npz").n_frames
    check_replay(tmp_path / "w.rrd", n, robot_bodies=10, expect=("/human/joints", "/human/bones", "/targets"))
    cells = _cells(page.read_text())
    for key in ("key_position_error_m", "joint_limit_violations", "frames"):
        assert json.loads(cells[key]) == data["metrics"][key]
    # without --report the page is still written, from the report in memory
    page2 = tmp_path / "run2.html"
    assert main(argv[:6] + ["--html", str(page2), "--quiet"]) == 0
    assert main(["retarget", str(tmp_path), "--robot", "nao", "--out-dir", str(tmp_path / "b"), "--rerun", "x.rrd"]) == 2
    assert _cells(page2.read_text())["frames"] == cells["frames"]
