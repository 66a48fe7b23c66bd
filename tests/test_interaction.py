"""Paper 003: pair frame, posture spaces, key poses, segmentation, HMM selection, interaction meshes,
the online responder, the CLI and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfdkit.errors import DataError, InvalidArgument
from lfdkit.interact import (
    EuclideanSelector,
    HMMSelector,
    PhaseHMMSelector,
    PostureSpace,
    causal_velocity,
    deform,
    fit_key_poses,
    mesh_edges,
    pair_frame,
    segment_trajectory,
    segment_weights,
)
from lfdkit.interact.selection import collapse
from lfdkit.motion.synth import synth
from lfdkit.systems.interaction import InteractionModel, demo_from_pair, evaluate_run


def test_pair_frame_removes_the_sensor_placement():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(20, 8, 3)) * 0.1
    B = A + np.array([0.9, 0.1, 0.0])
    c, s = np.cos(2.5), np.sin(2.5)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    move = np.array([3.0, -1.0, 0.4])  # the same pair seen from elsewhere (the other side of a sensor)
    f1, f2 = pair_frame(A, 0, B), pair_frame(A @ Rz.T + move, 0, B @ Rz.T + move)
    np.testing.assert_allclose(f1.apply(B), f2.apply(B @ Rz.T + move), atol=1e-12)
    np.testing.assert_allclose(f1.inverse(f1.apply(A)), A, atol=1e-12)
    assert f1.apply(B[:10, 0]).mean(0)[0] > 0.8  # the partner is along +x
    with pytest.raises(DataError, match="partner"):
        pair_frame(A, 0)


def test_posture_space_key_poses_and_segments():
    rng = np.random.default_rng(1)
    centres = np.array([[0, 0, 0, 0], [3, 0, 1, 0], [0, 3, 0, 1.0]])
    Z = np.concatenate([c + 0.1 * rng.normal(size=(80, 4)) for c in centres])
    kp = fit_key_poses(Z, k_range=(1, 6))
    assert kp.k == 3  # BIC finds the three clusters
    lab = kp.assign(Z)
    assert all(len(set(lab[i * 80 : (i + 1) * 80])) == 1 for i in range(3))
    Y = np.hstack([Z, Z @ rng.normal(size=(4, 6))])  # 10-D data of rank 4
    ps = PostureSpace(0.999).fit(Y)
    assert ps.dim == 4 and ps.explained_ > 0.999
    np.testing.assert_allclose(ps.inverse(ps.transform(Y)), Y, atol=1e-6)
    # a trajectory that dwells, moves, dwells: segment starts near the changes
    t = np.concatenate([np.zeros(40), np.linspace(0, 1, 30), np.ones(40)])
    traj = np.column_stack([t, 0.5 * t]) + 0.01 * rng.normal(size=(110, 2))
    starts = segment_trajectory(traj, min_len=10)
    assert starts[0] == 0 and any(35 <= s <= 50 for s in starts) and len(starts) <= 8


def test_hmm_selection_uses_context_and_euclidean_baseline():
    assert collapse(np.array([1, 1, 2, 2, 2, 1, 3])).tolist() == [1, 2, 1, 3]
    seqs = [np.array([0, 1, 2, 0]), np.array([0, 3, 4, 0])]  # both start and end in key pose 0 (rest)
    h = HMMSelector().fit(seqs, 5)
    assert np.argmax(h.posterior(np.array([0, 0, 1, 1, 2]))) == 0
    assert np.argmax(h.posterior(np.array([0, 3, 3, 4, 4, 0]))) == 1  # back at rest: context decides
    p = h.posterior(np.array([0]))
    assert p == pytest.approx([0.5, 0.5])  # rest alone is ambiguous
    for seq in ([0, 1, 1, 3, 4, 2, 0], [4, 4, 3], [2]):  # our forward pass == hmmlearn's forward-backward
        np.testing.assert_allclose(h.posterior(np.array(seq)), h.posterior_hmmlearn(np.array(seq)), atol=1e-10)
    e = EuclideanSelector().fit(np.array([[0.0, 0], [1, 1]]), np.array([0, 1]))
    assert e.select(np.array([0.9, 0.8])) == 1


def test_phase_hmm_tells_the_order_of_the_same_poses():
    """Two interactions through the same poses in opposite order (rocket vs parachute): the paper's
    one-state HMM sees the same key poses and cannot tell them apart; the phase HMM can."""
    rng = np.random.default_rng(3)
    t = np.linspace(0, 1, 90)
    up = np.column_stack([np.concatenate([np.zeros(20), t, np.ones(20)])[:130], np.zeros(130)])
    demos = [up, up[::-1].copy()]  # rise vs sink, the same points

    def feats(x):
        return np.hstack([x, causal_velocity(x, 3)])

    h = PhaseHMMSelector(phase_len=15).fit([feats(d) for d in demos])
    hk = HMMSelector().fit([np.digitize(d[:, 0], [0.25, 0.5, 0.75]) for d in demos], 4)
    acc, acc_paper = [], []
    for i, d in enumerate(demos):  # another person: 30 % slower, offset, noisy
        x = np.interp(np.linspace(0, len(d) - 1, 170), np.arange(len(d)), d[:, 0])
        x = 0.9 * x + 0.05 + 0.02 * rng.normal(size=x.size)
        X = np.column_stack([x, np.zeros_like(x)])
        P = h.filter(feats(X))
        assert P.shape == (170, 2)
        np.testing.assert_allclose(P.sum(1), 1.0)
        mid = slice(60, 150)  # while moving and after
        acc.append(np.mean(P[mid].argmax(1) == i))
        keys = np.digitize(x, [0.25, 0.5, 0.75])
        acc_paper.append(np.mean([np.argmax(hk.posterior(keys[max(0, k - 29) : k + 1])) == i for k in range(60, 150)]))
    assert min(acc) > 0.9
    assert min(acc_paper) < 0.7  # the reversed interaction looks the same to the paper's HMM
    # the numpy forward filter == hmmlearn's GaussianHMM posterior on each prefix, summed over phases
    X = feats(np.column_stack([np.linspace(0, 1, 40), np.zeros(40)]))
    P, hl = h.filter(X), h.to_hmmlearn()
    for k in (0, 5, 39):
        ref = np.bincount(h.owner_, hl.predict_proba(X[: k + 1])[-1], minlength=2)
        np.testing.assert_allclose(P[k], ref, atol=1e-8)
    # state round trip and online == offline
    h2 = PhaseHMMSelector.from_state(*h.to_state())
    np.testing.assert_allclose(np.array([h2.step(x) for x in X]), P)
    np.testing.assert_allclose(causal_velocity(np.arange(6.0)[:, None], 2)[:, 0], [0, 0.5, 1, 1, 1, 1])
    with pytest.raises(InvalidArgument, match="phase_len"):
        PhaseHMMSelector(phase_len=1)
    with pytest.raises(DataError, match="feature trajectories"):
        PhaseHMMSelector().fit([np.zeros((10, 2)), np.zeros((10, 3))])


def test_mesh_deformation_follows_the_observed_agent():
    rng = np.random.default_rng(2)
    Po, Pc = rng.normal(size=(8, 3)), rng.normal(size=(8, 3)) + [1.0, 0, 0]
    corr = np.abs(np.corrcoef(rng.normal(size=(8, 50))))
    for topo in ("correlation", "delaunay", "full"):
        E = mesh_edges(Po, Pc, topo, corr)
        assert E.shape[1] == 2 and np.all(E[:, 0] < E[:, 1])
        shift = np.array([0.0, 0.0, 0.3])
        X, e0, e1 = deform(Po, Pc, Po + shift, E, np.zeros(8), reg=1e-9)
        if topo != "correlation":  # connected meshes: a rigid shift of the observed agent moves everything
            np.testing.assert_allclose(X, Pc + shift, atol=1e-5)
            assert e1 < 1e-9 < e0
    E = mesh_edges(Po, Pc, "full")
    assert len(E) == 16 * 15 // 2
    Ec = mesh_edges(Po, Pc, "correlation", corr, n_pairs=1)
    d = np.linalg.norm(Po[:, None] - Pc[None], axis=2)
    u, l = np.unravel_index(np.argmin(d), d.shape)
    assert [u, 8 + l] in Ec.tolist() and len(Ec) == 6  # one tetrahedron on the closest pair
    # held markers stay put; the soft weight follows Eq. 5
    X, _, _ = deform(Po, Pc, Po + [0, 0, 0.3], mesh_edges(Po, Pc, "full"), np.full(8, 1e6))
    np.testing.assert_allclose(X, Pc, atol=1e-4)
    t = np.linspace(0, 1, 60)
    still = np.zeros((60, 1, 3))
    smooth = np.stack([np.sin(2 * np.pi * t), t, t * 0], axis=1)[:, None]
    w = segment_weights(np.concatenate([still, smooth], axis=1))
    assert w[0] == 1.0 and w[1] < 0.1


@pytest.fixture(scope="module")
def handover_model():
    return InteractionModel().fit([demo_from_pair(*synth(k, 0), k) for k in ("handover", "handshake", "high_five")])


def test_responder_adapts_to_a_higher_hand_over(handover_model):
    from lfdkit.robots import load_robot

    jaco = load_robot("jaco")
    obs, par = synth("handover", 5, offset=[0, 0, 0.3])
    tc = int(round(obs.source["synth"]["t_contact_s"] * 30))
    # the paper's followed demonstration, and the nearest moments' (whose mesh gate gives up some of the lift
    # where the demonstration's hands are still apart on the approach)
    for prediction, within in (("demo", 0.12), ("moments", 0.15)):
        ho = InteractionModel(prediction=prediction).fit([handover_model.demos_[0]])
        errs = {}
        for topo in ("correlation", "delaunay"):
            r = evaluate_run(ho, obs, jaco, partner=par, topology=topo)
            errs[topo] = abs(r["replay"]["controlled"][tc, 6, 2] - r["partner"][tc, 6, 2])
            m = r["metrics"]
            assert m["joint_limit_violations"] == 0 and m["deformation_energy_after"] < m["deformation_energy_before"]
        demo_h = ho.demos_[0].controlled[:, 6, 2].max()
        assert r["partner"][tc, 6, 2] > demo_h + 0.2  # the truth really is far from the demonstration
        assert errs["correlation"] < within and errs["correlation"] < 0.5 * errs["delaunay"], prediction


def test_model_round_trip_and_bad_input(handover_model, tmp_path):
    from lfdkit.robots import load_robot

    handover_model.save(tmp_path / "m.npz")
    m2 = InteractionModel.load(tmp_path / "m.npz")
    obs, par = synth("high_five", 3)
    jaco = load_robot("jaco")
    r1 = evaluate_run(handover_model, obs, jaco, partner=par, truth_label="high_five")
    r2 = evaluate_run(m2, obs, jaco, partner=par, truth_label="high_five")
    np.testing.assert_allclose(r1["replay"]["controlled"], r2["replay"]["controlled"])
    assert r1["metrics"]["selection_accuracy"] == r2["metrics"]["selection_accuracy"]
    np.testing.assert_array_equal(r1["replay"]["phase"], r2["replay"]["phase"])
    # the responder's online phase posterior is the offline filter over the whole recording
    from lfdkit.systems.interaction import phase_features, posture_features

    Z = handover_model.G_.transform(posture_features(r1["observed"], handover_model.markers_, handover_model._use))
    offline = handover_model.phase_hmm_.filter(phase_features(Z)).argmax(1)
    np.testing.assert_array_equal(r1["replay"]["phase"], offline)
    with pytest.raises(InvalidArgument, match="selector"):
        InteractionModel(selector="best")
    # a model file from before the phase HMM: a clear error, not a KeyError
    from lfdkit.errors import ModelFileError
    from lfdkit.latent.modelio import load_model, save_model

    a, meta = load_model(tmp_path / "m.npz", "InteractionModel")
    save_model(
        tmp_path / "old.npz", "InteractionModel", {k: v for k, v in a.items() if not k.startswith("phase_hmm/")}, meta
    )
    with pytest.raises(ModelFileError, match="older lfdkit"):
        InteractionModel.load(tmp_path / "old.npz")
    from lfdkit.motion.ops import trim

    with pytest.raises(DataError, match="differ in length"):
        demo_from_pair(obs, trim(par, 0, 50), "x")
    with pytest.raises(InvalidArgument, match="not one of the model's interactions"):
        evaluate_run(handover_model, obs, jaco, truth_label="juggling")
    with pytest.raises(InvalidArgument, match="outside the recording"):
        evaluate_run(handover_model, obs, jaco, segment="0:100000")
    with pytest.raises(DataError, match="trained on 8 markers"):
        from lfdkit.systems.interaction import Responder

        Responder(handover_model).step(np.zeros((6, 3)))


def test_several_demonstrations_per_interaction(handover_model, tmp_path):
    """Two people's demonstrations of one interaction: the selectors sum over them, the responder follows
    the chosen interaction's most probable demonstration, and the model file keeps the grouping."""
    from lfdkit.systems.interaction import Responder, prepare_observed, replay

    extra = [demo_from_pair(*synth(k, 6), k) for k in ("handover", "handshake")]
    model = InteractionModel().fit(handover_model.demos_ + extra)
    assert model.labels_ == ["handover", "handshake", "high_five", "handover", "handshake"]
    assert model.interactions_ == ["handover", "handshake", "high_five"] and model.n_interactions == 3
    np.testing.assert_array_equal(model.demo_class_, [0, 1, 2, 0, 1])
    np.testing.assert_allclose(model.by_interaction([0.1, 0.2, 0.3, 0.15, 0.25]), [0.25, 0.45, 0.3])
    # the interaction with the larger sum wins even when another one has the single largest demonstration
    assert model.choose([0.3, 0.0, 0.4, 0.3, 0.0]) == (0, 0)
    s = Responder(model).step(model.demos_[3].observed[0])
    assert s["posterior"].shape == (3,) and abs(s["posterior"].sum() - 1) < 1e-9
    O, _ = prepare_observed(model, *synth("high_five", 3))
    rp = replay(model, O)
    active = np.linalg.norm(O[:, 6] - O[0, 6], axis=1) > 0.05
    assert np.mean(rp["labels"][active] == 2) > 0.8  # indices into interactions_, not demonstrations
    assert all(model.demo_class_[d] == c for d, c in zip(rp["demos"], rp["labels"], strict=True))
    model.save(tmp_path / "m2.npz")
    back = InteractionModel.load(tmp_path / "m2.npz")
    assert back.interactions_ == model.interactions_ and back.labels_ == model.labels_
    np.testing.assert_array_equal(replay(back, O)["labels"], rp["labels"])


