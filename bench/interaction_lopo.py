"""Paper 003 on people the model has not seen: leave-one-pair-out over the four shared pairs.

For each held-out pair: the settings (the nearest moments' neighbours, lags and filter, features, phase length,
phase variance floor, both partners as demonstrations, the paper HMM's K) are chosen by an inner
leave-one-pair-out over the three training pairs (the held-out pair never tunes anything); the model is fitted
on the training pairs' recordings with the library's default selector, the nearest moments; each of the
held-out pair's four recordings is run online, frame by frame, through ``Responder.step`` with each partner
as the observed person (8 runs per fold), with JACO and NAO in the loop. Scored over the annotated segments:

* selection: confusion matrix, mean diagonal, per interaction, for the nearest moments ("ours"), the phase HMM,
  the paper's HMM and the Euclidean baseline; time-to-decision (the fraction of the segment after which the
  choice is right and stays right; 1 = never) and flips; and, with the library's default settings, the
  previous protocol (one pair teaches, the other three are tested: ``one_pair``);
* partner prediction: the partner's gesture arm relative to its own shoulder at the segment's start (MSE,
  m^2) and the hand's absolute error (m; per frame, and at contact: the frame where the real hands are
  closest), for the responder, the nearest training demonstration's partner aligned by DTW (offline) and the
  mean training partner of the true interaction (oracle label); the responder's prediction (the paper's
  followed demonstration, or the nearest moments' average with the mesh gated at a reach) is chosen by the
  inner leave-one-pair-out's partner-arm MSE;
* the robot: its hand against the IK target, against the real partner's hand (contact interactions),
  joint-position and velocity-limit violations, and the step's latency including IK.

Usage: ``python bench/interaction_lopo.py [--out FILE] [--quick]`` (6-20 minutes; ``--quick``: a
one-point grid).
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import INTERACTION, emit, machine, need  # noqa: E402

REAL = ("waving", "shaking", "rocket", "parachute")
CONTACT = ("shaking", "rocket", "parachute")
PAIRS = (1, 2, 3, 4)
REC = {1: 0, 2: 0, 3: 1, 4: 0}  # the recording of each pair that is shared
GRID = {
    "features": [("r_elbow", "r_hand"), ("r_elbow", "r_hand", "l_elbow", "l_hand")],
    "phase_len": [10, 15, 25],
    "phase_floor": [0.02, 0.05, 0.15],
    "both": [False, True],
}
K_GRID = [6, 10, 16]
MOMENTS_GRID = {
    "features": GRID["features"],
    "both": GRID["both"],
    "moments_k": [1, 2, 4],
    "moments_lags": [(5, 15, 30), (3, 10, 20, 40)],
    # the top, 0.995, keeps a belief about 200 frames (7 s): stickier would fit recordings of one interaction
    # each and slow a live session that goes from one interaction to the next
    "moments_stay": [0.95, 0.99, 0.995],
    # the evidence's smoothing: one frame's odds at most (1 + floor) / floor (0.02: about the earlier fixed
    # half-neighbour share with 24 demonstrations; 0.5: 3 to 1)
    "moments_floor": [0.02, 0.1, 0.2, 0.5],
}
SELECTORS = {"ours": "labels", "phase_hmm": "phase", "paper_hmm": "paper", "euclidean": "baseline"}
#: the partner prediction's settings, chosen by the inner leave-one-pair-out's partner-arm error: the paper's
#: followed demonstration (DTW-matched frame), or the nearest moments' average with the mesh gated at each reach
PREDICTION_GRID = [("demo", 0.4), ("moments", 0.15), ("moments", 0.25), ("moments", 0.4), ("moments", 0.8)]


def _annotation() -> dict[tuple[str, int], slice]:
    out = {}
    for line in (INTERACTION / "annotation.txt").read_text().splitlines():
        a, p, r, s, e, _ = line.split()
        if int(p) in REC and int(r) == REC[int(p)]:
            out[(a, int(p))] = slice(int(s), int(e))
    return out


class Data:
    """The shared recordings as two-person demonstrations in both directions, loaded once."""

    def __init__(self) -> None:
        from lfdkit.motion.io import load_motion
        from lfdkit.systems.interaction import demo_from_pair

        ann = _annotation()
        self.runs = []  # (pair, interaction, who observed, Demo, segment)
        self._features: dict[tuple[int, tuple[str, ...]], np.ndarray] = {}
        for p in PAIRS:
            for k in REAL:
                a, b = (load_motion(INTERACTION / k / f"pair_{p}_rec_{REC[p]}_user_{u}.txt") for u in (1, 2))
                seg = ann[(k[0], p)]
                self.runs.append((p, k, 1, demo_from_pair(a, b, k), seg, (a, b)))
                self.runs.append((p, k, 2, demo_from_pair(b, a, k), seg, (b, a)))

    def features(self, d, markers: tuple[str, ...]) -> np.ndarray:
        """The observed agent's posture features of demonstration ``d`` (computed once per markers)."""
        from lfdkit.interact.demos import MARKERS, posture_features

        key = (id(d), tuple(markers))
        if key not in self._features:
            self._features[key] = posture_features(d.observed, MARKERS, list(markers))
        return self._features[key]

    def demos(self, pairs, both: bool):
        return [d for p, _, who, d, _, _ in self.runs if p in pairs and (both or who == 1)]

    def tests(self, pairs):
        return [r for r in self.runs if r[0] in pairs]


