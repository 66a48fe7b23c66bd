"""Paper 002, II: the suit renderer's ground truth, calibration, part and joint maps, lifting, path, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfdkit.errors import DataError, FormatError
from lfdkit.motion.ops import resample
from lfdkit.motion.synth import synth
from lfdkit.vision import PARTS, Detector, SuitModel, SuitRenderer, calibrate, joint_positions
from lfdkit.vision.render import TRACKED
from tests.conftest import CMU


@pytest.fixture(scope="module")
def rendered():
    m = resample(synth("wave", 1), 30.0)
    r = SuitRenderer(m, size=(160, 120), seed=0)
    try:
        frames, labels = r.render([0, 20, 40], labels=True)
    except Exception as e:  # noqa: BLE001
        pytest.skip(f"no offscreen rendering here: {e}")
    return r, frames, labels, r.truth()


def test_truth_projects_onto_the_rendered_body(rendered):
    r, frames, labels, truth = rendered
    assert frames.shape == (3, 120, 160, 3) and labels.shape == (3, 120, 160)
    assert set(np.unique(labels[0])) == set(range(len(r.spec.labels) + 1))  # every part is in view
    J = truth["joints2d"][0]
    assert np.all((J >= 0) & (J < [160, 120]))
    # the projected knee lands on the knee patch's pixels, the head on the head
    for name in ("l_knee", "r_knee", "head"):
        x, y = np.round(J[TRACKED.index(name)]).astype(int)
        win = labels[0, max(y - 1, 0) : y + 2, max(x - 1, 0) : x + 2]
        assert (r.spec.labels.index(name if name != "head" else "head") + 1) in win
    assert truth["joints3d"].shape == (r.motion.n_frames, len(TRACKED), 3)


def test_calibration_and_detection(rendered, tmp_path):
    r, frames, labels, truth = rendered
    suit = calibrate(frames[0], labels[0])
    np.testing.assert_allclose(suit.means[1 + r.spec.labels.index("torso")], r.spec.colours["torso"], atol=0.12)
    suit.save(tmp_path / "suit.json")
    suit = SuitModel.load(tmp_path / "suit.json")
    det = Detector(suit, downsample=1)  # full-resolution maps, comparable with the segmentation
    parts = det.part_maps(frames[1])
    np.testing.assert_allclose(parts.sum(0), 1.0, atol=1e-5)
    # the most probable label agrees with the segmentation on most body pixels
    body = labels[1] > 0
    assert np.mean(parts.argmax(0)[body] == labels[1][body]) > 0.9
    J = joint_positions(det.joint_maps(parts), TRACKED)
    err = np.linalg.norm(J - truth["joints2d"][20], axis=1)
    assert np.nanmedian(err) < 3.0 and np.nanmax(err) < 12.0  # pixels at 160 x 120
    # a blurred kernel: the FFT blur keeps mass and spreads a point
    pt = np.zeros((120, 160))
    pt[60, 80] = 1.0
    b = det.blur(pt)
    assert b.sum() == pytest.approx(1.0) and b.max() < 0.1
    # the default 2x2-downsampled maps find the same joints within a few pixels
    J2 = joint_positions(Detector(suit).joint_maps(Detector(suit).part_maps(frames[1])), TRACKED)
    assert np.nanmedian(np.linalg.norm(J2 - truth["joints2d"][20], axis=1)) < 4.0


def test_joint_offsets_correct_the_map_peaks(rendered, tmp_path):
    """The neck's map peaks where the torso's silhouette ends, above the joint; offsets calibrated on two
    labelled frames move the peaks of a third frame onto the joints."""
    from lfdkit.vision.detect import apply_offsets, body_axes

    r, frames, labels, truth = rendered
    idx = [0, 40]
    suit = calibrate(frames[[0, 2]], labels[[0, 2]], joints2d=truth["joints2d"][idx])
    assert set(suit.offsets) == set(TRACKED)
    assert suit.offsets["neck"][0] < -0.05  # the neck joint lies below its peak, along the torso
    det = Detector(suit)
    peaks = joint_positions(det.joint_maps(det.part_maps(frames[1])), TRACKED)
    moved = apply_offsets(peaks, suit.offsets, TRACKED)
    e0 = np.linalg.norm(peaks - truth["joints2d"][20], axis=1)
    e1 = np.linalg.norm(moved - truth["joints2d"][20], axis=1)
    k = TRACKED.index("neck")
    assert e1[k] < 0.5 * e0[k] and np.nanmean(e1) < np.nanmean(e0)
    u, v, s = body_axes(truth["joints2d"][20], TRACKED)
    assert abs(np.linalg.norm(u) - 1) < 1e-9 and abs(u @ v) < 1e-9 and s > 10
    suit.save(tmp_path / "s.json")
    back = SuitModel.load(tmp_path / "s.json").offsets
    assert set(back) == set(suit.offsets)  # pytest >= 9 compares dicts of tuples only element by element
    for k, v in suit.offsets.items():
        assert np.allclose(back[k], v, rtol=1e-6, atol=1e-9), k
    d = json.loads((tmp_path / "s.json").read_text())
    d["joint_offsets"] = {"neck": 3}
    (tmp_path / "s.json").write_text(json.dumps(d))
    with pytest.raises(FormatError, match="joint_offsets"):
        SuitModel.load(tmp_path / "s.json")
    with pytest.raises(DataError, match="do not match"):
        calibrate(frames[[0, 2]], labels[[0, 2]], joints2d=truth["joints2d"][[0]])
    with pytest.raises(DataError, match="unknown joint"):
        calibrate(frames[0], labels[0], joints2d=truth["joints2d"][0][:1], joint_names=["nose"])


def test_kinematic_priors_keep_joints_on_the_body(rendered):
    """A patch of the ankle's colour painted on the background: the plain colour map jumps to it; gated by
    the limbs the ankle joins and kept within reach of the knee, the ankle stays on the leg."""
    r, frames, labels, truth = rendered
    suit = calibrate(frames[0], labels[0])
    frame = frames[1].copy()
    colour = (np.array(r.spec.colours["l_ankle"]) * 255).astype(np.uint8)
    frame[5:25, 5:25] = colour  # a big look-alike in the top-left corner, far from the legs
    k = TRACKED.index("l_ankle")
    plain = Detector(suit, gate_patches=False, reach=0.0)
    guarded = Detector(suit)

    def ankle(det, img):
        return joint_positions(det.joint_maps(det.part_maps(img)), TRACKED)[k]

    assert np.linalg.norm(ankle(plain, frame) - ankle(plain, frames[1])) > 40  # jumped to the look-alike
    np.testing.assert_allclose(ankle(guarded, frame), ankle(guarded, frames[1]), atol=0.05)  # not moved by it
    # the shoulder prior pulls the shoulders toward the neck: never further from the truth on this wave
    for name in ("l_shoulder", "r_shoulder"):
        j = TRACKED.index(name)
        no_prior = Detector(suit, shoulder_prior=0.0)
        a = joint_positions(no_prior.joint_maps(no_prior.part_maps(frames[1])), TRACKED)[j]
        b = joint_positions(guarded.joint_maps(guarded.part_maps(frames[1])), TRACKED)[j]
        t = truth["joints2d"][20, j]
        assert np.linalg.norm(b - t) <= np.linalg.norm(a - t) + 1.0


def test_bad_input(rendered, tmp_path):
    r, frames, labels, _ = rendered
    with pytest.raises(DataError, match="does not match the frame"):
        calibrate(frames[0], labels[0][:, :50])
    lab = labels[0].copy()
    lab[lab == 1] = 0  # no head pixels
    with pytest.raises(DataError, match="part 'head'"):
        calibrate(frames[0], lab)
    suit = calibrate(frames[0], labels[0])
    with pytest.raises(DataError, match="does not match the calibration"):
        Detector(suit).part_maps(np.zeros((240, 320, 3), np.uint8))
    p = tmp_path / "s.json"
    suit.save(p)
    d = json.loads(p.read_text())
    d["labels"] = [x for x in d["labels"] if x != "l_shin"]
    p.write_text(json.dumps(d))
    with pytest.raises(DataError, match="lacks part"):
        SuitModel.load(p)
    p.write_text("{not json")
    with pytest.raises(FormatError):
        SuitModel.load(p)
    with pytest.raises(DataError, match="lacks the landmark"):
        from lfdkit.motion.motion import Motion

        SuitRenderer(Motion(positions=np.zeros((3, 2, 3)), joints=["a", "b"], fps=30.0))
    assert len(PARTS) == 14


def test_lifting_contains_the_true_pose(rendered):
    from lfdkit.vision.lift import BodyProportions, lift

    r, _, _, truth = rendered
    cam = (truth["joints3d"] - truth["cam_pos"]) @ truth["cam_R"]
    i = {n: k for k, n in enumerate(TRACKED)}
    cam = np.concatenate([cam, 0.5 * (cam[:, i["l_hip"]] + cam[:, i["r_hip"]])[:, None]], axis=1)
    body = BodyProportions.from_points(cam, TRACKED + ["pelvis"])
    focal = 0.5 * 120 / np.tan(np.deg2rad(float(truth["fovy"])) / 2)
    t = 20
    S = lift(truth["joints2d"][t], TRACKED, body, focal, (80, 60))
    assert S.shape == (16, len(TRACKED) + 1, 3)
    err = [np.linalg.norm((s - s[-1]) - (cam[t] - cam[t, -1]), axis=1).mean() for s in S]
    assert min(err) < 0.05 < max(err)  # one sign choice is the pose; the others are its mirror images
    assert np.isfinite(S).all() and abs(float(S[0, -1, 2]) - float(cam[t, -1, 2])) < 0.3  # the body's depth


def test_leg_depth_and_forearm_prior():
    """A thigh raised forward with the knee bent back is lifted with the right depths; the forearm prior
    costs a wrist behind its elbow and decides between otherwise equal paths."""
    from lfdkit.vision.lift import BodyProportions, forearm_cost, lift, smoothest_path

    names = TRACKED
    body = BodyProportions()
    P = {n: np.zeros(3) for n in names}  # camera frame, person 4 m away facing the camera
    P.update(neck=np.array([0, 0.5, -4.0]), head=np.array([0, 0.675, -4.0]),
             l_shoulder=np.array([0.15, 0.5, -4.0]), r_shoulder=np.array([-0.15, 0.5, -4.0]),
             l_hip=np.array([0.1, 0.0, -4.0]), r_hip=np.array([-0.1, 0.0, -4.0]))  # fmt: skip
    for s in "lr":
        P[f"{s}_elbow"] = P[f"{s}_shoulder"] + [0, -0.2, 0]
        P[f"{s}_wrist"] = P[f"{s}_elbow"] + [0, 0, 0.175]  # forearm toward the camera (in front)
    a, b = np.deg2rad(40), np.deg2rad(10)  # thigh 40 deg forward, knee bent 30 deg (the least-flexion root)
    for s in "lr":
        P[f"{s}_knee"] = P[f"{s}_hip"] + 0.4 * np.array([0, -np.cos(a), np.sin(a)])
        P[f"{s}_ankle"] = P[f"{s}_knee"] + 0.4 * np.array([0, -np.cos(b), np.sin(b)])
    X = np.array([P[n] for n in names])
    focal, c = 300.0, (160.0, 120.0)
    uv = np.stack([c[0] + focal * X[:, 0] / -X[:, 2], c[1] - focal * X[:, 1] / -X[:, 2]], axis=1)
    S = lift(uv, names, body, focal, c)
    flat = lift(uv, names, body, focal, c, leg_depth=False)
    ortho = lift(uv, names, body, focal, c, perspective=False)
    k = {n: i for i, n in enumerate(names)}
    rel = lambda Q: Q[:, :-1] - Q[:, -1:]  # noqa: E731 - pelvis-relative
    truth = X - 0.5 * (X[k["l_hip"]] + X[k["r_hip"]])
    legs = [k[f"{s}_{n}"] for s in "lr" for n in ("knee", "ankle")]
    e = np.linalg.norm(rel(S)[:, legs] - truth[legs], axis=2).mean(1)
    e_flat = np.linalg.norm(rel(flat)[:, legs] - truth[legs], axis=2).mean(1)
    e_ortho = np.linalg.norm(rel(ortho) - truth, axis=2).mean(1)
    e_all = np.linalg.norm(rel(S) - truth, axis=2).mean(1)
    assert e_all.min() < 0.01 < 0.02 < e_ortho.min()  # perspective lifting is exact, the scaled orthographic not
    assert e.max() < 0.01 and e_flat.min() > 0.1  # exact on the camera rays
    cost = forearm_cost(S, names + ["pelvis"], body, weight=0.2)
    good = int(np.argmin(np.linalg.norm(rel(S) - truth, axis=2).mean(1)))
    assert cost[good] == 0 and cost.max() > 0.3  # both wrists behind: 2 x 0.2 x ~1 forearm
    # two equally smooth paths (all signs kept vs all flipped): the prior picks the plausible one
    choice, _ = smoothest_path([S] * 5, m=4, unary=[cost] * 5)
    assert all(cost[c] == 0 for c in choice)


def test_smoothest_path_prefers_continuity():
    from lfdkit.vision.lift import smoothest_path

    rng = np.random.default_rng(0)
    T, J = 30, 5
    true = np.cumsum(rng.normal(0, 0.01, (T, J, 3)), axis=0)
    cands = []
    for t in range(T):
        c = np.stack([true[t] + rng.normal(0, 0.5, (J, 3)) for _ in range(6)])  # distractors
        k = rng.integers(6)
        c[k] = true[t]
        cands.append((c, k))
    choice, commit = smoothest_path([c for c, _ in cands], m=10)
    assert np.mean(choice == np.array([k for _, k in cands])) > 0.9
    assert all(commit[t] >= t for t in range(T))


def test_cli_render_calibrate_imitate(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    from lfdkit.cli import main
    from lfdkit.motion.io import save_motion
    from lfdkit.motion.ops import trim

    save_motion(trim(resample(synth("wave", 3), 30.0), 0, 40), tmp_path / "m.npz")
    v, tr, cal = tmp_path / "v.mp4", tmp_path / "truth.npz", tmp_path / "calib"
    assert main(["video", "render", "--motion", str(tmp_path / "m.npz"), "--out", str(v), "--truth", str(tr),
                 "--size", "160x120", "--calib-out", str(cal)]) == 0  # fmt: skip
    from lfdkit.vision.calibrate import CALIB_FRAMES

    assert len(json.loads((cal / "calib.json").read_text())["frames"]) >= CALIB_FRAMES  # the paper's few frames
    assert main(["video", "calibrate", "--from", str(cal), "--out", str(tmp_path / "suit.json")]) == 0
    assert len(json.loads((tmp_path / "suit.json").read_text())["joint_offsets"]) == len(TRACKED)
    # several calibration frames named one by one; a joints file for another number of frames is refused
    cal3 = tmp_path / "calib3"
    assert main(["video", "render", "--motion", str(tmp_path / "m.npz"), "--out", str(tmp_path / "v3.mp4"),
                 "--truth", str(tmp_path / "t3.npz"), "--size", "160x120", "--calib-out", str(cal3),
                 "--calib-frames", "3"]) == 0  # fmt: skip
    listed = json.loads((cal3 / "calib.json").read_text())["frames"]
    assert len(listed) >= 3 and len({e["clip_frame"] for e in listed}) == len(listed)
    frames = [x for e in listed for x in ("--frame", str(cal3 / e["image"]), "--labels", str(cal3 / e["labels"]))]
    joints = ["--joints", str(cal3 / "joints.json")]
    assert main(["video", "calibrate", *frames, *joints, "--out", str(tmp_path / "s3.json")]) == 0
    assert main(["video", "calibrate", *frames[:4], *joints, "--out", str(tmp_path / "x.json")]) == 2
    assert main(["video", "calibrate", "--from", str(cal3), *frames[:4], "--out", str(tmp_path / "x.json")]) == 2
    assert main(["video", "calibrate", "--from", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x.json")]) == 2
    assert main(["video", "calibrate", "--out", str(tmp_path / "x.json")]) == 2
    args = ["video", "imitate", str(v), "--suit", str(tmp_path / "suit.json"), "--robot", "nao", "--truth", str(tr),
            "--out", str(tmp_path / "t.npz"), "--report", str(tmp_path / "r.json")]  # fmt: skip
    assert main(args + ["--overlay", str(tmp_path / "o.mp4"), "--rerun", str(tmp_path / "v.rrd")]) == 0
    from lfdkit.robots import JointTrajectory
    from tests.rrd import check_replay

    check_replay(tmp_path / "v.rrd", JointTrajectory.load(tmp_path / "t.npz").n_frames, robot_bodies=10,
                 expect=("/tracked/joints", "/tracked/bones"))  # fmt: skip
    import imageio.v2 as imageio

    assert imageio.get_reader(tmp_path / "o.mp4").get_data(0).shape == (120, 320, 3)  # the video | the robot
    m = json.loads((tmp_path / "r.json").read_text())["metrics"]
    assert m["frames"] == 40 and m["lost_frames"] == 0 and m["joint_limit_violations"] == 0
    assert m["joints_out_of_view"] == 0 and m["frames_with_joints_out_of_view"] == 0
    assert m["pck_2d"] > 0.8 and m["mpjpe_m"] < 0.25 and m["fps"] > 0  # 160 x 120: 6-pixel PCK radius
    assert m["commands_per_frame"] >= 1 and 0 < m["pruned_fraction"] < 1 and m["frames_beyond_limits"] == 0
    # bad input: a video of another size than the calibration, a missing video
    assert main(["video", "render", "--motion", str(tmp_path / "m.npz"), "--out", str(tmp_path / "big.mp4"),
                 "--truth", str(tmp_path / "t2.npz"), "--size", "200x160"]) == 0  # fmt: skip
    assert main(args[:2] + [str(tmp_path / "big.mp4")] + args[3:]) == 2
    assert main(args[:2] + [str(tmp_path / "none.mp4")] + args[3:]) == 2
    assert main(args + ["--limit-tolerance", "-1"]) == 2
    assert main(args + ["--camera-height", "-1"]) == 2
    assert main(args + ["--camera-height", "1.0", "--camera-pitch", "0.7"]) == 0  # the renderer's camera
    assert main(args + ["--level-ankles", "-0.1"]) == 2
    assert main(args + ["--no-level-ankles", "--elbow-peaks", "--joint-arm-path"]) == 0  # the paper's choices
    assert main(args + ["--downsample", "1"]) == 0  # full-resolution maps
    assert main(args + ["--downsample", "0"]) == 2
    jaco = list(args)
    jaco[jaco.index("nao")] = "jaco"  # an arm robot: refused clearly, not a traceback
    assert main(jaco) == 2


def test_joints_past_the_frame_edge_are_reported_not_invented(tmp_path):
    """Filmed from close up, the feet leave the bottom of the picture: the ankles are reported out of view
    (NaN in 2-D, listed in ``missing``) instead of being put on the shins, the rest is tracked, and the
    robot still gets finite joints (the ankles held at their last seen offset)."""
    from lfdkit.systems.monocular import to_motion, track
    from lfdkit.vision import Camera

    m = resample(synth("wave", 2), 30.0)
    far = SuitRenderer(m, size=(160, 120), seed=0)
    near = SuitRenderer(m, camera=Camera(distance=1.9), size=(160, 120), seed=0)
    try:
        f_far, l_far = far.render([0, 10], labels=True)
        frames, _ = near.render(list(range(0, 30, 3)))
    except Exception as e:  # noqa: BLE001
        pytest.skip(f"no offscreen rendering here: {e}")
    j2 = near.truth()["joints2d"][0:30:3]
    outside = (j2[..., 1] >= 120) | (j2[..., 1] < 0) | (j2[..., 0] < 0) | (j2[..., 0] >= 160)
    ankles = [TRACKED.index("l_ankle"), TRACKED.index("r_ankle")]
    assert outside[:, ankles].all() and not outside[:, : TRACKED.index("l_hip")].any()  # the set-up
    res = track(frames, calibrate(f_far, l_far), fovy=45.0)
    assert res["missing"][:, ankles].mean() > 0.8  # reported, not invented
    arms = [TRACKED.index(n) for n in ("l_elbow", "r_elbow", "l_wrist", "r_wrist", "neck")]
    assert not res["missing"][:, arms].any() and np.isfinite(res["poses2d"][:, arms]).all()
    assert np.isfinite(res["poses3d"]).all() and res["lost"] == []
    assert np.isfinite(to_motion(res["poses3d"], 30.0).positions).all()


def test_lift_sequence_stands_in_for_missing_joints():
    """A knee unseen in the middle frames: listed in ``missing``, placed at its hip plus the last seen
    hip-to-knee vector; its ankle (seen) is lifted on its own camera ray from there."""
    from lfdkit.systems.monocular import lift_sequence
    from lfdkit.vision.lift import BodyProportions

    rng = np.random.default_rng(0)
    base = {"head": (160, 40), "neck": (160, 60), "l_shoulder": (175, 62), "r_shoulder": (145, 62),
            "l_elbow": (180, 80), "r_elbow": (140, 80), "l_wrist": (182, 98), "r_wrist": (138, 98),
            "l_hip": (168, 110), "r_hip": (152, 110), "l_knee": (169, 140), "r_knee": (151, 140),
            "l_ankle": (170, 170), "r_ankle": (150, 170)}  # fmt: skip
    P = np.array([[base[n] for n in TRACKED]], float).repeat(12, 0) + rng.normal(0, 0.3, (12, len(TRACKED), 2))
    k = TRACKED.index("l_knee")
    P[4:8, k] = np.nan
    out = lift_sequence([p[None] for p in P], BodyProportions(), 290.0, (160.0, 120.0), smooth3d=0)  # the stand-ins as made
    assert out["missing"][:, k].tolist() == [False] * 4 + [True] * 4 + [False] * 4
    assert out["missing"].sum() == 4 and np.isfinite(out["poses3d"]).all()
    hip = TRACKED.index("l_hip")
    Q = out["poses3d"]
    np.testing.assert_allclose(Q[5, k] - Q[5, hip], Q[3, k] - Q[3, hip], atol=1e-12)  # the last seen vector
    a = TRACKED.index("l_ankle")
    shin = np.linalg.norm(Q[5, a] - Q[5, k])
    assert abs(shin - BodyProportions().length("l_knee", "l_ankle")) < 1e-6  # at the bone's length
    ray = Q[5, a] / -Q[5, a, 2]  # the ankle's 3-D point projects onto its pixel
    np.testing.assert_allclose(160 + 290 * ray[0], out["poses2d"][5, a, 0], atol=1e-6)
    assert np.isnan(out["poses2d"][4:8, k]).all() and np.isfinite(out["poses2d"][:4, k]).all()


def test_frames_without_the_person_are_reported_lost(rendered):
    from lfdkit.systems.monocular import track

    r, frames, labels, _ = rendered
    suit = calibrate(frames[0], labels[0])
    empty = np.broadcast_to(frames[0][:2, :2].mean((0, 1)).astype(np.uint8), frames[0].shape)  # background only
    seq = [frames[0], frames[1], empty, empty, frames[2], frames[1]]
    res = track(seq, suit, candidates=4)
    assert res["lost"] == [2, 3]
    assert np.isnan(res["poses3d"][[2, 3]]).all() and np.isfinite(res["poses3d"][[0, 1, 4, 5]]).all()


def test_floor_cue_puts_a_standing_leg_behind_the_hip():
    """A person 4 m from a level camera 1 m up, the right leg a step behind (knee 8 cm, ankle 20 cm
    behind the hip, the foot on the floor). The thigh-forward prior puts that knee in front; with the
    floor known the ankle's height tells the thigh is back; without it, levelling the two ankles does
    (the default). The other leg, under the body, is not moved by the floor cue."""
    from lfdkit.vision.lift import BodyProportions, Floor, lift

    X = {"head": (0, 0.6, 0), "neck": (0, 0.45, 0), "l_shoulder": (0.18, 0.43, 0), "r_shoulder": (-0.18, 0.43, 0),
         "l_elbow": (0.2, 0.15, 0), "r_elbow": (-0.2, 0.15, 0), "l_wrist": (0.21, -0.1, 0), "r_wrist": (-0.21, -0.1, 0),
         "l_hip": (0.1, -0.05, 0), "r_hip": (-0.1, -0.05, 0), "l_knee": (0.1, -0.47, 0.03), "r_knee": (-0.1, -0.462, -0.08),
         "l_ankle": (0.1, -0.92, 0.0), "r_ankle": (-0.1, -0.92, -0.2)}  # fmt: skip
    P = np.array([X[n] for n in TRACKED], float) + [0.0, 0.0, -4.0]  # camera coordinates
    P = np.vstack([P, 0.5 * (P[TRACKED.index("l_hip")] + P[TRACKED.index("r_hip")])])
    uv = np.column_stack([160 + 290 * P[:-1, 0] / -P[:-1, 2], 120 - 290 * P[:-1, 1] / -P[:-1, 2]])
    body = BodyProportions.from_points(P[None], TRACKED + ["pelvis"])
    floor = Floor.from_camera(1.0, 0.0)
    assert abs(float(floor.height(P[TRACKED.index("r_ankle")])) - 0.08) < 1e-9
    k, a = TRACKED.index("r_knee"), TRACKED.index("r_ankle")
    plain, cued = (
        lift(uv, TRACKED, body, 290.0, (160.0, 120.0), level_ankles=None)[0],
        lift(uv, TRACKED, body, 290.0, (160.0, 120.0), floor=floor)[0],
    )
    level = lift(uv, TRACKED, body, 290.0, (160.0, 120.0))[0]  # the default: level ankles, no floor
    assert np.linalg.norm(level[k] - P[k]) < 0.02 and np.linalg.norm(level[a] - P[a]) < 0.02  # so does this
    assert plain[k, 2] - plain[TRACKED.index("r_hip"), 2] > 0.05  # the prior: in front
    assert np.linalg.norm(cued[k] - P[k]) < 0.02 and np.linalg.norm(cued[a] - P[a]) < 0.02
    lk = TRACKED.index("l_knee")
    np.testing.assert_allclose(cued[lk], plain[lk])


def test_floor_geometry_and_arguments():
    from lfdkit.errors import InvalidArgument
    from lfdkit.vision.lift import Floor

    f = Floor.from_camera(1.5, 10.0)  # tilted down: a point straight ahead at 4 m is 4 sin(10 deg) lower
    assert abs(float(f.height(np.array([0.0, 0.0, -4.0]))) - (1.5 - 4 * np.sin(np.deg2rad(10)))) < 1e-12
    R = np.column_stack([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # the renderer's level camera: right, up, back
    g = Floor.from_truth({"cam_R": R, "cam_pos": np.array([0.0, 4.0, 1.2])})
    np.testing.assert_allclose(g.up, [0.0, 1.0, 0.0]) and abs(g.camera_height_m - 1.2) < 1e-12
    for bad in (dict(up=np.zeros(3), camera_height_m=1.0), dict(up=np.ones(3), camera_height_m=-1.0),
                dict(up=np.ones(3), camera_height_m=1.0, tolerance_m=-0.1)):  # fmt: skip
        with pytest.raises(InvalidArgument):
            Floor(**bad)


def test_bent_elbow_sits_where_the_limb_axes_cross():
    """The elbow's joint map peaks in the inner corner of a bend; where the arm is bent, the crossing of the
    upper arm's and the forearm's axes is nearer the joint (procedural wave, raised right arm at 320x240)."""
    m = resample(synth("wave", 1), 30.0)
    r = SuitRenderer(m, size=(320, 240), seed=0)
    idx = list(range(36, 110, 12))
    try:
        frames, labels = r.render([0, 6] + idx, labels=True)
    except Exception as e:  # noqa: BLE001
        pytest.skip(f"no offscreen rendering here: {e}")
    truth = r.truth()["joints2d"]
    det = Detector(calibrate(frames[:2], labels[:2]))
    e = TRACKED.index("r_elbow")
    peak, cross = [], []
    for i, f in zip(idx, frames[2:], strict=True):
        parts = det.part_maps(f)
        maps = det.joint_maps(parts)
        bent = det.bent_elbows(parts, maps)
        assert "l_elbow" not in bent  # the hanging left arm is straight: its peak is kept
        if "r_elbow" in bent:
            peak.append(np.linalg.norm(joint_positions(maps, TRACKED)[e] - truth[i, e]))
            cross.append(np.linalg.norm(bent["r_elbow"] - truth[i, e]))
    assert len(cross) >= 5  # measured: every one of the 7 frames
    assert np.mean(cross) < 0.6 * np.mean(peak) and np.mean(cross) < 2.0  # measured 1.1 vs 3.0 px
    assert Detector(det.suit, elbow_axes=None).bent_elbows(parts, maps) == {}


def test_separate_arm_paths_keep_one_arm_out_of_the_others_choice():
    """With one path per arm, noise on the right wrist cannot change the left arm's chosen commands."""
    from lfdkit.robots import load_robot
    from lfdkit.systems.monocular import lift_sequence
    from lfdkit.vision.lift import BodyProportions
    from lfdkit.vision.render import focal_px

    m = resample(synth("wave", 1), 30.0)
    r = SuitRenderer(m, size=(320, 240), seed=0)
    t = r.truth()
    j2 = t["joints2d"][::3]
    noisy = j2.copy()
    rng = np.random.default_rng(0)
    noisy[:, TRACKED.index("r_wrist")] += rng.normal(0, 4.0, (len(j2), 2))
    robot = load_robot("hoap2")
    kw = dict(body=BodyProportions(), focal=focal_px(float(t["fovy"]), 240), centre=(160, 120), robot=robot, smooth=0.0)
    a = lift_sequence([p[None] for p in j2], **kw)
    b = lift_sequence([p[None] for p in noisy], **kw)
    n = len(a["arm_joints"]) // 2
    np.testing.assert_array_equal(a["arm_commands"][:, :n], b["arm_commands"][:, :n])
    np.testing.assert_array_equal(a["poses3d"][:, TRACKED.index("l_wrist")], b["poses3d"][:, TRACKED.index("l_wrist")])
    assert not np.allclose(a["arm_commands"][:, n:], b["arm_commands"][:, n:])
    assert a["commands_per_frame"] >= 1 and 0 <= a["pruned_fraction"] < 1
    joint = lift_sequence([p[None] for p in j2], separate_arms=False, **kw)
    assert set(joint) == set(a)  # the same report either way