def test_moments_prediction_on_a_hand_computation(handover_model):
    """The partner the mesh adapts is the mean of both agents over the chosen interaction's demonstrations, each at
    its moment nearest to the live one; the mesh's change is gated by how far apart that mean's hands are."""
    from lfdkit.interact.demos import posture_features
    from lfdkit.interact.mesh import deform
    from lfdkit.interact.selection import delay_embed
    from lfdkit.systems.interaction import prepare_observed, replay

    model = InteractionModel().fit(handover_model.demos_ + [demo_from_pair(*synth(k, 6), k) for k in ("handover", "handshake")])
    sel, mk, use = model.moments_selector_, model.markers_, model._use
    O, _ = prepare_observed(model, *synth("handover", 3))
    rp = replay(model, O)
    ha = mk.index("r_hand")
    for t in (20, 45, 70):
        q = (delay_embed(posture_features(O[: t + 1], mk, use), sel.lags)[-1] - sel.mean_) / sel.scale_
        js = np.flatnonzero(model.demo_class_ == rp["labels"][t])
        near = []
        for j in js:
            E = (delay_embed(posture_features(model.demos_[j].observed, mk, use), sel.lags) - sel.mean_) / sel.scale_
            d2 = np.sum((E - q) ** 2, axis=1)
            near.append((float(d2.min()), int(j), int(np.argmin(d2))))
        ref_o = np.mean([model.demos_[j].observed[f] for _, j, f in near], axis=0)
        ref_c = np.mean([model.demos_[j].controlled[f] for _, j, f in near], axis=0)
        _, j, f = min(near)
        assert (rp["demos"][t], rp["frames"][t]) == (j, f)
        seg = int(np.searchsorted(model.seg_starts_[j], f, side="right") - 1)
        X, _, _ = deform(ref_o, ref_c, O[t], model.frame_edges(j, f, "correlation"), model.seg_w_[j][seg])
        gate = np.exp(-((np.linalg.norm(ref_o[ha] - ref_c[ha]) / model.mesh_reach) ** 2))
        np.testing.assert_allclose(rp["controlled"][t], ref_c + gate * (X - ref_c), atol=1e-9)
    with pytest.raises(InvalidArgument, match="prediction"):
        InteractionModel(prediction="mean")
    with pytest.raises(InvalidArgument, match="mesh_reach"):
        InteractionModel(mesh_reach=0.0)
    # a model file from before the prediction (no per-demonstration moment counts) still runs the same
    from lfdkit.interact.selection import MomentsSelector

    state = model.moments_selector_.to_state()[0]
    np.testing.assert_array_equal(state["lengths"], [len(d.observed) for d in model.demos_])
    a, meta = model.to_state()
    del a["moments/lengths"]
    back = InteractionModel.from_state(a, meta)
    np.testing.assert_array_equal(back.moments_selector_.lengths_, state["lengths"])
    np.testing.assert_allclose(replay(back, O[:80])["controlled"], rp["controlled"][:80])
    with pytest.raises(InvalidArgument, match="step"):
        MomentsSelector().fit([np.zeros((5, 2))], np.array([0])).nearest_frames(np.array([0]))


