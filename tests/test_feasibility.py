"""The feasibility layer: every written trajectory within the joint position, velocity and acceleration limits
(scale re-times, clamp follows, error refuses), on hand-made cases and as a property over procedural
demonstrations to every built-in robot."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from lfdkit.motion.synth import ARM_ACTIONS, synth
from lfdkit.robots import JointTrajectory, load_robot
from lfdkit.robots.feasibility import (
    InfeasibleTrajectory,
    Limits,
    RateLimiter,
    clamp_to_limits,
    make_feasible,
    measure,
    retime,
)
from lfdkit.robots.retarget import retarget


def _limits(v=1.0, a=np.inf, n=2) -> Limits:
    return Limits(tuple(f"j{i}" for i in range(n)), np.full(n, -10.0), np.full(n, 10.0), np.full(n, v), np.full(n, a))


def _on_path(P: np.ndarray, Q: np.ndarray, tol: float = 1e-9) -> bool:
    """Every row of P lies on the polyline through the rows of Q."""
    for p in P:
        best = np.inf
        for a, b in zip(Q[:-1], Q[1:], strict=True):
            e = b - a
            s = np.clip((p - a) @ e / max(e @ e, 1e-300), 0, 1)
            best = min(best, float(np.linalg.norm(p - (a + s * e))))
        if best > tol:
            return False
    return True


def test_scale_slows_down_only_where_it_must():
    """One fast segment among slow ones: the re-timed path is the same path, within the velocity limit,
    and much shorter than the uniform slow-down the spike alone would impose."""
    fps = 30.0
    x = np.concatenate([np.linspace(0, 0.5, 31), [1.5], np.linspace(1.5, 2.0, 31)[1:]])  # 1 rad in one frame
    Q = np.stack([x, 0.2 * x], axis=1)
    lim = _limits(v=1.0)
    m = measure(Q, fps, lim)
    assert m.velocity > 0 and m.required_scale == pytest.approx(30.0)  # 1 rad in 1/30 s at 1 rad/s
    out, t_in = retime(Q, fps, lim)
    after = measure(out, fps, lim)
    assert after.velocity == 0 and after.max_velocity <= 1.0 + 1e-9
    assert _on_path(out, Q) and np.allclose(out[0], Q[0]) and np.allclose(out[-1], Q[-1])
    assert np.all(np.diff(t_in) >= -1e-12)  # the input is followed forward in time
    stretch = (len(out) - 1) / (len(Q) - 1)
    assert 1.3 < stretch < 3.0 < m.required_scale  # measured: 1.48x against the uniform 30x


def test_acceleration_limits_hold_from_rest_to_rest():
    fps = 30.0
    t = np.linspace(0, 1, 31)
    Q = np.stack([np.sin(2 * np.pi * t), t], axis=1) * 2.0
    lim = _limits(v=20.0, a=15.0)
    assert measure(Q, fps, lim).acceleration > 0
    out, _ = retime(Q, fps, lim)
    m = measure(out, fps, lim)
    assert m.velocity == 0 and m.acceleration == 0 and _on_path(out, Q)
    v = np.diff(out, axis=0) * fps
    assert np.abs(v[0]).max() <= 15.0 / fps + 1e-9 and np.abs(v[-1]).max() <= 15.0 / fps + 1e-9  # from and to rest


def test_rate_limiter_follows_within_the_limits_and_settles():
    lim = _limits(v=2.0, a=10.0, n=1)
    r = RateLimiter(lim, 50.0)
    out = np.array([r.step([0.0])] + [r.step([1.0]) for _ in range(150)])[:, 0]
    v = np.diff(out) * 50.0
    assert np.abs(v).max() <= 2.0 + 1e-9 and np.abs(np.diff(v) * 50.0).max() <= 10.0 + 1e-9
    assert out[-1] == pytest.approx(1.0, abs=1e-6) and out.max() <= 1.0 + 2.0 / 50.0  # settles; overshoot < a step
    Q = np.array([[0.0], [0.01], [0.02]]) + np.pi / 7
    assert np.array_equal(clamp_to_limits(Q, 50.0, _limits(v=2.0, n=1)), Q)  # feasible: back bit for bit


def test_policies_on_a_real_robot(tmp_path):
    """JACO's push at a person's speed: scale re-times it to 0 violations in less time than the uniform
    slow-down it reports, clamp keeps its timing and reports the tracking error, error refuses; the floating
    base of a humanoid is re-timed along."""
    jaco = load_robot("jaco")
    traj = retarget(synth("push_forward", 0), jaco, mode="arm").trajectory
    out, rep = make_feasible(traj, jaco, "scale")
    assert rep.input_velocity_limit_violations > 0 and rep.velocity_limit_violations == 0
    assert 1.0 < rep.time_scale < rep.required_time_scale and out.meta["feasibility"]["policy"] == "scale"
    assert jaco.limit_violations(out.positions) == 0
    c, crep = make_feasible(traj, jaco, "clamp")
    assert c.n_frames == traj.n_frames and crep.velocity_limit_violations == 0 and crep.tracking_error_rad > 0
    with pytest.raises(InfeasibleTrajectory, match="needs .*x slower"):
        make_feasible(traj, jaco, "error")
    nao = load_robot("nao")
    walk = retarget(synth("walk", 1, speed=2.0), nao).trajectory
    fast = JointTrajectory(walk.positions, walk.joints, 3 * walk.fps, "nao", walk.base_pos, walk.base_quat)
    w, wrep = make_feasible(fast, nao, "scale")
    assert wrep.time_scale > 1 and w.base_pos.shape == (w.n_frames, 3)
    assert np.allclose(np.linalg.norm(w.base_quat, axis=1), 1.0) and np.allclose(w.base_pos[-1], walk.base_pos[-1])
    with pytest.raises(Exception, match="on-infeasible policy must be one of scale, clamp, error"):
        make_feasible(traj, jaco, "wait")


def test_acceleration_limits_from_the_mapping():
    mp = load_robot("nao").mapping.to_json()
    mp["acceleration_limits"] = {"default": 40.0}
    nao = load_robot("nao", mp)
    lim = Limits.of(nao)
    assert lim.has_acceleration and np.all(lim.acceleration == 40.0)
    traj = retarget(synth("wave", 2), nao, mode="arm").trajectory
    out, rep = make_feasible(traj, nao, "scale")
    assert rep.input_acceleration_limit_violations > 0 and rep.acceleration_limit_violations == 0
    mp["acceleration_limits"] = {"default": -1}
    with pytest.raises(Exception, match="acceleration_limits.default"):
        load_robot("nao", mp)


_ROBOTS = {("jaco", "arm"): None, ("nao", "arm"): None, ("nao", "full"): None, ("hoap2", "full"): None}


def _robot(name: str):
    key = next(k for k in _ROBOTS if k[0] == name)
    if _ROBOTS[key] is None:
        for k in _ROBOTS:
            if k[0] == name:
                _ROBOTS[k] = load_robot(name)
    return _ROBOTS[key]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    target=st.sampled_from(sorted(_ROBOTS)),
    kind=st.sampled_from(list(ARM_ACTIONS) + ["walk", "one_leg_balance"]),
    seed=st.integers(0, 10_000),
    speed=st.floats(0.5, 3.0),
)
@example(target=("nao", "arm"), kind="reach_side", seed=737, speed=2.0)  # a slow-down rounded up to whole frames
def test_property_every_written_trajectory_is_feasible(target, kind, seed, speed):
    """Any procedural demonstration (every kind, any seed, up to 3x its natural speed) to any built-in robot:
    under ``scale`` the written trajectory has 0 violations of any kind and is never longer than the uniform
    slow-down; ``error`` refuses exactly when ``scale`` stretches time."""
    name, mode = target
    if mode == "full" and kind in ARM_ACTIONS:
        kind = "walk"
    robot = _robot(name)
    traj = retarget(synth(kind, seed, speed=speed), robot, mode=mode).trajectory
    out, rep = make_feasible(traj, robot, "scale")
    assert rep.joint_limit_violations == rep.velocity_limit_violations == rep.acceleration_limit_violations == 0
    # the output is sampled at the input's rate and ends on the last pose, so the uniform slow-down it is
    # compared with is rounded up to whole frames (NAO arm, reach_side, seed 737, speed 2: 58/57 vs 1.008)
    frames = traj.n_frames - 1
    assert 1.0 <= rep.time_scale <= np.ceil(frames * rep.required_time_scale - 1e-9) / frames + 1e-9
    stretches = rep.time_scale > 1.0 + 1e-9
    try:
        make_feasible(traj, robot, "error")
        refused = False
    except InfeasibleTrajectory:
        refused = True
    assert refused == (stretches or rep.input_joint_limit_violations > 0)


def test_cli_reports_carry_the_feasibility_keys(tmp_path):
    from lfdkit.cli import main
    from lfdkit.motion.io import save_motion

    save_motion(synth("push_forward", 3), tmp_path / "p.npz")
    assert main(["retarget", str(tmp_path / "p.npz"), "--robot", "jaco", "--mode", "arm",
                 "--out", str(tmp_path / "t.npz"), "--report", str(tmp_path / "r.json")]) == 0  # fmt: skip
    m = json.loads((tmp_path / "r.json").read_text())["metrics"]
    keys = {"joint_limit_violations", "velocity_limit_violations", "acceleration_limit_violations",
            "max_joint_velocity", "required_time_scale", "policy", "time_scale"}  # fmt: skip
    assert keys <= set(m) and m["velocity_limit_violations"] == 0 and m["policy"] == "scale"
    t = JointTrajectory.load(tmp_path / "t.npz")
    assert t.n_frames > m["frames"]  # re-timed: more frames at the same rate
    assert main(["retarget", str(tmp_path / "p.npz"), "--robot", "jaco", "--mode", "arm",
                 "--out", str(tmp_path / "e.npz"), "--on-infeasible", "error"]) == 2  # fmt: skip
    assert not (tmp_path / "e.npz").exists()


def test_branch_flip_is_resolved_from_the_previous_solution():
    """A frame whose IK lands on another elbow/wrist branch (a large joint jump) is re-solved as a
    continuation from the previous frame: a small step that still reaches the target."""
    from lfdkit.robots.ik import IKSolver, IKTask
    from lfdkit.robots.retarget import BRANCH_JUMP_RAD, _resolve_on_branch

    r = load_robot("jaco")
    arm = r.mapping["arms"]["right"]
    ik = IKSolver(r, [IKTask(arm.end_effector, 1.0, 0.0)], joints=arm["joints"], iterations=20,
                  posture_cost=1e-3, velocity_limits=False)  # fmt: skip
    q0 = r.neutral.copy()
    q0[[r.joints.index(j) for j in arm.joints]] = np.asarray(arm.ik_start, float)
    ik.reset(r.qpos(q0))
    x0 = r.fk(np.array([q0]), [arm.end_effector])[0, 0]
    a, b = {arm.end_effector: x0 + [0.0, 0.0, -0.05]}, {arm.end_effector: x0 + [0.0, 0.03, -0.06]}
    prev = ik.solve(a, 1.0, iterations=60).copy()
    ik.reset(r.qpos(r.neutral))  # the same target from a far-away start: another branch
    jump = ik.solve(b, 1.0, iterations=80).copy()
    assert np.abs(r.joints_of(jump) - r.joints_of(prev)).max() > BRANCH_JUMP_RAD
    q, better = _resolve_on_branch(ik, r, prev, a, b, jump, 1 / 30, 20)
    assert better and np.abs(r.joints_of(q) - r.joints_of(prev)).max() < 0.2
    assert ik.max_error(b) < 0.005
