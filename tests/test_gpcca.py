"""GPCCA (paper 000): fit, imitate, certainty, gating, limits, persistence, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfdkit.cli import main
from lfdkit.errors import DataError, InvalidArgument, LfdError
from lfdkit.motion.synth import synth
from lfdkit.robots import load_robot
from lfdkit.systems.gpcca import GPCCA, ImitationController, evaluate, human_observation, paired_data


@pytest.fixture(scope="module")
def setup():
    robot = load_robot("nao")
    walk = synth("walk", seed=2, duration=5.0, height=1.75, speed=1.0)
    train = paired_data(walk, robot, fps=30.0, start=30, frames=37)
    models = {k: GPCCA(k, max_iter=300).fit(train, robot) for k in ("decomposed", "comprehensive")}
    return robot, walk, train, models


def test_fits_and_imitates_training_and_new_frames(setup):
    robot, walk, train, models = setup
    for kind, g in models.items():
        assert len(g.components_) == (5 if kind == "decomposed" else 1)
        out = g.infer(train.human)
        assert np.rad2deg(np.sqrt(np.mean((out["robot"] - train.robot) ** 2))) < 1.0  # training frames
    from lfdkit.motion.ops import trim

    steady = trim(walk, 96)  # after the 0.6 s start-up ramp: four seconds of walking, mostly unseen frames
    traj, metrics, extra = evaluate(models["decomposed"], steady, robot)
    ref = extra["reference"].positions
    mean_pose = np.rad2deg(np.sqrt(np.mean((ref - train.robot.mean(0)) ** 2)))
    assert metrics["joint_rmse_deg_raw"] < 4.5 and metrics["joint_rmse_deg_raw"] < 0.5 * mean_pose
    assert metrics["joint_limit_violations"] == 0
    assert traj.n_frames == metrics["frames"] == 127
    assert robot.limit_violations(traj.positions) == 0


def test_certainty_higher_at_training_points(setup):
    _, _, train, models = setup
    comp = models["decomposed"].components_[0]
    X = comp.model.X_
    c_train = 1.0 / (comp.forward(X, 0)[1] + comp.forward(X, 1)[1])
    far = X.mean(0) + 8 * X.std(0)
    c_far = 1.0 / (comp.forward(far[None], 0)[1] + comp.forward(far[None], 1)[1])
    assert c_train.min() > 5 * c_far[0]
    assert c_far[0] == pytest.approx(comp.prior_certainty, rel=0.05)


def test_step_equals_batch_inference(setup):
    _, _, train, models = setup
    g = models["decomposed"]
    out = g.infer(train.human[:10])
    # certainty is 1 / predictive variance; at training frames that variance is k** - k K^-1 k, a difference of
    # two numbers near the prior variance, so the two code paths agree to rounding of the prior variance, not
    # of the (tiny) result: compare variances with a tolerance scaled by each component's prior variance
    prior_var = np.array([1.0 / comp.prior_certainty for comp in g.components_])
    for t in range(10):
        r, c, _ = g.step(train.human[t])
        np.testing.assert_allclose(r, out["robot"][t], atol=1e-10)
        var, ref = 1.0 / c, 1.0 / out["certainty"][t]
        assert np.all(np.abs(var - ref) <= 1e-4 * ref + 1e-6 * prior_var), (var, ref, prior_var)


def test_refit_forgets_the_batched_predictor(setup):
    """fit(A); step; fit(B); step agrees with infer of B (the batched predictor of the first fit used to
    survive the refit and answer 0.30 rad off); and a refit model predicts as a fresh fit."""
    from sklearn.base import clone

    robot, walk, train, models = setup
    other = paired_data(synth("walk", seed=5, duration=4.0), robot, fps=30.0, start=20, frames=37)
    g = GPCCA("decomposed", max_iter=300).fit(train, robot)
    g.step(train.human[0])  # builds the batched predictor and the coupling indices
    g.fit(other, robot)
    r, c, _ = g.step(other.human[3])
    np.testing.assert_allclose(r, g.infer(other.human[3:4])["robot"][0], atol=1e-10)
    fresh = clone(g).fit(other, robot)
    assert np.array_equal(fresh.infer(other.human)["robot"], g.infer(other.human)["robot"])


def test_refinement_reaches_the_maximum_likelihood_latent_point(setup):
    """Many lightly damped steps land on the minimum of the weighted human reconstruction error,
    found independently by scipy on the GPLVM's own predict_normalized."""
    from scipy.optimize import minimize

    from lfdkit.latent.batched import refine_latent

    _, _, train, models = setup
    comp = models["decomposed"].components_[0]
    m = comp.model
    from lfdkit.motion.ops import resample

    w7 = resample(synth("walk", seed=7, duration=3.0, height=1.7), 30.0)
    h = human_observation(w7, train.human_names)[0][40:46, comp.hcols]  # unseen frames of another walker
    x0, _ = comp.latent(h)
    x = refine_latent(x0, h, comp.lm, 200, 1e-6)
    Yw = m._normalize(h, 0)

    def sse(xx, i):
        return float(np.sum((Yw[i] - m.predict_normalized(xx[None], 0)[0][0]) ** 2))

    for i in range(len(h)):
        ref = minimize(sse, x[i], args=(i,), method="Nelder-Mead", options={"xatol": 1e-9, "fatol": 1e-12})
        assert sse(x[i], i) <= ref.fun + 1e-9  # no better point nearby: a minimum
        assert sse(x[i], i) < sse(x0[i], i)  # and better than the inverse GP's estimate
    # two damped steps (the default) already improve the reconstruction on every frame
    x3, _ = comp.latent(h, 2, 1.0)
    assert all(sse(x3[i], i) < sse(x0[i], i) for i in range(len(h)))