def test_real_pairs_cross_validate(interaction_dir):
    """One pair of people teaches the four interactions; the other pair's hand-shake is recognised and answered."""
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot

    def pair(kind, p):
        return (
            load_motion(interaction_dir / kind / f"pair_{p}_rec_0_user_1.txt"),
            load_motion(interaction_dir / kind / f"pair_{p}_rec_0_user_2.txt"),
        )

    kinds = ("waving", "shaking", "rocket", "parachute")
    # the phase HMM: on this one hand-shake the default nearest moments are right on fewer frames (0.64), though
    # over every one-pair-teaches-another combination they are better (docs/bench/interaction_lopo.json, one_pair)
    model = InteractionModel(selector="phase").fit([demo_from_pair(*pair(k, 1), k) for k in kinds])
    assert model.facing_sign_ in (-1.0, 1.0)
    obs, par = pair("shaking", 2)  # annotated 29-310
    r = evaluate_run(model, obs, load_robot("jaco"), partner=par, truth_label="shaking", segment="29:310")
    m = r["metrics"]
    assert m["selection_accuracy"] > 0.75 and m["selection_accuracy"] > m["baseline_accuracy"]
    assert m["selection_accuracy"] == m["phase_hmm_accuracy"]  # the model's selector
    assert m["hand_error_m"] < 0.15
    assert m["deformation_energy_after"] < 0.2 * m["deformation_energy_before"]
    # without the partner the frame comes from the observed agent's facing direction: nearly the same
    # answer (measured 0.63 vs 0.78: the facing direction is a few degrees off the line to the partner)
    r2 = evaluate_run(model, obs, load_robot("jaco"), truth_label="shaking", segment="29:310")
    assert abs(r2["metrics"]["selection_accuracy"] - m["selection_accuracy"]) < 0.2
    # the parachute fist-bump of the other pair: the phase HMM follows the order (bump high, sink), the
    # paper's one-state HMM does not (measured 1.00 vs 0.47)
    from lfdkit.systems.interaction import prepare_observed, replay

    O, _ = prepare_observed(model, *pair("parachute", 2))
    rp = replay(model, O)
    k = kinds.index("parachute")
    assert np.mean(rp["phase"][30:168] == k) > 0.9 and np.mean(rp["paper"][30:168] == k) < 0.7


