"""Resampling, trimming, mirroring, normalisation and the feature views."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import InvalidArgument
from lfdkit.motion import SEGMENTS, arm_xyz, body_frame, heading_align, joint_angles, markers, mirror, resample, trim
from lfdkit.motion.io import load_motion
from lfdkit.motion.ops import mirror_name, root_relative, segment_channels
from lfdkit.motion.synth import synth


@pytest.fixture(scope="module")
def walk():
    return synth("walk", seed=4, duration=2.0)


def test_resample_preserves_duration_and_bones(walk):
    r = resample(walk, 30.0)
    assert r.fps == 30.0
    assert abs(r.duration - walk.duration) <= 0.5 / 30.0
    assert r.n_frames == round(walk.duration * 30) + 1
    np.testing.assert_allclose(r.positions[0], walk.positions[0], atol=1e-12)
    L0 = walk.skeleton.bone_lengths(walk.positions[:1])
    assert np.abs(r.skeleton.bone_lengths(r.positions) - L0).max() < 1e-9
    # frames that coincide in time coincide in pose (120 Hz -> 30 Hz: every 4th frame)
    np.testing.assert_allclose(r.positions[5], walk.positions[20], atol=1e-9)


def test_resample_markers_linear():
    m = synth("wave", seed=0)
    mk = m.copy(skeleton=None, local_rotations=None, root_translation=None, channels=None, channel_names=[])
    r = resample(mk, 60.0)
    np.testing.assert_allclose(r.positions[3], m.positions[6], atol=1e-12)


def test_trim_bounds(walk):
    t = trim(walk, 10, 50)
    assert t.n_frames == 40
    np.testing.assert_array_equal(t.positions[0], walk.positions[10])
    with pytest.raises(InvalidArgument, match="outside the clip"):
        trim(walk, 10, 10_000)


def test_mirror_twice_is_identity(cmu_dir):
    m = load_motion(cmu_dir / "asfamc/35/35_01.amc")
    mm = mirror(mirror(m))
    np.testing.assert_allclose(mm.positions, m.positions, atol=1e-9)
    np.testing.assert_allclose(mm.local_rotations, m.local_rotations, atol=1e-9)


def test_mirror_swaps_sides(walk):
    m = mirror(walk)
    # the mirrored right wrist is the reflected left wrist: same height, same distance to the pelvis
    np.testing.assert_allclose(m.landmark("r_wrist")[:, 2], walk.landmark("l_wrist")[:, 2], atol=1e-9)
    assert mirror_name("lfemur", walk.joints) == "rfemur"
    assert mirror_name("LeftArm", ["LeftArm", "RightArm"]) == "RightArm"
    assert mirror_name("head", walk.joints) == "head"
    # FK of the mirrored skeleton reproduces the mirrored positions
    from lfdkit.motion import forward_kinematics

    p, _ = forward_kinematics(m.skeleton, m.local_rotations, m.root_translation)
    np.testing.assert_allclose(p, m.positions, atol=1e-9)


def test_heading_align_faces_x(walk):
    a = heading_align(walk, "frame")
    lat = a.landmark("l_hip") - a.landmark("r_hip")
    assert np.all(lat[:, 1] > 0) and np.abs(lat[:, 0]).max() < 1e-9
    bf = body_frame(walk)
    np.testing.assert_allclose(bf[:, 0], 0, atol=1e-12)  # pelvis at the origin
    assert np.all(bf[:, walk.joints.index("lhipjoint"), 1] > 0)


def test_root_relative(walk):
    r = root_relative(walk)
    np.testing.assert_allclose(r.landmark("pelvis"), 0, atol=1e-12)


def test_arm_xyz_is_9d_in_body_frame(cmu_dir):
    m = load_motion(cmu_dir / "bvh/141_16.bvh")
    X = arm_xyz(m, "right")
    assert X.shape == (m.n_frames, 9)
    sh, el, wr = X[:, :3], X[:, 3:6], X[:, 6:]
    assert np.all(sh[:, 1] < 0)  # right shoulder on the right (-y) of the body frame
    ua = np.linalg.norm(el - sh, axis=1)
    assert np.ptp(ua) < 1e-9 and 0.2 < ua[0] < 0.4
    assert wr[:, 2].max() > sh[:, 2].max()  # the wave raises the hand above the shoulder


def test_markers_and_missing_landmark(walk):
    X = markers(walk, ["head", "r_wrist"])
    np.testing.assert_allclose(X[:, 3:], walk.landmark("r_wrist"))
    with pytest.raises(InvalidArgument, match="no landmark 'tail'"):
        markers(walk, ["tail"])


def test_arm_xyz_needs_arm_joints():
    from lfdkit.motion import Motion

    m = Motion(np.zeros((3, 2, 3)), ["a", "b"], 30.0)
    with pytest.raises(InvalidArgument, match="lacks the right arm joints"):
        arm_xyz(m, "right")


def test_joint_angles_and_segments(cmu_dir):
    m = load_motion(cmu_dir / "asfamc/35/35_01.amc")
    v, names = joint_angles(m)
    assert v.shape == (358, 56) and not any(n.startswith("root.") for n in names)
    seg = {s: segment_channels(m, s) for s in SEGMENTS}
    assert sum(len(i) for i in seg.values()) == 56  # the five segments partition the DOFs
    assert [names[i] for i in seg["left_leg"]][:3] == ["lfemur.rx", "lfemur.ry", "lfemur.rz"]
    b = load_motion(cmu_dir / "bvh/16_11.bvh")
    vb, nb = joint_angles(b)
    assert sum(len(segment_channels(b, s)) for s in SEGMENTS) == len(nb)