def test_arm_segments_read_the_spine(setup):
    _, _, train, models = setup
    g = models["decomposed"]
    names = train.human_names
    arm = next(c for c in g.components_ if c.name == "right_arm")
    torso = next(c for c in g.components_ if c.name == "torso")
    read = {names[i].split(".")[0] for i in arm.hcols}
    assert {"rhumerus", "thorax"} <= read and "lhumerus" not in read  # (the walk keeps lowerback still)
    own = {names[i].split(".")[0] for i in arm.hcols[arm.own]}
    assert "thorax" not in own and "rhumerus" in own
    # a spine DOF is reconstructed (and scored) once, by the torso
    spine_col = names.index("thorax.ry")  # the one spine DOF the procedural walk moves
    assert spine_col in torso.hcols[torso.own]
    cols = np.concatenate([c.hcols[c.own] for c in g.components_])
    assert len(cols) == len(np.unique(cols))
    flat = GPCCA("decomposed", max_iter=50, chain=False).fit(train, load_robot("nao"))
    assert "thorax" not in {names[i].split(".")[0] for i in flat.components_[-1].hcols}


def test_gating_holds_the_pose_on_an_out_of_distribution_frame(setup):
    _, _, train, models = setup
    g = models["decomposed"]
    ctl = ImitationController(g, gain=1.0)
    for h in train.human[:5]:
        q_before, _ = ctl.step(h)
    odd = train.human[5].copy()
    odd += 3.0  # every joint three radians off: no training pose is like it
    q, info = ctl.step(odd)
    assert info["gated"].sum() >= 4 and ctl.gated_frames == 1
    for c in np.flatnonzero(info["gated"]):
        cols = g.components_[c].rcols
        np.testing.assert_allclose(q[cols], q_before[cols], atol=1e-12)  # the last confident command is held


def test_output_never_violates_limits(setup):
    robot, _, train, models = setup
    ctl = ImitationController(models["comprehensive"])
    rng = np.random.default_rng(0)
    H = train.human + rng.normal(0, 0.5, train.human.shape)  # noisy pose estimates
    Q, _, _ = ctl.run(H)
    assert robot.limit_violations(Q) == 0
    step = np.abs(np.diff(Q, axis=0))
    assert np.all(step <= robot.velocity_limits / 30.0 + 1e-12)


def test_saved_model_reloads_to_identical_output(setup, tmp_path):
    _, _, train, models = setup
    g = models["decomposed"]
    g.save(tmp_path / "g.npz")
    g2 = GPCCA.load(tmp_path / "g.npz")
    np.testing.assert_array_equal(g2.infer(train.human)["robot"], g.infer(train.human)["robot"])
    np.testing.assert_array_equal(g2.step(train.human[3])[0], g.step(train.human[3])[0])


def test_bad_input(setup, tmp_path):
    robot, walk, train, models = setup
    with pytest.raises(DataError, match="trained for robot 'nao', not 'hoap2'"):
        evaluate(models["decomposed"], walk, load_robot("hoap2"))
    from lfdkit.motion import Motion

    with pytest.raises(LfdError):
        evaluate(models["decomposed"], Motion(np.zeros((5, 2, 3)), ["a", "b"], 30.0), robot)
    with pytest.raises(DataError, match="need more frames than latent dimensions"):
        GPCCA("comprehensive").fit(paired_data(walk, robot, frames=8), robot)
    with pytest.raises(InvalidArgument, match="outside the clip"):
        paired_data(walk, robot, start=100, frames=500)
    with pytest.raises(InvalidArgument, match="refine_iter"):
        GPCCA(refine_iter=-1)
    with pytest.raises(InvalidArgument, match="damping"):
        GPCCA(damping=0.0)
    with pytest.raises(DataError, match="lacks joints the model needs"):
        human_observation(synth("wave", 0).copy(channel_names=["x.rx"], channels=np.zeros((1, 1))), train.human_names)