def test_cmu_wave_bent_elbow_and_separate_arm_paths(cmu_dir):
    """The real CMU wave (141_16), filmed in the suit: placing the raised right arm's elbow at its limbs'
    crossing lowers the right elbow's 3-D error, and with one path per arm it leaves the hanging left arm's
    commands exactly as they were (searched jointly, they changed in all 75 frames). Full-resolution maps
    bring the joints nearer than the default half-resolution ones, in 2-D and in 3-D."""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import trim
    from lfdkit.robots import load_robot
    from lfdkit.systems.monocular import mpjpe, track, truth_in_camera
    from lfdkit.vision import Camera
    from lfdkit.vision.lift import BodyProportions

    m = trim(resample(load_motion(cmu_dir / "bvh" / "141_16.bvh"), 30.0), 0, 75)
    r = SuitRenderer(m, camera=Camera(distance=4.0), size=(320, 240), seed=0)
    ex = resample(synth("exercise", 0), 30.0)
    rc = SuitRenderer(ex, size=(320, 240), seed=1)
    ci = [int(i) for i in np.linspace(0, ex.n_frames - 1, 12)]
    try:
        frames, _ = r.render()
        cf, cl = rc.render(ci, labels=True)
    except Exception as e:  # noqa: BLE001
        pytest.skip(f"no offscreen rendering here: {e}")
    suit = calibrate(cf, cl, joints2d=rc.truth()["joints2d"][ci])
    truth = r.truth()
    cam = truth_in_camera(truth)
    kw = dict(
        body=BodyProportions.from_points(cam, TRACKED + ["pelvis"]),
        fovy=float(truth["fovy"]),
        robot=load_robot("hoap2"),
    )
    new, old = track(frames, suit, **kw), track(frames, suit, elbow_axes=None, **kw)
    n = len(new["arm_joints"]) // 2
    np.testing.assert_array_equal(new["arm_commands"][:, :n], old["arm_commands"][:, :n])
    e = TRACKED.index("r_elbow")

    def err(res):
        P, C = res["poses3d"] - res["poses3d"][:, -1:], cam - cam[:, -1:]
        return float(np.linalg.norm(P[:, e] - C[:, e], axis=1).mean())

    assert err(new) < 0.6 * err(old)  # measured 0.054 vs 0.141 m
    # full-resolution maps (the default is half): the joints nearer in 2-D, and so in 3-D
    full = track(frames, suit, downsample=1, **kw)
    e2d = [np.mean(np.linalg.norm(res["poses2d"] - truth["joints2d"], axis=2)) for res in (new, full)]
    assert e2d[1] < e2d[0] and mpjpe(full["poses3d"], cam) < mpjpe(new["poses3d"], cam)  # 1.75 vs 1.88 px, 0.048 vs 0.051 m