def _settings_score(data: Data, train: list[int], cfg: dict, k: int) -> tuple[float, float, float]:
    """Inner leave-one-pair-out over ``train``: (mean diagonal of the phase HMM, of the paper's HMM, the
    worst interaction of the phase HMM)."""
    from lfdkit.interact.evaluation import select_labels
    from lfdkit.systems.interaction import InteractionModel

    ours, paper = {k_: [] for k_ in REAL}, {k_: [] for k_ in REAL}
    for held in train:
        rest = [p for p in train if p != held]
        m = InteractionModel(k=k, features=cfg["features"], phase_len=cfg["phase_len"],
                             phase_floor=cfg["phase_floor"]).fit(data.demos(rest, cfg["both"]))  # fmt: skip
        for _, kind, _, d, seg, _ in data.tests([held]):
            truth = m.interactions_.index(kind)
            ours[kind].append(float(np.mean(select_labels(m, d.observed, "phase")[seg] == truth)))
            paper[kind].append(float(np.mean(_paper_labels(m, d.observed)[seg] == truth)))
    per = [np.mean(v) for v in ours.values()]
    return float(np.mean(per)), float(np.mean([np.mean(v) for v in paper.values()])), float(min(per))


def _moments_score(data: Data, train: list[int], cfg: dict) -> tuple[float, float]:
    """Inner leave-one-pair-out of the nearest moments alone (what the model fits from the same features):
    (mean diagonal, worst interaction)."""
    from lfdkit.interact.selection import MomentsSelector

    def feats(d):
        return data.features(d, cfg["features"])

    acc: dict[str, list[float]] = {k_: [] for k_ in REAL}
    for held in train:
        demos = data.demos([p for p in train if p != held], cfg["both"])
        sel = MomentsSelector(cfg["moments_k"], cfg["moments_lags"], cfg["moments_stay"], cfg["moments_floor"])
        sel.fit([feats(d) for d in demos], [REAL.index(d.label) for d in demos])
        for _, kind, _, d, seg, _ in data.tests([held]):
            acc[kind].append(float(np.mean(sel.filter(feats(d)).argmax(1)[seg] == REAL.index(kind))))
    per = [np.mean(v) for v in acc.values()]
    return float(np.mean(per)), float(min(per))


def _paper_labels(model, O: np.ndarray) -> np.ndarray:
    """The paper's HMM's per-frame choice over the last H key poses (as ``Responder.paper_label``)."""
    from lfdkit.interact.demos import posture_features

    Z = model.G_.transform(posture_features(O, model.markers_, model._use))
    keys = model.keys_.assign(Z)
    H = model.window
    return np.array([model.choose(model.hmm_.posterior(keys[max(t - H + 1, 0) : t + 1]))[0] for t in range(len(O))])


def _model(cfg: dict, k: int):
    """The unfitted model that ``cfg``'s settings describe (with the prediction where it is chosen already)."""
    from lfdkit.systems.interaction import InteractionModel

    pred = {n: cfg[n] for n in ("prediction", "mesh_reach") if n in cfg}
    return InteractionModel(k=k, features=cfg["features"], phase_len=cfg["phase_len"], phase_floor=cfg["phase_floor"],
                            moments_k=cfg["moments_k"], moments_lags=cfg["moments_lags"], moments_stay=cfg["moments_stay"],
                            moments_floor=cfg["moments_floor"], **pred)  # fmt: skip