def test_cli_fit_and_run(tmp_path):
    from lfdkit.cli import main
    from lfdkit.motion.io import save_motion

    obs, par = synth("handshake", 4)
    save_motion(obs, tmp_path / "o.npz")
    save_motion(par, tmp_path / "p.npz")
    assert (
        main(
            [
                "interact",
                "fit",
                "--builtin",
                "0",
                "--out",
                str(tmp_path / "m.npz"),
                "--report",
                str(tmp_path / "f.json"),
            ]
        )
        == 0
    )
    f = json.loads((tmp_path / "f.json").read_text())["metrics"]
    assert f["interactions"] == ["handover", "handshake", "high_five"] and f["key_poses"] >= 2
    # another person's hand-shake as a second demonstration of the same interaction
    fit2 = ["interact", "fit", "--pair", str(tmp_path / "o.npz"), str(tmp_path / "p.npz"), "--label", "handshake",
            "--builtin", "0", "--out", str(tmp_path / "m2.npz"), "--report", str(tmp_path / "f2.json")]  # fmt: skip
    assert main(fit2) == 0
    f2 = json.loads((tmp_path / "f2.json").read_text())["metrics"]
    assert f2["interactions"] == ["handshake", "handover", "high_five"]
    assert f2["demonstrations"] == ["handshake", "handover", "handshake", "high_five"]
    args = ["interact", "run", "--model", str(tmp_path / "m.npz"), "--observed", str(tmp_path / "o.npz"),
            "--partner", str(tmp_path / "p.npz"), "--truth-label", "handshake", "--robot", "nao",
            "--out", str(tmp_path / "t.npz"), "--report", str(tmp_path / "r.json"), "--plot", str(tmp_path / "h.png"),
            "--rerun", str(tmp_path / "i.rrd")]  # fmt: skip
    assert main(args) == 0
    from lfdkit.robots import JointTrajectory as _JT
    from tests.rrd import check_replay

    check_replay(tmp_path / "i.rrd", _JT.load(tmp_path / "t.npz").n_frames, robot_bodies=10,
                 expect=("/pair/observed/joints", "/pair/controlled/bones", "/pair/partner/joints", "/ee_target",
                         "/pair/robot_hand", "/pair/gesture_hand"))  # fmt: skip
    m = json.loads((tmp_path / "r.json").read_text())["metrics"]
    need = {"selection_accuracy", "baseline_accuracy", "hand_error_m", "robot_hand_error_m", "deformation_energy_before",
            "deformation_energy_after", "latency_ms_p50", "latency_ms_p99", "joint_limit_violations"}  # fmt: skip
    assert need <= set(m) and m["joint_limit_violations"] == 0 and m["hand_error_m"] < 0.2
    assert (tmp_path / "h.png").read_bytes()[:4] == b"\x89PNG"
    from lfdkit.robots import JointTrajectory

    assert JointTrajectory.load(tmp_path / "t.npz").robot == "nao"
    assert main(["interact", "fit", "--out", str(tmp_path / "x.npz")]) == 2
    assert main(["interact", "fit", "--builtin", "0", "--phase-len", "1", "--out", str(tmp_path / "x.npz")]) == 2
    assert m["selection_accuracy"] == m["moments_accuracy"] and 0 <= m["paper_hmm_accuracy"] <= 1  # the default
    assert main(args[:-6] + ["--offset", "1,2", "--out", str(tmp_path / "y.npz")]) == 2
