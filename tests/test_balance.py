"""Paper 002, III: action space, support margin, sensor state, GP forward model, stabilisation, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfdkit.balance import ActionSpace, ForwardModel, StateReader
from lfdkit.balance.sensing import support_margin
from lfdkit.errors import DataError, InvalidArgument
from lfdkit.motion.synth import synth
from lfdkit.robots import JointTrajectory, load_robot
from lfdkit.robots.retarget import retarget
from lfdkit.systems.balance import rollout, stabilize


@pytest.fixture(scope="module")
def hoap2_lift():
    robot = load_robot("hoap2")
    return robot, retarget(synth("one_leg_balance", 1), robot, mode="full", fps=30.0).trajectory


def test_action_space_is_the_pca_of_the_poses():
    rng = np.random.default_rng(0)
    B = np.linalg.qr(rng.normal(size=(10, 2)))[0]
    Q = rng.normal(size=(200, 2)) * [2.0, 0.5] @ B.T + 0.3
    s = ActionSpace(2).fit(Q)
    assert s.explained_ == pytest.approx(1.0)
    np.testing.assert_allclose(s.C_.T @ s.C_, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(s.decode(s.encode(Q)), Q, atol=1e-10)
    assert abs(s.C_[:, 0] @ B[:, 0]) == pytest.approx(1.0, abs=1e-3)  # first axis = the larger spread
    assert ActionSpace(1).fit(Q).explained_ == pytest.approx(4 / 4.25, abs=0.03)


def test_support_margin():
    sq = np.array([[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]])
    assert support_margin(np.array([0.05, 0.05]), sq) == pytest.approx(0.05)
    assert support_margin(np.array([0.02, 0.05]), sq) == pytest.approx(0.02)
    assert support_margin(np.array([0.15, 0.05]), sq) == pytest.approx(-0.05)


def test_standing_state_and_forward_model(hoap2_lift):
    robot, traj = hoap2_lift
    space = ActionSpace(4).fit(traj.positions)
    assert space.explained_ > 0.96  # the paper's d = 4 covers 96 %
    reader = StateReader(robot, space)
    stand = JointTrajectory(np.tile(robot.neutral, (30, 1)), robot.joints, 30.0, robot.name)
    s = rollout(robot, stand, reader)
    assert not s["fell"] and s["S"][:, -2].min() > 0.015 and np.rad2deg(s["S"][:, -1].max()) < 2  # CoP well inside
    # a GP trained on three perturbed trials predicts a fourth, held out, better than "nothing changes"
    rng = np.random.default_rng(0)
    A0 = space.encode(traj.positions)
    runs = []
    for _ in range(4):
        A = A0 + 0.05 * rng.normal(size=(1, 4)) * np.linspace(0, 1, len(A0))[:, None]
        q = space.decode(A) + (traj.positions - space.decode(A0))
        runs.append(
            (
                rollout(
                    robot, JointTrajectory(q, traj.joints, 30.0, robot.name, traj.base_pos, traj.base_quat), reader
                )["S"],
                A,
            )
        )
    fm = ForwardModel(max_points=300)
    for S, A in runs[:3]:
        fm.add(S[:60], A[:60])
    fm.fit()
    S, A = runs[3]
    pred, sd = fm.predict(S[:59], A[1:60])
    err = np.sqrt(np.mean((pred - S[1:60]) ** 2, axis=0))  # per state dimension
    persistence = np.sqrt(np.mean((S[1:60] - S[:59]) ** 2, axis=0))
    assert np.all(err < persistence) and np.mean(err / persistence) < 0.5
    assert fm.error(S[:60], A[:60]) == pytest.approx(float(np.sqrt(np.mean(err**2))), rel=1e-9)
    assert np.all(sd > 0)


@pytest.mark.slow  # a minute; by default the README's balance example (the CLI exits 1 if it falls) and the demo's
# balance part (naive replay falls, stabilised stays up) hold the same figures
def test_known_falling_motion_becomes_stable(hoap2_lift):
    robot, traj = hoap2_lift
    res = stabilize(robot, traj, seed=0)
    m = res.metrics
    assert m["naive_fell"] and not m["fell"]
    # 5 bootstrap + 20 constrained trials, then extra ones until one stays up (this motion needs them)
    assert m["tracking_rmse_deg"] < 8.0 and 25 <= m["trials"] <= 50 and m["stable_trials"] >= 1
    assert robot.limit_violations(res.trajectory.positions) == 0
    # the result replays upright in physics on its own
    again = rollout(robot, res.trajectory, StateReader(robot, ActionSpace(4).fit(traj.positions)))
    assert not again["fell"]


def test_stable_motion_is_left_alone():
    robot = load_robot("nao")
    traj = retarget(synth("wave", 2), robot, mode="full", fps=30.0).trajectory
    res = stabilize(robot, traj, seed=0)
    assert not res.metrics["naive_fell"] and not res.metrics["fell"] and res.metrics["trials"] == 0
    res = stabilize(robot, traj, bootstrap=1, trials=2, seed=0, skip_if_stable=False)
    assert res.metrics["trials"] == 3 and not res.metrics["fell"]
    assert res.metrics["tracking_rmse_deg"] < 1e-6  # the input itself was stable and the most imitative


def test_bad_input(hoap2_lift, tmp_path):
    robot, traj = hoap2_lift
    with pytest.raises(DataError, match="trajectory is for robot 'hoap2'"):
        stabilize(load_robot("nao"), traj)
    short = JointTrajectory(traj.positions[:5], traj.joints, 30.0, robot.name)
    with pytest.raises(DataError, match="at least 10 frames"):
        stabilize(robot, short)
    jaco = load_robot("jaco")
    arm = JointTrajectory(np.tile(jaco.neutral, (20, 1)), jaco.joints, 30.0, "jaco")
    with pytest.raises(InvalidArgument, match="humanoid with feet"):
        stabilize(jaco, arm)
    from lfdkit.cli import main

    traj.save(tmp_path / "t.npz")
    rc = main(["balance", str(tmp_path / "t.npz"), "--robot", "hoap2", "--bootstrap", "2", "--trials", "2",
               "--extra-trials", "0", "--out", str(tmp_path / "s.npz"), "--report", str(tmp_path / "r.json"),
               "--rerun", str(tmp_path / "b.rrd"), "--quiet"])  # fmt: skip
    from tests.rrd import check_replay

    rows = check_replay(tmp_path / "b.rrd", traj.n_frames, robot_bodies=10)
    assert sum(1 for e in rows if e.startswith("/naive/robot/")) >= 10  # the naive replay beside it
    assert rows["/contacts"] == traj.n_frames  # the floor contacts of the stabilised motion, per frame
    m = json.loads((tmp_path / "r.json").read_text())["metrics"]
    assert rc == (1 if m["fell"] else 0) and m["naive_fell"] and m["trials"] == 4
    assert {
        "fell",
        "naive_fell",
        "tracking_rmse_deg",
        "min_support_margin_m",
        "trials",
        "wall_s",
        "variance_explained",
    } <= set(m)
    assert main(["balance", str(tmp_path / "t.npz"), "--robot", "jaco", "--out", str(tmp_path / "x.npz")]) == 2