def _prediction_score(data: Data, train: list[int], cfg: dict) -> dict[str, float]:
    """Inner leave-one-pair-out of the partner prediction with the selection settings ``cfg``: per
    (prediction, mesh_reach) of PREDICTION_GRID the mean over interactions of the held inner pair's partner-arm
    MSE (m^2; responder replays without a robot: the prediction does not depend on it)."""
    from lfdkit.interact.evaluation import partner_arm_mse
    from lfdkit.systems.interaction import prepare_observed, replay

    err: dict[tuple, dict[str, list[float]]] = {v: {k_: [] for k_ in REAL} for v in PREDICTION_GRID}
    for held in train:
        m = _model(cfg, 10).fit(data.demos([p for p in train if p != held], cfg["both"]))
        for _, kind, _, _, seg, (obs_m, par_m) in data.tests([held]):
            O, P = prepare_observed(m, obs_m, par_m)
            for v in PREDICTION_GRID:
                m.prediction, m.mesh_reach = v
                err[v][kind].append(partner_arm_mse(replay(m, O).controlled, P, m.markers_, seg))
    return {f"{a}@{r}": round(float(np.mean([np.mean(e) for e in err[(a, r)].values()])), 4) for a, r in PREDICTION_GRID}


def rank(scored: tuple) -> tuple[float, float]:
    """A (score, settings) pair's rank: the inner mean diagonal to 3 places, then the worst interaction."""
    return round(scored[0][0], 3), scored[0][-1]


def _choose_settings(data: Data, train: list[int], quick: bool) -> dict:
    """Every setting by the inner leave-one-pair-out: the nearest moments' (the selector that runs the robot,
    the library's default) with the markers and partners, then the phase HMM's best with those (the model
    shares them), then K by the paper HMM's. The phase HMM's best over all its settings is kept for the record
    (would the inner leave-one-pair-out have preferred it?)."""
    grid = [dict(zip(GRID, v, strict=True)) for v in itertools.product(*GRID.values())]
    mgrid = [dict(zip(MOMENTS_GRID, v, strict=True)) for v in itertools.product(*MOMENTS_GRID.values())]
    if quick:
        grid = [{"features": ("r_elbow", "r_hand"), "phase_len": 15, "phase_floor": 0.05, "both": True}]
        mgrid = [{"features": ("r_elbow", "r_hand"), "both": True, "moments_k": 1, "moments_lags": (5, 15, 30),
                  "moments_stay": 0.995, "moments_floor": 0.5}]  # fmt: skip
    shared = ("features", "both")
    (m_mean, m_worst), m_best = max(((_moments_score(data, train, cfg), cfg) for cfg in mgrid), key=rank)
    phase = [(_settings_score(data, train, cfg, 10), cfg) for cfg in grid]
    (any_mean, _, _), _ = max(phase, key=rank)
    (p_mean, _, p_worst), p_best = max((s for s in phase if all(s[1][k] == m_best[k] for k in shared)), key=rank)
    ks = [10] if quick else K_GRID
    k_scores = {k: _settings_score(data, train, p_best, k)[1] for k in ks}
    k_best = max(k_scores, key=lambda k: (round(k_scores[k], 3), -k))
    cfg = {**p_best, **{k: m_best[k] for k in MOMENTS_GRID if k not in shared}}
    pred = {"moments@0.4": None} if quick else _prediction_score(data, train, cfg)
    pred_best = min(pred, key=lambda v: (pred[v] or 0.0, v))
    return {**cfg, "k": k_best, "prediction": pred_best.split("@")[0], "mesh_reach": float(pred_best.split("@")[1]),
            "inner_partner_arm_mse": pred,
            "inner_mean_diagonal_moments": round(m_mean, 3), "inner_worst_moments": round(m_worst, 3),
            "inner_mean_diagonal_phase": round(p_mean, 3), "inner_worst_phase": round(p_worst, 3),
            "inner_mean_diagonal_phase_any_markers": round(any_mean, 3),
            "inner_paper_by_k": {str(k): round(v, 3) for k, v in k_scores.items()},
            "grid_size": len(grid) + len(mgrid)}  # fmt: skip


