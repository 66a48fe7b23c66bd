"""BVH loading: channel orders, End Sites, units, export round trip, and the real CMU BVH clips."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import ParseError
from lfdkit.motion.io import load_motion
from lfdkit.motion.io.bvh import CMU_UNIT, load_bvh, write_bvh

BVH = """HIERARCHY
ROOT Hips
{{
	OFFSET 0 0 0
	CHANNELS 6 Xposition Yposition Zposition {order}
	JOINT Arm
	{{
		OFFSET 1 0 0
		CHANNELS 3 {order}
		End Site
		{{
			OFFSET 0 2 0
		}}
	}}
}}
MOTION
Frames: {n}
Frame Time: 0.033333
{rows}
"""


def _bvh(tmp_path, rows, order="Zrotation Yrotation Xrotation", name="t.bvh"):
    f = tmp_path / name
    f.write_text(BVH.format(order=order, n=len(rows), rows="\n".join(rows)))
    return load_bvh(f, scale=1.0)


def _zup(v):
    x, y, z = v
    return np.array([x, -z, y])


def test_rest_pose_and_end_site(tmp_path):
    m = _bvh(tmp_path, ["0 0 0 0 0 0 0 0 0"])
    assert m.joints == ["Hips", "Arm", "Arm_End"]
    np.testing.assert_allclose(m.positions[0], [_zup([0, 0, 0]), _zup([1, 0, 0]), _zup([1, 2, 0])], atol=1e-12)
    assert m.fps == pytest.approx(30.0, rel=1e-4)


def test_channel_order_matters(tmp_path):
    # Arm rotated by Z=90 and X=90. ZYX order: R = Rz Ry Rx -> end dir = Rz(Rx y) = Rz z = z
    zyx = _bvh(tmp_path, ["0 0 0 0 0 0 90 0 90"], "Zrotation Yrotation Xrotation", "a.bvh")
    d = zyx.positions[0, 2] - zyx.positions[0, 1]
    np.testing.assert_allclose(d / 2, _zup([0, 0, 1]), atol=1e-9)
    # XYZ order with the same numbers (X=90 first listed, Z=90 last): R = Rx Ry Rz -> Rx(Rz y) = Rx(-x) = -x
    xyz = _bvh(tmp_path, ["0 0 0 0 0 0 90 0 90"], "Xrotation Yrotation Zrotation", "b.bvh")
    d = xyz.positions[0, 2] - xyz.positions[0, 1]
    np.testing.assert_allclose(d / 2, _zup([-1, 0, 0]), atol=1e-9)


def test_parent_rotation_moves_child(tmp_path):
    m = _bvh(tmp_path, ["5 0 0 90 0 0 0 0 0"])  # root Z=90
    np.testing.assert_allclose(m.positions[0, 0], _zup([5, 0, 0]))
    np.testing.assert_allclose(m.positions[0, 1], _zup([5, 1, 0]), atol=1e-9)  # Rz(90) x = y


def test_wrong_channel_count(tmp_path):
    with pytest.raises(ParseError, match=r"t.bvh:\d+: MOTION frame: expected 9 numbers, found 8"):
        _bvh(tmp_path, ["0 0 0 0 0 0 0 0"])


def test_units_auto_and_explicit(cmu_dir):
    m = load_bvh(cmu_dir / "bvh/141_16.bvh")
    assert m.source["unit"] == "cmu" and m.source["scale"] == pytest.approx(CMU_UNIT)
    m2 = load_bvh(cmu_dir / "bvh/141_16.bvh", scale=0.01)
    np.testing.assert_allclose(m2.positions, m.positions * (0.01 / CMU_UNIT), atol=1e-9)


@pytest.mark.parametrize("name, frames", [("16_11", 534), ("141_16", 299)])
def test_cmu_bvh(cmu_dir, name, frames):
    m = load_motion(cmu_dir / f"bvh/{name}.bvh")
    assert m.n_frames == frames and m.fps == 120.0
    assert len(m.channel_names) == 96
    lengths = m.skeleton.bone_lengths(m.positions)
    assert np.ptp(lengths, axis=0).max() < 1e-9
    assert 1.4 <= m.height() <= 2.0


def test_write_read_round_trip(cmu_dir, tmp_path):
    m = load_motion(cmu_dir / "bvh/141_16.bvh")
    write_bvh(m, tmp_path / "w.bvh", scale=m.source["scale"])
    m2 = load_bvh(tmp_path / "w.bvh", scale=m.source["scale"])
    np.testing.assert_allclose(m2.positions, m.positions, atol=1e-5)


def test_asf_motion_exports_to_bvh_exactly(cmu_dir, tmp_path):
    a = load_motion(cmu_dir / "asfamc/35/35_01.amc")
    write_bvh(a, tmp_path / "a.bvh", scale=0.01)
    b = load_bvh(tmp_path / "a.bvh", scale=0.01)
    # every ASF joint (bone end) is a BVH joint or End Site
    d = np.linalg.norm(a.positions[:, :, None] - b.positions[:, None], axis=-1).min(axis=2)
    assert d.max() < 1e-4
