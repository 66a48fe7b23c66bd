"""The nearest demonstrated moments (lfdkit.interact.selection.MomentsSelector): its probabilities against
scikit-learn's k-nearest-neighbour classifier, online steps against the batch filter, model files, bad settings,
and the responder running on it."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import DataError, InvalidArgument, ModelFileError
from lfdkit.interact.selection import MomentsSelector, delay_embed


def _sequences(seed: int = 0) -> tuple[list[np.ndarray], list[int]]:
    """Five random-walk feature trajectories (T, 3) of three interactions (two with two demonstrations)."""
    rng = np.random.default_rng(seed)
    seqs = [
        np.cumsum(rng.normal(size=(n, 3)), axis=0) + 3 * c for n, c in ((60, 0), (80, 1), (50, 2), (70, 0), (40, 1))
    ]
    return seqs, [0, 1, 2, 0, 1]


def test_delay_embed_by_hand():
    F = np.arange(12.0).reshape(6, 2)  # frame t = (2t, 2t + 1)
    E = delay_embed(F, (1, 4))
    assert E.shape == (6, 6)
    np.testing.assert_allclose(E[5], [10, 11, 2, 2, 8, 8])  # F[5], F[5] - F[4], F[5] - F[1]
    np.testing.assert_allclose(E[2], [4, 5, 2, 2, 4, 4])  # the 4-frame lag clipped at frame 0
    np.testing.assert_allclose(E[0, 2:], 0)


def test_probabilities_are_scikit_learns_neighbours_reweighted_by_class_size():
    from sklearn.neighbors import KNeighborsClassifier

    seqs, labels = _sequences()
    sel = MomentsSelector(k=3, lags=(2, 5)).fit(seqs, labels)
    X = np.concatenate([delay_embed(s, (2, 5)) for s in seqs])
    y = np.concatenate([np.full(len(s), c) for s, c in zip(seqs, labels, strict=True)])
    mu, sd = X.mean(0), X.std(0)
    knn = KNeighborsClassifier(3 * len(seqs)).fit((X - mu) / sd, y)
    Q = delay_embed(np.cumsum(np.random.default_rng(1).normal(size=(40, 3)), axis=0) + 2, (2, 5))
    ref = knn.predict_proba((Q - mu) / sd) / np.bincount(y)
    ref /= ref.sum(1, keepdims=True)
    np.testing.assert_allclose(sel.proba(Q), ref, atol=1e-12)
    # without the reweighting the interaction with the most frames would be favoured: the two differ
    assert np.abs(knn.predict_proba((Q - mu) / sd) - ref).max() > 0.05


def test_online_steps_are_the_batch_filter_and_the_filter_commits():
    seqs, labels = _sequences()
    sel = MomentsSelector(k=2, lags=(3, 10), stay=0.9).fit(seqs, labels)
    F = seqs[1][5:45] + 0.1  # near a demonstration of interaction 1
    batch = sel.filter(F)
    sel.reset()
    online = np.array([sel.step(f) for f in F])
    np.testing.assert_allclose(online, batch, atol=1e-12)
    np.testing.assert_allclose(batch.sum(1), 1.0)
    assert np.mean(batch.argmax(1) == 1) > 0.9
    # the sticky filter changes its mind less often than the frame-by-frame probabilities
    raw = sel.proba(delay_embed(F, (3, 10))).argmax(1)
    assert np.sum(np.diff(batch.argmax(1)) != 0) <= np.sum(np.diff(raw) != 0)


def test_the_evidence_floor_on_a_hand_computation():
    """Each frame multiplies the sticky prior by the neighbours' shares plus the floor."""
    seqs, labels = _sequences()
    F = seqs[1][5:25] + 0.1
    for floor in (0.02, 0.5):
        sel = MomentsSelector(k=2, lags=(3, 10), stay=0.9, floor=floor).fit(seqs, labels)
        P = sel.proba(delay_embed(F, (3, 10)))
        S = P.shape[1]
        b = np.full(S, 1.0 / S) * (P[0] + floor)
        b /= b.sum()
        for p in P[1:]:
            b = (0.9 * b + 0.1 / S) * (p + floor)
            b /= b.sum()
        np.testing.assert_allclose(sel.filter(F)[-1], b, atol=1e-12)