def test_map_peak_finds_the_peak_between_pixels():
    from lfdkit.vision.detect import map_peak

    yy, xx = np.mgrid[0:30, 0:40]
    m = np.exp(-((xx - 10.3) ** 2 + (yy - 7.6) ** 2) / (2 * 1.5**2))
    x, y = map_peak(m / m.sum())
    # the plain maximum is (10, 8); the 3 x 3 centroid moves toward the true peak (measured 10.08, 7.89:
    # on a blob this wide it stops short of it)
    assert 10.05 < x < 10.3 and 7.6 < y < 7.95
    edge = np.zeros((5, 5))
    edge[0, 0] = 1.0
    assert map_peak(edge) == (0.0, 0.0)  # at the border: the window is cut, not wrapped


def test_level_ankles_put_a_standing_leg_behind_the_hip():
    """A person standing with the right leg a step back: the knee-flexion prior puts that thigh forward;
    levelling the two ankles (both on the floor) puts it back, with no camera height known."""
    from lfdkit.vision.lift import BodyProportions, camera_rays, lift
    from lfdkit.vision.render import focal_px

    names = TRACKED
    body = BodyProportions()
    j = {n: k for k, n in enumerate(names + ["pelvis"])}
    L = body.length
    P = np.zeros((len(names) + 1, 3))  # a body 4 m in front of a camera 1 m above the hips, facing it
    P[j["pelvis"]] = [0, 0, -4.0]
    P[j["neck"]] = P[j["pelvis"]] + [0, body.torso_m, 0]
    P[j["head"]] = P[j["neck"]] + [0, L("neck", "head"), 0]
    for s, x in (("l", 1.0), ("r", -1.0)):  # facing the camera: the left side on the image's right
        P[j[f"{s}_hip"]] = P[j["pelvis"]] + [x * L("pelvis", f"{s}_hip"), 0, 0]
        P[j[f"{s}_shoulder"]] = P[j["neck"]] + [x * L("neck", f"{s}_shoulder"), 0, 0]
        P[j[f"{s}_elbow"]] = P[j[f"{s}_shoulder"]] + [0, -L(f"{s}_shoulder", f"{s}_elbow"), 0]
        P[j[f"{s}_wrist"]] = P[j[f"{s}_elbow"]] + [0, -L(f"{s}_elbow", f"{s}_wrist"), 0]
        back = 0.35 if s == "r" else 0.0  # the right thigh and shin lean back (away from the camera)
        t = np.array([0, -np.cos(back), -np.sin(back)])
        P[j[f"{s}_knee"]] = P[j[f"{s}_hip"]] + L(f"{s}_hip", f"{s}_knee") * t
        P[j[f"{s}_ankle"]] = P[j[f"{s}_knee"]] + L(f"{s}_knee", f"{s}_ankle") * np.array([0, -1.0, 0])
    P[:, 1] -= 1.0  # the camera 1 m above the hips
    f = focal_px(45.0, 240)
    uv = np.stack([P[:-1, 0] / -P[:-1, 2] * f + 160, -P[:-1, 1] / -P[:-1, 2] * f + 120], axis=1)
    assert np.allclose(camera_rays(uv, f, (160, 120)) * -P[:-1, 2:3], P[:-1])
    k = j["r_knee"]
    prior = lift(uv, names, body, f, (160, 120), level_ankles=None)[0]
    level = lift(uv, names, body, f, (160, 120))[0]
    assert prior[k, 2] > P[j["r_hip"], 2] + 0.05  # the prior alone: the thigh forward
    # levelled: both legs where they are (the straight left leg too: on its pixel's ray the prior took the
    # second solution, 0.25 m nearer the camera, because "forward" wins a tie)
    for n in ("l_knee", "l_ankle", "r_knee", "r_ankle"):
        assert np.linalg.norm(level[j[n]] - P[j[n]]) < 0.03, n
    assert np.linalg.norm(prior[j["r_ankle"]] - P[j["r_ankle"]]) > 0.15


