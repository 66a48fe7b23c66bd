"""Paper 001 pipeline: training, RANSAC map, INV-Tr, reproduction, persistence."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import DataError, LfdError
from lfdkit.motion.synth import ARM_ACTIONS, synth
from lfdkit.robots import load_robot
from lfdkit.systems.hyperspace import Hyperspace, paired_actions


@pytest.fixture(scope="module")
def trained():
    robot = load_robot("jaco")
    acts = paired_actions([synth(k, s) for k in ARM_ACTIONS for s in (1, 2)], robot)
    return robot, acts, Hyperspace(max_frames=300, grid_steps=5).fit(acts, robot)


def test_refit_forgets_the_inv_tr_tree(trained):
    """After a refit INV-Tr queries the new grid (its KD-tree of the first fit used to survive and index a
    grid of another size), and a refit model decodes as a fresh fit."""
    robot, acts, _ = trained
    h = Hyperspace(max_frames=120, grid_steps=4)
    h.fit(acts[:4], robot)
    x = h.robot_model_.X_[:5]
    h.inv_tr(x)  # builds the KD-tree
    h.fit(acts[4:], robot)
    fresh = Hyperspace(max_frames=120, grid_steps=4).fit(acts[4:], robot)
    assert np.array_equal(h.inv_tr(fresh.robot_model_.X_[:5]), fresh.inv_tr(fresh.robot_model_.X_[:5]))


def test_training_actions_are_reproduced(trained):
    robot, acts, hs = trained
    assert hs.map_.inlier_ratio > 0.6
    errs = [hs.errors(hs.reproduce(a.human), robot, a.ee_target, a.robot)["error_traj_m"] for a in acts]
    assert np.median(errs) < 0.15
    # a wrong map (identity instead of RANSAC's) reproduces much worse
    from lfdkit.latent.correspondence import LatentMap

    good = hs.map_
    hs.map_ = LatentMap(np.diag([-1.0, -1.0, 1.0]), "homography", good.inliers)
    bad = [hs.errors(hs.reproduce(a.human), robot, a.ee_target, a.robot)["error_traj_m"] for a in acts]
    hs.map_ = good
    assert np.median(bad) > 1.5 * np.median(errs)


def test_inv_tr_grid_keeps_only_configurations_on_the_manifold(trained):
    """INV-Tr's grid pairs are those the robot GPLVM reproduces about as well as its own training poses;
    the training pairs are always there."""
    robot, acts, hs = trained
    m, sp = hs.robot_model_, hs.robot_model_.spaces_[0]
    n_train = len(m.X_)
    assert len(hs.grid_q_) >= n_train and hs.grid_size_ == 5 ** len(hs.rcols_)
    q_grid, x_grid = hs.grid_q_[:-n_train][:, hs.rcols_], hs.grid_x_[:-n_train]
    err_train = np.linalg.norm((m.predict(m.X_, 0, return_var=False) - (sp.Yn * sp.std + sp.mean)) / sp.std, axis=1)
    if len(q_grid):
        err = np.linalg.norm((m.predict(x_grid, 0, return_var=False) - q_grid) / sp.std, axis=1)
        assert err.max() <= 2.0 * np.percentile(err_train, 95)
    np.testing.assert_array_equal(hs.grid_x_[-n_train:], m.X_)


def test_inv_tr_stays_in_limits_and_round_trips(trained, tmp_path):
    robot, acts, hs = trained
    rng = np.random.default_rng(0)
    X = rng.normal(size=(50, 2)) * 3
    q = hs.inv_tr(X)
    assert np.all(q >= hs.lower_ - 1e-12) and np.all(q <= hs.upper_ + 1e-12)
    hs.save(tmp_path / "h.npz")
    h2 = Hyperspace.load(tmp_path / "h.npz")
    np.testing.assert_array_equal(h2.inv_tr(X), q)
    np.testing.assert_allclose(h2.reproduce(acts[0].human)["joints"], hs.reproduce(acts[0].human)["joints"])


def test_warp_map_reproduces_better_and_round_trips(trained, tmp_path):
    """The warp map on the same two latent spaces: lower training residual and ERROR_Traj than the
    homography; saved and reloaded, the same map."""
    from lfdkit.latent.correspondence import fit_latent_map

    robot, acts, hs = trained
    Xa, Xb = hs.human_model_.X_, hs.robot_model_.X_
    warp = fit_latent_map(Xa, Xb, kind="warp", seed=hs.seed)
    res = lambda m: np.linalg.norm(m.apply(Xa) - Xb, axis=1)[m.inliers].mean()  # noqa: E731
    assert res(warp) < 0.5 * res(hs.map_)
    good = hs.map_
    err = lambda: np.mean([hs.errors(hs.reproduce(a.human), robot, a.ee_target, a.robot)["error_traj_m"] for a in acts])  # noqa: E731
    e_hom = err()
    hs.map_, hs.map_kind = warp, "warp"
    try:
        assert err() < e_hom
        hs.save(tmp_path / "w.npz")
        h2 = Hyperspace.load(tmp_path / "w.npz")
        assert h2.map_.kind == "warp"
        np.testing.assert_allclose(h2.map_.apply(Xa[:30]), warp.apply(Xa[:30]), atol=1e-12)
    finally:
        hs.map_, hs.map_kind = good, "homography"


def test_bad_input(trained):
    _, _, hs = trained
    with pytest.raises(DataError, match=r"\(T, 9\)"):
        hs.reproduce(np.zeros((5, 6)))


def test_cli_fit_imitate(tmp_path):
    import json

    from lfdkit.cli import main
    from lfdkit.motion.io import save_motion

    assert (
        main(
            [
                "hyperspace",
                "fit",
                "--robot",
                "nao",
                "--builtin-actions",
                "2",
                "--grid-steps",
                "4",
                "--out",
                str(tmp_path / "h.npz"),
                "--report",
                str(tmp_path / "f.json"),
            ]
        )
        == 0
    )
    f = json.loads((tmp_path / "f.json").read_text())["metrics"]
    assert f["actions"] == 10 and 0 < f["ransac_inlier_ratio"] <= 1
    assert 0 < f["map_residual_latent"] < 2  # ERROR_Latent on the training pairs, in latent spreads
    save_motion(synth("reach_side", 55), tmp_path / "m.npz")
    assert (
        main(
            [
                "hyperspace",
                "imitate",
                "--model",
                str(tmp_path / "h.npz"),
                "--motion",
                str(tmp_path / "m.npz"),
                "--out",
                str(tmp_path / "t.npz"),
                "--report",
                str(tmp_path / "i.json"),
                "--plot",
                str(tmp_path / "latent.png"),
                "--video",
                str(tmp_path / "v.mp4"),
                "--rerun",
                str(tmp_path / "h.rrd"),
            ]
        )
        == 0
    )
    from lfdkit.robots import JointTrajectory
    from tests.rrd import check_replay

    check_replay(tmp_path / "h.rrd", JointTrajectory.load(tmp_path / "t.npz").n_frames, robot_bodies=3,
                 expect=("/human/joints", "/ee_target", "/latent/human/path", "/latent/robot/path"))  # fmt: skip
    import matplotlib.image as mpimg

    img = mpimg.imread(tmp_path / "latent.png")
    assert img.shape[1] > 600 and img[..., :3].std() > 0.05  # two panels with content
    import imageio.v2 as imageio

    reader = imageio.get_reader(tmp_path / "v.mp4")
    assert reader.get_data(0).shape == (240, 640, 3)  # human | robot
    m = json.loads((tmp_path / "i.json").read_text())["metrics"]
    assert {
        "frames",
        "error_traj_m",
        "error_latent",
        "path_length_ratio",
        "ransac_inlier_ratio",
        "joint_limit_violations",
    } <= set(m)
    assert m["joint_limit_violations"] == 0 and m["error_traj_m"] < 0.3
    assert 0 < m["error_traj_own_joints_m"] < 0.3  # the robot's own joints through its latent space
    assert (
        main(
            [
                "hyperspace",
                "imitate",
                "--model",
                str(tmp_path / "h.npz"),
                "--motion",
                str(tmp_path / "m.npz"),
                "--robot",
                "jaco",
                "--out",
                str(tmp_path / "x.npz"),
            ]
        )
        == 2
    )
    # a motion unlike the demonstrations (a walk's arm swing: part of it) is flagged, and refused on request
    assert m["off_manifold_fraction"] < 0.05 and "off_manifold_first_frames" in m
    save_motion(synth("walk", 4), tmp_path / "walk.npz")
    base = ["hyperspace", "imitate", "--model", str(tmp_path / "h.npz"), "--motion", str(tmp_path / "walk.npz")]
    assert main([*base, "--out", str(tmp_path / "b.npz"), "--report", str(tmp_path / "b.json")]) == 0
    assert json.loads((tmp_path / "b.json").read_text())["metrics"]["off_manifold_fraction"] > 0.05
    assert main([*base, "--out", str(tmp_path / "r.npz"), "--max-off-manifold", "0.05"]) == 2
    assert not (tmp_path / "r.npz").exists()
    assert main([*base, "--out", str(tmp_path / "r.npz"), "--max-off-manifold", "1.5"]) == 2


def test_manifold_distance_on_values(trained):
    """The GPLVM's predictive variance over its prior: 0 on its training latents, 1 far from them; the
    hyperspace flags a new demonstrator's reach (a trained kind) on no frame and arm motions of kinds it
    was never shown on many (a one-leg balance's arms on most, a walk's swing on a third)."""
    robot, acts, hs = trained
    g = hs.human_model_
    Y = hs._human(acts[0].human)[:, hs.hcols_]
    x = g.project(Y, 0, max_iter=50)
    v, _, _ = g.manifold_distance(Y[:5], g.X_[:5])  # the variance does not depend on Y
    assert v.max() < 1e-3
    with pytest.raises(DataError, match="latent points"):
        g.manifold_distance(Y, g.X_[:5])
    v_far, _, _ = g.manifold_distance(Y[:5], x[:5] + 100.0)
    np.testing.assert_allclose(v_far, 1.0, atol=1e-6)
    # z is the decoding's miss in predictive standard deviations: by hand for one frame
    mean, var = g.predict_normalized(x[:1], 0)
    Yn = (Y[:1] - g._space(0)[0].mean) / g._space(0)[0].std
    if g._space(0)[0].log_w is not None:
        Yn = Yn * np.exp(g._space(0)[0].log_w)
    _, z1, _ = g.manifold_distance(Y[:1], x[:1])
    assert z1[0] == pytest.approx(np.sqrt(np.mean((mean - Yn) ** 2) / var[0]))
    novel = paired_actions([synth("reach_side", 55)], robot)[0]
    assert hs.manifold_distance(novel.human).fraction < 0.05
    flagged = {k: hs.manifold_distance(paired_actions([synth(k, 3)], robot)[0].human) for k in ("walk", "one_leg_balance")}
    assert flagged["one_leg_balance"].fraction > 0.5 and flagged["walk"].fraction > 0.25
    assert flagged["one_leg_balance"].reconstruction_error.max() > 0.25  # the pose, not only the latent, is unlike


def test_back_constraint_projects_new_demonstrators_consistently(tmp_path):
    """Back-constrained GPLVMs: a new person's arm and the robot's joints for it land closer together in
    the robot latent (ERROR_Latent about 30 % lower on NAO); the option survives save/load. Both fits are
    non-convex: OpenBLAS's kernel for the CPU moves the ratio (0.70-0.72 over its Haswell, SkylakeX and Zen
    kernels on one machine), so the bound leaves room for that and still needs a clear gain."""
    robot = load_robot("nao")
    acts = paired_actions([synth(k, s) for k in ARM_ACTIONS for s in (1, 2)], robot)
    novel = paired_actions([synth(k, s) for k in ARM_ACTIONS for s in (998, 999)], robot)

    def latent_error(hs):
        return np.mean([hs.errors(hs.reproduce(a.human), robot, a.ee_target, a.robot)["error_latent"] for a in novel])

    free = Hyperspace(max_frames=300, grid_steps=5).fit(acts, robot)
    bc = Hyperspace(max_frames=300, grid_steps=5, back_constraint=2.0).fit(acts, robot)
    assert bc.human_model_.back_constraint == bc.robot_model_.back_constraint == 2.0
    assert latent_error(bc) < 0.8 * latent_error(free)
    bc.save(tmp_path / "bc.npz")
    h2 = Hyperspace.load(tmp_path / "bc.npz")
    assert h2.back_constraint == 2.0
    np.testing.assert_allclose(h2.reproduce(novel[0].human)["joints"], bc.reproduce(novel[0].human)["joints"])
    from lfdkit.cli import main

    args = ["hyperspace", "fit", "--robot", "nao", "--builtin-actions", "1", "--out", str(tmp_path / "x.npz")]
    assert main([*args, "--back-constraint", "0"]) == 2
    assert not (tmp_path / "x.npz").exists()


def test_path_length_ratio_is_one_for_the_kinesthetic_pairing(trained):
    """The robot's own paired joints follow the human wrist: its end-effector path is as long (ratio ~1);
    a trajectory with frame-to-frame jitter added is measurably longer."""
    robot, acts, hs = trained
    a = acts[0]
    out = hs.reproduce(a.human)
    own = dict(out, joints=a.robot)
    assert hs.errors(own, robot, a.ee_target, a.robot)["path_length_ratio"] == pytest.approx(1.0, abs=0.1)
    rng = np.random.default_rng(0)
    jitter = dict(out, joints=a.robot + rng.normal(0, 0.05, a.robot.shape))
    assert hs.errors(jitter, robot, a.ee_target, a.robot)["path_length_ratio"] > 1.5
    with pytest.raises(LfdError, match="smooth"):
        Hyperspace(smooth=-1)


def test_own_joints_error_and_map_residual_measure_the_latent_space_not_the_map(trained):
    """``error_traj_own_joints_m`` is the robot's own joints through its latent space and INV-Tr (computed
    by hand here): below ERROR_Traj on the training demonstrations on average (not on each: where the
    robot's own joints project onto another demonstration's track, the mapped path can decode better, as
    the bench found on NAO's push_forward), lower there than on another person's
    demonstrations of the same kinds, independent of the mapped trajectory. ``map_residual`` is
    ERROR_Latent's metric on the map's training correspondences: 0 for an exact map, larger when the map
    is perturbed."""
    robot, acts, hs = trained
    a = acts[0]
    out = hs.reproduce(a.human)
    e = hs.errors(out, robot, a.ee_target, a.robot)
    own = hs.robot_model_.project(a.robot[:, hs.rcols_], 0, max_iter=50)
    q = hs.decode(own)[1]
    ee = robot.fk(hs.full_joints(q, robot), [robot.mapping["arms"]["right"]["end_effector"]])[:, 0]
    assert e["error_traj_own_joints_m"] == pytest.approx(np.linalg.norm(ee - a.ee_target, axis=1).mean(), rel=1e-9)
    train = [hs.errors(hs.reproduce(x.human), robot, x.ee_target, x.robot) for x in acts]
    own_train = np.mean([r["error_traj_own_joints_m"] for r in train])
    assert own_train < 0.75 * np.mean([r["error_traj_m"] for r in train])  # the map adds error on top
    new = paired_actions([synth(k, 999) for k in ARM_ACTIONS[1:3]], robot)
    f_new = [hs.errors(hs.reproduce(x.human), robot, x.ee_target, x.robot)["error_traj_own_joints_m"] for x in new]
    assert np.mean(f_new) > 1.5 * np.mean([r["error_traj_own_joints_m"] for r in train[2:6]])  # same kinds
    wrong = dict(out, joints=np.tile(a.robot[0], (len(a.robot), 1)))  # another mapped trajectory: the same
    assert hs.errors(wrong, robot, a.ee_target, a.robot)["error_traj_own_joints_m"] == e["error_traj_own_joints_m"]
    d = hs.mahalanobis(out["robot_latent"], own)
    assert e["error_latent"] == pytest.approx(d.mean()) and e["error_latent_sq"] == pytest.approx(np.mean(d**2))
    assert e["error_latent_sq"] >= e["error_latent"] ** 2  # Jensen: equal only for a constant distance
    r0 = hs.map_residual()
    assert 0 < r0 < 1.0
    assert hs.mahalanobis(hs.robot_model_.X_, hs.robot_model_.X_).max() == 0
    H = hs.map_.H.copy()
    try:
        hs.map_.H = H @ np.array([[1.0, 0, 1.0], [0, 1.0, 0], [0, 0, 1.0]])  # shift the actor's latent
        assert hs.map_residual() > r0 + 0.1
    finally:
        hs.map_.H = H


@pytest.fixture(scope="module")
def shared_nao():
    robot = load_robot("nao")
    acts = paired_actions([synth(k, s) for k in ARM_ACTIONS for s in (1, 2)], robot)
    return robot, acts, Hyperspace(max_frames=240, grid_steps=4, decoder="shared").fit(acts, robot)


def test_shared_decoder_is_the_shared_latent_mean_and_survives_save_load(shared_nao, tmp_path):
    """``decoder="shared"``: the human arm projected into one latent space of both agents, the robot joints its
    GP mean there (computed by hand here: project, predict, smooth, clip); the paper's pieces are still fitted
    (the HRC tasks use them) and the paper decoder of the same model differs; the model survives save/load."""
    from scipy.ndimage import gaussian_filter1d

    from lfdkit.systems.hyperspace import normalized_arm

    robot, acts, hs = shared_nao
    m = hs.shared_model_
    assert m.n_spaces == 2 and m.latent_dim == 3 and hs.robot_model_.latent_dim == 2
    a = acts[3]
    out = hs.reproduce(a.human)
    x = m.project(normalized_arm(a.human)[:, hs.hcols_], 0, max_iter=50)
    q = np.tile(hs.rconst_, (len(x), 1))
    q[:, hs.rcols_] = m.predict(x, 1, return_var=False)
    q = np.clip(gaussian_filter1d(q, hs.smooth, axis=0, mode="nearest"), hs.lower_, hs.upper_)
    np.testing.assert_allclose(out["shared_latent"], x)
    np.testing.assert_allclose(out["joints"], q)
    # a training demonstration comes back near its paired joints (the GP mean interpolates its data) and its
    # end effector near the human wrist's target; which decoder is better on new people is the bench's question
    assert np.abs(out["joints"] - a.robot).mean() < 0.2
    assert hs.errors(out, robot, a.ee_target, a.robot)["error_traj_m"] < 0.06
    assert hs.get_params()["decoder"] == "shared" and hs.get_params()["shared_dim"] == 3
    hs.save(tmp_path / "s.npz")
    h2 = Hyperspace.load(tmp_path / "s.npz")
    assert h2.decoder == "shared"
    np.testing.assert_allclose(h2.reproduce(a.human)["joints"], out["joints"])
    with pytest.raises(LfdError, match="decoder"):
        Hyperspace(decoder="nearest")
    with pytest.raises(LfdError, match="decoder"):
        hs.with_decoder("nearest")
    with pytest.raises(LfdError, match="shared_dim"):
        Hyperspace(shared_dim=0)


def test_with_decoder_shares_the_paper_pieces_and_fits_on_the_same_frames(shared_nao, tmp_path):
    """``with_decoder`` returns a new model whose paper pieces are this one's (not refitted) and whose decoder is
    fitted on the frames both GPLVMs were fitted on; ``direct`` is GP regression from those human frames to those
    robot frames (fitted by hand here) and survives save/load; the original model is unchanged."""
    from lfdkit.latent import GPRegression

    robot, acts, hs = shared_nao
    paper = hs.with_decoder("paper")
    direct = hs.with_decoder("direct")
    assert hs.decoder == "shared" and paper.decoder == "paper" and not hasattr(paper, "shared_model_")
    assert direct.human_model_ is hs.human_model_ and direct.map_ is hs.map_
    H, R = hs._training_pairs()
    assert H.shape == (len(hs.human_model_.X_), len(hs.hcols_)) and R.shape[1] == len(hs.rcols_)
    from lfdkit.systems.hyperspace import normalized_arm

    np.testing.assert_allclose(H[0], normalized_arm(acts[0].human)[0, hs.hcols_], atol=1e-9)  # the first frame
    np.testing.assert_allclose(R[0], acts[0].robot[0, hs.rcols_], atol=1e-9)
    a = acts[2]
    ref = GPRegression().fit(H, R).predict(normalized_arm(a.human)[:, hs.hcols_])
    q = np.tile(hs.rconst_, (len(ref), 1))
    q[:, hs.rcols_] = ref
    from scipy.ndimage import gaussian_filter1d

    q = np.clip(gaussian_filter1d(q, hs.smooth, axis=0, mode="nearest"), hs.lower_, hs.upper_)
    np.testing.assert_allclose(direct.reproduce(a.human)["joints"], q, atol=1e-8)
    np.testing.assert_allclose(paper.reproduce(a.human)["joints"], hs.decode(hs.map_.apply(
        hs.human_model_.project(normalized_arm(a.human)[:, hs.hcols_], 0, max_iter=50)))[1])  # fmt: skip
    direct.save(tmp_path / "d.npz")
    np.testing.assert_allclose(Hyperspace.load(tmp_path / "d.npz").reproduce(a.human)["joints"], q, atol=1e-8)


def test_cli_fit_with_real_demos_and_the_shared_decoder(tmp_path):
    """``hyperspace fit --demos FILE --decoder shared``: the file is paired kinesthetically and named after
    itself in the repertoire; imitate reports the decoder."""
    import json

    from lfdkit.cli import main
    from lfdkit.motion.io import save_motion

    save_motion(synth("wave", 77), tmp_path / "my_wave.npz")
    save_motion(synth("reach_top", 78), tmp_path / "novel.npz")
    fit = ["hyperspace", "fit", "--robot", "nao", "--builtin-actions", "1", "--grid-steps", "4",
           "--demos", str(tmp_path / "my_wave.npz"), "--decoder", "shared", "--out", str(tmp_path / "h.npz"),
           "--report", str(tmp_path / "f.json")]  # fmt: skip
    assert main(fit) == 0
    f = json.loads((tmp_path / "f.json").read_text())["metrics"]
    assert f["decoder"] == "shared" and f["actions"] == len(ARM_ACTIONS) + 1
    assert "my_wave" in Hyperspace.load(tmp_path / "h.npz").repertoire_
    im = ["hyperspace", "imitate", "--model", str(tmp_path / "h.npz"), "--motion", str(tmp_path / "novel.npz"),
          "--out", str(tmp_path / "t.npz"), "--report", str(tmp_path / "i.json")]  # fmt: skip
    assert main(im) == 0
    r = json.loads((tmp_path / "i.json").read_text())["metrics"]
    hs = Hyperspace.load(tmp_path / "h.npz")
    robot = load_robot("nao")
    from lfdkit.motion.io import load_motion

    act = paired_actions([load_motion(tmp_path / "novel.npz")], robot)[0]
    e = hs.errors(hs.reproduce(act.human), robot, act.ee_target, act.robot)
    # the CLI runs under its BLAS thread limit: the projection's optimiser sees other rounding (a few per cent)
    assert r["decoder"] == "shared" and r["error_traj_m"] == pytest.approx(e["error_traj_m"], rel=0.05)
    assert r["error_traj_m"] < 0.2  # six training demonstrations: a rough model, but on the arm's scale
    with pytest.raises(SystemExit) as e:  # argparse: an unknown decoder is a usage error
        main([*fit[:-4], "--decoder", "nearest", "--out", str(tmp_path / "x.npz")])
    assert e.value.code == 2
    missing = [*fit[:-4], "--demos", str(tmp_path / "missing.bvh"), "--out", str(tmp_path / "x.npz")]
    assert main(missing) == 2 and not (tmp_path / "x.npz").exists()  # a demonstration that does not exist


def test_agents_keep_the_start_rule_their_figures_were_measured_with(trained):
    """The GP core's multiscale default changed (issue 22); the hyperspace's GPLVMs keep the old rule (starts
    compared on the coarsest level, fitted there to 1e-9) until its benchmarks choose (docs/hyperspace.md)."""
    _, _, hs = trained
    for m in (hs.human_model_, hs.robot_model_):
        assert (m.compare_rows, m.coarse_tol) == (0, 1e-9)


def test_task_decoder_is_the_hand_gp_then_the_pairing_ik_and_survives_save_load(trained, tmp_path):
    """``decoder="task"``: GP regression from the shoulder-relative arm (:func:`task_features`) to the hand
    position the paired joints put the robot at, then the pairing's IK: computed by hand here. A new
    demonstrator of a trained kind is reproduced within the procedural goal (the hand map is near linear, the IK
    reaches it), with the path about as long as the wrist's; the model survives save/load, and a loaded paper
    model can take the task decoder (its training pairs are in the file)."""
    from lfdkit.latent import GPRegression
    from lfdkit.robots.retarget import track_arm_targets
    from lfdkit.systems.hyperspace import task_features

    robot, acts, hs = trained
    task = hs.with_decoder("task")
    arm = robot.mapping["arms"]["right"]
    assert arm.elbow_cost == 0 and task.task_y_.shape == (len(hs.human_model_.X_), 3)  # JACO: the hand only
    ee_train = robot.fk(hs.full_joints(hs._training_pairs()[1], robot), [arm["end_effector"]])[:, 0]
    np.testing.assert_allclose(task.task_y_, ee_train, atol=1e-9)  # rcols_ are all of JACO's arm joints here
    novel = paired_actions([synth("reach_side", 991)], robot)[0]
    out = task.reproduce(novel.human, robot)
    ee = GPRegression("rbf+linear").fit(task.task_x_, task.task_y_).predict(task_features(novel.human))
    ee[:, 2] = np.maximum(ee[:, 2], robot.mapping.workspace_min_z)
    Q, _ = track_arm_targets(robot, "right", ee, None, escape=True)
    np.testing.assert_allclose(out["ee_targets"], ee, atol=1e-6)
    np.testing.assert_allclose(out["joints"], Q[:, robot.joint_index(hs.joints_)], atol=1e-5)
    e = task.errors(out, robot, novel.ee_target, novel.robot)
    assert e["error_traj_m"] < 0.03 and 0.9 < e["path_length_ratio"] < 1.1
    assert e["error_traj_m"] < 0.5 * hs.errors(hs.reproduce(novel.human), robot, novel.ee_target, novel.robot)["error_traj_m"]
    with pytest.raises(LfdError, match="pass robot"):
        task.reproduce(novel.human)
    with pytest.raises(LfdError, match="trained for robot"):
        task.reproduce(novel.human, load_robot("nao"))
    task.save(tmp_path / "t.npz")
    np.testing.assert_allclose(Hyperspace.load(tmp_path / "t.npz").reproduce(novel.human, robot)["joints"], out["joints"])
    hs.save(tmp_path / "p.npz")
    again = Hyperspace.load(tmp_path / "p.npz").with_decoder("task")
    np.testing.assert_allclose(again.reproduce(novel.human, robot)["joints"], out["joints"], atol=1e-6)


def test_cli_decoder_choices_are_the_models():
    from lfdkit.cli.hyperspace_cmd import DECODER_CHOICES
    from lfdkit.systems.hyperspace import DECODERS

    assert DECODER_CHOICES == DECODERS


def test_track_arm_targets_checks_its_targets():
    from lfdkit.robots.retarget import track_arm_targets

    robot = load_robot("jaco")
    with pytest.raises(LfdError, match=r"\(T, 3\)"):
        track_arm_targets(robot, "right", np.zeros((4, 2)), None)
    with pytest.raises(LfdError, match="no left arm"):
        track_arm_targets(robot, "left", np.zeros((4, 3)), None)


def test_corner_escape_reaches_an_overhead_wave_the_warm_started_ik_loses(interaction_dir):
    """A real overhead wave (pair 2, user 1, its annotated segment) drives JACO's warm-started pairing IK into a
    corner of its joint box (a joint at a stop, the hand far from a reachable target) for most of the clip; the
    escape solves such frames again from the start pose and keeps what is closer. Each escape is a jump: the
    feasibility layer re-times it."""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import trim
    from lfdkit.robots.retarget import ESCAPE_ERROR, track_arm_targets

    seg = next(line.split() for line in (interaction_dir / "annotation.txt").read_text().splitlines()
               if line.split()[:3] == ["w", "2", "0"])  # fmt: skip
    m = load_motion(interaction_dir / "waving" / "pair_2_rec_0_user_1.txt")
    robot = load_robot("jaco")
    arm = robot.mapping["arms"]["right"]
    act = paired_actions([trim(m, int(seg[3]), min(int(seg[4]), m.n_frames))], robot)[0]
    err = {}
    for escape in (False, True):
        Q, _ = track_arm_targets(robot, "right", act.ee_target, None, escape=escape)
        err[escape] = np.linalg.norm(robot.fk(Q, [arm["end_effector"]])[:, 0] - act.ee_target, axis=1)
    assert err[False].mean() > ESCAPE_ERROR and err[True].mean() < 0.02 and err[True].max() < 0.1


def test_cli_fit_and_imitate_with_the_task_decoder(tmp_path):
    """``hyperspace fit --decoder task`` then ``imitate``: the report names the decoder and its ERROR_Traj is the
    model's on the same motion (the task decoder needs the robot; the CLI passes it)."""
    import json

    from lfdkit.cli import main
    from lfdkit.motion.io import load_motion, save_motion

    save_motion(synth("reach_top", 78), tmp_path / "novel.npz")
    fit = ["hyperspace", "fit", "--robot", "nao", "--builtin-actions", "1", "--grid-steps", "4", "--decoder", "task",
           "--out", str(tmp_path / "h.npz")]  # fmt: skip
    assert main(fit) == 0
    im = ["hyperspace", "imitate", "--model", str(tmp_path / "h.npz"), "--motion", str(tmp_path / "novel.npz"),
          "--out", str(tmp_path / "t.npz"), "--report", str(tmp_path / "i.json")]  # fmt: skip
    assert main(im) == 0
    r = json.loads((tmp_path / "i.json").read_text())["metrics"]
    hs, robot = Hyperspace.load(tmp_path / "h.npz"), load_robot("nao")
    act = paired_actions([load_motion(tmp_path / "novel.npz")], robot)[0]
    e = hs.errors(hs.reproduce(act.human, robot), robot, act.ee_target, act.robot)
    assert r["decoder"] == "task" and r["error_traj_m"] == pytest.approx(e["error_traj_m"], rel=0.05, abs=1e-3)
    assert r["error_traj_m"] < 0.1  # five training demonstrations, one per kind: a rough model
