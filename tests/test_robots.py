"""Robot layer: published dimensions, IK, retargeting of real walks, trajectories, replay, bad input."""

from __future__ import annotations

import json
import os
import warnings

import numpy as np
import pytest

from lfdkit.cli import main
from lfdkit.errors import DataError, InvalidArgument, LfdError, ParseError
from lfdkit.motion.io import load_motion
from lfdkit.motion.synth import synth
from lfdkit.robots import JointTrajectory, load_robot
from lfdkit.robots.ik import IKSolver, IKTask
from lfdkit.robots.retarget import retarget

os.environ.setdefault("MUJOCO_GL", "egl")


def _dist(r, a, b, q=None):
    r.forward(q)
    return float(np.linalg.norm(r.frame_pos(a) - r.frame_pos(b)))


def test_nao_dimensions_match_published():
    r = load_robot("nao")
    assert _dist(r, "l_shoulder", "l_elbow") == pytest.approx(np.hypot(0.105, 0.015), abs=1e-9)
    assert _dist(r, "l_elbow", "l_wrist") == pytest.approx(0.05595, abs=1e-9)
    assert _dist(r, "r_shoulder", "r_wrist", np.zeros(r.n_joints)) == pytest.approx(np.hypot(0.105 + 0.05595, 0.015))
    assert _dist(r, "l_hip", "l_knee") == pytest.approx(0.100, abs=1e-9)
    assert _dist(r, "l_knee", "l_ankle") == pytest.approx(0.1029, abs=1e-9)
    assert _dist(r, "l_shoulder", "r_shoulder") == pytest.approx(0.196, abs=1e-9)
    r.forward(np.zeros(r.n_joints))
    assert r.frame_pos("l_ankle")[2] - r.frame_pos("l_sole")[2] == pytest.approx(0.04519, abs=1e-9)
    assert r.mass == pytest.approx(5.305, abs=0.02)
    assert r.info()["dof"] == 25 and r.n_joints == 26  # HipYawPitch joints are coupled


def test_hoap2_dimensions_match_published():
    r = load_robot("hoap2")
    z = np.zeros(r.n_joints)
    assert _dist(r, "l_hip", "l_knee", z) == pytest.approx(0.100, abs=1e-9)
    assert _dist(r, "l_knee", "l_ankle", z) == pytest.approx(0.100, abs=1e-9)
    r.forward(z)
    assert r.frame_pos("l_hip")[2] - r.frame_pos("l_sole")[2] == pytest.approx(0.235, abs=1e-9)
    assert _dist(r, "l_shoulder", "l_elbow", z) == pytest.approx(0.101, abs=1e-9)
    assert _dist(r, "l_hip", "r_hip", z) == pytest.approx(0.078, abs=1e-9)
    assert r.mass == pytest.approx(7.16, abs=0.01) and r.info()["dof"] == 25


def test_jaco_dimensions():
    r = load_robot("jaco")
    assert _dist(r, "shoulder", "elbow") == pytest.approx(0.41, abs=1e-3)
    assert r.n_joints == 6 and np.all(np.isfinite(r.lower))
    r.forward(np.zeros(6))
    assert r.frame_pos("shoulder")[2] == pytest.approx(0.2755, abs=1e-3)


@pytest.mark.parametrize(
    "name, frame, joints", [("jaco", "ee", None), ("nao", "r_hand_ee", "right"), ("hoap2", "l_hand_ee", "left")]
)
def test_ik_reaches_reachable_targets_within_limits(name, frame, joints):
    r = load_robot(name)
    arm = r.mapping["arms"][joints] if joints else r.mapping["arms"]["right"]
    ik = IKSolver(r, [IKTask(frame)], joints=arm["joints"], velocity_limits=False, tol=1e-5, posture_cost=1e-6)
    rng = np.random.default_rng(0)
    idx = r.joint_index(arm["joints"])

    def sample():
        q = r.neutral.copy()
        q[idx] = rng.uniform(np.maximum(r.lower[idx], -3), np.minimum(r.upper[idx], 3))
        return q

    for _ in range(25):
        target = r.fk(sample(), [frame])[0]
        err = np.inf
        for attempt in range(4):  # a limit can block the way from one start: restart from random poses
            ik.reset(None if attempt == 0 else r.qpos(sample()))
            qj = r.joints_of(ik.solve({frame: target}, 1.0, iterations=300))
            assert r.limit_violations(qj) == 0
            err = np.linalg.norm(r.fk(qj, [frame])[0] - target)
            if err < 1e-3:
                break
        assert err < 1e-3


