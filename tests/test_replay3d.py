"""3-D replays (viz.replay3d, ``--rerun``): read back with rerun's reader, the robot's bodies, people, points
and the latent trajectory are on the frame timeline, one row per frame; bad input is refused."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import DataError, InvalidArgument
from lfdkit.robots import load_robot
from lfdkit.viz.replay3d import Replay3D, stretch
from tests.rrd import check_replay, entities


def test_a_replay_holds_every_stream_per_frame(tmp_path):
    robot = load_robot("nao")
    T = 25
    q = np.array([robot.qpos(robot.neutral + 0.01 * t) for t in range(T)])
    people = np.random.default_rng(0).normal(size=(T, 4, 3))
    with Replay3D(tmp_path / "r.rrd", T, 30.0) as rp:
        rp.robot(robot, q)
        rp.skeleton("human", people, [(0, 1), (1, 2), (2, 3)])
        targets = np.zeros((T, 2, 3))
        targets[3, 1] = np.nan  # a missing target is not drawn, the frame is still there
        rp.points("targets", targets)
        rp.latent(np.random.default_rng(1).normal(size=(T, 2)))
    m = robot.model
    n_bodies = len({int(m.geom_bodyid[g]) for g in range(m.ngeom) if Replay3D._visible(m, g)})
    assert n_bodies > 10
    check_replay(tmp_path / "r.rrd", T, robot_bodies=n_bodies,
                 expect=("/human/joints", "/human/bones", "/targets", "/latent/path", "/latent/now"))  # fmt: skip
    rows, static = entities(tmp_path / "r.rrd")
    assert "/human/bones" in static  # its colour and width, once


def test_bad_replays_are_refused(tmp_path):
    robot = load_robot("jaco")
    with pytest.raises(InvalidArgument, match=r"\.rrd"):
        Replay3D(tmp_path / "r.mp4", 10, 30.0)
    with pytest.raises(InvalidArgument, match="frames"):
        Replay3D(tmp_path / "r.rrd", 0, 30.0)
    rp = Replay3D(tmp_path / "r.rrd", 10, 30.0)
    with pytest.raises(DataError, match="9 frames for a replay of 10"):
        rp.points("p", np.zeros((9, 3)))
    with pytest.raises(DataError, match="columns"):
        rp.robot(robot, np.zeros((10, robot.model.nq + 1)))
    with pytest.raises(DataError, match=r"\(T, J, 3\)"):
        rp.skeleton("h", np.zeros((10, 3)), [])
    rp.save()


def test_stretch_keeps_the_ends():
    a = np.arange(10)
    assert stretch(a, 10) is a or np.array_equal(stretch(a, 10), a)
    s = stretch(a, 19)
    assert len(s) == 19 and s[0] == 0 and s[-1] == 9 and np.all(np.diff(s) >= 0)
