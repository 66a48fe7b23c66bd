"""Paper 003's evaluation: interaction selection (Table I), spatial and temporal generalisation,
deformation energy and latency.

* Real two-person recordings (``../shared/data/interaction``): a model of the four interactions from one
  pair of people, run on the other pair (both ways); confusion matrices of our phase HMM (``hmm``), the
  paper's one-state HMM (``paper_hmm``) and the Euclidean baseline over the
  annotated interaction segments; hand error against the real partner; JACO and NAO in the loop.
* Procedural: a model of hand-over, hand-shake and high-five (seed 0) run on other people (seeds 1-5).
* Spatial: the procedural hand-over with its meeting point shifted -40..+40 cm in height (model of the
  seed-0 hand-over alone), per mesh topology: height error of the adapted controlled hand against the
  real partner's at the moment of contact; the range around 0 where it stays <= ``--meet-tol``.
* Temporal: the hand-over and the real hand-shake at 0.5x-2x speed.
* Identifiability (what the demonstrations allow): procedural selection with 1, 2, 3, 5 people per
  interaction; the observed hand before contact, hand-over vs hand-shake of one person against two people's
  hand-overs; the real segments' whole-segment DTW nearest demonstration of the other pair; the real
  recordings with both partners of a pair as demonstrations.
Usage: ``python bench/interaction_paper.py [--out FILE]`` (about 4 minutes).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import INTERACTION, emit, machine  # noqa: E402

#: the selector these tables were first measured with (and that the docs' prose describes): the phase HMM. The
#: default nearest moments on people it has not seen: bench/interaction_lopo.py (leave one pair out, one pair).
SELECTOR = "phase"
#: ... and the paper's answer: the followed demonstration's DTW-matched frame through the mesh (the default,
#: the nearest moments' average, is measured in bench/interaction_lopo.py)
PREDICTION = "demo"
REAL = ("waving", "shaking", "rocket", "parachute")
PROC = ("handover", "handshake", "high_five")


def _annotation() -> dict[tuple[str, int], tuple[int, int]]:
    out = {}
    for line in (INTERACTION / "annotation.txt").read_text().splitlines():
        a, p, r, s, e, _ = line.split()
        if r == "0":
            out[(a, int(p))] = (int(s), int(e))
    return out


def _contiguous(offsets: list[float], ok: list[bool]) -> list[float] | None:
    i0 = int(np.argmin(np.abs(offsets)))
    if not ok[i0]:
        return None
    lo = hi = i0
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < len(ok) - 1 and ok[hi + 1]:
        hi += 1
    return [round(offsets[lo], 2), round(offsets[hi], 2)]


def _gesture_frames(O: np.ndarray) -> np.ndarray:
    """Frames (T,) of a procedural recording's gesture, not its rest poses: the gesture hand (marker 6) more
    than 5 cm from where it started."""
    return np.linalg.norm(O[:, 6] - O[0, 6], axis=1) > 0.05


def _diagonal(model, runs: list[tuple[int, np.ndarray, slice | None]]) -> list[float]:
    """Per interaction the fraction of its frames the model's selector picks it (no robot in the loop):
    ``runs`` of (interaction index, pair-frame markers, scored frames or None = the gesture frames)."""
    from lfdkit.systems.interaction import replay

    hit: dict[int, list[float]] = {}
    for i, O, sl in runs:
        lab = replay(model, O)["labels"]
        if sl is None:
            sl = _gesture_frames(O)
        hit.setdefault(i, []).append(float(np.mean(lab[sl] == i)))
    return [round(float(np.mean(hit[i])), 3) for i in sorted(hit)]


def _identifiability(pair) -> dict:
    """What the demonstrations allow: more demonstrations per interaction, and how far apart the
    interactions are for the observed agent compared with how far apart two people are."""
    from dtaidistance import dtw_ndim

    from lfdkit.motion.synth import synth
    from lfdkit.systems.interaction import MARKERS, InteractionModel, demo_from_pair, posture_features, prepare_observed

    out: dict = {}
    demo = {}

    def d(k: str, seed: int):
        if (k, seed) not in demo:
            demo[(k, seed)] = demo_from_pair(*synth(k, seed), k)
        return demo[(k, seed)]

    val = [(i, d(k, s).observed, None) for i, k in enumerate(PROC) for s in range(1, 6)]  # in the pair frame
    per = {}
    for people in ([0], [0, 6], [0, 6, 7], [0, 6, 7, 8, 9]):
        model = InteractionModel(selector=SELECTOR, prediction=PREDICTION).fit([d(k, s) for s in people for k in PROC])
        diag = _diagonal(model, val)
        per[str(len(people))] = {"diagonal": diag, "mean": round(float(np.mean(diag)), 3)}
    out["procedural_people_per_interaction"] = per
    # the observed agent's gesture hand (arm-length units) before the hands meet: hand-over vs hand-shake
    # of the same person, and the hand-over of two different people
    feat = lambda x: posture_features(x.observed, MARKERS, ["r_hand"])  # noqa: E731
    rows = []
    for s in range(1, 6):
        ho, hs, other = feat(d("handover", s)), feat(d("handshake", s)), feat(d("handover", s % 5 + 1))
        tc = int(round(synth("handover", s)[0].source["synth"]["t_contact_s"] * 30.0))
        O = d("handover", s).observed
        active = _gesture_frames(O)
        n = min(tc, len(hs), len(other))
        rows.append([float(np.linalg.norm(ho[:n] - hs[:n], axis=1).mean()),
                     float(np.linalg.norm(ho[:n] - other[:n], axis=1).mean()),
                     float((tc - np.argmax(active)) / active.sum())])  # fmt: skip
    r = np.array(rows)
    out["procedural_before_contact"] = {
        "handover_vs_handshake_same_person": round(float(r[:, 0].mean()), 3),
        "handover_vs_handover_other_person": round(float(r[:, 1].mean()), 3),
        "share_of_gesture_frames": round(float(r[:, 2].mean()), 3),
    }
    if pair is not None:
        ann = _annotation()
        seg = {}
        for k in REAL:
            for p in (1, 2):
                s, e = ann[(k[0], p)]
                seg[(k, p)] = np.ascontiguousarray(
                    posture_features(demo_from_pair(*pair(k, p), k).observed, MARKERS, ["r_elbow", "r_hand"])[s:e]
                )
        # offline and whole-segment (more than any online selector has): DTW per frame pair, pair 2 x pair 1
        D = np.array([[dtw_ndim.distance(seg[(k, 2)], seg[(k1, 1)]) / (len(seg[(k, 2)]) + len(seg[(k1, 1)]))
                       for k1 in REAL] for k in REAL])  # fmt: skip
        out["real_whole_segment_dtw"] = {
            "rows_pair2_cols_pair1": D.round(4).tolist(),
            "nearest_pair1_demo_of_pair2": [REAL[int(i)] for i in D.argmin(1)],
            "nearest_pair2_demo_of_pair1": [REAL[int(i)] for i in D.argmin(0)],
        }
        both = {}
        for tr, va in ((1, 2), (2, 1)):
            demos = [demo_from_pair(*pair(k, tr), k) for k in REAL]
            demos += [demo_from_pair(*pair(k, tr)[::-1], k) for k in REAL]  # each partner as the observed agent
            model = InteractionModel(selector=SELECTOR, prediction=PREDICTION).fit(demos)
            runs = []
            for i, k in enumerate(REAL):
                s, e = ann[(k[0], va)]
                runs.append((i, prepare_observed(model, *pair(k, va))[0], slice(s, e)))
            diag = _diagonal(model, runs)
            both[f"train_pair{tr}_validate_pair{va}"] = {"diagonal": diag, "mean": round(float(np.mean(diag)), 3)}
        out["real_both_partners_as_demonstrations"] = both
    print("identifiability", out, file=sys.stderr, flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    ap.add_argument("--figures", default="docs/img", help="where to write the figures ('' for none)")
    ap.add_argument("--meet-tol", type=float, default=0.10, help="height error (m) that still counts as meeting")
    a = ap.parse_args()
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair, evaluate_run

    robots = {n: load_robot(n) for n in ("jaco", "nao")}
    out: dict = {
        "benchmark": "interaction_paper",
        "machine": machine(),
        "paper": {
            "selection_diagonal": [0.93, 0.96],
            "euclidean_diagonal": [0.05, 0.27],
            "spatial_cm": [-25, 25],
            "delaunay_spatial_cm": [-10, 10],
            "energy": [0.25, 0.023],
            "latency_ms": 33,
        },  # fmt: skip
        "goal": {"selection": 0.97, "spatial_cm": [-35, 35], "latency_ms_p99": 3.0},
    }
    # ------------------------------------------------------------ real recordings
    if INTERACTION.exists():
        ann = _annotation()

        def pair(kind: str, p: int):
            d = INTERACTION / kind
            return load_motion(d / f"pair_{p}_rec_0_user_1.txt"), load_motion(d / f"pair_{p}_rec_0_user_2.txt")

        real = {}
        for train, val in ((1, 2), (2, 1)):
            model = InteractionModel(selector=SELECTOR, prediction=PREDICTION).fit([demo_from_pair(*pair(k, train), k) for k in REAL])
            hmm, paper_hmm, euc, runs = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros((4, 4)), {}
            for i, k in enumerate(REAL):
                s, e = ann[(k[0], val)]
                obs, par = pair(k, val)
                for rname, robot in robots.items():
                    r = evaluate_run(model, obs, robot, partner=par, truth_label=k, segment=f"{s}:{e}")
                    m = r["metrics"]
                    if rname == "jaco":
                        for mat, key in ((hmm, "phase"), (paper_hmm, "paper"), (euc, "baseline")):
                            lab = r["replay"][key][s:e]
                            mat[:, i] = np.bincount(lab, minlength=4) / len(lab)  # column = actual class
                    runs[f"{k}/{rname}"] = {x: round(m[x], 4) for x in ("selection_accuracy", "paper_hmm_accuracy",
                                            "baseline_accuracy", "hand_error_m",
                                            "robot_hand_error_m", "deformation_energy_before", "deformation_energy_after",
                                            "latency_ms_p50", "latency_ms_p99", "joint_limit_violations")}  # fmt: skip
                print(train, val, k, runs[f"{k}/jaco"], file=sys.stderr, flush=True)
            real[f"train_pair{train}_validate_pair{val}"] = {
                "rows_predicted_cols_actual": list(REAL),
                "hmm": hmm.round(3).tolist(),
                "paper_hmm": paper_hmm.round(3).tolist(),
                "euclidean": euc.round(3).tolist(),
                "hmm_diagonal_mean": round(float(np.diag(hmm).mean()), 3),
                "paper_hmm_diagonal_mean": round(float(np.diag(paper_hmm).mean()), 3),
                "euclidean_diagonal_mean": round(float(np.diag(euc).mean()), 3),
                "runs": runs,
            }
        out["real"] = real
    else:
        out["real"] = {"skipped": f"no recordings at {INTERACTION}"}

    # ------------------------------------------------------------ procedural selection
    model = InteractionModel(selector=SELECTOR, prediction=PREDICTION).fit([demo_from_pair(*synth(k, 0), k) for k in PROC])
    hmm, paper_hmm, euc = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
    for i, k in enumerate(PROC):
        for seed in range(1, 6):
            obs, par = synth(k, seed)
            r = evaluate_run(model, obs, robots["jaco"], partner=par)
            O = r["observed"]
            active = _gesture_frames(O)
            for mat, key in ((hmm, "phase"), (paper_hmm, "paper"), (euc, "baseline")):
                mat[:, i] += np.bincount(r["replay"][key][active], minlength=3) / active.sum() / 5
    out["procedural_selection"] = {"classes": list(PROC), "hmm": hmm.round(3).tolist(),
                                   "paper_hmm": paper_hmm.round(3).tolist(), "euclidean": euc.round(3).tolist(),
                                   "hmm_diagonal_mean": round(float(np.diag(hmm).mean()), 3),
                                   "paper_hmm_diagonal_mean": round(float(np.diag(paper_hmm).mean()), 3),
                                   "euclidean_diagonal_mean": round(float(np.diag(euc).mean()), 3)}  # fmt: skip
    print("procedural", out["procedural_selection"], file=sys.stderr, flush=True)

    out["identifiability"] = _identifiability(pair if INTERACTION.exists() else None)

    # ------------------------------------------------------------ spatial generalisation
    ho = InteractionModel(selector=SELECTOR, prediction=PREDICTION).fit([demo_from_pair(*synth("handover", 0), "handover")])
    offsets = [round(float(x), 2) for x in np.arange(-0.40, 0.401, 0.05)]
    spatial = {}
    for topo in ("correlation", "delaunay", "full"):
        errs, robot_errs = [], []
        for dz in offsets:
            obs, par = synth("handover", 5, offset=[0.0, 0.0, dz])
            tc = int(round(obs.source["synth"]["t_contact_s"] * 30.0))
            r = evaluate_run(ho, obs, robots["jaco"], partner=par, topology=topo)
            h = r["hand"]
            errs.append(abs(float(r["replay"]["controlled"][tc, h, 2] - r["partner"][tc, h, 2])))
            robot_errs.append(float(np.linalg.norm(r["replay"]["ee"][tc] - r["replay"]["ee_target"][tc])))
        spatial[topo] = {
            "height_error_m": [round(x, 3) for x in errs],
            "meets_range_m": _contiguous(offsets, [x <= a.meet_tol for x in errs]),
            "robot_ik_error_m": [round(x, 3) for x in robot_errs],
        }
        print("spatial", topo, spatial[topo]["meets_range_m"], file=sys.stderr, flush=True)
    out["spatial"] = {"offsets_m": offsets, "meet_tol_m": a.meet_tol, "topologies": spatial}

    # ------------------------------------------------------------ temporal generalisation
    temporal = {}
    for speed in (0.5, 0.75, 1.0, 1.5, 2.0):
        obs, par = synth("handover", 5)
        r = evaluate_run(ho, obs, robots["jaco"], partner=par, speed=speed)
        row = {"handover_hand_error_m": round(r["metrics"]["hand_error_m"], 4)}
        if INTERACTION.exists():
            model_real = InteractionModel(selector=SELECTOR, prediction=PREDICTION).fit([demo_from_pair(*pair(k, 1), k) for k in REAL])
            obs, par = pair("shaking", 2)
            rr = evaluate_run(model_real, obs, robots["jaco"], partner=par, truth_label="shaking", speed=speed)
            row.update(real_shaking_selection=round(rr["metrics"]["selection_accuracy"], 3),
                       real_shaking_hand_error_m=round(rr["metrics"]["hand_error_m"], 4))  # fmt: skip
        temporal[str(speed)] = row
        print("temporal", speed, row, file=sys.stderr, flush=True)
    out["temporal"] = temporal
    if a.figures and INTERACTION.exists():
        from lfdkit.viz.interaction_plots import plot_hand_heights, plot_meshes, plot_posture_space

        fig = Path(a.figures)
        model_real = InteractionModel(selector=SELECTOR, prediction=PREDICTION).fit([demo_from_pair(*pair(k, 1), k) for k in REAL])
        plot_posture_space(model_real, fig / "interaction_posture_space.png")
        plot_meshes(model_real, fig / "interaction_meshes.png", demo=REAL.index("shaking"))
        obs, par = pair("shaking", 2)
        plot_hand_heights(
            evaluate_run(model_real, obs, robots["jaco"], partner=par), fig / "interaction_hand_heights.png"
        )
        obs, par = synth("handover", 5, offset=[0.0, 0.0, 0.3])
        plot_hand_heights(evaluate_run(ho, obs, robots["jaco"], partner=par), fig / "interaction_handover_plus30cm.png")
    emit(out, a.out)


if __name__ == "__main__":
    main()
