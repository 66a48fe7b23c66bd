"""ASF/AMC loading and forward kinematics, on hand-computed poses and on the real CMU subject-35 walks."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import LfdError, ParseError
from lfdkit.motion.io import load_motion
from lfdkit.motion.io.asf_amc import INCH, find_asf, load_amc, parse_asf

TINY_ASF = """:version 1.10
:name tiny
:units
  mass 1.0
  length 1.0
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name upper
     direction 1 0 0
     length 10
     axis {axis} XYZ
    dof rx ry rz
    limits (-180 180)
           (-180 180)
           (-180 180)
  end
  begin
     id 2
     name lower
     direction 0 1 0
     length 5
     axis 0 0 0 XYZ
    dof rx
  end
:hierarchy
  begin
    root upper
    upper lower
  end
"""


def _tiny(tmp_path, frames: list[str], axis: str = "0 0 0"):
    asf = tmp_path / "tiny.asf"
    asf.write_text(TINY_ASF.format(axis=axis))
    amc = tmp_path / "tiny_01.amc"
    body = [":FULLY-SPECIFIED", ":DEGREES"]
    for i, f in enumerate(frames, start=1):
        body += [str(i)] + f.strip().splitlines()
    amc.write_text("\n".join(body) + "\n")
    return load_amc(amc, asf)


def _zup(v):
    """ASF y-up vector -> lfdkit z-up."""
    x, y, z = v
    return np.array([x, -z, y])


def test_rest_pose_is_asf_offsets(tmp_path):
    m = _tiny(tmp_path, ["root 0 0 0 0 0 0\nupper 0 0 0\nlower 0"])
    u = INCH  # length unit 1.0 -> one inch
    np.testing.assert_allclose(m.positions[0, 0], 0, atol=1e-12)
    np.testing.assert_allclose(m.positions[0, 1], _zup([10 * u, 0, 0]), atol=1e-12)
    np.testing.assert_allclose(m.positions[0, 2], _zup([10 * u, 5 * u, 0]), atol=1e-12)


@pytest.mark.parametrize(
    "dof, expected_lower_dir",
    [
        # rotate the upper bone by 90 deg about each axis (dof order rx ry rz)
        ("90 0 0", [0, 0, 1]),  # Rx(90): y -> z
        ("0 90 0", [0, 1, 0]),  # Ry(90) leaves y
        ("0 0 90", [-1, 0, 0]),  # Rz(90): y -> -x
    ],
)
def test_single_dof_rotations(tmp_path, dof, expected_lower_dir):
    m = _tiny(tmp_path, [f"root 0 0 0 0 0 0\nupper {dof}\nlower 0"])
    p = m.positions[0]
    lower = (p[2] - p[1]) / np.linalg.norm(p[2] - p[1])
    np.testing.assert_allclose(lower, _zup(expected_lower_dir), atol=1e-9)


def test_axis_convention_changes_rotation_axis(tmp_path):
    # with the bone frame rotated by axis (0 0 90), a local rx is a rotation about world y
    m = _tiny(tmp_path, ["root 0 0 0 0 0 0\nupper 90 0 0\nlower 0"], axis="0 0 90")
    p = m.positions[0]
    upper = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
    # C = Rz(90); M = Rx(90); L = C M C^-1 = rotation of 90 deg about C x = world y: x -> -z
    np.testing.assert_allclose(upper, _zup([0, 0, -1]), atol=1e-9)


def test_dof_order_is_application_order(tmp_path):
    # rx then rz (matrix Rz Rx) differs from rz then rx
    m = _tiny(tmp_path, ["root 0 0 0 0 0 0\nupper 90 0 90\nlower 0"])
    p = m.positions[0]
    lower = (p[2] - p[1]) / np.linalg.norm(p[2] - p[1])
    # y --Rx(90)--> z --Rz(90)--> z
    np.testing.assert_allclose(lower, _zup([0, 0, 1]), atol=1e-9)


def test_root_translation_in_metres(tmp_path):
    m = _tiny(tmp_path, ["root 1 2 3 0 0 0\nupper 0 0 0\nlower 0"])
    np.testing.assert_allclose(m.positions[0, 0], _zup([INCH, 2 * INCH, 3 * INCH]))
    np.testing.assert_allclose(m.channels[0, :3], [INCH, 2 * INCH, 3 * INCH])


def test_units_from_asf_and_limits(cmu_dir):
    asf = parse_asf(cmu_dir / "asfamc/35/35.asf")
    assert asf.length_unit_m == pytest.approx(0.0254 / 0.45)
    assert asf.bones["lfemur"].dof == ["rx", "ry", "rz"]
    np.testing.assert_allclose(np.rad2deg(asf.bones["ltibia"].limits), [[-10, 170]])
    assert asf.parents["ltibia"] == "lfemur" and asf.parents["lhipjoint"] == "root"


def test_find_asf_by_subject_prefix(cmu_dir):
    assert find_asf(cmu_dir / "asfamc/35/35_05.amc").name == "35.asf"


@pytest.mark.parametrize("trial, frames", [("35_01", 358), ("35_02", 406), ("35_05", 427)])
def test_cmu_frame_counts(cmu_dir, trial, frames):
    m = load_motion(cmu_dir / f"asfamc/35/{trial}.amc")
    assert m.n_frames == frames
    assert m.fps == 120.0
    assert m.positions.shape == (frames, 31, 3)


def test_cmu_subject35_height(cmu_dir):
    m = load_motion(cmu_dir / "asfamc/35/35_01.amc")
    assert 1.5 <= m.height() <= 2.0


@pytest.mark.parametrize("trial", ["35_01", "35_02", "35_05"])
def test_cmu_walks_speed_and_foot_contacts(cmu_dir, trial):
    m = load_motion(cmu_dir / f"asfamc/35/{trial}.amc")
    pel = m.landmark("pelvis")
    speed = np.linalg.norm(pel[-1, :2] - pel[0, :2]) / m.duration
    assert 0.8 <= speed <= 2.0
    toes = [m.landmark("l_toe")[:, 2], m.landmark("r_toe")[:, 2]]
    floor = min(float(np.percentile(z, 2)) for z in toes)
    stride = int(1.2 * m.fps)  # a stride of a 1.2 m/s walk takes ~1.1 s
    for z in toes:
        for s in range(0, m.n_frames - stride):
            assert z[s : s + stride].min() - floor < 0.03


def test_cmu_bone_lengths_constant(cmu_dir):
    m = load_motion(cmu_dir / "asfamc/35/35_02.amc")
    lengths = m.skeleton.bone_lengths(m.positions)
    assert np.ptp(lengths, axis=0).max() < 1e-9
    asf = parse_asf(cmu_dir / "asfamc/35/35.asf")
    j = m.joints.index("ltibia")
    assert lengths[0, j - 1] == pytest.approx(asf.bones["ltibia"].length * asf.length_unit_m)


def test_amc_without_asf(tmp_path):
    amc = tmp_path / "99_01.amc"
    amc.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\n")
    with pytest.raises(LfdError, match="no ASF skeleton found"):
        load_motion(amc)


def test_amc_bone_not_in_asf(tmp_path):
    with pytest.raises(ParseError, match="'elbow' is not in the ASF"):
        _tiny(tmp_path, ["root 0 0 0 0 0 0\nupper 0 0 0\nelbow 0"])


def test_fast_and_checked_amc_parsers_agree(cmu_dir):
    from lfdkit.motion.io._text import read_text
    from lfdkit.motion.io.asf_amc import _amc_checked, _amc_fast

    asf = parse_asf(cmu_dir / "asfamc/35/35.asf")
    col = {n: i for i, n in enumerate(asf.channel_names())}
    text = read_text(cmu_dir / "asfamc/35/35_02.amc")
    deg_f, fast = _amc_fast(text, asf, col)
    deg_c, checked = _amc_checked("x", text, asf, col)
    assert fast is not None and deg_f == deg_c
    np.testing.assert_array_equal(fast, checked)