@pytest.fixture(scope="module")
def walk_nao(cmu_dir):
    return retarget(load_motion(cmu_dir / "asfamc/35/35_01.amc"), load_robot("nao"))


def test_retargeted_cmu_walk(walk_nao):
    m = walk_nao.metrics
    assert m["joint_limit_violations"] == 0 and m["velocity_limit_violations"] == 0
    assert m["foot_penetration_m"] < 0.01
    assert m["key_position_error_m"] < 0.02
    traj = walk_nao.trajectory
    r = load_robot("nao")
    soles = r.fk(traj.positions, ["l_sole", "r_sole"], traj.base_pos, traj.base_quat)
    lifted = soles[..., 2] > 0.008
    assert lifted[:, 0].any() and lifted[:, 1].any()
    assert np.mean(lifted[:, 0] & lifted[:, 1]) < 0.05  # never both feet up for long: the feet alternate
    changes = np.sum(np.diff(lifted[:, 0].astype(int)) == 1)
    assert changes >= 2  # the left foot lifts in more than one stride
    # the robot walks forward as the human does, scaled
    assert np.linalg.norm(traj.base_pos[-1, :2] - traj.base_pos[0, :2]) > 0.5


@pytest.mark.parametrize("robot", ["hoap2", "humanoid_cmu"])
def test_retarget_other_humanoids(cmu_dir, robot):
    res = retarget(load_motion(cmu_dir / "asfamc/35/35_05.amc"), load_robot(robot))
    assert res.metrics["joint_limit_violations"] == 0 and res.metrics["foot_penetration_m"] < 0.01


@pytest.mark.parametrize("robot", ["jaco", "nao"])
def test_arm_mode_follows_the_wrist(robot):
    r = load_robot(robot)
    res = retarget(synth("push_forward", 1), r, mode="arm")
    assert res.metrics["joint_limit_violations"] == 0
    assert res.metrics["key_position_error_m"] < 0.02
    ee = r.mapping["arms"]["right"]["end_effector"]
    path = res.targets[ee]
    assert np.ptp(path[:, 0]) > 0.1  # the pushing motion moves the end effector forward


@pytest.mark.parametrize("kind", ["reach_top", "reach_side", "wave"])
def test_arm_ik_start_picks_the_elbow_branch(kind):
    """From JACO's folded neutral pose the warm-started IK stays on an elbow branch that cannot reach
    from the top (0.14-0.21 m short); an ``ik_start`` in the arm mapping puts it on one that tracks
    every kind."""
    r = load_robot("jaco")
    assert r.mapping.arms["right"].ik_start == (0.0, 2.9, 1.5, 0.0, 1.0, 0.0)  # JACO ships one
    assert retarget(synth(kind, 999), r, mode="arm").metrics["key_position_error_m"] < 0.01
    if kind == "reach_top":  # the reason for ik_start, measured: from the neutral pose
        mp = r.mapping.to_json()
        del mp["arms"]["right"]["ik_start"]
        r2 = load_robot("jaco", mp)
        assert r2.mapping.arms["right"].ik_start is None
        assert retarget(synth(kind, 999), r2, mode="arm").metrics["key_position_error_m"] > 0.05


def test_bad_ik_start_is_refused_when_the_robot_loads():
    mp = load_robot("jaco").mapping.to_json()
    mp["arms"]["right"]["ik_start"] = [0.0, 2.0]
    with pytest.raises(InvalidArgument, match="arms.right.ik_start' must list one angle"):
        load_robot("jaco", mp)


