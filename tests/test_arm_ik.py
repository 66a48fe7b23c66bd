"""The online responder's arm IK (robots.arm_ik): reaches what is reachable, never leaves a joint or velocity
limit, agrees with mink's IKSolver where both converge, and refuses what it cannot pose."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import InvalidArgument
from lfdkit.robots import load_robot
from lfdkit.robots.arm_ik import ArmPositionIK
from lfdkit.robots.ik import IKSolver, IKTask

ARMS = [("jaco", "right"), ("nao", "right"), ("hoap2", "left")]


def _arm(name: str, side: str):
    r = load_robot(name)
    arm = r.mapping["arms"][side]
    return r, arm, r.joint_index(list(arm["joints"]))


def _sample(r, idx, rng):
    q = r.neutral.copy()
    q[idx] = rng.uniform(np.maximum(r.lower[idx], -3), np.minimum(r.upper[idx], 3))
    return q


@pytest.mark.parametrize("name, side", ARMS)
def test_reaches_reachable_targets_within_limits(name, side):
    """Random reachable targets from the neutral pose and random restarts (a joint limit can block the way
    from one start, for any local IK): as many reached as with mink, every answer within the joint limits."""
    r, arm, idx = _arm(name, side)
    ee = arm["end_effector"]
    ik = ArmPositionIK(r, ee, arm["joints"], velocity_limits=False, tol=1e-5, posture_cost=1e-6, iterations=300)
    mink_ik = IKSolver(r, [IKTask(ee)], joints=arm["joints"], velocity_limits=False, tol=1e-5, posture_cost=1e-6)
    rng = np.random.default_rng(1)
    ours = theirs = 0
    n = 15
    for _ in range(n):
        target = r.fk(_sample(r, idx, rng), [ee])[0]
        starts = [None] + [r.qpos(_sample(r, idx, rng)) for _ in range(5)]
        reached = []
        for start in starts:
            ik.reset(start)
            qj = r.joints_of(ik.solve(target, 1.0))
            assert r.limit_violations(qj) == 0
            err = np.linalg.norm(r.fk(qj, [ee])[0] - target)
            assert ik.error(target) == pytest.approx(err, abs=1e-12)
            reached.append(err < 1e-3)
        ours += any(reached)
        ok = []
        for start in starts:
            mink_ik.reset(start)
            qm = r.joints_of(mink_ik.solve({ee: target}, 1.0, iterations=300))
            ok.append(np.linalg.norm(r.fk(qm, [ee])[0] - target) < 1e-3)
        theirs += any(ok)
    assert ours >= theirs and ours >= n - 1


@pytest.mark.parametrize("name, side", ARMS)
def test_a_frame_never_moves_a_joint_faster_than_its_limit(name, side):
    r, arm, idx = _arm(name, side)
    ik = ArmPositionIK(r, arm["end_effector"], arm["joints"])
    rng = np.random.default_rng(2)
    dt = 1 / 30
    q_prev = r.neutral[idx]
    for _ in range(40):  # targets far apart and out of reach: every step is clamped somewhere
        escapes = ik.escapes
        q = r.joints_of(ik.solve(rng.uniform(-2, 2, 3), dt))
        assert r.limit_violations(q) == 0
        if ik.escapes == escapes:  # a restart out of a corner jumps (the responder's rate limiter follows it)
            assert np.all(np.abs(q[idx] - q_prev) <= r.velocity_limits[idx] * dt + 1e-9)
        untouched = np.setdiff1d(np.arange(r.n_joints), idx)
        np.testing.assert_array_equal(q[untouched], r.neutral[untouched])
        q_prev = q[idx]


def test_follows_a_slow_reachable_path_closely():
    """A target moving well within the joints' speed is tracked to millimetres, frame by frame."""
    r, arm, idx = _arm("jaco", "right")
    ee = arm["end_effector"]
    ik = ArmPositionIK(r, ee, arm["joints"])
    q0 = r.neutral.copy()
    ik.reset(r.qpos(q0))
    errs = []
    for k in range(90):
        q = q0.copy()
        q[idx] += 0.3 * np.sin(2 * np.pi * k / 90) * np.array([1, 0.5, 0.5, 0, 0, 0])
        target = r.fk(q, [ee])[0]
        ik.solve(target, 1 / 30)
        errs.append(ik.error(target))
    assert max(errs) < 5e-3


def test_leaves_a_corner_of_the_joint_box():
    """NAO's arm with every joint at a limit (where a real hand-wave recording drove the descent) and a
    reachable target on the other side: no step within the limits gets closer, so the plain descent stays
    far away; the restart from the neutral pose reaches it."""
    r, arm, idx = _arm("nao", "right")
    ee = arm["end_effector"]
    corner = r.neutral.copy()
    corner[idx] = [r.upper[idx[0]], r.lower[idx[1]], r.lower[idx[2]], r.upper[idx[3]], 1.5, 0.0]
    goal = r.neutral.copy()
    goal[idx] = [-0.2, -0.5, 1.4, 1.1, 0.1, 0.0]
    target = r.fk(goal, [ee])[0]
    errors = {}
    for esc in (None, 0.05):
        ik = ArmPositionIK(r, ee, arm["joints"], escape_error=esc)
        ik.reset(r.qpos(corner))
        for _ in range(30):
            ik.solve(target, 1 / 30)
        errors[esc] = ik.error(target)
        assert r.limit_violations(r.joints_of(ik.qpos)) == 0
    assert errors[None] > 0.05 and errors[0.05] < 0.005 and ik.escapes >= 1


def test_refuses_what_it_cannot_pose():
    r, arm, _ = _arm("jaco", "right")
    with pytest.raises(InvalidArgument, match="iterations"):
        ArmPositionIK(r, arm["end_effector"], arm["joints"], iterations=0)
    with pytest.raises(InvalidArgument, match="no site or body"):
        ArmPositionIK(r, "no_such_frame", arm["joints"])
    with pytest.raises(InvalidArgument, match="no joint"):
        ArmPositionIK(r, arm["end_effector"], ["joint_99"])
    with pytest.raises(InvalidArgument, match="at least one joint"):
        ArmPositionIK(r, arm["end_effector"], [])
