"""The learned 3-D pose prior of the monocular lift (lfdkit.vision.pose_prior, issue 27)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from lfdkit.cli import main as cli
from lfdkit.errors import FormatError, InvalidArgument
from lfdkit.motion.ops import resample
from lfdkit.motion.synth import synth
from lfdkit.systems.monocular import TrackerConfig, lift_sequence, mpjpe, smooth_chosen, truth_in_camera
from lfdkit.vision import SuitRenderer
from lfdkit.vision.lift import BodyProportions
from lfdkit.vision.pose_prior import (
    PosePrior,
    _features,
    _kept,
    gravity_frame,
    motion_joints,
    procedural_prior,
)
from lfdkit.vision.render import TRACKED, focal_px

NAMES = TRACKED + ["pelvis"]


@pytest.fixture(scope="module")
def prior() -> PosePrior:
    """Fitted on three procedural performers' walks and waves (none of them the tested performer)."""
    train = [motion_joints(resample(synth(k, s), 30.0), NAMES) for s in (11, 12, 13) for k in ("walk", "wave")]
    return PosePrior.fit(train, NAMES, n_components=8, sources=["synth 11-13"])


def _world_to_camera_up(P: np.ndarray) -> np.ndarray:
    """World (z up) poses -> a frame whose y is up (the prior's default for camera coordinates)."""
    return P[..., [0, 2, 1]] * np.array([1.0, 1.0, -1.0])


