"""Closed-form arm angles (paper 002, II-E) and the monocular path over robot commands."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.robots import load_robot
from lfdkit.robots.arm_angles import ArmAngles
from lfdkit.vision.render import TRACKED


@pytest.mark.parametrize("name", ["hoap2", "nao"])
def test_arm_angles_invert_mujoco_forward_kinematics(name):
    """Random in-limit arm angles -> MuJoCo FK -> link directions -> the solver: one of its four sets is
    the original (to 1e-9 rad) and every set reproduces the directions."""
    robot = load_robot(name)
    rng = np.random.default_rng(1)
    for side in ("left", "right"):
        arm, names = ArmAngles(robot, side), robot.mapping["arms"][side]
        q = rng.uniform(arm.lower, arm.upper, (100, 4))
        Q = np.zeros((100, robot.n_joints))
        Q[:, robot.joint_index(arm.joints)] = q
        s, e, w = np.moveaxis(robot.fk(Q, [names["shoulder"], names["elbow"], names["wrist"]]), 1, 0)
        sets = arm.solve(e - s, w - e)
        assert sets.shape == (100, 4, 4)
        assert np.abs(sets - q[:, None]).max(axis=2).min(axis=1).max() < 1e-9
        u, f = arm.directions(sets)
        unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
        np.testing.assert_allclose(u, np.broadcast_to(unit(e - s)[:, None], u.shape), atol=1e-9)
        np.testing.assert_allclose(f, np.broadcast_to(unit(w - e)[:, None], f.shape), atol=1e-9)
        assert arm.within_limits(sets).any(axis=1).all()


def test_roll_damping_only_near_a_straight_elbow():
    robot = load_robot("hoap2")
    arm = ArmAngles(robot, "right")
    q = np.array([[0.3, -0.4, 1.0, -0.05], [0.3, -0.4, 1.0, -1.5]])  # nearly straight / bent elbow
    u, f = arm.directions(q)
    exact, damped = arm.solve(u, f), arm.solve(u, f, roll_damping=0.4)
    k = np.abs(exact - q[:, None]).max(axis=2).argmin(axis=1)
    roll = damped[np.arange(2), k, 2]
    assert abs(roll[0] - arm.rest[2]) < 0.02 * abs(1.0 - arm.rest[2]) + 1e-9  # pulled to rest
    assert abs(roll[1] - 1.0) < 0.1  # bent 1.5 rad: weight 0.93
    np.testing.assert_allclose(damped[..., :2], exact[..., :2])  # the shoulder is not touched


def _pose(forearm: np.ndarray) -> np.ndarray:
    """A person facing the camera 3 m away (camera coordinates, x right, y up, z toward the camera), the
    right upper arm hanging, its forearm along ``forearm``; the left arm hanging straight."""
    P = {"head": (0, 0.25), "neck": (0, 0), "l_shoulder": (0.17, -0.02), "r_shoulder": (-0.17, -0.02),
         "l_elbow": (0.19, -0.3), "l_wrist": (0.2, -0.55), "r_elbow": (-0.19, -0.3),
         "l_hip": (0.1, -0.5), "r_hip": (-0.1, -0.5), "l_knee": (0.1, -0.92), "r_knee": (-0.1, -0.92),
         "l_ankle": (0.1, -1.34), "r_ankle": (-0.1, -1.34)}  # fmt: skip
    X = {n: np.array([x, y, -3.0]) for n, (x, y) in P.items()}
    X["r_wrist"] = X["r_elbow"] + 0.25 * forearm / np.linalg.norm(forearm)
    X["pelvis"] = 0.5 * (X["l_hip"] + X["r_hip"])
    return np.array([X[n] for n in TRACKED + ["pelvis"]])


def test_candidates_beyond_the_joint_limits_are_pruned():
    """A forearm bent forward (toward the camera) is a HOAP-2 elbow flexion; bent backward it would need
    the elbow to bend the wrong way: no angle set of that candidate is within the limits."""
    from lfdkit.robots.arm_commands import arm_solvers as _arms
    from lfdkit.robots.arm_commands import candidate_commands

    robot = load_robot("hoap2")
    arms = _arms(robot)
    C = np.stack([_pose(np.array([0.0, -0.5, 1.0])), _pose(np.array([0.0, -0.5, -1.0]))])
    cmd, valid, excess = candidate_commands(C, arms, robot, tol=0.05, names=TRACKED + ["pelvis"])
    assert cmd.shape == (2, 16, 8) and valid.shape == excess.shape == (2, 16)
    assert valid[0].any() and not valid[1].any() and excess[1].min() > 0.5
    q = cmd[0][valid[0]][0]
    u, f = arms[1].directions(q[4:])  # the right arm's forearm: down and forward in the robot's frame
    assert f[0] > 0.6 and f[2] < -0.3


def test_track_with_a_robot_gives_smooth_commands_within_limits():
    """A procedural wave filmed in the suit, tracked with HOAP-2's angles: every command within the
    limits, the trajectory's arms = the path, the robot waves with the person's hand, and the path about
    as smooth as each frame's best candidate alone and far smoother than a random in-limit choice."""
    from lfdkit.systems.monocular import robot_trajectory, track
    from tests.conftest import suit_wave

    r, frames, suit = suit_wave()
    robot = load_robot("hoap2")
    res = track(frames, suit, robot=robot, smooth3d=0)  # the path search itself, before any smoothing
    assert res["frames_beyond_limits"] == 0 and 0.5 < res["pruned_fraction"] < 1.0
    assert 1 <= res["commands_per_frame"] < 256
    traj, alone = robot_trajectory(res, robot), robot_trajectory(res, robot, which="best")
    assert robot.limit_violations(traj.positions) == 0 and robot.limit_violations(alone.positions) == 0
    idx = [traj.joints.index(n) for n in res["arm_joints"]]
    np.testing.assert_allclose(traj.positions[:, idx], res["arm_commands"])
    # the person waves with the right hand (above the left in most frames): so does the robot, not mirrored
    J = r.truth()["joints3d"]
    person = J[:, TRACKED.index("r_wrist"), 2] > J[:, TRACKED.index("l_wrist"), 2] + 0.1
    q = np.tile(robot.neutral, (traj.n_frames, 1))
    q[:, robot.joint_index(traj.joints)] = traj.positions
    W = robot.fk(q, ["r_wrist", "l_wrist"])
    assert person.mean() > 0.5 and (W[person, 0, 2] > W[person, 1, 2]).mean() > 0.9
    # the path's own cost: about as smooth as each frame's best candidate alone on this short clip (the
    # paper's beam is not exact: 1.5 % rougher here; 4 % / 50 % smoother on the CMU wave / walk, see the
    # benchmark), far smoother than choosing at random among the in-limit angle sets
    step = lambda q: np.linalg.norm(np.diff(q, axis=0), axis=1).sum()  # noqa: E731
    assert step(res["arm_commands"]) <= 1.02 * step(res["best_arm_commands"])
    assert step(res["arm_commands"]) < 0.8 * _random_path_step(frames, suit, robot)


