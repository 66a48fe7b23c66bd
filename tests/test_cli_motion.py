"""The motion CLI end to end."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from lfdkit.cli import main
from lfdkit.motion.io import load_motion


def test_version_and_help():
    r = subprocess.run([sys.executable, "-m", "lfdkit", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("lfdkit ")
    r = subprocess.run([sys.executable, "-m", "lfdkit", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "motion" in r.stdout and "demo" in r.stdout


def test_info_json(cmu_dir, capsys):
    assert main(["motion", "info", str(cmu_dir / "asfamc/35/35_01.amc"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["format"] == "amc" and info["frames"] == 358 and info["fps"] == 120.0
    assert info["units"] == "m" and 1.5 < info["height_m"] < 2.0
    assert info["duration_s"] == round(357 / 120, 6) and "lfemur" in info["joints"]


def test_info_with_explicit_asf(synth_files, tmp_path, capsys):
    amc = tmp_path / "elsewhere.amc"
    amc.write_bytes(synth_files["amc"].read_bytes())
    assert main(["motion", "info", str(amc), "--asf", str(synth_files["asf"]), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frames"] == 40


def test_convert_npz_csv_bvh(cmu_dir, tmp_path):
    src = str(cmu_dir / "asfamc/35/35_01.amc")
    assert main(["motion", "convert", src, str(tmp_path / "a.npz"), "--fps", "30"]) == 0
    z = np.load(tmp_path / "a.npz", allow_pickle=False)
    assert z["positions"].shape == (90, 31, 3) and float(z["fps"]) == 30.0
    assert main(["motion", "convert", src, str(tmp_path / "a.csv")]) == 0
    assert main(["motion", "convert", src, str(tmp_path / "a.bvh")]) == 0
    b = load_motion(tmp_path / "a.bvh", scale=0.01)
    a = load_motion(src)
    assert abs(b.height() - a.height()) < 0.15


def test_plot(synth_files, tmp_path):
    assert main(["motion", "plot", str(synth_files["bvh"]), "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_synth_single_and_pair(tmp_path, capsys):
    assert main(["motion", "synth", "walk", "--seed", "2", "--duration", "1", "--out", str(tmp_path / "w.npz")]) == 0
    assert load_motion(tmp_path / "w.npz").n_frames == 121
    assert (
        main(
            ["motion", "synth", "handshake", "--out", str(tmp_path / "a.npz"), "--partner-out", str(tmp_path / "b.npz")]
        )
        == 0
    )
    a, b = load_motion(tmp_path / "a.npz"), load_motion(tmp_path / "b.npz")
    assert a.n_frames == b.n_frames
    assert main(["motion", "synth", "handshake", "--out", str(tmp_path / "c.npz")]) == 2
    assert "--partner-out" in capsys.readouterr().err