def test_cli_fit_imitate(tmp_path):
    from lfdkit.motion.io import save_motion

    save_motion(synth("walk", seed=5, duration=4.0), tmp_path / "w.npz")
    assert (
        main(
            [
                "gpcca",
                "fit",
                "--motion",
                str(tmp_path / "w.npz"),
                "--robot",
                "hoap2",
                "--model",
                "decomposed",
                "--start",
                "20",
                "--out",
                str(tmp_path / "m.npz"),
                "--report",
                str(tmp_path / "f.json"),
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "gpcca",
                "imitate",
                "--model",
                str(tmp_path / "m.npz"),
                "--motion",
                str(tmp_path / "w.npz"),
                "--out",
                str(tmp_path / "t.npz"),
                "--plot",
                str(tmp_path / "l.png"),
                "--report",
                str(tmp_path / "i.json"),
                "--rerun",
                str(tmp_path / "g.rrd"),
            ]
        )
        == 0
    )
    from lfdkit.robots import JointTrajectory
    from tests.rrd import check_replay

    rows = check_replay(tmp_path / "g.rrd", JointTrajectory.load(tmp_path / "t.npz").n_frames, robot_bodies=10,
                        expect=("/human/joints",))  # fmt: skip
    assert sum(1 for e in rows if e.startswith("/latent/") and e.endswith("/path")) >= 2  # one per latent space
    f = json.loads((tmp_path / "f.json").read_text())["metrics"]
    # the robot poses of the training frames are fitted closely at their own latent points (Eq. 14 sums
    # variance-weighted squared errors over the robot's joints: 0.1 is a few percent of a std per joint)
    assert f["frames"] == 37 and f["train_robot_wsse_mean"] < 0.1
    m = json.loads((tmp_path / "i.json").read_text())["metrics"]
    for k in (
        "frames",
        "joint_rmse_deg",
        "human_wsse_mean",
        "robot_wsse_mean",
        "certainty_mean",
        "gated_frames",
        "error_certainty_spearman",
        "latency_ms_p50",
        "latency_ms_p99",
        "joint_limit_violations",
    ):
        assert k in m
    assert m["joint_limit_violations"] == 0 and m["joint_rmse_deg"] < 5
    assert (tmp_path / "l.png").read_bytes()[:4] == b"\x89PNG"
    assert (
        main(
            [
                "gpcca",
                "imitate",
                "--model",
                str(tmp_path / "m.npz"),
                "--motion",
                str(tmp_path / "w.npz"),
                "--robot",
                "nao",
                "--out",
                str(tmp_path / "x.npz"),
            ]
        )
        == 2
    )
    assert (
        main(
            [
                "gpcca",
                "fit",
                "--motion",
                str(tmp_path / "w.npz"),
                "--robot",
                "hoap2",
                "--frames",
                "900",
                "--out",
                str(tmp_path / "y.npz"),
            ]
        )
        == 2
    )


def test_cmu_walk_beats_both_baselines(cmu_dir):
    """Paper 000's experiment, shortened: one 37-frame cycle of 35_01 -> 60 frames of 35_02 (NAO)."""
    from sklearn.linear_model import Ridge
    from sklearn.neighbors import KNeighborsRegressor

    from lfdkit.metrics import joint_rmse_deg
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import resample, trim
    from lfdkit.robots.retarget import retarget

    robot = load_robot("nao")
    train = paired_data(load_motion(cmu_dir / "asfamc/35/35_01.amc"), robot, fps=30.0, start=30, frames=37)
    test = trim(resample(load_motion(cmu_dir / "asfamc/35/35_02.amc"), 30.0), 0, 60)
    H = human_observation(test, train.human_names)[0]
    ref = retarget(test, robot).trajectory.positions
    g = GPCCA("decomposed").fit(train, robot)
    ours = joint_rmse_deg(g.infer(H)["robot"], ref)
    nn = joint_rmse_deg(KNeighborsRegressor(1).fit(train.human, train.robot).predict(H), ref)
    ridge = joint_rmse_deg(Ridge(alpha=1.0).fit(train.human, train.robot).predict(H), ref)
    assert ours < 0.9 * min(nn, ridge) and ours < 3.0
    paper = GPCCA("decomposed", chain=False, refine_iter=0).fit(train, robot)  # the paper's inverse GP alone
    assert ours < joint_rmse_deg(paper.infer(H)["robot"], ref)
