"""Leave-one-pair-out scoring (lfdkit.interact.evaluation): folds, decision times, partner-prediction metrics
on hand computations, and ``lfdkit interact fit`` with several people's recordings."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfdkit.errors import DataError
from lfdkit.interact.demos import MARKERS
from lfdkit.interact.evaluation import (
    confusion,
    contact_hand_error,
    decision,
    hand_error,
    leave_one_group_out,
    mean_partner,
    nearest_demo_partner,
    partner_arm_mse,
    relative_arm,
    select_labels,
)


def test_folds_never_share_a_group():
    groups = [1, 1, 2, 3, 3, 3, 4, 2]
    folds = leave_one_group_out(groups)
    assert [f[0] for f in folds] == [1, 2, 3, 4]
    seen = []
    for held, train, test in folds:
        assert {groups[i] for i in test} == {held}
        assert held not in {groups[i] for i in train}
        assert sorted([*train, *test]) == list(range(len(groups)))
        seen += list(test)
    assert sorted(seen) == list(range(len(groups)))  # every recording is tested exactly once
    with pytest.raises(DataError, match="at least 2 groups"):
        leave_one_group_out([5, 5])


def test_decision_time_accuracy_and_flips():
    lab = np.array([9, 9, 1, 0, 0, 2, 2, 2, 2, 2, 9])
    d = decision(lab, 2, slice(2, 10))  # scored: 1 0 0 2 2 2 2 2
    assert d.time_to_decision == pytest.approx(3 / 8) and d.accuracy == pytest.approx(5 / 8) and d.flips == 2
    assert decision(np.full(5, 2), 2, slice(0, 5)).time_to_decision == 0.0
    late_flip = decision(np.array([2, 2, 2, 2, 1]), 2, slice(0, 5))  # right, then wrong at the end: never settled
    assert late_flip.time_to_decision == 1.0 and late_flip.accuracy == pytest.approx(0.8)
    with pytest.raises(DataError, match="empty"):
        decision(lab, 2, slice(4, 4))


def test_confusion_is_the_mean_of_recording_fractions():
    C = confusion([0, 0, 1], [np.array([0, 0, 1, 1]), np.array([0, 0, 0, 0]), np.array([1, 1, 0])], 2)
    np.testing.assert_allclose(C, [[0.75, 0.25], [1 / 3, 2 / 3]])


def _person(T: int, rng) -> np.ndarray:
    return rng.normal(size=(T, len(MARKERS), 3))


def test_partner_metrics_on_a_hand_computation():
    rng = np.random.default_rng(0)
    true = _person(12, rng)
    seg = slice(2, 10)
    sh, el, ha = (MARKERS.index(n) for n in ("r_shoulder", "r_elbow", "r_hand"))
    # a whole-body offset does not change the relative arm, but moves the hand
    shifted = true + np.array([0.3, 0.0, 0.4])
    assert partner_arm_mse(shifted, true, MARKERS, seg) == pytest.approx(0.0, abs=1e-12)
    assert hand_error(shifted, true, MARKERS, seg) == pytest.approx(0.5)
    # the elbow 0.2 m off on 2 of the 8 scored frames: (2 x 0.04) / (8 frames x 3 markers)
    bent = true.copy()
    bent[[3, 7], el] += [0.0, 0.2, 0.0]
    assert partner_arm_mse(bent, true, MARKERS, seg) == pytest.approx(2 * 0.04 / 24)
    # relative to the shoulder at the segment's first frame, not per frame
    rel = relative_arm(true, MARKERS, seg)
    np.testing.assert_allclose(rel[0, 0], 0.0)
    np.testing.assert_allclose(rel[5, 2], true[7, ha] - true[2, sh])
    with pytest.raises(DataError, match="r_elbow"):
        partner_arm_mse(true[:, :2], true[:, :2], ["torso", "head"], seg)


def test_contact_hand_error_is_taken_where_the_real_hands_meet():
    rng = np.random.default_rng(1)
    observed, true = _person(12, rng), _person(12, rng)
    ha = MARKERS.index("r_hand")
    true[6, ha] = observed[6, ha] + [0.01, 0.0, 0.0]  # the real hands meet at frame 6
    pred = true.copy()
    pred[6, ha] += [0.0, 0.3, 0.4]  # 0.5 m off there, and right everywhere else
    assert contact_hand_error(pred, true, observed, MARKERS, slice(2, 10)) == pytest.approx(0.5)
    assert contact_hand_error(pred, true, observed, MARKERS, slice(7, 12)) == 0.0  # frame 6 outside the segment


def test_hold_metrics_on_a_hand_computation():
    from lfdkit.systems.interaction_scoring import hold_metrics

    # the real hands approach along x, 1.0 -> 0.1 m apart, hold at 0.1 and 0.12 (within 5 cm of the closest)
    gap = np.array([1.0, 0.6, 0.3, 0.1, 0.12, 0.1, 0.4, 1.0])
    O = np.zeros((8, 3))
    P = np.column_stack([gap, np.zeros(8), np.zeros(8)])
    C = P + np.array([0.0, 0.0, 0.03])  # the answer 3 cm above the partner's hand throughout
    C[0] += [0.0, 0.0, 0.5]  # far off at rest: not in the hold figures
    m = hold_metrics(O, P, C)
    assert m["hold_frames"] == 3
    assert m["hold_hand_error_m"] == pytest.approx(0.03)
    assert m["hold_partner_gap_m"] == pytest.approx((0.1 + 0.12 + 0.1) / 3)
    want = np.mean([np.hypot(g, 0.03) for g in (0.1, 0.12, 0.1)])
    assert m["hold_answer_gap_m"] == pytest.approx(want)


def test_mean_partner_time_normalises():
    a = np.linspace(0, 1, 5)[:, None, None] * np.ones((1, 2, 3))
    b = np.linspace(0, 3, 9)[:, None, None] * np.ones((1, 2, 3))
    m = mean_partner([a, b], 3)
    np.testing.assert_allclose(m[:, 0, 0], [0.0, 1.0, 2.0])


def test_nearest_demo_partner_finds_and_aligns_the_demonstration():
    rng = np.random.default_rng(1)
    t = np.linspace(0, 1, 40)
    demos = []
    for k in range(3):
        o = np.zeros((40, 8, 3))
        o[:, 6, 0] = np.sin(2 * np.pi * (k + 1) * t)
        c = rng.normal(size=(40, 8, 3))
        demos.append((o, c))
    query = demos[1][0][::2]  # demonstration 1 at twice the speed

    def feats(P):
        return P[:, 6, :1]

    best, pred = nearest_demo_partner(query, demos, feats)
    assert best == 1 and pred.shape == (20, 8, 3)
    np.testing.assert_allclose(pred[-1], demos[1][1][-1])  # the last frames align
    assert np.mean([np.any(np.all(np.isclose(pred[i], demos[1][1]), axis=(1, 2))) for i in range(20)]) == 1.0


def test_select_labels_is_what_the_responder_chooses():
    from lfdkit.motion.synth import synth
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair, prepare_observed, replay

    model = InteractionModel(k=6).fit([demo_from_pair(*synth(k, 0), k) for k in ("handover", "handshake", "high_five")])
    O, _ = prepare_observed(model, *synth("handshake", 3))
    np.testing.assert_array_equal(select_labels(model, O), replay(model, O)["labels"])


def _pair(d, kind, p, rec=0):
    return [str(d / kind / f"pair_{p}_rec_{rec}_user_{u}.txt") for u in (1, 2)]


def test_cli_fit_with_several_people(interaction_dir, tmp_path):
    """Two pairs of people, two interactions, both directions: eight demonstrations named by their folders."""
    from lfdkit.cli import main

    args = ["interact", "fit", "--both-ways", "--k", "6", "--phase-floor", "0.1", "--features", "r_elbow,r_hand,l_hand",
            "--mesh-reach", "0.3"]
    for p in (1, 2):
        for kind in ("shaking", "waving"):
            args += ["--pair", *_pair(interaction_dir, kind, p)]
    out, rep = tmp_path / "m.npz", tmp_path / "fit.json"
    assert main([*args, "--out", str(out), "--report", str(rep)]) == 0
    m = json.loads(rep.read_text())["metrics"]
    assert m["interactions"] == ["shaking", "waving"] and len(m["demonstrations"]) == 8
    assert m["features"] == ["r_elbow", "r_hand", "l_hand"]
    from lfdkit.systems.interaction import InteractionModel

    model = InteractionModel.load(out)
    assert model.phase_hmm_.floor == 0.1 and model.keys_.k == 6
    assert model.prediction == "moments" and model.mesh_reach == 0.3
    # another pair's hand-shake is run and scored
    run = tmp_path / "run.json"
    o, c = _pair(interaction_dir, "shaking", 4)
    assert main(["interact", "run", "--model", str(out), "--observed", o, "--partner", c, "--robot", "nao",
                 "--truth-label", "shaking", "--segment", "40:275", "--out", str(tmp_path / "q.npz"),
                 "--report", str(run)]) == 0  # fmt: skip
    assert json.loads(run.read_text())["metrics"]["selection_accuracy"] > 0.5
    # the paper's followed demonstration instead of the model's prediction: same selection, another answer
    run_demo = tmp_path / "run_demo.json"
    assert main(["interact", "run", "--model", str(out), "--observed", o, "--partner", c, "--robot", "nao",
                 "--truth-label", "shaking", "--segment", "40:275", "--prediction", "demo",
                 "--out", str(tmp_path / "q2.npz"), "--report", str(run_demo)]) == 0  # fmt: skip
    a, b = (json.loads(f.read_text())["metrics"] for f in (run, run_demo))
    assert a["selection_accuracy"] == b["selection_accuracy"] and a["hand_error_m"] != b["hand_error_m"]


def test_cli_prediction_choices_are_the_models():
    from lfdkit.cli.interact_cmd import PREDICTION_CHOICES
    from lfdkit.systems.interaction import PREDICTIONS

    assert PREDICTION_CHOICES == PREDICTIONS


def test_cli_fit_bad_recordings(interaction_dir, tmp_path, capsys):
    from lfdkit.cli import main

    a, b = _pair(interaction_dir, "shaking", 1)
    lines = open(a).read().splitlines()
    short = tmp_path / "short.txt"
    short.write_text("\n".join(lines[:-5]) + "\n")
    assert main(["interact", "fit", "--pair", str(short), b, "--out", str(tmp_path / "m.npz")]) == 2
    err = capsys.readouterr().err
    assert "short.txt" in err and "differ in length" in err
    nan = tmp_path / "nan.txt"
    tok = lines[6].split()
    tok[5] = "nan"
    nan.write_text("\n".join([*lines[:6], " ".join(tok), *lines[7:]]) + "\n")
    assert main(["interact", "fit", "--pair", str(nan), b, "--out", str(tmp_path / "m.npz")]) == 2
    assert "nan.txt:7" in capsys.readouterr().err
    wrong = tmp_path / "seven.txt"
    tok = lines[0].split()
    wrong.write_text(" ".join([tok[0], "7", *tok[2:23]]) + "\n" + "\n".join(lines[1:]) + "\n")
    assert main(["interact", "fit", "--pair", str(wrong), b, "--out", str(tmp_path / "m.npz")]) == 2
    err = capsys.readouterr().err
    assert "seven.txt:1" in err and "joint count" in err
    assert not (tmp_path / "m.npz").exists()
