"""Self-collision avoidance in the IK (robots.collision_limit): a hand driven into a hip, feet crossing."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lfdkit.robots import load_robot
from lfdkit.robots.ik import IKSolver, IKTask
from lfdkit.robots.quality import DEEP_M, retarget_quality, self_contact_pairs

ARM = ["RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw"]
LEG = ["LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch", "LAnkleRoll"]


@pytest.fixture(scope="module")
def nao():
    return load_robot("nao")


def _deepest(robot, qpos: np.ndarray) -> float:
    """The deepest self-contact (m) of one pose, over the pairs the quality figures count."""
    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(m, d)
    ft = np.empty(6)
    return max(0.0, *(-mujoco.mj_geomDistance(m, d, a, b, 0.1, ft) for a, b in self_contact_pairs(robot)))


def _drive(robot, frame: str, joints: list[str], target: np.ndarray, pairs, steps: int = 60) -> np.ndarray:
    """Track ``target`` for ``frame`` moving only ``joints`` at 30 Hz from the neutral pose: (steps, nq)."""
    ik = IKSolver(robot, [IKTask(frame)], joints=joints, velocity_limits=True, collision_pairs=pairs, iterations=2)
    ik.reset()
    return np.stack([ik.solve({frame: target}, 1 / 30) for _ in range(steps)])


def _arm_in_hip(robot) -> np.ndarray:
    """Where the right wrist is with the arm swung down and in through the thigh (the quality test's pose)."""
    q = robot.neutral.copy()
    q[robot.joint_index(["RShoulderPitch", "RShoulderRoll", "RElbowRoll"])] = [1.5, 0.3, 0.05]
    robot.forward(q)
    return robot.frame_pos("r_wrist").copy()


def test_a_hand_driven_into_the_hip_stays_out(nao):
    target = _arm_in_hip(nao)
    free = _drive(nao, "r_wrist", ARM, target, ())
    assert _deepest(nao, free[-1]) > DEEP_M  # without the limit the hand goes in
    kept = _drive(nao, "r_wrist", ARM, target, self_contact_pairs(nao, min_chain_joints=3))
    assert max(_deepest(nao, q) for q in kept) < 2e-3
    assert retarget_quality(nao, kept, 30.0).self_contact_frames == 0
    nao.forward(nao.joints_of(kept[-1]))
    assert np.linalg.norm(nao.frame_pos("r_wrist") - target) > 0.01  # it stopped short, as it must


def test_a_foot_stepping_onto_the_other_stays_beside_it(nao):
    """NAO's feet are boxes: box on box closes slowly under a bound that only stops closing (the nearest
    direction flips between the top and the side); pushed back out they stay apart."""
    nao.forward(nao.neutral)
    target = nao.frame_pos("r_ankle") + [0.0, 0.02, 0.0]  # the left ankle 2 cm beside the right's centre
    free = _drive(nao, "l_ankle", LEG, target, ())
    assert _deepest(nao, free[-1]) > DEEP_M
    kept = _drive(nao, "l_ankle", LEG, target, self_contact_pairs(nao, min_chain_joints=3))
    assert max(_deepest(nao, q) for q in kept) < 2e-3


def test_the_distance_cache_asks_less_and_changes_nothing(nao):
    """Frame to frame most pairs are far: the cache skips them, and the solution is the one asking all."""
    from lfdkit.robots.collision_limit import SelfCollisionLimit

    target = _arm_in_hip(nao)
    pairs = self_contact_pairs(nao, min_chain_joints=3)

    def run(cache: bool) -> tuple[np.ndarray, int]:
        ik = IKSolver(nao, [IKTask("r_wrist")], joints=ARM, collision_pairs=pairs, iterations=2)
        lim = ik._collision[0]
        assert isinstance(lim, SelfCollisionLimit)
        if not cache:
            lim._bounds = lambda data: np.full(len(pairs), -np.inf)  # every pair asked every time
        ik.reset()
        return np.stack([ik.solve({"r_wrist": target}, 1 / 30) for _ in range(30)]), lim.queries

    (cached, asked), (every, all_asked) = run(True), run(False)
    assert all_asked == 30 * 2 * len(pairs) and asked < all_asked / 3
    np.testing.assert_allclose(cached, every, atol=1e-9)
