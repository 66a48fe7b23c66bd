"""robots.frame_tasks: the stacked frame tasks give mink's QP objective and the same IK solution."""

from __future__ import annotations

import importlib

import mink
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lfdkit.robots import load_robot
from lfdkit.robots.frame_tasks import FrameTasks

FRAMES = [
    ("r_wrist", 1.0, 0.2),
    ("l_wrist", 1.0, 0.0),
    ("r_ankle", 2.0, 1.0),
    ("head_site", 0.5, 0.3),
    ("pelvis_site", 1.0, 1.0),
]


def _setup(native: bool, monkeypatch):
    ft = importlib.import_module("lfdkit.robots.frame_tasks")
    if not native:
        monkeypatch.setattr(ft, "_native", None)
    robot = load_robot("nao")
    rng = np.random.default_rng(3)
    conf = mink.Configuration(robot.model)
    q = robot.qpos(robot.neutral)
    q[robot._qadr_arr] += rng.uniform(-0.3, 0.3, robot.n_joints)
    q[robot._qadr_arr] = np.clip(q[robot._qadr_arr], robot.lower, robot.upper)
    conf.update(q)
    kinds = [robot.frame_id(f)[0] for f, _, _ in FRAMES]
    P = np.array(
        [conf.get_transform_frame_to_world(f, k).translation() for (f, _, _), k in zip(FRAMES, kinds, strict=True)]
    )
    P += rng.normal(0, 0.05, P.shape)  # targets a few cm and degrees away, as between frames of a motion
    R = Rotation.from_rotvec(rng.normal(0, 0.3, (len(FRAMES), 3))).as_matrix()
    ours = FrameTasks(robot.model, [(f, k) for (f, _, _), k in zip(FRAMES, kinds, strict=True)],
                      [c for _, c, _ in FRAMES], [o for _, _, o in FRAMES], lm_damping=1.0)  # fmt: skip
    ours.set_targets(P, R)
    theirs = []
    for (f, c, o), k, p, r in zip(FRAMES, kinds, P, R, strict=True):
        t = mink.FrameTask(f, k, position_cost=c, orientation_cost=o, lm_damping=1.0)
        t.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(r), p))
        theirs.append(t)
    return robot, conf, ours, theirs


@pytest.mark.parametrize("native", [True, False], ids=["compiled-lie-ops", "python-lie-ops"])
def test_objective_equals_minks_frame_tasks(native, monkeypatch):
    _, conf, ours, theirs = _setup(native, monkeypatch)
    solve_ik = importlib.import_module("mink.solve_ik")
    H1, c1 = solve_ik._compute_qp_objective(conf, [ours], 1e-4)
    H2, c2 = solve_ik._compute_qp_objective(conf, theirs, 1e-4)
    assert np.abs(H2).max() > 1.0 and np.abs(c2).max() > 1e-2  # a real problem, not zeros on both sides
    np.testing.assert_allclose(H1, H2, rtol=1e-9, atol=1e-9 * np.abs(H2).max())
    np.testing.assert_allclose(c1, c2, rtol=1e-9, atol=1e-9 * np.abs(c2).max())
    e1 = ours.compute_error(conf)
    e2 = np.concatenate([t.compute_error(conf) for t in theirs])
    np.testing.assert_allclose(e1, e2, atol=1e-12)


def test_ik_step_equals_minks(monkeypatch):
    robot, conf, ours, theirs = _setup(True, monkeypatch)
    limits = [mink.ConfigurationLimit(robot.model, gain=0.95)]
    v1 = mink.solve_ik(conf, [ours], 1 / 30, "daqp", damping=1e-4, limits=limits)
    v2 = mink.solve_ik(conf, theirs, 1 / 30, "daqp", damping=1e-4, limits=limits)
    assert np.abs(v2).max() > 0.1
    np.testing.assert_allclose(v1, v2, atol=1e-8)


def test_position_only_targets_have_identity_rotation():
    robot = load_robot("nao")
    t = FrameTasks(robot.model, [("r_wrist", robot.frame_id("r_wrist")[0])], [1.0], [0.0])
    t.set_targets(np.array([[0.1, 0.2, 0.3]]))
    np.testing.assert_array_equal(t._targets[0], [1, 0, 0, 0, 0.1, 0.2, 0.3])