def test_trajectory_round_trips(walk_nao, tmp_path):
    t = walk_nao.trajectory
    for ext in (".npz", ".json", ".csv"):
        t.save(tmp_path / f"t{ext}")
        t2 = JointTrajectory.load(tmp_path / f"t{ext}")
        atol = 0 if ext != ".csv" else 1e-6
        np.testing.assert_allclose(t2.positions, t.positions, atol=atol)
        np.testing.assert_allclose(t2.base_pos, t.base_pos, atol=atol if ext == ".csv" else 0)
        assert t2.joints == t.joints and t2.fps == pytest.approx(t.fps, rel=1e-6)
    z = np.load(tmp_path / "t.npz", allow_pickle=False)
    assert {"positions", "joints", "fps"} <= set(z.files)
    t.save(tmp_path / "t.yaml")
    y = (tmp_path / "t.yaml").read_text().splitlines()
    assert y[0] == f"# lfdkit.trajectory robot=nao fps={t.fps:g}"  # a YAML comment: the message is unchanged
    assert y[4] == "joint_names:" and y[5] == f"- {t.joints[0]}"
    assert sum(1 for ln in y if ln.startswith("- positions: [")) == t.n_frames
    assert "time_from_start: {sec: 1, nanosec: 0}" in "\n".join(y)
    # the ROS 2 YAML reads back, with the floating base from its MultiDOFJointTrajectory beside it
    b = (tmp_path / "t.base.yaml").read_text()
    assert "joint_names:\n- base" in b and b.count("- transforms: [{translation:") == t.n_frames
    t3 = JointTrajectory.load(tmp_path / "t.yaml")
    assert t3.robot == "nao" and t3.joints == t.joints and t3.fps == t.fps
    np.testing.assert_allclose(t3.positions, t.positions, atol=5e-7)
    np.testing.assert_allclose(t3.base_pos, t.base_pos, atol=5e-7)
    np.testing.assert_allclose(t3.base_quat, t.base_quat, atol=5e-8)
    # a YAML without the lfdkit comment (from ros2 topic echo): the rate from time_from_start
    (tmp_path / "r.yaml").write_text("\n".join(y[1:]) + "\n")
    t4 = JointTrajectory.load(tmp_path / "r.yaml")
    assert t4.robot is None and t4.fps == pytest.approx(t.fps) and t4.base_pos is None
    (tmp_path / "bad.yaml").write_text("joint_names: [a]\npoints: [\n")
    with pytest.raises(ParseError, match="bad.yaml:.*not valid YAML"):
        JointTrajectory.load(tmp_path / "bad.yaml")
    (tmp_path / "empty.yaml").write_text("joint_names: [a]\npoints: []\n")
    with pytest.raises(ParseError, match="no points"):
        JointTrajectory.load(tmp_path / "empty.yaml")


def test_physics_standing_is_stable():
    for name in ("nao", "hoap2"):
        r = load_robot(name)
        T = 60
        tr = JointTrajectory(
            np.tile(np.zeros(r.n_joints), (T, 1)),
            r.joints,
            30.0,
            name,
            np.tile(r.qpos(np.zeros(r.n_joints))[:3], (T, 1)),
            np.tile([1.0, 0, 0, 0], (T, 1)),
        )
        from lfdkit.robots.sim import replay_physics

        assert not replay_physics(r, tr)["fell"]


