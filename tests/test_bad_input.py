"""Every bad input a user can give raises an LfdError naming the file (and line); the CLI exits 2 on one line."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.cli import main
from lfdkit.errors import LfdError, ParseError
from lfdkit.motion import Motion
from lfdkit.motion.io import load_motion


def _copy(src, dst, transform=lambda s: s):
    dst.write_text(transform(src.read_text()))
    return dst


def test_truncated_amc(synth_files, tmp_path):
    _copy(synth_files["asf"], tmp_path / "77.asf")
    lines = synth_files["amc"].read_text().splitlines()
    f = tmp_path / "77_01.amc"
    f.write_text("\n".join(lines[: len(lines) - 5]) + "\n")
    with pytest.raises(ParseError, match=r"77_01.amc:\d+: frame '40' has \d+ bone lines, expected 29"):
        load_motion(f)


def test_amc_without_its_asf(synth_files, tmp_path):
    f = _copy(synth_files["amc"], tmp_path / "77_01.amc")
    with pytest.raises(LfdError, match="77_01.amc: no ASF skeleton found .* --asf"):
        load_motion(f)


def test_asf_bone_missing_from_hierarchy(synth_files, tmp_path):
    asf = _copy(synth_files["asf"], tmp_path / "77.asf", lambda s: s.replace("    rhand rfingers\n", ""))
    with pytest.raises(ParseError, match=r"77.asf: bone\(s\) missing from the :hierarchy: rfingers"):
        load_motion(synth_files["amc"], asf=asf)


def test_hierarchy_names_unknown_bone(synth_files, tmp_path):
    asf = _copy(synth_files["asf"], tmp_path / "77.asf", lambda s: s.replace("rhand rfingers", "rhand rfingers tail"))
    with pytest.raises(ParseError, match=r"77.asf:\d+: hierarchy names bone 'tail'"):
        load_motion(synth_files["amc"], asf=asf)


def test_bvh_wrong_channel_count(synth_files, tmp_path):
    lines = synth_files["bvh"].read_text().splitlines()
    k = lines.index("MOTION") + 5
    lines[k] = lines[k].rsplit(" ", 1)[0]
    f = tmp_path / "x.bvh"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ParseError, match=rf"x.bvh:{k + 1}: MOTION frame: expected \d+ numbers"):
        load_motion(f)


def test_bvh_channels_count_mismatch(synth_files, tmp_path):
    f = _copy(
        synth_files["bvh"],
        tmp_path / "y.bvh",
        lambda s: s.replace("CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 4 Zrotation Yrotation Xrotation", 1),
    )
    with pytest.raises(ParseError, match=r"y.bvh:\d+: CHANNELS of .* says 4 but lists 3"):
        load_motion(f)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_nan_inf_in_amc(synth_files, tmp_path, bad):
    _copy(synth_files["asf"], tmp_path / "77.asf")
    lines = synth_files["amc"].read_text().splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("lfemur"))
    lines[k] = "lfemur " + bad + " 0 0"
    f = tmp_path / "77_01.amc"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ParseError, match=rf"77_01.amc:{k + 1}: bone 'lfemur': non-finite value"):
        load_motion(f)


def test_nan_in_bvh(synth_files, tmp_path):
    lines = synth_files["bvh"].read_text().splitlines()
    k = lines.index("MOTION") + 4
    toks = lines[k].split()
    toks[7] = "nan"
    lines[k] = " ".join(toks)
    f = tmp_path / "n.bvh"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ParseError, match=rf"n.bvh:{k + 1}: MOTION frame: non-finite"):
        load_motion(f)


def test_nan_in_motion_array():
    with pytest.raises(LfdError, match="non-finite position at frame 1"):
        Motion(np.array([[[0, 0, 0]], [[np.nan, 0, 0]]]), ["a"], 30.0)


@pytest.mark.parametrize("ext", [".amc", ".asf", ".bvh", ".npz", ".txt", ".c3d"])
def test_empty_file(tmp_path, ext):
    f = tmp_path / f"empty{ext}"
    f.write_text("")
    if ext == ".amc":
        (tmp_path / "empty.asf").write_text("")
    with pytest.raises(LfdError, match="empty"):
        load_motion(f)


def test_unknown_extension(tmp_path):
    f = tmp_path / "m.fbx"
    f.write_text("x")
    with pytest.raises(LfdError, match=r"unknown motion format '.fbx'; readable: .amc, .asf, .bvh"):
        load_motion(f)


def test_missing_file():
    with pytest.raises(LfdError, match="no such file"):
        load_motion("does/not/exist.bvh")


def test_npz_not_a_motion(tmp_path):
    f = tmp_path / "x.npz"
    np.savez(f, a=np.zeros(3))
    with pytest.raises(LfdError, match="missing array 'positions'"):
        load_motion(f)
    g = tmp_path / "y.npz"
    g.write_bytes(b"PK\x03\x04 garbage")
    with pytest.raises(LfdError, match="y.npz"):
        load_motion(g)


def test_cli_prints_one_line_and_exits_2(tmp_path, capsys):
    f = tmp_path / "m.fbx"
    f.write_text("x")
    rc = main(["motion", "info", str(f)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("lfdkit: error: ") and err.count("\n") == 1 and "Traceback" not in err


def test_cli_truncated_amc_exits_2(synth_files, tmp_path, capsys):
    _copy(synth_files["asf"], tmp_path / "77.asf")
    lines = synth_files["amc"].read_text().splitlines()
    (tmp_path / "77_01.amc").write_text("\n".join(lines[:-3]))
    assert main(["motion", "info", str(tmp_path / "77_01.amc")]) == 2
    assert "77_01.amc:" in capsys.readouterr().err