def _fold(data: Data, held: int, quick: bool, robots: dict) -> dict:
    from lfdkit.interact.demos import posture_features
    from lfdkit.interact.evaluation import (
        contact_hand_error,
        decision,
        hand_error,
        mean_partner,
        nearest_demo_partner,
        partner_arm_mse,
    )
    from lfdkit.robots.feasibility import Limits, measure
    from lfdkit.systems.interaction import prepare_observed, replay

    train = [p for p in PAIRS if p != held]
    t0 = time.perf_counter()
    cfg = _choose_settings(data, train, quick)
    tune_s = time.perf_counter() - t0
    model = _model(cfg, cfg["k"]).fit(data.demos(train, cfg["both"]))  # the default selector: the nearest moments
    mk = model.markers_
    train_segs = [(r[3].observed[r[4]], r[3].controlled[r[4]], r[1]) for r in data.tests(train)]

    def feats(P):
        return posture_features(P, mk, list(cfg["features"]))

    runs = []
    for p, kind, who, _, seg, (obs_m, par_m) in data.tests([held]):
        truth = model.interactions_.index(kind)
        O, P = prepare_observed(model, obs_m, par_m)  # the held-out pair in its own pair frame
        row = {"pair": p, "interaction": kind, "observed_user": who, "segment": [seg.start, seg.stop]}
        _, near = nearest_demo_partner(O[seg], [(o, c) for o, c, _ in train_segs], feats)
        near_full = np.array(P)
        near_full[seg] = near
        oracle = np.array(P)
        oracle[seg] = mean_partner([c for _, c, k in train_segs if k == kind], seg.stop - seg.start)
        preds = {"responder": None, "nearest_demo_dtw": near_full, "mean_partner_oracle": oracle}
        for rname, robot in robots.items():
            rep = replay(model, O, robot=robot)
            if rname == "jaco":  # selection and the markers do not depend on the robot
                for sel, lab in ((sel, rep[field]) for sel, field in SELECTORS.items()):
                    row[sel] = decision(lab, truth, seg).to_dict()
                    row[sel]["labels"] = np.bincount(lab[seg], minlength=model.n_interactions).tolist()
                preds["responder"] = rep["controlled"]
                for name, pred in preds.items():
                    row[f"arm_mse_m2_{name}"] = partner_arm_mse(pred, P, mk, seg)
                    row[f"hand_error_m_{name}"] = hand_error(pred, P, mk, seg)
                    if kind in CONTACT:
                        row[f"hand_error_at_contact_m_{name}"] = contact_hand_error(pred, P, O, mk, seg)
            lim = Limits.of(robot)
            meas = measure(rep["q"], 30.0, lim)
            lat = rep["latency_ms"][5:]
            hand = mk.index("r_hand")
            row[rname] = {
                "robot_hand_vs_target_m": float(np.mean(np.linalg.norm(rep["ee"][seg] - rep["ee_target"][seg], axis=1))),
                "robot_hand_vs_partner_m": float(np.mean(np.linalg.norm(rep["ee_pair"][seg] - P[seg, hand], axis=1))),
                "joint_limit_violations": int(meas.position),
                "velocity_limit_violations": int(meas.velocity),
                "latency_ms_p50": float(np.percentile(lat, 50)),
                "latency_ms_p99": float(np.percentile(lat, 99)),
            }  # fmt: skip
        runs.append(row)
        print(f"held {held} {kind} user {who}: ours {row['ours']['accuracy']:.2f} "
              f"ttd {row['ours']['time_to_decision']:.2f} arm {row['arm_mse_m2_responder']:.3f} "
              f"near {row['arm_mse_m2_nearest_demo_dtw']:.3f}", file=sys.stderr, flush=True)  # fmt: skip
    return {"held_out_pair": held, "settings": {**cfg, "features": list(cfg["features"]),
                                                "moments_lags": list(cfg["moments_lags"])},
            "tuning_s": round(tune_s, 1), "runs": runs}  # fmt: skip


def one_pair(data: Data) -> dict:
    """The previous protocol, with the library's default settings: one pair teaches (one way, or both
    partners as demonstrations), each of the other three pairs' eight runs is selected frame by frame;
    mean diagonal per selector over the 12 teacher/test combinations (selection only, no robot)."""
    from lfdkit.interact.evaluation import select_labels
    from lfdkit.systems.interaction import InteractionModel

    out: dict = {}
    for both in (False, True):
        acc: dict[str, dict[str, list[float]]] = {s: {k: [] for k in REAL} for s in ("moments", "phase", "paper")}
        for teach in PAIRS:
            m = InteractionModel().fit(data.demos([teach], both))
            for _, kind, _, d, seg, _ in data.tests([p for p in PAIRS if p != teach]):
                truth = m.interactions_.index(kind)
                for sel in ("moments", "phase"):
                    acc[sel][kind].append(float(np.mean(select_labels(m, d.observed, sel)[seg] == truth)))
                acc["paper"][kind].append(float(np.mean(_paper_labels(m, d.observed)[seg] == truth)))
        out["both_ways" if both else "one_way"] = {
            sel: {"mean_diagonal": round(float(np.mean([np.mean(v) for v in a.values()])), 3),
                  "per_interaction": {k: round(float(np.mean(v)), 3) for k, v in a.items()}}
            for sel, a in acc.items()
        }  # fmt: skip
    return out