def test_render_and_replay_cli(walk_nao, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    walk_nao.trajectory.save(tmp_path / "w.npz")
    try:
        rc = main(
            [
                "replay",
                str(tmp_path / "w.npz"),
                "--robot",
                "nao",
                "--out",
                str(tmp_path / "w.mp4"),
                "--size",
                "160x120",
                "--report",
                str(tmp_path / "r.json"),
            ]
        )
    except LfdError as e:  # pragma: no cover - machines without a GL backend
        pytest.skip(f"no offscreen rendering here: {e}")
    if rc != 0:
        pytest.skip("no offscreen rendering here")
    assert (tmp_path / "w.mp4").stat().st_size > 1000
    assert main(["replay", str(tmp_path / "w.npz"), "--robot", "hoap2", "--out", str(tmp_path / "x.mp4")]) == 2


def test_unknown_robot_lists_valid():
    with pytest.raises(InvalidArgument, match="built-in robots: jaco, nao, hoap2, humanoid_cmu"):
        load_robot("r2d2")


def test_malformed_and_wrong_mappings(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x", "kind": "arm",, }')
    with pytest.raises(LfdError, match=r"bad.json:1: not valid JSON"):
        load_robot("nao", bad)
    from lfdkit.robots.catalog import _builtin_mapping

    mp = _builtin_mapping("nao")
    mp["frames"]["l_wrist"] = "no_such_site"
    with pytest.raises(
        InvalidArgument, match=r"field 'frames.l_wrist' names 'no_such_site', which is not a site or body"
    ):
        load_robot("nao", mp)
    mp = _builtin_mapping("nao")
    del mp["feet"]
    with pytest.raises(InvalidArgument, match="field 'feet' is missing"):
        load_robot("nao", mp)
    mp = _builtin_mapping("jaco")
    mp["arms"]["right"]["joints"] = ["joint_9"]
    with pytest.raises(InvalidArgument, match="names joint 'joint_9'"):
        load_robot("jaco", mp)
    mp = _builtin_mapping("jaco")
    mp["arms"]["right"]["ik_start"] = [0.0, 2.9]
    with pytest.raises(InvalidArgument, match=r"field 'arms.right.ik_start' must list one angle"):
        load_robot("jaco", mp)


URDF = """<robot name="tiny">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision>
    <visual><geometry><mesh filename="missing/base.stl"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.02" length="0.2"/></geometry></collision>
    <collision><geometry><mesh filename="missing/arm.stl"/></geometry></collision>
    <inertial><mass value="0.5"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.05"/>
    <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""


def test_urdf_with_missing_meshes_falls_back(tmp_path):
    (tmp_path / "tiny.urdf").write_text(URDF)
    mp = {
        "name": "tiny",
        "kind": "arm",
        "frames": {},
        "arms": {
            "right": {"joints": ["j1"], "shoulder": "world", "elbow": "arm", "wrist": "arm", "end_effector": "arm"}
        },
    }
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = load_robot(str(tmp_path / "tiny.urdf"), mp)
    assert r.joints == ["j1"] and any("mesh files missing" in str(x.message) for x in w)
    with pytest.raises(InvalidArgument, match="needs a mapping"):
        load_robot(str(tmp_path / "tiny.urdf"))


def test_motion_without_needed_joints():
    from lfdkit.motion import Motion

    m = Motion(np.zeros((5, 2, 3)), ["a", "b"], 30.0)
    with pytest.raises(InvalidArgument, match="lacks landmarks the mapping needs"):
        retarget(m, load_robot("nao"))


def test_trajectory_for_another_robot(walk_nao):
    with pytest.raises(DataError, match="is for robot 'nao', not 'hoap2'"):
        load_robot("hoap2").check_trajectory(walk_nao.trajectory)


def test_batch_reports_failures_without_stopping(cmu_dir, tmp_path, capsys):
    d = tmp_path / "clips"
    d.mkdir()
    (d / "35_01.amc").write_bytes((cmu_dir / "asfamc/35/35_01.amc").read_bytes())
    (d / "35.asf").write_bytes((cmu_dir / "asfamc/35/35.asf").read_bytes())
    (d / "broken.bvh").write_text("HIERARCHY\nROOT x\n{\n")
    rc = main(
        [
            "retarget",
            str(d),
            "--robot",
            "hoap2",
            "--out-dir",
            str(tmp_path / "out"),
            "--workers",
            "2",
            "--quiet",
            "--report",
            str(tmp_path / "b.json"),
        ]
    )
    assert rc == 0
    rep = json.loads((tmp_path / "b.json").read_text())
    assert rep["metrics"]["clips"] == 2 and rep["metrics"]["failed"] == 1
    out = capsys.readouterr().out
    assert "FAILED" in out and "35_01.amc" in out
    assert (tmp_path / "out/35_01.npz").exists()


def test_cli_robots_list_show(capsys):
    assert main(["robots", "list", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["name"] for r in rows} == {"jaco", "nao", "hoap2", "humanoid_cmu", "g1"}
    assert main(["robots", "show", "nao", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    j = {x["name"]: x for x in info["joints"]}
    assert j["LElbowRoll"]["lower"] == pytest.approx(np.deg2rad(-88.5)) and j["LElbowRoll"]["upper"] == pytest.approx(
        np.deg2rad(-2)
    )


def test_cli_retarget_report(cmu_dir, tmp_path):
    rc = main(
        [
            "retarget",
            str(cmu_dir / "bvh/141_16.bvh"),
            "--robot",
            "jaco",
            "--mode",
            "arm",
            "--out",
            str(tmp_path / "t.npz"),
            "--report",
            str(tmp_path / "r.json"),
        ]
    )
    assert rc == 0
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["system"] == "retarget" and {
        "frames",
        "fps",
        "joint_limit_violations",
        "max_joint_velocity",
        "key_position_error_m",
    } <= set(rep["metrics"])


@pytest.mark.slow  # a local Ray cluster starts in about a minute; the batch logic runs in the process engine's tests
def test_batch_on_local_ray(cmu_dir, tmp_path):
    pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'lfdkit[ray]'")
    from lfdkit.robots.batch import retarget_batch

    res = retarget_batch(
        [cmu_dir / "bvh/141_16.bvh", tmp_path / "missing.bvh"],
        "jaco",
        tmp_path / "out",
        engine="ray",
        workers=2,
        progress=False,
        mode="arm",
    )
    import ray

    ray.shutdown()
    assert [r["ok"] for r in res] == [True, False]
    assert (tmp_path / "out/141_16.npz").exists() and "no such file" in res[1]["error"]


def test_side_by_side_video(cmu_dir, tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    try:
        rc = main(
            [
                "retarget",
                str(cmu_dir / "bvh/141_16.bvh"),
                "--robot",
                "nao",
                "--out",
                str(tmp_path / "t.npz"),
                "--video",
                str(tmp_path / "v.mp4"),
            ]
        )
    except LfdError as e:  # pragma: no cover
        pytest.skip(f"no offscreen rendering here: {e}")
    assert rc == 0
    import imageio.v2 as imageio

    frame = imageio.get_reader(tmp_path / "v.mp4").get_data(10)
    assert frame.shape == (240, 640, 3)  # human skeleton | robot


def test_arm_ik_leaves_out_couplings_of_frozen_joints():
    """NAO's HipYawPitch coupling is not part of an arm-only QP (it cannot change the solution): same
    joint angles as with it; a full-body solver keeps it."""
    import mink

    nao = load_robot("nao")
    arm = nao.mapping["arms"]["right"]
    ee = arm["end_effector"]
    lean = IKSolver(nao, [IKTask(ee)], joints=arm["joints"], iterations=2, tol=0)
    ref = IKSolver(nao, [IKTask(ee)], joints=arm["joints"], iterations=2, tol=0)
    ref.extra.append(mink.EqualityConstraintTask(nao.model, cost=100.0))
    assert len(lean.extra) == 1 and len(IKSolver(nao, [IKTask(ee)]).extra) == 2
    x0 = nao.fk(np.array([nao.neutral]), [ee])[0, 0]
    for k in range(20):
        target = {ee: x0 + 0.05 * np.array([np.sin(k / 5), 0.0, np.cos(k / 5)])}
        np.testing.assert_allclose(lean.solve(target), ref.solve(target), atol=1e-12)
