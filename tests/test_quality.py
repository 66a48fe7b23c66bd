"""Retargeting quality (robots.quality): every figure measured on poses whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.robots import load_robot
from lfdkit.robots.quality import retarget_quality
from tests.conftest import CMU


@pytest.fixture(scope="module")
def nao():
    return load_robot("nao")


def _standing(r, T: int, dz: float = 0.0, vx: float = 0.0, fps: float = 30.0) -> np.ndarray:
    """T frames of the neutral pose, its base ``dz`` m above the standing height and moving ``vx`` m/s."""
    Q = np.tile(r.qpos(r.neutral), (T, 1))
    base = r._free_qadr
    Q[:, base + 2] += dz
    Q[:, base] += vx * np.arange(T) / fps
    return Q


def test_a_neutral_stand_is_clean(nao):
    q = retarget_quality(nao, _standing(nao, 10), 30.0, ["l_sole", "r_sole"])
    assert q.penetration_max_m < 1e-3 and q.penetration_frames_share == 0.0
    assert abs(q.stance_foot_height_median_m) < 5e-3
    assert q.foot_sliding_mean_m_per_s == 0.0 and q.self_contact_frames == 0
    assert q.joint_limit_violations == 0 and q.velocity_limit_violations == 0


def test_sinking_floating_and_sliding_feet(nao):
    feet = ["l_sole", "r_sole"]
    sunk = retarget_quality(nao, _standing(nao, 10, dz=-0.05), 30.0, feet)
    assert sunk.penetration_max_m == pytest.approx(0.05, abs=5e-3) and sunk.penetration_frames_share == 1.0
    assert sunk.stance_foot_height_median_m == pytest.approx(-0.05, abs=5e-3)
    floating = retarget_quality(nao, _standing(nao, 10, dz=0.05), 30.0, feet)
    assert floating.penetration_max_m == 0.0 and floating.stance_foot_height_p95_m == pytest.approx(0.05, abs=5e-3)
    assert floating.foot_sliding_mean_m_per_s == 0.0  # above the 2 cm band: not standing, not sliding
    sliding = retarget_quality(nao, _standing(nao, 10, vx=0.5), 30.0, feet)
    assert sliding.foot_sliding_mean_m_per_s == pytest.approx(0.5, rel=1e-6) and sliding.foot_sliding_share == 1.0


def test_an_arm_through_the_hip_is_a_self_contact(nao):
    """The right arm swung down and in through the thigh: counted, and the pair named."""
    Q = _standing(nao, 5)
    q = nao.neutral.copy()
    q[nao.joint_index(["RShoulderPitch", "RShoulderRoll", "RElbowRoll"])] = [1.5, 0.3, 0.05]
    Q[2:] = nao.qpos(q)
    res = retarget_quality(nao, Q, 30.0)
    assert res.self_contact_frames == 3 and res.self_contact_max_m > 0.01
    assert any("Thigh" in p or "Hip" in p or "Pelvis" in p or "Torso" in p for p in res.self_contact_pairs)
    assert res.velocity_limit_violations > 0 and res.joint_limit_violations == 0  # a jump, within the limits
    assert res.stance_foot_height_median_m is None  # no feet named


def test_an_arm_without_feet_has_no_stance_figures():
    jaco = load_robot("jaco")
    q = retarget_quality(jaco, np.tile(jaco.qpos(jaco.neutral), (3, 1)), 30.0)
    assert q.stance_foot_height_median_m is None and q.foot_sliding_share is None
    assert q.self_contact_frames == 0


@pytest.mark.skipif(not (CMU / "asfamc/35/35_01.amc").exists(), reason="the shared CMU data (../shared) is absent")
def test_every_retarget_report_has_the_quality_figures(nao):
    """A real walk on NAO: the feet stand on the floor (the retargeting pins them), nothing sinks."""
    from lfdkit.motion.io import load_motion
    from lfdkit.robots.retarget import retarget

    m = retarget(load_motion(CMU / "asfamc/35/35_01.amc"), nao).metrics
    assert m["penetration_max_m"] < 0.01 and m["penetration_frames_share"] == 0.0
    assert 0.0 <= m["stance_foot_height_median_m"] < 0.01
    assert 0.0 <= m["foot_sliding_share"] <= 1.0 and m["self_contact_frames"] >= 0
    assert all("|" in p for p in m["self_contact_pairs"])


@pytest.mark.skipif(not (CMU / "asfamc/35/35_01.amc").exists(), reason="the shared CMU data (../shared) is absent")
@pytest.mark.parametrize("deg", [180, -150])
def test_a_person_facing_any_way_at_the_start_is_followed_from_the_first_frame(nao, deg):
    """The walk turned about the vertical: the same key error, and the first frame already converged."""
    from lfdkit.motion.io import load_motion
    from lfdkit.robots.retarget import retarget

    m = load_motion(CMU / "asfamc/35/35_01.amc")
    a = np.deg2rad(deg)
    R = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    turned = m.copy(positions=m.positions @ R.T, local_rotations=None, root_translation=None)
    base, res = retarget(m, nao), retarget(turned, nao)
    assert abs(res.metrics["key_position_error_m"] - base.metrics["key_position_error_m"]) < 1e-3
    tr = res.trajectory
    first = nao.fk(tr.positions[0], list(res.targets), tr.base_pos[0], tr.base_quat[0])
    err0 = np.linalg.norm(first - np.stack([res.targets[f][0] for f in res.targets]), axis=1)
    assert err0.mean() < 0.02