def summarise(folds: list[dict]) -> dict:
    """Means over folds and runs, the worst fold and run beside them."""
    from lfdkit.interact.evaluation import confusion

    runs = [r for f in folds for r in f["runs"]]
    n = len(REAL)
    out: dict = {}
    for sel in SELECTORS:
        C = confusion([REAL.index(r["interaction"]) for r in runs],
                      [np.repeat(np.arange(n), r[sel]["labels"]) for r in runs], n)  # fmt: skip
        per_fold = []
        for f in folds:
            Cf = confusion([REAL.index(r["interaction"]) for r in f["runs"]],
                           [np.repeat(np.arange(n), r[sel]["labels"]) for r in f["runs"]], n)  # fmt: skip
            per_fold.append(round(float(np.mean(np.diag(Cf))), 3))
        out[sel] = {
            "confusion": np.round(C, 3).tolist(),
            "mean_diagonal": round(float(np.mean(np.diag(C))), 3),
            "per_interaction": {k: round(float(C[i, i]), 3) for i, k in enumerate(REAL)},
            "mean_diagonal_per_fold": per_fold,
            "worst_run_accuracy": round(min(r[sel]["accuracy"] for r in runs), 3),
            "time_to_decision_mean": round(float(np.mean([r[sel]["time_to_decision"] for r in runs])), 3),
            "never_settled": int(sum(r[sel]["time_to_decision"] >= 1.0 for r in runs)),
            "flips_mean": round(float(np.mean([r[sel]["flips"] for r in runs])), 2),
        }
    for name in ("responder", "nearest_demo_dtw", "mean_partner_oracle"):
        out[f"partner_{name}"] = {
            "arm_mse_m2": {k: round(float(np.mean([r[f"arm_mse_m2_{name}"] for r in runs if r["interaction"] == k])), 4)
                           for k in REAL},
            "arm_mse_m2_mean": round(float(np.mean([r[f"arm_mse_m2_{name}"] for r in runs])), 4),
            "hand_error_m": {k: round(float(np.mean([r[f"hand_error_m_{name}"] for r in runs if r["interaction"] == k])), 3)
                             for k in REAL},
            "contact_hand_error_m": round(float(np.mean([r[f"hand_error_m_{name}"] for r in runs
                                                         if r["interaction"] in CONTACT])), 3),
            "hand_error_at_contact_m": round(float(np.mean([r[f"hand_error_at_contact_m_{name}"] for r in runs
                                                            if r["interaction"] in CONTACT])), 3),
            "worst_run_arm_mse_m2": round(float(max(r[f"arm_mse_m2_{name}"] for r in runs)), 4),
        }  # fmt: skip
    for rname in ("jaco", "nao"):
        rr = [r[rname] for r in runs if rname in r]
        if rr:
            out[rname] = {
                "robot_hand_vs_target_m": round(float(np.mean([x["robot_hand_vs_target_m"] for x in rr])), 4),
                "robot_hand_vs_partner_contact_m": round(float(np.mean([r[rname]["robot_hand_vs_partner_m"]
                                                                        for r in runs if r["interaction"] in CONTACT])), 3),
                "joint_limit_violations": int(sum(x["joint_limit_violations"] for x in rr)),
                "velocity_limit_violations": int(sum(x["velocity_limit_violations"] for x in rr)),
                "latency_ms_p99_max": round(max(x["latency_ms_p99"] for x in rr), 2),
                "latency_ms_p50_median": round(float(np.median([x["latency_ms_p50"] for x in rr])), 2),
            }  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    ap.add_argument("--quick", action="store_true", help="one point of the settings grid (a smoke run)")
    ap.add_argument("--folds", type=int, nargs="+", default=list(PAIRS), help="held-out pairs")
    a = ap.parse_args()
    need(INTERACTION)
    from lfdkit.robots import load_robot

    robots = {"jaco": load_robot("jaco"), "nao": load_robot("nao")}
    data = Data()
    t0 = time.perf_counter()
    folds = [_fold(data, h, a.quick, robots) for h in a.folds]
    out = {"machine": machine(), "protocol": "leave one pair out; settings by inner leave-one-pair-out on the training pairs",
           "grid": {k: [list(x) if isinstance(x, tuple) else x for x in v] for k, v in (GRID | MOMENTS_GRID).items()}
           | {"k": K_GRID, "prediction": [list(v) for v in PREDICTION_GRID]},
           "quick": a.quick, "summary": summarise(folds), "one_pair": one_pair(data), "folds": folds,
           "wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
    emit(out, a.out)


if __name__ == "__main__":
    main()