def test_calibration_frames_cover_every_part():
    """A part hidden in the best-looking frames (an ankle behind the other leg) is taken from another frame;
    more frames are spread over the clip; a part never seen is named."""
    from lfdkit.errors import DataError
    from lfdkit.vision.calibrate import choose_calibration_frames, part_pixels

    counts = np.full((10, 4), 200)
    counts[:, 3] = 0
    counts[7, 3] = 40  # part 3 only in frame 7
    assert choose_calibration_frames(counts) == [7]
    counts[7, 3], counts[2, 3], counts[6, 3] = 10, 25, 25  # no frame shows it well: two frames together do
    pick = choose_calibration_frames(counts)
    assert counts[pick, 3].sum() >= 30 and len(pick) == 2
    spread = choose_calibration_frames(np.full((10, 4), 200), 3)
    assert len(spread) == 3 and spread[-1] - spread[0] >= 8
    counts[:, 2] = 0
    with pytest.raises(DataError, match="l_arm.*never visible"):
        choose_calibration_frames(counts, names=["head", "l_arm", "r_arm"])
    lab = np.zeros((2, 4, 4), int)
    lab[0, :2], lab[1, 0, 0] = 1, 2
    assert part_pixels(lab, 2).tolist() == [[8, 8, 0], [15, 0, 1]]


