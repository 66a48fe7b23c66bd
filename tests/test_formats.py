"""npz, CSV, C3D and the two-person text format."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import LfdError
from lfdkit.motion.io import load_motion, save_motion
from lfdkit.motion.io.c3d import load_c3d, write_c3d
from lfdkit.motion.synth import synth


def test_npz_round_trip_is_exact(cmu_dir, tmp_path):
    m = load_motion(cmu_dir / "asfamc/35/35_01.amc")
    save_motion(m, tmp_path / "m.npz")
    m2 = load_motion(tmp_path / "m.npz")
    assert np.array_equal(m.positions, m2.positions)
    assert np.array_equal(m.local_rotations, m2.local_rotations)
    assert np.array_equal(m.channels, m2.channels)
    assert m.joints == m2.joints and m.channel_names == m2.channel_names and m.fps == m2.fps
    assert np.array_equal(m.skeleton.offsets, m2.skeleton.offsets) and m2.skeleton.convention == "asf"
    z = np.load(tmp_path / "m.npz", allow_pickle=False)  # never pickled
    assert {"positions", "joints", "parents", "fps"} <= set(z.files)
    assert z["positions"].dtype == np.float64 and z["positions"].shape == (358, 31, 3)


def test_npz_synth_round_trip(tmp_path):
    m = synth("reach_top", seed=1)
    save_motion(m, tmp_path / "s.npz")
    m2 = load_motion(tmp_path / "s.npz")
    assert np.array_equal(m.positions, m2.positions)
    assert m2.source["synth"]["kind"] == "reach_top"


def test_csv_rows_per_frame(tmp_path):
    m = synth("point_side", seed=0)
    save_motion(m, tmp_path / "m.csv")
    a = np.loadtxt(tmp_path / "m.csv", delimiter=",", skiprows=1)
    assert a.shape == (m.n_frames, 1 + 3 * len(m.joints))
    np.testing.assert_allclose(a[:, 1:4], m.positions[:, 0], atol=1e-6)
    np.testing.assert_allclose(a[-1, 0], m.duration, atol=1e-6)


def test_c3d_round_trip_units_and_rate(tmp_path):
    pytest.importorskip("ezc3d")
    m = synth("wave", seed=2)
    write_c3d(m, tmp_path / "m.c3d")
    c = load_c3d(tmp_path / "m.c3d")
    assert c.joints == m.joints and c.fps == pytest.approx(m.fps)
    assert c.skeleton is None and c.source["units_in"] == "mm"
    np.testing.assert_allclose(c.positions, m.positions, atol=1e-5)  # float32 mm storage


def test_c3d_garbage_is_lfd_error(tmp_path):
    pytest.importorskip("ezc3d")
    f = tmp_path / "bad.c3d"
    f.write_bytes(b"\x02\x50" + b"\x00" * 300)
    with pytest.raises(LfdError):
        load_c3d(f)


def test_interaction_txt(interaction_dir):
    m = load_motion(interaction_dir / "shaking/pair_1_rec_0_user_1.txt")
    assert m.n_frames == 344 and len(m.joints) == 8
    assert m.fps == pytest.approx(30.0, abs=0.1)
    assert m.duration == pytest.approx(11.48, abs=0.05)
    # millimetres -> metres: upper arm length plausible
    ua = np.linalg.norm(m.landmark("r_shoulder") - m.landmark("r_elbow"), axis=1)
    assert 0.2 < np.median(ua) < 0.4
    # z-up: head above torso
    assert np.all(m.landmark("head")[:, 2] > m.landmark("torso")[:, 2])
    assert m.source["filled_joints"] == []


def _facing_sides(m, partner) -> float:
    """(left shoulder - right shoulder) along the person's left, facing the partner, z up (m; > 0: right-handed)."""
    fwd = partner.landmark("torso")[:10].mean(0) - m.landmark("torso")[:10].mean(0)
    fwd[2] = 0.0
    left = np.cross([0.0, 0.0, 1.0], fwd / np.linalg.norm(fwd))
    return float((m.landmark("l_shoulder") - m.landmark("r_shoulder"))[:10].mean(0) @ left)


def test_interaction_txt_is_right_handed_on_a_hand_made_pair(tmp_path):
    """The sensor frame (x, y up, z depth away from the sensor) is left-handed. Two people facing each other
    along x, seen from the sensor: A at x = -500 mm faces +x, so (y up, depth away) puts A's left at larger
    depth and A's right shoulder at smaller depth; B at +500 faces -x, its right shoulder at larger depth."""
    files = {}
    for name, x0, right_dz in (("a", -500.0, -200.0), ("b", 500.0, 200.0)):
        torso = np.array([x0, 1000.0, 1500.0])
        j = [torso, torso + [0, 300, 0], torso + [0, 200, right_dz], torso + [0, 200, -right_dz],
             torso + [0, 0, right_dz], torso + [0, 0, -right_dz], torso + [0, -200, right_dz], torso + [0, -200, -right_dz]]  # fmt: skip
        files[name] = tmp_path / f"{name}.txt"
        files[name].write_text("\n".join("0.033 8 " + " ".join(f"{v:.1f}" for p in j for v in p) for _ in range(12)) + "\n")
    a, b = load_motion(files["a"]), load_motion(files["b"])
    assert _facing_sides(a, b) == pytest.approx(0.4) and _facing_sides(b, a) == pytest.approx(0.4)
    assert np.all(a.landmark("head")[:, 2] > a.landmark("torso")[:, 2])


def test_interaction_txt_shared_recordings_are_right_handed(interaction_dir):
    """Every shared person-recording: the gesture (right) shoulder on the person's right, facing the partner
    (with a plain rotation to z-up all 32 came out mirrored)."""
    rec = {1: 0, 2: 0, 3: 1, 4: 0}
    sides = []
    for kind in ("waving", "shaking", "rocket", "parachute"):
        for p, r in rec.items():
            a, b = (load_motion(interaction_dir / kind / f"pair_{p}_rec_{r}_user_{u}.txt") for u in (1, 2))
            sides += [_facing_sides(a, b), _facing_sides(b, a)]
    assert len(sides) == 32 and min(sides) > 0.15  # shoulder width 0.24-0.44 m on this data


def test_interaction_txt_detects_fill_in_arm(tmp_path):
    rows = []
    rng = np.random.default_rng(0)
    for _ in range(20):
        torso = np.array([0, 1000, 1500]) + rng.normal(0, 5, 3)
        ls = torso + [200, 200, 0] + rng.normal(0, 5, 3)  # the other shoulder moves; its arm hangs rigidly
        j = [
            torso,
            torso + [0, 300, 0],
            torso + [-200, 200, 0],
            ls,
            torso + [-200 + rng.normal(0, 20), 0, 0],
            ls + [0, -300, 0],
            torso + [-200, -200 + rng.normal(0, 20), 0],
            ls + [0, -550, 0],
        ]
        rows.append("0.033 8 " + " ".join(f"{v:.3f}" for p in j for v in p))
    f = tmp_path / "p.txt"
    f.write_text("\n".join(rows) + "\n")
    m = load_motion(f)
    assert m.source["filled_joints"] == ["l_elbow", "l_hand"]
