"""Paper 001 HRC tasks in MuJoCo physics: scene geometry, detection, closing, failure cases, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfdkit.errors import DataError, InvalidArgument
from lfdkit.motion.synth import ARM_ACTIONS, synth
from lfdkit.robots import load_robot
from lfdkit.systems import hrc
from lfdkit.systems.hyperspace import Hyperspace, paired_actions


@pytest.fixture(scope="module")
def jaco_model(tmp_path_factory):
    robot = load_robot("jaco")
    acts = paired_actions([synth(k, s) for k in ARM_ACTIONS for s in (1, 2)], robot)
    hs = Hyperspace(max_frames=300, grid_steps=5).fit(acts, robot)
    path = tmp_path_factory.mktemp("hrc") / "jaco.npz"
    hs.save(path)
    return robot, hs, path


def test_contact_frame_of_a_straight_push():
    t = np.linspace(0, 1, 50)[:, None]
    out = np.array([0.3, 0.1, 0.4]) * np.sin(np.pi * t)  # out and back along one direction
    f = hrc.contact_frame(out, np.array([0, 0, 1.0]), np.array([0, 0, 1.0]))
    np.testing.assert_allclose(f["e"], out[int(f["index"])])
    np.testing.assert_allclose(f["e"], [0.3, 0.1, 0.4], atol=1e-3)
    np.testing.assert_allclose(f["u"], np.array([0.3, 0.1, 0.4]) / np.linalg.norm([0.3, 0.1, 0.4]), atol=1e-6)
    R = np.column_stack([f["u"], f["v"], f["a"]])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)  # right-handed: MuJoCo quaternions need it


def test_repertoire_survives_save_load(jaco_model):
    robot, hs, path = jaco_model
    h2 = Hyperspace.load(path)
    assert set(h2.repertoire_) == set(ARM_ACTIONS)
    q = h2.action_joints("push_forward", robot)
    np.testing.assert_allclose(q, hs.action_joints("push_forward", robot))
    assert robot.limit_violations(q) == 0
    steps = np.abs(np.diff(q, axis=0)).max(0)
    assert np.all(steps <= robot.velocity_limits / 30.0 + 1e-9)
    with pytest.raises(InvalidArgument, match="no action 'juggle'"):
        hs.action_joints("juggle", robot)


@pytest.mark.parametrize("scenario", ["drawer", "closet", "cabinet"])
def test_each_compartment_is_detected_and_closed(jaco_model, scenario):
    robot, hs, _ = jaco_model
    res, _ = hrc.run_scenario(hs, robot, scenario, seed=1)
    assert res.detected == scenario and res.action == hrc.SCENARIOS[scenario][0]
    assert res.success, res.metrics()
    assert res.close_error <= (0.015 if scenario == "drawer" else np.deg2rad(5))
    i = list(res.timeline["names"]).index(scenario)
    opening = res.timeline["opening"][:, i]
    assert opening.max() > 0.5 * (0.08 if scenario == "drawer" else np.deg2rad(25))  # the human opened it
    assert 1.0 < res.time_to_close_s < 8.0


def test_a_scene_runs_twice_alike(jaco_model):
    """The human lets go by zeroing the compartments' actuator gains during a trial; the scene gets them
    back afterwards, so a second trial in the same scene opens the compartment as the first did."""
    robot, hs, _ = jaco_model
    paths = {name: hs.action_joints(name, robot) for name in hs.repertoire_}
    scene, _ = hrc.build_scene(robot, paths, rng=np.random.default_rng(0))
    gains = scene.model.actuator_gainprm.copy(), scene.model.actuator_biasprm.copy()
    runs = [hrc.run_task(scene, "drawer", paths, rng=np.random.default_rng(4), time_limit_s=3.0) for _ in range(2)]
    assert np.array_equal(scene.model.actuator_gainprm, gains[0])
    assert np.array_equal(scene.model.actuator_biasprm, gains[1])
    assert np.array_equal(runs[0].timeline["opening"], runs[1].timeline["opening"])


def test_wrong_action_does_not_close(jaco_model):
    """The scene is physical: a wave instead of the push leaves the drawer open, the push leaves the cabinet open."""
    robot, hs, _ = jaco_model
    paths = {n: hs.action_joints(n, robot) for n in hs.repertoire_}
    scene, _ = hrc.build_scene(robot, paths, rng=np.random.default_rng(0))
    res = hrc.run_task(scene, "drawer", dict(paths, push_forward=paths["wave"]), rng=np.random.default_rng(0))
    assert res.detected == "drawer" and not res.success and res.close_error > 0.05
    scene, _ = hrc.build_scene(robot, paths, rng=np.random.default_rng(0))
    res = hrc.run_task(scene, "cabinet", dict(paths, reach_top=paths["push_forward"]), rng=np.random.default_rng(0))
    assert res.detected == "cabinet" and not res.success and res.close_error > np.deg2rad(15)


def test_press_holds_the_push_point(jaco_model):
    """The servos lag at a push's turnaround; holding the command there (press_s) gets the pusher to the
    point the furniture was placed for."""
    robot, hs, _ = jaco_model
    paths = {n: hs.action_joints(n, robot) for n in hs.repertoire_}
    ee_site = robot.mapping["arms"]["right"]["end_effector"]
    f = hrc.contact_frame(robot.fk(paths["reach_side"], [ee_site])[:, 0], np.array([0, 0, 1.0]), np.array([0, 0, 1.0]))
    reach = {}
    for press in (0.0, 0.4):
        scene, _ = hrc.build_scene(robot, paths, rng=np.random.default_rng(2))
        res = hrc.run_task(scene, "closet", paths, rng=np.random.default_rng(2), press_s=press)
        reach[press] = float(np.max((res.timeline["ee"] - f["e"]) @ f["u"]))  # m past the push point
    # the closed face stands 1.5 cm short of the push point: pressing gets the pusher onto it
    assert reach[0.4] > reach[0.0] + 0.003 and reach[0.4] > -0.016, reach


def test_bad_inputs(jaco_model):
    robot, hs, _ = jaco_model
    with pytest.raises(InvalidArgument, match="unknown scenario"):
        hrc.run_scenario(hs, robot, "fridge")
    with pytest.raises(InvalidArgument, match="press_s"):
        hrc.run_scenario(hs, robot, "drawer", press_s=-1.0)
    with pytest.raises(DataError, match="trained for robot 'jaco'"):
        hrc.run_scenario(hs, load_robot("nao"), "drawer")
    paths = {"wave": hs.action_joints("wave", robot)}
    with pytest.raises(InvalidArgument, match="lacks the action"):
        hrc.build_scene(robot, paths, rng=np.random.default_rng(0))


def test_cli_run_with_video(jaco_model, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    from lfdkit.cli import main

    _, _, path = jaco_model
    rep, vid = tmp_path / "r.json", tmp_path / "v.mp4"
    assert main(["hrc", "run", "--model", str(path), "--scenario", "drawer", "--seed", "2", "--report", str(rep),
                 "--video", str(vid), "--size", "64x48", "--time-limit", "4"]) == 0  # fmt: skip
    m = json.loads(rep.read_text())["metrics"]
    assert m["success"] is True and m["action"] == "push_forward" and m["time_to_close_s"] < 4.0
    import imageio.v2 as imageio

    reader = imageio.get_reader(vid)
    assert reader.count_frames() == 120 and reader.get_data(0).shape == (48, 64, 3)  # 4 s at 30 fps
    assert main(["hrc", "run", "--model", str(path), "--scenario", "drawer", "--size", "big", "--video", "x.mp4"]) == 2