def _random_path_step(frames, suit, robot) -> float:
    """The summed command step of a random choice among each frame's in-limit angle sets (mean of 20)."""
    from lfdkit.robots.arm_commands import arm_solvers as _arms
    from lfdkit.robots.arm_commands import candidate_commands
    from lfdkit.systems.monocular import track
    from lfdkit.vision.lift import BodyProportions, lift
    from lfdkit.vision.render import focal_px

    arms, rng = _arms(robot), np.random.default_rng(0)
    sets = []
    for p in track(frames, suit)["poses2d"]:
        cmd, valid, _ = candidate_commands(lift(p, TRACKED, BodyProportions(), focal_px(45.0, 120), (80, 60)), arms, robot, names=TRACKED + ["pelvis"])
        sets.append(cmd[valid])
    steps = [np.linalg.norm(np.diff([s[rng.integers(len(s))] for s in sets], axis=0), axis=1).sum() for _ in range(20)]
    return float(np.mean(steps))


def test_arm_commands_of_an_unseen_wrist_come_from_its_stand_in():
    """A wrist out of view in the middle frames: its arm's commands are those of the stand-in pose (the
    last seen forearm), finite and within the limits, and equal the seen frames' where the pose holds."""
    from lfdkit.systems.monocular import lift_sequence
    from lfdkit.vision.lift import BodyProportions

    base = {"head": (160, 40), "neck": (160, 60), "l_shoulder": (175, 62), "r_shoulder": (145, 62),
            "l_elbow": (180, 80), "r_elbow": (140, 80), "l_wrist": (182, 98), "r_wrist": (138, 98),
            "l_hip": (168, 110), "r_hip": (152, 110), "l_knee": (169, 140), "r_knee": (151, 140),
            "l_ankle": (170, 170), "r_ankle": (150, 170)}  # fmt: skip
    P = np.array([[base[n] for n in TRACKED]], float).repeat(10, 0)
    w = TRACKED.index("r_wrist")
    P[4:7, w] = np.nan
    robot = load_robot("nao")
    out = lift_sequence([p[None] for p in P], BodyProportions(), 290.0, (160.0, 120.0), smooth=0.0, robot=robot)
    q = out["arm_commands"]
    assert out["missing"][:, w].sum() == 3 and np.isfinite(q).all()
    lo, hi = robot.lower[robot.joint_index(out["arm_joints"])], robot.upper[robot.joint_index(out["arm_joints"])]
    assert ((q >= lo - 1e-12) & (q <= hi + 1e-12)).all()
    np.testing.assert_allclose(q[5], q[3], atol=1e-6)  # the held forearm: the same angles


def test_an_arm_of_another_layout_is_refused_clearly():
    from lfdkit.errors import ModelFileError

    with pytest.raises(ModelFileError, match="upper-arm roll"):
        ArmAngles(load_robot("jaco"), "right")  # JACO: shoulder, shoulder, elbow, ...