def test_state_round_trip():
    seqs, labels = _sequences()
    sel = MomentsSelector(k=2, floor=0.3).fit(seqs, labels)
    back = MomentsSelector.from_state(sel.to_state()[0])
    assert (back.k, back.lags, back.stay, back.floor) == (sel.k, sel.lags, sel.stay, 0.3)
    F = seqs[2] + 0.2
    np.testing.assert_allclose(back.filter(F), sel.filter(F))
    # a file from before the floor was a setting: the floor it used, half of one of the k x demonstrations' share
    state = sel.to_state()[0]
    state["params"] = state["params"][:4]
    assert MomentsSelector.from_state(state).floor == pytest.approx(0.5 / (2 * len(seqs)))
    del state["lengths"]  # a selector state from before the partner prediction, read alone
    with pytest.raises(ModelFileError, match="fit it again"):
        MomentsSelector.from_state(state)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"k": 0}, "neighbours"), ({"lags": ()}, "lags"), ({"lags": (0, 5)}, "lags"), ({"stay": 1.0}, "stay"),
     ({"floor": 0.0}, "floor"), ({"floor": float("nan")}, "floor")],
)
def test_bad_settings_are_refused(kwargs, match):
    with pytest.raises(InvalidArgument, match=match):
        MomentsSelector(**kwargs)
    from lfdkit.systems.interaction import InteractionModel

    with pytest.raises(InvalidArgument, match=match):
        InteractionModel(**{f"moments_{k}": v for k, v in kwargs.items()})


def test_bad_training_data_is_refused():
    seqs, labels = _sequences()
    with pytest.raises(DataError, match="one label per"):
        MomentsSelector().fit(seqs, labels[:-1])
    with pytest.raises(DataError, match="one d"):
        MomentsSelector().fit([seqs[0], seqs[1][:, :2]], [0, 1])


def test_responder_runs_on_the_moments(tmp_path):
    """With ``selector="moments"`` the responder's choice is the offline filter's, the followed demonstration
    shows the chosen interaction, and a saved model answers the same."""
    from lfdkit.interact.evaluation import select_labels
    from lfdkit.motion.synth import synth
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair, prepare_observed, replay

    kinds = ("handover", "handshake", "high_five")
    demos = [demo_from_pair(*synth(k, s), k) for s in (0, 7) for k in kinds]
    model = InteractionModel(k=6, selector="moments").fit(demos)
    O, _ = prepare_observed(model, *synth("high_five", 3))
    rp = replay(model, O)
    np.testing.assert_array_equal(rp["labels"], select_labels(model, O))
    np.testing.assert_array_equal(rp["labels"], rp["moments"])
    assert all(model.demo_class_[d] == c for d, c in zip(rp["demos"], rp["labels"], strict=True))
    active = np.linalg.norm(O[:, 6] - O[0, 6], axis=1) > 0.05
    assert np.mean(rp["labels"][active] == kinds.index("high_five")) > 0.8
    model.save(tmp_path / "m.npz")
    back = InteractionModel.load(tmp_path / "m.npz")
    assert back.selector == "moments" and back.moments_lags == model.moments_lags
    np.testing.assert_array_equal(replay(back, O)["labels"], rp["labels"])
    with pytest.raises(DataError, match="moments or phase"):
        select_labels(model, O, "paper")
    # a model file from before the nearest moments: a clear error, not a KeyError
    from lfdkit.errors import ModelFileError
    from lfdkit.latent.modelio import load_model, save_model

    a, meta = load_model(tmp_path / "m.npz", "InteractionModel")
    save_model(tmp_path / "old.npz", "InteractionModel", {k: v for k, v in a.items() if not k.startswith("moments/")},
               meta)  # fmt: skip
    with pytest.raises(ModelFileError, match="older lfdkit"):
        InteractionModel.load(tmp_path / "old.npz")


def test_cli_refuses_bad_lags(tmp_path, capsys):
    from lfdkit.cli import main

    rc = main(["interact", "fit", "--builtin", "0", "--moments-lags", "5,x", "--out", str(tmp_path / "m.npz")])
    assert rc == 2 and "--moments-lags" in capsys.readouterr().err


def test_phase_given_a_demonstration_the_phase_hmm_does_not_believe():
    """The phase HMM's phase *given* demonstration B follows the person's progress through B even while its
    joint posterior is all on A (what bounds the DTW search when the nearest moments chose B)."""
    from lfdkit.interact.selection import PhaseHMMSelector

    ramp = np.linspace(0.0, 1.0, 90)
    A = np.stack([ramp, np.zeros(90)], 1)
    B = np.stack([ramp, np.full(90, 0.3)], 1)  # the same progress, a little off in the second feature
    hmm = PhaseHMMSelector(phase_len=10, floor=0.05).fit([A, B])
    for x in A[:55]:
        post = hmm.step(x, within=True)
    assert post[0] > 0.99  # the joint belief is on A
    a, b = hmm.phase_frames(1, within=True)
    assert a - 10 <= 54 < b + 10  # B's phase given B: where the person is in it
    hmm.reset()
    assert hmm.phase_frames(1, within=True) == (0, 10)  # a fresh history starts at B's first phase