def test_gravity_frame_is_a_rotation_with_up_last():
    rng = np.random.default_rng(0)
    P = rng.normal(size=(5, len(NAMES), 3))
    up = np.array([0.1, 0.2, 1.0])
    R = gravity_frame(P, NAMES, up)
    assert np.allclose(np.einsum("nji,njk->nik", R, R), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    assert np.allclose(R[:, :, 2], up / np.linalg.norm(up))
    j = {n: k for k, n in enumerate(NAMES)}
    left = np.einsum("nc,nc->n", P[:, j["l_hip"]] - P[:, j["r_hip"]], R[:, :, 1])
    assert (left > 0).all()  # the left axis points from the right hip to the left one


def test_cost_ignores_where_the_body_stands_faces_and_its_size(prior):
    m = resample(synth("walk", 3), 30.0)
    P = _world_to_camera_up(motion_joints(m, NAMES))[::10]
    torso = float(np.median(np.linalg.norm(P[:, NAMES.index("neck")] - P[:, -1], axis=1)))
    c = prior.cost(P, torso)
    a = np.deg2rad(70.0)  # turned about the up axis (camera y), moved, scaled with its torso
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    Q = 1.3 * (P @ R.T) + np.array([2.0, -0.5, -4.0])
    assert np.allclose(prior.cost(Q, 1.3 * torso), c, rtol=1e-9)


def test_cost_is_the_gaussian_and_its_marginals(prior):
    m = resample(synth("walk", 3), 30.0)
    P = _world_to_camera_up(motion_joints(m, NAMES))[::20]
    C = prior.covariance()
    assert np.allclose(np.linalg.inv(C), prior.precision(), atol=1e-6 * np.abs(prior.precision()).max())
    e = _features(P, NAMES, np.array([0.0, 1.0, 0.0]), 0.5)
    ref = -multivariate_normal(prior.mean, C).logpdf(e) + multivariate_normal(prior.mean, C).logpdf(prior.mean)
    assert np.allclose(prior.cost(P, 0.5), ref, rtol=1e-6)
    # one arm: the marginal over its joints' coordinates
    joints = ("l_shoulder", "l_elbow", "l_wrist")
    flat = {3 * NAMES.index(n) + c for n in joints for c in range(3)}
    sel = [k for k, f in enumerate(_kept(NAMES)) if f in flat]
    g = multivariate_normal(prior.mean[sel], C[np.ix_(sel, sel)])
    ref = g.logpdf(prior.mean[sel]) - g.logpdf(e[:, sel])
    assert np.allclose(prior.cost(P, 0.5, joints=joints), ref, rtol=1e-6)
    with pytest.raises(InvalidArgument, match="no joint"):
        prior.cost(P, 0.5, joints=("l_toe",))


def test_a_knee_bent_forward_is_less_likely_than_the_real_one(prior):
    m = resample(synth("walk", 3), 30.0)
    P = _world_to_camera_up(motion_joints(m, NAMES))
    j = {n: k for k, n in enumerate(NAMES)}
    torso = float(np.median(np.linalg.norm(P[:, j["neck"]] - P[:, -1], axis=1)))
    bad = P.copy()  # the shin mirrored about the thigh's line: the knee bends the wrong way
    for s in "lr":
        h, k, a = P[:, j[f"{s}_hip"]], P[:, j[f"{s}_knee"]], P[:, j[f"{s}_ankle"]]
        u = (k - h) / np.linalg.norm(k - h, axis=1, keepdims=True)
        v = a - k
        bad[:, j[f"{s}_ankle"]] = k + 2 * (v * u).sum(1, keepdims=True) * u - v
    bent = np.linalg.norm(bad - P, axis=2).max(1) > 0.05  # frames where the mirror moves the ankle
    legs = ("l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle")
    good_c, bad_c = prior.cost(P, torso, joints=legs), prior.cost(bad, torso, joints=legs)
    assert bent.sum() > 20
    assert np.mean(good_c[bent] < bad_c[bent]) > 0.9


def _true_projections(kind: str) -> tuple[np.ndarray, BodyProportions, list[np.ndarray], float]:
    """Procedural performer 3 (in no prior here) filmed at 320 x 240: its camera-frame truth (T, J', 3), its
    body, its true 2-D joints as one candidate per frame, the focal length (px)."""
    r = SuitRenderer(resample(synth(kind, 3), 30.0), size=(320, 240))
    tr = r.truth()
    T = truth_in_camera(tr)
    s = [tr["joints2d"][t][None].astype(float) for t in range(len(T))]
    return T, BodyProportions.from_points(T, NAMES), s, focal_px(r.camera.fovy, 240)


def test_the_prior_chooses_legs_and_arms_of_an_unseen_performer(prior):
    """Lifting the true projections of performer 3 (not in the prior): the prior's choices are nearer the
    truth than the knee-flexion and forearm priors'."""
    for kind, ratio in (("walk", 0.8), ("wave", 0.5)):
        T, body, s, f = _true_projections(kind)
        without = mpjpe(lift_sequence([c.copy() for c in s], body, f, (160, 120))["poses3d"], T)
        with_prior = mpjpe(lift_sequence([c.copy() for c in s], body, f, (160, 120), prior=prior)["poses3d"], T)
        assert with_prior < ratio * without, (kind, with_prior, without)


def test_a_leg_out_of_view_keeps_the_other_legs_choice(prior):
    T, body, s, f = _true_projections("walk")
    full = lift_sequence([c.copy() for c in s], body, f, (160, 120), prior=prior, smooth3d=0)["poses3d"]
    cut = [c.copy() for c in s]
    for c in cut:
        c[0, TRACKED.index("l_ankle")] = np.nan  # the left ankle past the frame's edge
    res = lift_sequence(cut, body, f, (160, 120), prior=prior, smooth3d=0)
    part = res["poses3d"]
    none = lift_sequence([c.copy() for c in s], body, f, (160, 120), smooth3d=0)["poses3d"]
    rk, ra = NAMES.index("r_knee"), NAMES.index("r_ankle")
    assert np.isfinite(part[:, [rk, ra, NAMES.index("l_knee")]]).all()
    assert res["missing"][:, TRACKED.index("l_ankle")].all()  # reported, a stand-in in the poses

    def err(P):  # the right leg's error relative to the pelvis (m)
        return float(np.linalg.norm((P - P[:, -1:])[:, [rk, ra]] - (T - T[:, -1:])[:, [rk, ra]], axis=2).mean())

    assert err(part) < err(full) + 0.01 < err(none)  # chosen from what is seen, still better than no prior


def test_a_prior_of_other_joints_is_refused(prior):
    odd = PosePrior(["neck", "l_hip", "r_hip", "pelvis"], np.zeros(8), np.zeros((1, 8)), np.ones(1), 0.1, [])
    s = [np.zeros((1, len(TRACKED), 2))]
    with pytest.raises(InvalidArgument, match="not the tracked ones"):
        lift_sequence(s, BodyProportions(), 300.0, (160, 120), prior=odd)


def test_smooth_chosen_smooths_relative_poses_and_commands_within_runs():
    rng = np.random.default_rng(1)
    T = 40
    base = rng.normal(size=(1, len(NAMES), 3))
    P = base + 0.02 * rng.normal(size=(T, len(NAMES), 3))
    P += np.linspace(0, 1, T)[:, None, None]  # the body walks; its pelvis must stay where it is
    P[20] = np.nan  # a lost frame splits the runs
    q = np.clip(rng.normal(size=(T, 4)), -1, 1)
    q[20] = np.nan
    P0, q0 = P.copy(), q.copy()
    ok = [t for t in range(T) if t != 20]
    smooth_chosen([P], [q, None], ok, 2.0)
    assert np.allclose(P[ok, -1], P0[ok, -1])
    assert np.isnan(P[20]).all() and np.isnan(q[20]).all()
    rel, rel0 = P[ok] - P[ok, -1:], P0[ok] - P0[ok, -1:]
    assert rel.std(axis=0).mean() < 0.6 * rel0.std(axis=0).mean()
    assert (q[ok] >= -1).all() and (q[ok] <= 1).all()
    assert np.allclose(q[:20].mean(0), q0[:20].mean(0), atol=0.15)  # a run is smoothed on its own
    # a NaN entry (an arm out of view, filled in later) stays NaN and does not spread to its neighbours
    q = np.zeros((10, 2))
    q[4, 0] = np.nan
    P = np.zeros((10, len(NAMES), 3))
    P[4, 3] = np.nan
    smooth_chosen([P], [q], list(range(10)), 3.0)
    assert np.isnan(q[4, 0]) and np.isfinite(np.delete(q, 4, axis=0)).all() and np.isfinite(q[:, 1]).all()
    assert np.isnan(P[4, 3]).all() and np.isfinite(np.delete(P, 4, axis=0)).all() and np.allclose(np.nan_to_num(P), 0)


def test_save_load_and_bad_files(prior, tmp_path):
    f = tmp_path / "prior.json"
    prior.save(f)
    back = PosePrior.load(f)
    P = _world_to_camera_up(motion_joints(resample(synth("walk", 3), 30.0), NAMES))[::15]
    assert np.allclose(back.cost(P, 0.5), prior.cost(P, 0.5))
    assert back.sources == ["synth 11-13"]
    with pytest.raises(InvalidArgument, match="no such pose prior"):
        PosePrior.load(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{not json")
    with pytest.raises(FormatError, match="not a pose prior"):
        PosePrior.load(tmp_path / "bad.json")
    d = json.loads(f.read_text())
    d["mean"] = d["mean"][:-1]
    (tmp_path / "short.json").write_text(json.dumps(d))
    with pytest.raises(FormatError, match="disagree"):
        PosePrior.load(tmp_path / "short.json")
    with pytest.raises(InvalidArgument, match="frames"):
        PosePrior.fit([np.zeros((10, 3, 3))], NAMES)
    with pytest.raises(InvalidArgument, match="pelvis"):
        PosePrior.fit([np.zeros((10, 2, 3))], ["neck", "l_hip"])
    with pytest.raises(InvalidArgument, match="prior_weight"):
        TrackerConfig(prior_weight=-1.0)


def test_packaged_procedural_prior_is_what_its_script_writes():
    p = procedural_prior()
    assert p.names == NAMES and len(p.components) == 12
    assert "seeds 100-119" in p.sources  # performers far from the demo's (seeds 1-3)
    assert p.noise > 0 and (p.variances > p.noise).all()


def test_cli_prior_and_imitate_with_it(tmp_path, cmu_dir, capsys):
    out = tmp_path / "prior.json"
    assert cli(["video", "prior", str(cmu_dir / "bvh" / "16_11.bvh"), "--out", str(out), "-q"]) == 0
    p = PosePrior.load(out)
    assert p.sources == ["16_11.bvh"] and len(p.components) == 12
    assert cli(["video", "prior", str(tmp_path / "none.bvh"), "--out", str(out), "-q"]) == 2
    assert cli(["video", "prior", str(cmu_dir / "bvh" / "16_11.bvh"), "--components", "0", "--out", str(out)]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text("[]")
    capsys.readouterr()
    assert cli(["video", "imitate", "v.mp4", "--suit", "s.json", "--robot", "hoap2", "--out", "q.npz",
                "--prior", str(bad)]) == 2  # fmt: skip
    assert "not a pose prior" in capsys.readouterr().err
