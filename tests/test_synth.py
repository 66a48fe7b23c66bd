"""Procedural demonstrations: determinism, human limits, contacts, and the action targets."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import InvalidArgument
from lfdkit.motion.synth import ARM_ACTIONS, PAIR_KINDS, synth
from lfdkit.motion.synth.generate import min_jerk


def _within_limits(m):
    asf_bones = {}
    from lfdkit.motion.synth import make_skeleton

    sk = make_skeleton(1.7)
    for b, bone in sk.bones.items():
        if bone.limits is not None:
            for k, c in enumerate(bone.dof):
                asf_bones[f"{b}.{c}"] = bone.limits[k]
    for i, n in enumerate(m.channel_names):
        if n in asf_bones:
            lo, hi = asf_bones[n]
            assert m.channels[:, i].min() >= lo - 1e-9 and m.channels[:, i].max() <= hi + 1e-9, n


def test_min_jerk_profile():
    s = np.linspace(0, 1, 101)
    y = min_jerk(s)
    assert y[0] == 0 and y[-1] == 1 and y[50] == pytest.approx(0.5)
    assert np.all(np.diff(y) >= 0)


def test_same_seed_same_motion_and_variation():
    a, b, c = synth("push_forward", 5), synth("push_forward", 5), synth("push_forward", 6)
    assert np.array_equal(a.positions, b.positions)
    assert a.height() != pytest.approx(c.height(), abs=1e-3)


def test_walk_is_a_walk():
    m = synth("walk", seed=1, duration=4.0, height=1.75, speed=1.0)
    pel = m.landmark("pelvis")
    speed = np.linalg.norm(pel[-1, :2] - pel[120, :2]) / ((m.n_frames - 121) / m.fps)
    assert 0.8 <= speed <= 1.8
    assert m.positions[..., 2].min() > -1e-9  # never below the floor
    for toe in ("l_toe", "r_toe"):  # each foot touches down in every stride
        z = m.landmark(toe)[:, 2]
        for s in range(120, m.n_frames - 150, 30):
            assert z[s : s + 150].min() < 0.03
    _within_limits(m)
    assert 1.70 <= m.height() <= 1.80


@pytest.mark.parametrize("kind", ARM_ACTIONS)
def test_arm_actions_reach_their_goals(kind):
    m = synth(kind, seed=2)
    g = np.array(m.source["synth"]["goal_rel_shoulder_m"])
    rel = m.landmark("r_wrist") - m.landmark("r_shoulder")
    t1 = m.source["synth"]["t_reach_s"][1]
    i = int(round(t1 * m.fps))
    assert np.linalg.norm(rel[i]) == pytest.approx(np.linalg.norm(g), abs=0.02)
    # starts and ends relaxed: wrist below the shoulder
    assert rel[0, 2] < -0.3 and rel[-1, 2] < -0.3
    _within_limits(m)
    assert np.allclose(m.positions[..., 2].min(axis=1), 0.0, atol=1e-9)  # standing on the floor


def test_one_leg_balance_lifts_one_foot():
    m = synth("one_leg_balance", seed=0, side="left")
    lz, rz = m.landmark("l_ankle")[:, 2], m.landmark("r_ankle")[:, 2]
    assert lz.max() - lz[0] > 0.1 and np.ptp(rz) < 0.02
    # the pelvis moves over the stance foot while the leg is up
    i = int(np.argmax(lz))
    d = np.linalg.norm(m.landmark("pelvis")[i, :2] - m.landmark("r_ankle")[i, :2])
    d0 = np.linalg.norm(m.landmark("pelvis")[0, :2] - m.landmark("r_ankle")[0, :2])
    assert d < d0
    _within_limits(m)


def test_exercise_moves_one_dof_at_a_time():
    """Paper 000's exercise set: each listed DOF in turn, every other channel at rest meanwhile."""
    m = synth("exercise", seed=0)
    dofs = m.source["synth"]["dofs"]
    assert len(dofs) == 28 and "lfemur.rx" in dofs and "rwrist.ry" in dofs and "lowerneck.ry" in dofs
    rest = m.channels[0]
    moved = []
    for name in dofs:
        c = m.channel_names.index(name)
        dev = np.abs(m.channels[:, c] - rest[c])
        t = int(np.argmax(dev))
        assert dev[t] > np.deg2rad(8), name
        others = [i for i, n in enumerate(m.channel_names) if n.split(".")[1].startswith("r") and n != name]
        others = [i for i in others if not m.channel_names[i].startswith("root")]
        assert np.abs(m.channels[t, others] - rest[others]).max() < 1e-9, name
        moved.append(t)
    assert np.all(np.diff(moved) > 0)  # in the listed order
    _within_limits(m)


@pytest.mark.parametrize("kind", PAIR_KINDS)
def test_pairs_meet(kind):
    a, b = synth(kind, seed=3)
    assert a.n_frames == b.n_frames and a.fps == b.fps
    d = np.linalg.norm(a.landmark("r_wrist") - b.landmark("r_wrist"), axis=1)
    assert d.min() < 0.12 and d[0] > 0.4
    meet = np.array(a.source["synth"]["meet_point_m"])
    i = int(np.argmin(d))
    assert np.linalg.norm(0.5 * (a.landmark("r_wrist")[i] + b.landmark("r_wrist")[i]) - meet) < 0.06


def test_pair_offset_moves_meeting_point():
    a0, _ = synth("handover", seed=1)
    a1, _ = synth("handover", seed=1, offset=np.array([0, 0, 0.1]))
    assert a1.landmark("r_wrist")[:, 2].max() - a0.landmark("r_wrist")[:, 2].max() == pytest.approx(0.1, abs=0.02)


def test_bad_kind_lists_valid():
    with pytest.raises(InvalidArgument, match="valid: walk, push_forward"):
        synth("dance")