def test_calibration_names_the_frames_a_part_is_missing_from():
    from lfdkit.errors import DataError

    frames = np.zeros((2, 4, 4, 3), np.uint8)
    lab = np.zeros((2, 4, 4), int)
    lab[:, :2] = 1
    lab[1, 3, 3] = 2
    with pytest.raises(DataError, match=r"part 'b' has 1 labelled pixels .*frame 0: 0, frame 1: 1.*add a frame"):
        calibrate(frames, lab, names=["a", "b"])


@pytest.mark.skipif(not (CMU / "asfamc/49/49_01.amc").exists(), reason="the shared CMU data (../shared) is absent")
def test_render_calibrate_on_a_clip_whose_first_frame_hides_an_ankle(tmp_path):
    """49_01's first frame shows no pixel of the left ankle: the README's render -> calibrate path still works."""
    pytest.importorskip("imageio_ffmpeg")
    from lfdkit.cli import main

    clip, cal = CMU / "asfamc/49/49_01.amc", tmp_path / "calib"
    assert main(["video", "render", "--motion", str(clip), "--asf", str(CMU / "asfamc/49/49.asf"), "--out",
                 str(tmp_path / "v.mp4"), "--truth", str(tmp_path / "t.npz"), "--calib-out", str(cal), "-q"]) == 0  # fmt: skip
    listed = json.loads((cal / "calib.json").read_text())["frames"]
    assert listed[0]["clip_frame"] != 0 or len(listed) > 1
    assert main(["video", "calibrate", "--from", str(cal), "--out", str(tmp_path / "suit.json")]) == 0


def test_body_ratios_from_clicked_joints():
    """Over a few frames of a real wave (141_16 when present, else a procedural one), the largest image
    length of each bone in image torso lengths comes within a few per cent of the true ratio; the clicked
    joints of `calibrate` store them in the suit; bones never clicked keep the default."""
    from lfdkit.systems.monocular import truth_in_camera
    from lfdkit.vision.lift import BONES, BodyProportions, torso_from_stature

    m = resample(synth("wave", 5), 30.0)
    r = SuitRenderer(m, size=(320, 240), seed=0)
    t = r.truth()
    true = BodyProportions.from_points(truth_in_camera(t), TRACKED + ["pelvis"])
    idx = [0, len(t["joints2d"]) // 2, len(t["joints2d"]) - 1]
    est = BodyProportions.from_image_joints(t["joints2d"][idx], TRACKED, torso_m=0.6)
    assert est.torso_m == 0.6
    for a, b in BONES:
        k = f"{a}-{b}"
        assert abs(est.ratios[k] - true.ratios[k]) < 0.1 * true.ratios[k] + 0.02, (k, est.ratios[k], true.ratios[k])
    J = t["joints2d"][idx].copy()
    J[:, TRACKED.index("head")] = np.nan
    assert BodyProportions.from_image_joints(J, TRACKED).ratios["neck-head"] == BodyProportions().ratios["neck-head"]
    with pytest.raises(Exception, match="need neck"):
        BodyProportions.from_image_joints(J[:, 2:], TRACKED[2:])
    assert abs(torso_from_stature(1.8) - 0.576) < 1e-9
    with pytest.raises(Exception, match="0.5-2.6 m"):
        torso_from_stature(18.0)
    f, lab = r.render(idx, labels=True)
    suit = calibrate(f, lab, joints2d=t["joints2d"][idx])
    assert suit.body_ratios == pytest.approx(BodyProportions.from_image_joints(t["joints2d"][idx], TRACKED).ratios)


def test_imitate_with_the_performers_height(tmp_path):
    """``--height``: the body from the suit's clicked joints and the stature (not the truth); reported."""
    pytest.importorskip("imageio_ffmpeg")
    from lfdkit.cli import main
    from lfdkit.motion.io import save_motion
    from lfdkit.motion.ops import trim

    m = trim(resample(synth("wave", 1), 30.0), 0, 30)
    save_motion(m, tmp_path / "m.npz")
    v, tr, cal = tmp_path / "v.mp4", tmp_path / "t.npz", tmp_path / "cal"
    assert main(["video", "render", "--motion", str(tmp_path / "m.npz"), "--out", str(v), "--truth", str(tr),
                 "--calib-out", str(cal), "-q"]) == 0  # fmt: skip
    assert main(["video", "calibrate", "--from", str(cal), "--out", str(tmp_path / "s.json"), "-q"]) == 0
    args = ["video", "imitate", str(v), "--suit", str(tmp_path / "s.json"), "--robot", "hoap2", "--truth", str(tr),
            "--out", str(tmp_path / "q.npz"), "--report", str(tmp_path / "r.json"), "-q"]  # fmt: skip
    mp = {}
    for h in (None, m.source["synth"]["height_m"], 1.2):
        assert main(args + ([] if h is None else ["--height", str(h)])) == 0
        rep = json.loads((tmp_path / "r.json").read_text())
        mp[h] = rep["metrics"]["mpjpe_m"]
        assert rep["inputs"]["body"] == ("ground truth" if h is None else "height + clicked joints")
    true_h = m.source["synth"]["height_m"]
    assert mp[true_h] < mp[1.2] and mp[true_h] < 0.12  # the right scale beats a wrong one
    assert main(args + ["--height", "0.1"]) == 2
