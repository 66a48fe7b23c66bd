"""Write the tables of measured figures into README.md and docs/*.md from the benchmark JSON (docs/bench).

Each table sits between ``<!-- bench:NAME -->`` and ``<!-- /bench:NAME -->`` in a document; NAME is a
function of this module's TABLES that reads the JSON and returns the markdown. Run
``python scripts/bench_tables.py`` after a benchmark; ``--check`` exits 1 when a document is out of date
(tests/test_bench_tables.py runs it), so no measured figure is typed by hand.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "docs" / "bench"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def load(name: str) -> dict:
    return json.loads((BENCH / f"{name}.json").read_text())


def _f(x: float | None, nd: int = 2) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(head: list[str], rows: list[list[str]]) -> str:
    return "\n".join([_row(head), _row(["---"] * len(head)), *(_row(r) for r in rows)])


# ---------------------------------------------------------------------------- tables
def threads() -> str:
    """BLAS threads: wall time idle and with a CPU-bound process running, per job and setting."""
    d = load("threads")
    result = {(r["job"], r["threads"]): r.get("result") for r in d["rows"] if r["load"] == "idle"}
    name = {"gpcca": "log-likelihoods", "hyperspace": "map residual", "video": "MPJPE (m)", "balance": "tracking (deg)",
            "demo": "wall (s)"}  # fmt: skip
    rows = []
    for job, by in d["summary"].items():
        for th, s in by.items():
            r = result.get((job, th))
            shown = "-" if r is None else (", ".join(f"{x:.1f}" for x in r) if isinstance(r, list) else f"{r:.4g}")
            rows.append([job, th, _f(s["idle_s"], 1), _f(s["busy_s"], 1), _f(s["busy_over_idle"]),
                         f"{name.get(job, 'result')}: {shown}"])  # fmt: skip
    return _table(["job (README command)", "--threads", "idle (s)", "busy (s)", "busy / idle", "result (idle run)"], rows)


def balance() -> str:
    """Per motion: the naive replay, the result of exploration seed 0, and the success rate over the seeds."""
    d = load("balance")
    rows = []
    for key, r in d["runs"].items():
        robot, motion = key.split("/", 1)
        after = "unchanged" if r["trials"] == 0 else ("**falls**" if r["fell"] else "**stable**")
        rows.append([f"{robot} {motion.replace('_', ' ')}", str(r["frames"]), "falls" if r["naive_fell"] else "stands",
                     after, f"{r['stable_runs']} / {r['explore_seeds']}", _f(r["tracking_rmse_deg"], 1),
                     f"{r['stable_trials']} / {r['trials']}", _f(r["min_support_margin_m"], 3),
                     _f(r.get("frames_below_margin"), 2), _f(r["wall_s_per_100_frames"], 1)])  # fmt: skip
    sm = d["summary"]
    return _table(["robot / motion", "frames", "naive replay", "after (seed 0)", "stable over seeds", "tracking (deg)",
                   "stable trials", "min CoP margin (m)", "frames below margin", "s per 100 frames"], rows) + (
        f"\nOne-leg balances: {sm['one_leg_naive_falls']} fall when replayed open loop, {sm['one_leg_falls_after']} "
        f"fall after stabilisation (exploration seed 0), {sm['one_leg_stable_runs']} runs stable over the "
        f"exploration seeds; max tracking {sm['max_tracking_rmse_deg']:.1f} degrees.\n")  # fmt: skip


def interaction_lopo() -> str:
    """Leave-one-pair-out: selection per selector, partner prediction per predictor, the robots."""
    d = load("interaction_lopo")
    sm = d["summary"]
    names = {"ours": "**nearest moments (ours, default)**", "phase_hmm": "phase HMM", "paper_hmm": "paper's HMM",
             "euclidean": "Euclidean"}  # fmt: skip
    inter = list(sm["ours"]["per_interaction"])
    rows = [[names[k], _f(sm[k]["mean_diagonal"], 3), " / ".join(_f(x, 2) for x in sm[k]["mean_diagonal_per_fold"]),
             *(_f(sm[k]["per_interaction"][i], 2) for i in inter), _f(sm[k]["worst_run_accuracy"], 2),
             _f(sm[k]["time_to_decision_mean"], 2), str(sm[k]["never_settled"]), _f(sm[k]["flips_mean"], 1)]
            for k in names]  # fmt: skip
    sel = _table(["selector", "mean diagonal", "per held-out pair", *inter, "worst recording",
                  "time to decision", "never settled (of 32)", "flips"], rows)  # fmt: skip
    conf = sm["ours"]["confusion"]
    sel += ("\n\nConfusion of the nearest moments over the 32 runs (row: the true interaction, the mean over its "
            "recordings of the share of the segment's frames given to each; per run: `folds[].runs[].ours.labels` "
            "in the JSON):\n\n"
            + _table(["true \\ chosen", *inter], [[t, *(_f(x, 2) for x in row)] for t, row in zip(inter, conf, strict=True)]))
    pn = {"responder": "responder (online)", "nearest_demo_dtw": "nearest demonstration, DTW (offline)",
          "mean_partner_oracle": "mean training partner (true label)"}  # fmt: skip
    contact = [r for f in d["folds"] for r in f["runs"] if "hand_error_at_contact_m_responder" in r]

    def worst(name: str, key: str) -> float:  # a predictor's worst recording of the contact interactions
        return max(r[f"{key}_{name}"] for r in contact)

    rows = [[pn[k], *(_f(sm[f"partner_{k}"]["arm_mse_m2"][i], 3) for i in inter),
             _f(sm[f"partner_{k}"]["arm_mse_m2_mean"], 3), _f(sm[f"partner_{k}"]["worst_run_arm_mse_m2"], 3),
             f"{_f(sm[f'partner_{k}']['contact_hand_error_m'], 3)} ({_f(worst(k, 'hand_error_m'), 3)})",
             f"{_f(sm[f'partner_{k}']['hand_error_at_contact_m'], 3)} ({_f(worst(k, 'hand_error_at_contact_m'), 3)})"]
            for k in pn]  # fmt: skip
    part = _table(["partner prediction", *(f"arm MSE {i} (m^2)" for i in inter), "mean (m^2)", "worst recording (m^2)",
                   "hand error, contact interactions, per frame (m; worst recording)",
                   "hand error at contact (m; worst recording)"], rows)  # fmt: skip
    rows = [[r.upper(), _f(sm[r]["robot_hand_vs_target_m"], 3), _f(sm[r]["robot_hand_vs_partner_contact_m"], 3),
             str(sm[r]["joint_limit_violations"]), str(sm[r]["velocity_limit_violations"]),
             _f(sm[r]["latency_ms_p50_median"], 2), _f(sm[r]["latency_ms_p99_max"], 2)]
            for r in ("jaco", "nao") if r in sm]  # fmt: skip
    rob = _table(["robot", "hand vs IK target (m)", "hand vs partner, contact (m)", "joint-limit violations",
                  "velocity-limit violations", "step p50 (ms)", "step p99, worst recording (ms)"], rows)  # fmt: skip
    def chosen_in(f: dict) -> str:
        s = f["settings"]
        reach = f" (mesh reach {s['mesh_reach']} m)" if s["prediction"] == "moments" else ""
        inner = [f"moments {_f(s['inner_mean_diagonal_moments'], 3)}",
                 f"phase HMM with their markers {_f(s['inner_mean_diagonal_phase'], 3)}",
                 f"with any {_f(s['inner_mean_diagonal_phase_any_markers'], 3)}"]  # fmt: skip
        mse = s["inner_partner_arm_mse"]
        tail = "" if None in mse.values() else "; inner partner-arm MSE " + ", ".join(
            f"{k.replace('@', ' ')} {_f(v, 4)}" for k, v in mse.items())  # --quick scores no predictions
        return (f"pair {f['held_out_pair']}: moments k {s['moments_k']} per demonstration, lags "
                f"{'/'.join(map(str, s['moments_lags']))}, stay {s['moments_stay']}, evidence floor {s['moments_floor']}, "
                f"features {'+'.join(s['features'])}, both ways {s['both']}, phase {s['phase_len']}, floor "
                f"{s['phase_floor']}, K {s['k']}, prediction {s['prediction']}{reach} (inner mean diagonal: "
                f"{', '.join(inner)}{tail})")

    chosen = "; ".join(chosen_in(f) for f in d["folds"])
    one = ""
    if "one_pair" in d:
        op = d["one_pair"]
        sn = {"moments": "nearest moments (default)", "phase": "phase HMM", "paper": "paper's HMM"}
        rows = [[f"{sn[k]}, {w.replace('_', ' ')}", _f(op[w][k]["mean_diagonal"], 3),
                 *(_f(op[w][k]["per_interaction"][i], 2) for i in inter)]
                for w in ("one_way", "both_ways") for k in sn]  # fmt: skip
        one = ("\n\nTaught by one pair (the library's default settings, not tuned here), each of the other "
               "pairs' runs selected online; mean over the 12 teacher / test combinations:\n\n"
               + _table(["selector, the teaching pair", "mean diagonal", *inter], rows))
    return f"{sel}{one}\n\n{part}\n\n{rob}\n\nSettings chosen on the training pairs: {chosen}.\n"


def interaction_demo() -> str:
    """The demo's raised hand-over over seeds: the hand error split by where it comes from."""
    d = load("interaction_demo")
    sm = d["summary"]
    cols = [("selection_accuracy", "hand-over selected (frames)"), ("hand_error_m", "hand error, interaction (m)"),
            ("rest_hand_error_m", "outside the hold (m)"), ("partner_placement_error_m", "partner torso (m)"),
            ("contact_hand_error_m", "closest frame (m)"), ("hold_hand_error_m", "hold: vs real partner's hand (m)"),
            ("hold_answer_gap_m", "hold: answer to the person's hand (m)"),
            ("hold_partner_gap_m", "hold: real partner to the person's hand (m)")]  # fmt: skip
    rows = [[f"meeting point {o}", *(f"{_f(sm[o][k]['mean'], 3)} ({_f(sm[o][k]['worst'], 3)})" for k, _ in cols)]
            for o in ("0", "+20cm")]  # fmt: skip
    up = sm["+20cm"]
    return (_table([f"run (mean of {len(d['runs'])} seeds, worst in brackets)", *(c for _, c in cols)], rows)
            + f"\n\nAt +20 cm the answer's hand over the hold rose {_f(up['rise_answer_m'], 3)} m with the person's "
            f"{_f(up['rise_observed_m'], 3)} m (the real partner's {_f(up['rise_partner_m'], 3)} m); on the "
            f"{up['runs_selected']} seeds whose hand-over was taken for a hand-over on most frames, the hold error is "
            f"{_f(up['hold_hand_error_m_where_selected'], 3)} m."
            + (f" The phase HMM (`--selector phase`) takes the raised hand-over for a hand-over on "
               f"{_f(up['phase_selection_accuracy']['mean'], 3)} of its frames (worst "
               f"{_f(up['phase_selection_accuracy']['worst'], 3)})." if "phase_selection_accuracy" in up else "") + "\n")


def gpcca_paper() -> str:
    """Paper 000 on the real walks: joint RMSE per model and baseline, the step's latency."""
    r = load("gpcca_paper")["robots"]
    rows = [[k, f"**{_f(v['decomposed_rmse_deg'])} deg**", f"{_f(v['decomposed_control_loop_rmse_deg'])} deg",
             f"{_f(v['comprehensive_rmse_deg'])} deg", f"{_f(v['ridge_rmse_deg'])} deg",
             f"{_f(v['nearest_neighbour_rmse_deg'])} deg",
             f"{_f(v['latency_ms_p50_decomposed'])} / {_f(v['latency_ms_p99_decomposed'])} ms",
             str(v["joint_limit_violations"])] for k, v in r.items()]  # fmt: skip
    return _table(["robot", "decomposed", "+ control loop", "comprehensive", "ridge", "1-NN",
                   "latency p50 / p99 (decomposed)", "joint-limit violations"], rows)  # fmt: skip


def gpcca_ablation() -> str:
    """What the two changes to the paper's decomposed model contribute (joint RMSE, deg)."""
    r = load("gpcca_paper")["robots"]
    rows = [[k, _f(a["paper_inverse_gp_only"]), _f(a["with_spine_chain"]), _f(a["with_refinement"]),
             _f(v["decomposed_rmse_deg"])] for k, v in r.items() for a in [v["decomposed_ablation_rmse_deg"]]]  # fmt: skip
    return _table(["robot", "paper (inverse GP, plain segments)", "+ spine chain only", "+ refinement only",
                   "both (default)"], rows)  # fmt: skip


def gpcca_fig3() -> str:
    """Fig. 3: the fraction of frames where the decomposed model's human weighted SSE is lower."""
    r = load("gpcca_paper")["robots"]
    keys = ["train_exercise_paper_10_iterations", "train_exercise_converged", "train_walk_paper_10_iterations",
            "train_walk_converged"]  # fmt: skip
    rows = [[k, *(f"{100 * v[f'{c}_decomposed_lower_human_wsse_fraction']:.0f} %" for c in keys),
             f"{100 * v['decomposed_lower_human_wsse_fraction']:.0f} %"] for k, v in r.items()]  # fmt: skip
    med = "; ".join(f"{k}: " + ", ".join(f"{c.removeprefix('train_').replace('_', ' ')} {m[0]:.1f} vs {m[1]:.1f}"
                                         for c in keys for m in [v[f"{c}_median_log_human_wsse"]])
                    for k, v in r.items())  # fmt: skip
    return (_table(["robot", "exercise, 10 iterations", "exercise, converged", "walk, 10 iterations",
                    "walk, converged", "held-out walk frames"], rows)
            + f"\n\nMedian log weighted SSE, decomposed vs comprehensive: {med}.\n")  # fmt: skip


_CLIP = {"141_16_wave": "141_16 wave", "35_01_walk": "35_01 walk"}


def monocular() -> str:
    """Per clip: speed, MPJPE (path / best candidate / true 2-D joints), PCK, limits, smoothness, angle sets."""
    c = load("monocular")["clips"]
    rows = []
    for k, v in c.items():
        h, n = v["hoap2"], v["nao"]
        lo, hi = v["fps_end_to_end_range"]
        rows.append([_CLIP.get(k, k), str(v["frames"]), f"**{v['fps_end_to_end']:.0f}** ({lo:.0f}-{hi:.0f}; {v['fps_tracking_only']:.0f})",
                     f"**{_f(v['mpjpe_m'], 3)}** / {_f(v['mpjpe_best_candidate_m'], 3)} / {_f(v['mpjpe_true_2d_m'], 3)} m",
                     _f(v["pck_2d"]), f"{h['joint_limit_violations']} / {n['joint_limit_violations']}",
                     f"**{_f(h['smoothness_rad'], 4)}** / {_f(h['smoothness_rad_best_candidate'], 4)} ({_f(h['arm_smoothness_rad'], 3)} / "
                     f"{_f(h['arm_smoothness_rad_best_candidate'], 3)}; true poses {_f(h['arm_smoothness_rad_truth'], 3)})",
                     f"{h['commands_per_frame']:.1f} / {n['commands_per_frame']:.1f}"])  # fmt: skip
    return _table(["clip", "frames", "fps end to end, median of 3 (range; tracking only)",
                   "MPJPE path / best candidate / true 2-D joints", "PCK 2-D (12 px)", "limit violations (HOAP-2 / NAO)",
                   "HOAP-2 smoothness path / best (rad/frame; arms only)",
                   "angle sets per frame after pruning (HOAP-2 / NAO)"], rows)  # fmt: skip


_QUALITY = [("penetration_max_m", "floor penetration, max (m)", 3), ("penetration_frames_share", "frames > 1 cm into the floor", 2),
            ("stance_foot_height_median_m", "lowest sole, median (m)", 3), ("stance_foot_height_p95_m", "lowest sole, p95 (m)", 3),
            ("foot_sliding_mean_m_per_s", "foot sliding (m/s)", 2), ("foot_sliding_share", "standing sole-frames > 0.1 m/s", 2),
            ("self_contact_frames", "frames with self-contact > 1 cm", 0), ("self_contact_max_m", "deepest self-contact (m)", 3),
            ("velocity_limit_violations", "velocity-limit violations", 0), ("joint_limit_violations", "joint-limit violations", 0)]  # fmt: skip


def retarget_quality() -> str:
    """Per robot: each quality figure's mean over the shared clips and its worst clip."""
    d = load("retarget_quality")["robots"]
    names = list(d)
    rows = []
    for key, label, nd in _QUALITY:
        cells = [label]
        for r in names:
            v = d[r]["summary"].get(key)
            cells.append("-" if v is None else f"{_f(v['mean'], nd)} (worst {_f(v['worst'], nd)}, {v['worst_clip']})")
        rows.append(cells)
    rows.append(["clips with a self-contact"] + [f"{d[r]['summary']['clips_with_self_contact']} of {len(d[r]['clips'])}"
                                                  for r in names])  # fmt: skip
    return _table(["figure (mean over clips)"] + [f"{r} ({d[r]['mode']})" for r in names], rows)


def retarget_speed() -> str:
    """Frames/s of one process per robot (the CMU 35 walks at 30 Hz) and the G1 at 120 Hz beside GMR."""
    d = load("retarget_speed")
    rows = [[f"{k} ({r['mode']}), 35_01/02/05 at 30 Hz", f"{r['single_process_fps']:.0f}", f"{r['batch_fps_wall']:.0f}",
             f"{_f(r['key_position_error_m_mean'], 3)}", "-", str(r["joint_limit_violations"])]
            for k, r in d["robots"].items()]  # fmt: skip
    if g := d.get("g1_120hz"):
        for k, c in g["clips"].items():
            rows.append([f"**g1 (full), {k} at 120 Hz**, plants and self-collision on",
                         f"**{c['fps_best']:.0f}** (best of {g['repeats']}; runs " + ", ".join(f"{x:.0f}" for x in c["fps_runs"])
                         + f"); **{c['fps_best'] / max(g['gmr_fps']):.1f}x** GMR's {max(g['gmr_fps']):.0f}", "-",
                         _f(c["key_position_error_m"], 3),
                         f"{c['self_contact_frames']} self-contact frames, sliding share {_f(c['foot_sliding_share'], 2)}",
                         f"{c['joint_limit_violations']} joint, {c['velocity_limit_violations']} velocity"])  # fmt: skip
    return _table(["robot, clips", "frames/s, one process", "frames/s, batch of 2 workers", "key-position error (m)",
                   "quality", "limit violations"], rows)  # fmt: skip


def monocular_clips() -> str:
    """Every shared clip through the CLI (render -> calibrate --from -> imitate): the summary, then per clip."""
    d = load("monocular_clips")
    s, g = d["summary"], d["goal"]
    h = s["height_and_clicked_joints"]
    rows = [[f"**all {s['clips']} clips**", f"**{s['succeeded']} of {s['clips']}** succeeded",
             f"{s['first_frame_alone_would_refuse']} of {s['clips']}", f"up to {s['calibration_frames_max']}",
             f"mean **{_f(s['mpjpe_m_mean'], 3)}**, worst **{_f(s['mpjpe_m_worst'], 3)}** ({s['worst_clip']})",
             f"mean **{_f(h['mpjpe_m_mean'], 3)}**, worst **{_f(h['mpjpe_m_worst'], 3)}** (goal {g['mpjpe_m_mean']} / "
             f"{g['mpjpe_m_worst']})", f"median {_f(h['torso_per_head_ankle_span']['median'], 3)} "
             f"({_f(h['torso_per_head_ankle_span']['min'], 3)}-{_f(h['torso_per_head_ankle_span']['max'], 3)})",
             f"min {_f(s['fps_min'], 0)}", str(s["joint_limit_violations"]),
             str(sum(v.get("frames_torso_turned", 0) for v in d["clips"].values()))]]
    for k, v in d["clips"].items():
        ok = "yes" if v["ok"] else f"no ({v.get('failed_step')})"
        rows.append([k, ok, "refused" if v.get("first_frame_alone_refused") else "-",
                     ", ".join(map(str, v.get("calibration_frames", []))), _f(v.get("mpjpe_m"), 3),
                     _f(v.get("mpjpe_m_height_and_clicked_joints"), 3), _f(v.get("torso_per_head_ankle_span"), 3),
                     _f(v.get("fps"), 0), str(v.get("joint_limit_violations", "-")),
                     f"{v['frames_torso_turned']} of {v['frames']}" if "frames_torso_turned" in v else "-"])
    return _table(["clip", "render -> calibrate -> imitate", "first frame alone", "calibration frames (clip frame)",
                   "MPJPE (m), body from the truth", "MPJPE (m), body from clicked joints + height",
                   "torso / head-ankle span", "fps", "limit violations", "frames with the torso turned"], rows)  # fmt: skip


def monocular_prior() -> str:
    """The pose prior left out per subject: the summary, then per clip."""
    d = load("monocular_prior")
    s, g = d["summary"], d["goal"]

    def both(key: str) -> str:
        return f"mean **{_f(s[key]['mean'], 3)}**, worst {_f(s[key]['worst'], 3)} ({s[key]['worst_clip']})"

    rows = [[f"**all {s['clips']} clips, {s['subjects']} subjects**", both("mpjpe_m_current"),
             both("mpjpe_m_held_out_prior") + f"; worst subject {_f(s['worst_subject']['mpjpe_m'], 3)} "
             f"({s['worst_subject']['subject']}) (goal {g['mpjpe_m_mean']} / {g['mpjpe_m_worst_subject']})",
             both("mpjpe_m_held_out_prior_no_turn"), both("mpjpe_m_held_out_prior_no_hidden"),
             both("mpjpe_m_held_out_prior_own_offsets"), both("mpjpe_m_no_prior_fold_smoothing"),
             both("mpjpe_m_current_user_body"), both("mpjpe_m_held_out_prior_user_body"),
             both("mpjpe_m_procedural_prior"), f"{_f(s['mpjpe_m_true_2d_current']['mean'], 3)} / "
             f"**{_f(s['mpjpe_m_true_2d_held_out_prior']['mean'], 3)}**", f"min {_f(s['fps_min'], 0)}",
             str(s["joint_limit_violations"])]]
    for k, v in d["clips"].items():
        f = d["folds"][v["subject"]]
        turn = ("torso in the plane" if f["turn_torso"] is None else
                f"torso turned below cos {f['turn_torso']:g}, near side >= {f['turn_side']:g}")  # fmt: skip
        hidden = "hidden joints at their peaks" if f["hidden_evidence"] is None else f"hidden below {f['hidden_evidence']:g}"
        rows.append([f"{k} (fold: {'prior, arm weight ' + str(f['prior_weight']) if f['prior'] else 'no prior'}, "
                     f"{turn}, 3-D smoothing {f['smooth3d']:g}, {hidden}, offset prior scale {f['offset_scale']:g})",
                     _f(v["mpjpe_m_current"], 3), _f(v["mpjpe_m_held_out_prior"], 3),
                     _f(v["mpjpe_m_held_out_prior_no_turn"], 3), _f(v["mpjpe_m_held_out_prior_no_hidden"], 3),
                     _f(v["mpjpe_m_held_out_prior_own_offsets"], 3), _f(v["mpjpe_m_no_prior_fold_smoothing"], 3),
                     _f(v["mpjpe_m_current_user_body"], 3), _f(v["mpjpe_m_held_out_prior_user_body"], 3),
                     _f(v["mpjpe_m_procedural_prior"], 3),
                     f"{_f(v['mpjpe_m_true_2d_current'], 3)} / {_f(v['mpjpe_m_true_2d_held_out_prior'], 3)}",
                     _f(v["fps"], 0), str(v["joint_limit_violations"])])
    return _table(["clip (the settings its fold chose on the other subjects)", "MPJPE (m), current",
                   "MPJPE (m), the fold's settings (prior of the other subjects)",
                   "the same, torso in the image plane", "the same, hidden joints at their map peaks",
                   "the same, the performer's own offsets only", "no prior, the fold's 3-D smoothing",
                   "current, body from clicked joints + height",
                   "prior, body from clicked joints + height", "procedural prior",
                   "true 2-D joints: current / prior", "fps", "limit violations"], rows)  # fmt: skip


def monocular_calib_frames() -> str:
    """The pose prior's bench with the suit calibrated on 1, 4 (the default) or more frames: its summary per run
    (docs/bench/monocular_prior.json and every docs/bench/monocular_prior_calib*.json)."""
    runs = [load("monocular_prior"), *(json.loads(f.read_text()) for f in sorted(BENCH.glob("monocular_prior_calib*.json")))]
    rows = []
    for d in sorted(runs, key=lambda d: d.get("calibration_frames", 1)):
        s = d["summary"]
        rows.append([str(d.get("calibration_frames", 1)), _f(s["mpjpe_m_held_out_prior"]["mean"], 3),
                     f"{_f(s['worst_subject']['mpjpe_m'], 3)} ({s['worst_subject']['subject']})", _f(s["wave_141_16"], 3),
                     _f(s["mpjpe_m_current"]["mean"], 3), _f(s["mpjpe_m_true_2d_held_out_prior"]["mean"], 3),
                     f"{_f(s['fps_min'], 0)} ({d.get('timing_repeats', 1)})", d["commit"][:7]])  # fmt: skip
    return _table(["calibration frames", "MPJPE (m), held out, mean", "worst subject", "wave 141_16",
                   "no prior, mean", "true 2-D joints, prior", "fps, min (detection passes timed)", "commit"], rows)  # fmt: skip


_ABLATION = {
    "no_joint_offsets": "no joint offsets",
    "no_smoothing": "no temporal smoothing of the 2-D peaks",
    "no_3d_smoothing": "no 3-D smoothing of the chosen poses and commands",
    "no_turn_torso": "the torso always in the image plane (no turn)",
    "no_leg_depth": "legs in the torso plane",
    "no_forearm_prior": "no forearm prior (with robot angles the joint limits do its work)",
    "scaled_orthographic": "scaled-orthographic lifting instead of the camera rays (no ankle levelling there)",
    "sampled_candidates_8": "8 sampled 2-D candidates instead of the peaks alone",
    "no_level_ankles": "no ankle levelling (the thigh-forward prior alone)",
    "no_elbow_axes": "elbows at their map peaks (no bent-elbow crossing)",
    "joint_arm_paths": "one path over both arms (the paper's)",
    "paper_path_peaks_only": "both of these",
    "own_first_frame_colours_no_offsets": "colours from the clip's own first frame, no offsets (the previous protocol)",
}


def monocular_ablation() -> str:
    """MPJPE (m) per clip with one change to the shipped pipeline (HOAP-2's angles)."""
    c = load("monocular")["clips"]
    keys = list(c)
    rows = [["all of the above (as shipped)", *(_f(c[k]["mpjpe_m"], 3) for k in keys)]]
    rows += [[name, *(_f(c[k]["ablation_mpjpe_m"].get(a), 3) for k in keys)] for a, name in _ABLATION.items()]
    return _table(["change", *(_CLIP.get(k, k) for k in keys)], rows)


def monocular_noise() -> str:
    """MPJPE (m) from the true 2-D joints with white noise added, beside the detected joints'."""
    c = load("monocular")["clips"]
    levels = list(next(iter(c.values()))["mpjpe_m_true_2d_plus_noise"])
    rows = [[_CLIP.get(k, k), *(_f(v["mpjpe_m_true_2d_plus_noise"][lv], 3) for lv in levels),
             f"{_f(v['mpjpe_m'], 3)} ({_f(v['joint_error_2d_px'])} px)"] for k, v in c.items()]  # fmt: skip
    return _table(["2-D noise std", *(lv.replace("px", " px") for lv in levels), "detected joints (mean 2-D error)"], rows)


def interaction_spatial() -> str:
    """The hand-over raised or lowered: per mesh topology, the range that meets and the height errors."""
    d = load("interaction_paper")
    sp, paper = d["spatial"], d["paper"]
    off = sp["offsets_m"]
    ends = [off.index(min(off)), min(range(len(off)), key=lambda i: abs(off[i])), off.index(max(off))]
    names = {"correlation": "correlation (Eq. 4)", "delaunay": "Delaunay", "full": "fully connected"}
    ref = {"correlation": "{}..+{} cm".format(*paper["spatial_cm"]), "delaunay": "{}..+{} cm".format(*paper["delaunay_spatial_cm"]),
           "full": "(between the two)"}  # fmt: skip
    rows = []
    for k, v in sp["topologies"].items():
        lo, hi = v["meets_range_m"]
        whole = lo <= min(off) and hi >= max(off)
        rng = f"{lo * 100:+.0f}..{hi * 100:+.0f} cm" + (" (the whole tested range)" if whole else "")
        rows.append([names.get(k, k), f"**{rng}**" if whole else rng, " / ".join(_f(v["height_error_m"][i]) for i in ends) + " m",
                     ref.get(k, "-")])  # fmt: skip
    head = f"height error at {off[ends[0]] * 100:+.0f} / 0 / {off[ends[2]] * 100:+.0f} cm"
    return _table(["topology", "range that meets", head, "paper"], rows)


def interaction_pairs() -> str:
    """Selection with a model of one pair, the other pair's recordings: diagonal per interaction and selector."""
    d = load("interaction_paper")
    paper = d["paper"]
    rows = []
    for i, (k, v) in enumerate(d["real"].items()):
        a, b = k.removeprefix("train_pair").split("_validate_pair")
        inter = v["rows_predicted_cols_actual"]
        cells = [" / ".join(_f(v[s][j][j]) for s in ("hmm", "paper_hmm", "euclidean")) for j in range(len(inter))]
        mean = " / ".join(_f(v[f"{s}_diagonal_mean"]) for s in ("hmm", "paper_hmm", "euclidean"))
        ref = ("{}-{} / - / ".format(*paper["selection_diagonal"]) + "{}-{}".format(*paper["euclidean_diagonal"])) if i == 0 else ""
        rows.append([f"pair {a} -> pair {b}", *cells, mean, ref])
    inter = next(iter(d["real"].values()))["rows_predicted_cols_actual"]
    return _table(["train -> validate", *inter, "mean", "paper"], rows)


def interaction_latency() -> str:
    """Responder.step with IK on the real recordings: p50 and p99 per robot over every run of both folds."""
    d = load("interaction_paper")
    runs = [r for f in d["real"].values() for r in f["runs"].items()]
    rows = []
    for robot in sorted({k.split("/")[1] for k, _ in runs}):
        v = [r for k, r in runs if k.endswith("/" + robot)]
        p50 = sorted(r["latency_ms_p50"] for r in v)
        p99 = [r["latency_ms_p99"] for r in v]
        rows.append([robot.upper(), str(len(v)), _f(p50[len(p50) // 2]), f"{_f(min(p99))}-{_f(max(p99))}"])
    return _table(["robot", "runs", "step p50, median of the runs (ms)", "step p99, range over the runs (ms)"], rows) + \
        f"\n\nThe paper: {d['paper']['latency_ms']} ms (17 ms + 16 ms IK). Goal p99 <= {d['goal']['latency_ms_p99']:.0f} ms.\n"


_HS_VARIANTS = {
    "new_demonstrator_paper": "paper hyperparameters, homography",
    "new_demonstrator_learned": "learned hyperparameters, homography",
    "new_demonstrator_paper_warp": "warp",
    "new_demonstrator_paper_bc2": "back-constraint, homography",
    "new_demonstrator_paper_warp_bc2": "warp + back-constraint",
    "new_demonstrator_paper_warp_bc2_smooth3": "warp + back-constraint, smooth 3",
}


def hyperspace_variants() -> str:
    """Per model variant and robot, three new demonstrators: ERROR_Traj, ERROR_Latent, path ratio, the map's fit;
    then each kind held out of training altogether; HRC with the warp + back-constraint model."""
    r = load("hyperspace_tables")["robots"]
    rows = []
    for key, name in _HS_VARIANTS.items():
        for robot in ("jaco", "nao"):
            v = r[robot].get(key)
            if v is None:
                continue
            t = v["three_demonstrators"]
            rows.append([name, robot.upper(), f"{_f(t['mean_error_traj_m'], 3)} / {_f(t['max_error_traj_m'], 3)}",
                         f"{_f(t['mean_error_latent'])} / {_f(t['max_error_latent'])}",
                         f"{_f(t['mean_path_length_ratio'])} / {_f(t['max_path_length_ratio'])}",
                         _f(v["ransac_inlier_ratio"]), _f(v["map_residual_latent"])])  # fmt: skip
    var = _table(["model", "robot", "ERROR_Traj mean / max (m)", "ERROR_Latent mean / max", "path / wrist path mean / max",
                  "RANSAC inliers", "map residual (latent units)"], rows)  # fmt: skip
    held = []
    for key, name in (("held_out_kind_paper", "homography"), ("held_out_kind_paper_warp", "warp"),
                      ("held_out_kind_paper_warp_bc2", "warp + back-constraint")):  # fmt: skip
        cells = []
        for robot in ("jaco", "nao"):
            e = [a["error_traj_m"] for a in r[robot][key]["actions"].values()]
            cells.append(f"{_f(min(e), 3)}-{_f(max(e), 3)}")
        held.append([name, *cells])
    held_t = _table(["each kind held out of training (ERROR_Traj range, m)", "JACO", "NAO"], held)
    hrc = "; ".join(f"{robot.upper()} " + ", ".join(f"{k} {v['success']}" for k, v in r[robot]["hrc_warp_bc2"].items())
                    for robot in ("jaco", "nao"))  # fmt: skip
    return f"{var}\n\n{held_t}\n\nHRC with the warp + back-constraint model, 20 seeds each: {hrc}.\n"


def monocular_details() -> str:
    """Per clip: the robots' arm angles and smoothness, the other pipelines and protocols (m unless noted)."""
    d = load("monocular")
    c = d["clips"]
    rows = []
    for k, v in c.items():
        h, n = v["hoap2"], v["nao"]
        own = v["mpjpe_m_calibrated_on_own_frames"]
        rows.append([_CLIP.get(k, k),
                     f"{_f(h['arm_angle_error_rad'])} / {_f(h['arm_angle_error_rad_best_candidate'])}",
                     f"{_f(n['arm_angle_error_rad'])} / {_f(n['arm_angle_error_rad_best_candidate'])}",
                     f"{_f(n['smoothness_rad'], 4)} / {_f(n['smoothness_rad_best_candidate'], 4)}; {n['frames_beyond_limits']}",
                     f"{_f(v['pose_space_path_ik']['mpjpe_m'], 3)} ({_f(v['pose_space_path_ik']['hoap2_smoothness_rad'], 3)})",
                     _f(v["with_floor"]["mpjpe_m"], 3),
                     f"{_f(own['mpjpe_m'], 3)} ({_f(own['mpjpe_m_unlabelled_frames'], 3)})",
                     f"{_f(v['full_resolution_maps']['mpjpe_m'], 3)} at {v['full_resolution_maps']['fps_tracking_only']:.0f} fps",
                     f"{_f(v['through_codec']['mpjpe_m_downsample_2'], 3)} / {_f(v['through_codec']['mpjpe_m_downsample_1'], 3)}"])  # fmt: skip
    main = _table(["clip", "HOAP-2 arm angle error, path / best (rad)", "NAO arm angle error, path / best (rad)",
                   "NAO smoothness path / best; frames beyond limits", "3-D pose path + IK (HOAP-2 smoothness)",
                   "with the floor cue", "calibrated on 3 own frames (unlabelled frames)", "full-resolution maps",
                   "through H.264, half / full resolution"], rows)  # fmt: skip
    more = [[k.replace("_", " "), str(v["frames"]), _f(v["mpjpe_m"], 3), _f(v["mpjpe_true_2d_m"], 3),
             _f(v["mpjpe_m_full_resolution_maps"], 3),
             f"{_f(v['hoap2_smoothness_rad'], 3)} / {_f(v['hoap2_smoothness_rad_best_candidate'], 3)}",
             str(v["hoap2_joint_limit_violations"])] for k, v in d.get("more_clips", {}).items()]  # fmt: skip
    more_t = _table(["more clips", "frames", "MPJPE", "from the true 2-D joints", "full-resolution maps",
                     "HOAP-2 smoothness path / best", "limit violations"], more)  # fmt: skip
    return f"{main}\n\n{more_t}\n"


def live_load() -> str:
    """The responder server under load: round trips, the step, faults, memory, streamed vs offline."""
    d = load("live_load")
    m, rss, met, g = d["load"], d["server_rss_mib"], d["met"], d["goals"]
    ok = {True: "met", False: "**not met**"}
    same = d["streamed_vs_offline"]
    rows = [
        [f"round trip, {d['clients']} clients at {d['hz']:.0f} Hz, {d['seconds']:.0f} s ({m['replies']} replies; "
         f"the median of {d.get('repeats', 1)} runs by p99)",
         f"p50 {_f(m['latency_ms_p50'])} / p99 {_f(m['latency_ms_p99'])} / max {_f(m['latency_ms_max'], 1)} ms; "
         "p99 of each run " + ", ".join(_f(x) for x in d.get("latency_ms_p99_runs", [m["latency_ms_p99"]])) + " ms",
         f"p99 <= {g['latency_ms_p99']:.0f} ms", ok[met["latency_ms_p99"]]],
        ["the server's step alone (same frames)", f"p50 {_f(m['server_step_ms_p50'])} / p99 {_f(m['server_step_ms_p99'])} ms",
         "-", "-"],
        ["one client alone (round trip)", f"p50 {_f(d['solo']['latency_ms_p50'])} / p99 {_f(d['solo']['latency_ms_p99'])} ms",
         "-", "-"],
    ]  # fmt: skip
    if ik := d.get("arm_ik_ms"):
        rows.append([f"the step's arm IK, per frame ({ik['frames']} frames of the held-out recordings)",
                     f"own QP {_f(ik['own_qp']['ms_per_frame'], 3)} ms, mink {_f(ik['mink']['ms_per_frame'], 3)} ms "
                     f"({_f(ik['speedup'], 1)}x); mean error {_f(ik['own_qp']['mean_error_m'], 3)} vs "
                     f"{_f(ik['mink']['mean_error_m'], 3)} m", "-", "-"])
    rows += [
        ["good sessions lost (garbage client: every error code right; flaky client)",
         f"{d.get('lost_sessions_all_runs', m['lost_sessions'])} of {d['clients']} x {d.get('repeats', 1)}; "
         f"{m['oversized_closes']} oversized closes, {m['reconnects']} reconnects, "
         f"{m['dropped']} poses dropped", "0", ok[met["lost_sessions"]]],
        ["server memory after the first fifth of the runs", f"{_f(rss['growth_after_warmup'], 1)} MiB growth "
         f"({_f(rss['start'], 0)} -> {_f(rss['end'], 0)} MiB)", f"<= {g['rss_growth_mib']:.0f} MiB", ok[met["rss_growth_mib"]]],
        [f"streamed vs offline interact run ({len(same)} held-out recordings, lock-step)",
         f"labels identical in {sum(s['labels_identical'] for s in same)}; max joint difference "
         f"{max(s['max_abs_q_diff_rad'] for s in same):.1e} rad", "identical", ok[met["identical_replies"]]],
    ]  # fmt: skip
    pin = "the server on a core of its own (`--cpus 1`), the clients on the other" if d.get("pinned") else "not pinned"
    return _table(["measure", "measured", "goal", ""], rows) + f"\n\nRobot {d['robot']}; {pin}; commit {str(d['commit'])[:7]}.\n"


def _maybe(name: str) -> dict | None:
    return load(name) if (BENCH / f"{name}.json").exists() else None


def _gplvm_row() -> list[str] | None:
    d = _maybe("gplvm_vs_gpy")
    if d is None:
        return None
    cells = [f"N = {n}: {v['ll_at_least_as_good']} / {v['pairs']} pairs with ll >= GPy (worst margin "
             f"{v['min_ll_margin']:+.0f}, pair {v['worst_pair_ll']}), speedup median {v['median_speedup']:.1f}x, "
             f"min {v['min_speedup']:.1f}x" for n, v in d["worst"].items()]  # fmt: skip
    what = "GPLVM vs GPy, pairs of CMU subjects' walks (Q = 2, RBF-ARD)"
    return [what, "`python bench/gplvm_vs_gpy.py`", "; ".join(cells), ">= 10x at 400, 30x at 1000, ll >= GPy",
            "[latent](docs/latent.md)"]


def gplvm() -> str:
    """GPLVM vs GPy per pair of subjects, the worst pair per N, and the other parts of the bench."""
    d = load("gplvm_vs_gpy")
    rows = [[r["pair"], str(r["N"]), _f(r["gpy_s"], 1), _f(r["gpy_ll"], 0), _f(r["lfdkit_s"], 1), _f(r["lfdkit_ll"], 0),
             _f(r["speedup"], 1) + "x", "yes" if r["ll_at_least_as_good"] else "**no**",
             _f(r.get("lfdkit_s_to_gpy_ll"), 1)] for r in d["rows"]]  # fmt: skip
    out = [_table(["subjects", "N", "GPy (s)", "GPy ll", "lfdkit (s)", "lfdkit ll", "speedup", "ll >= GPy",
                   "lfdkit s to GPy's ll"], rows)]  # fmt: skip
    for n, w in d["worst"].items():
        out.append(f"N = {n}: {w['ll_at_least_as_good']} of {w['pairs']} pairs with a log-likelihood at least GPy's "
                   f"(worst margin {w['min_ll_margin']:+.0f}, pair {w['worst_pair_ll']}); speedup median "
                   f"{w['median_speedup']:.1f}x, min {w['min_speedup']:.1f}x.")  # fmt: skip
    if m := d.get("mrd"):
        out.append(f"Shared GPLVM vs GPy's MRD ({m['frames']} frames, {m['dims'][0]} + {m['dims'][1]} dims): "
                   f"{m['lfdkit_s']} s vs {m['gpy_mrd_s']} s ({m['speedup']}x); exact log-likelihood {m['lfdkit_ll']} "
                   f"vs {m['gpy_mrd_exact_ll_at_its_means']} at MRD's latent means (its bound {m['gpy_mrd_bound']}).")  # fmt: skip
    if h := d.get("heldout"):
        g = h["gpcca_cross_subject"]
        out.append(f"Held-out subjects ({len(h['rows'])}, {h['train_frames']} training frames of the others): joint-angle "
                   f"reconstruction GPLVM {h['gplvm_mean_deg']} deg mean / {h['gplvm_worst_deg']} worst, sparse "
                   f"{h['sparse_mean_deg']} / {h['sparse_worst_deg']}; GPCCA (trained on 35_01) on other subjects "
                   f"{g['mean_deg']} deg mean / {g['worst_deg']} worst.")  # fmt: skip
    if sp := d.get("sparse"):
        for name, c in sp.items():
            if isinstance(c, dict) and "fit_s" in c:
                out.append(f"Sparse GPLVM, {name.replace('_', ' ')}: {c['frames']} frames in {c['fit_s']} s, peak "
                           f"memory {c.get('peak_rss_gib', float('nan')):.2f} GiB, relative reconstruction RMSE "
                           f"{c['relative_reconstruction_rmse']}.")  # fmt: skip
    return "\n\n".join(out) + "\n"


def hyperspace_real() -> str:
    """Paper 001 on real arm motions of people not in training, per robot and source: mean, worst clip, worst person."""
    d = load("hyperspace_real")
    rows = []
    for robot, r in d["robots"].items():
        for source, sm in r["summary"].items():
            rows.append([robot, source, f"{sm['clips']} ({sm['people']})", _f(sm["error_traj_m_mean"], 3),
                         f"{_f(sm['error_traj_m_worst'], 3)} ({sm['worst_clip']})",
                         f"{_f(sm['worst_person_error_traj_m'], 3)} ({sm['worst_person']})",
                         _f(sm["path_length_ratio_mean"], 2), _f(sm["error_traj_own_joints_m_mean"], 3),
                         _f(sm.get("off_manifold_fraction_mean"), 2),
                         f"{sm['velocity_limit_violations']} (x{_f(sm['required_time_scale_max'], 2)})"])  # fmt: skip
    return _table(["robot", "source", "clips (people)", "ERROR_Traj mean (m)", "worst clip (m)", "worst person (m)",
                   "path-length ratio", "own joints through the latent space (m)", "frames flagged off the manifold",
                   "velocity-limit violations (time scale)"], rows)  # fmt: skip


HYPERSPACE_DECODERS = ("paper", "shared", "direct", "task")  # bench/hyperspace_decoders.py's order


def _decoders(r: dict) -> list[str]:
    """The decoders a robot's entry of hyperspace_decoders.json holds, in the bench's order."""
    return [dec for dec in HYPERSPACE_DECODERS if dec in r]


def _clip_mean(summary: dict) -> float:
    """The mean over every clip of a per-source summary (each source's mean weighted by its clips)."""
    n = sum(v["clips"] for v in summary.values())
    return sum(v["error_traj_m_mean"] * v["clips"] for v in summary.values()) / n


def _task_decoder_line(robot: str, r: dict) -> str:
    """The task decoder's per-clip path-length ratios and, on the two-person clips, its velocity figures beside
    the paper decoder's (leave one person out)."""
    clips = r["task"]["clips"]
    ratio = [c["path_length_ratio"] for c in clips]
    inside = sum(0.9 <= x <= 1.2 for x in ratio)

    def two_person(dec: str, key: str) -> list[float]:
        return [c[key] for c in r[dec]["clips"] if c["source"] == "interaction"]

    viol = {dec: statistics.median(two_person(dec, "velocity_limit_violations")) for dec in ("task", "paper")}
    scale = {dec: max(two_person(dec, "required_time_scale")) for dec in ("task", "paper")}
    return (f"{robot.upper()}, task decoder, leave one person out: path-length ratio within 0.9-1.2 on {inside} of "
            f"{len(clips)} clips ({min(ratio):.2f}-{max(ratio):.2f}); two-person clips: velocity-violating steps per "
            f"clip median {viol['task']:.0f} (paper decoder {viol['paper']:.0f}), worst time scale "
            f"x{scale['task']:.0f} (paper decoder x{scale['paper']:.0f}).")  # fmt: skip


def hyperspace_decoders() -> str:
    """Both decoders per robot: trained on the procedural actions only, and with the real motions of every other
    person in training (leave one person out); per source mean, worst clip and worst person; the procedural table."""
    d = load("hyperspace_decoders")
    rows = []
    for robot, r in d["robots"].items():
        for dec in _decoders(r):
            for proto, label in (("procedural_only", "procedural only"), ("leave_one_person_out", "+ other people")):
                for source, sm in r[dec][proto].items():
                    rows.append([robot, dec, label, source, f"{sm['clips']} ({sm['people']})",
                                 _f(sm["error_traj_m_mean"], 3), f"{_f(sm['error_traj_m_worst'], 3)} ({sm['worst_clip']})",
                                 f"{_f(sm['worst_person_error_traj_m'], 3)} ({sm['worst_person']})",
                                 _f(sm["path_length_ratio_mean"], 2), _f(sm["off_manifold_fraction_mean"], 2),
                                 f"{sm['velocity_limit_violations']} (x{_f(sm['required_time_scale_max'], 2)})"])  # fmt: skip
    out = [_table(["robot", "decoder", "training", "source", "clips (people)", "ERROR_Traj mean (m)", "worst clip (m)",
                   "worst person (m)", "path-length ratio", "flagged off the manifold",
                   "velocity-limit violations (time scale)"], rows)]  # fmt: skip
    rows = [[robot, source, _f(sm["pairing_at_limit_mean"], 2), str(sm["pairing_jumps"])]
            for robot, r in d["robots"].items() for source, sm in r["paper"]["procedural_only"].items()]  # fmt: skip
    out.append(_table(["robot", "source", "kinesthetic pairing: frames with a joint at its limit",
                       "one-frame steps > 0.5 rad"], rows))  # fmt: skip
    rows = []
    for robot, r in d["robots"].items():
        for dec in _decoders(r):
            a = r[dec]["leave_one_person_out_all"]
            rows.append([robot, dec, _f(a["error_traj_m_mean"], 3), _f(a["error_traj_m_worst"], 3),
                         _f(r[dec]["procedural_worst_kind_m"], 3)]
                        + [f"{_f(v['error_traj_m_mean'], 3)} / {_f(v['error_traj_m_max'], 3)}"
                           for v in r[dec]["procedural"].values()])  # fmt: skip
    kinds = list(next(iter(d["robots"].values()))["paper"]["procedural"])
    out.append(_table(["robot", "decoder", "every real clip, leave one person out: mean (m)", "worst clip (m)",
                       "procedural: worst kind (m)"] + [f"{k} mean / worst (m)" for k in kinds], rows))  # fmt: skip
    g = d["goal"]
    for robot, r in d["robots"].items():
        best = min(_decoders(r), key=lambda k: r[k]["leave_one_person_out_all"]["error_traj_m_mean"])
        a = r[best]["leave_one_person_out_all"]
        met = a["error_traj_m_mean"] <= g["error_traj_m_mean"] and a["error_traj_m_worst"] <= g["error_traj_m_worst"]
        out.append(f"{robot.upper()}, leave one person out: the best decoder is `{best}`, ERROR_Traj mean "
                   f"{a['error_traj_m_mean']:.3f} m, worst clip {a['error_traj_m_worst']:.3f} m: the goal is "
                   f"{'met' if met else '**missed**'}; the paper decoder {r['paper']['leave_one_person_out_all']['error_traj_m_mean']:.3f} m "
                   f"(trained on the procedural actions only: {_clip_mean(r['paper']['procedural_only']):.3f} m).")  # fmt: skip
    for robot, r in d["robots"].items():
        if "task" in r:
            out.append(_task_decoder_line(robot, r))
    folds = {r["folds"] for r in d["robots"].values()}
    out.append(f"{'/'.join(map(str, sorted(folds)))} folds over {next(iter(d['robots'].values()))['people']} people; "
               f"goals: mean <= {d['goal']['error_traj_m_mean']} m, worst <= {d['goal']['error_traj_m_worst']} m, "
               f"every procedural kind <= {d['goal']['procedural_every_kind_m']} m.")  # fmt: skip
    return "\n\n".join(out) + "\n"


def gplvm_basins() -> str:
    """Why lfdkit ends below GPy on some pairs: the frames per pair and N = 1000's repeats; the start's noise
    level at N = 400; the repeated-frames case fitted three ways."""
    d = load("gplvm_basins")
    fails = {(r["pair"], r["N"]): not r["ll_at_least_as_good"] for r in _maybe("gplvm_vs_gpy")["rows"]} \
        if _maybe("gplvm_vs_gpy") else {}  # fmt: skip
    rows = [[r["pair"], str(r["frames"]), f"{r['frames'] / 1000:.2f}", str(1000 - r["distinct_rows_1000"]),
             {True: "**no**", False: "yes", None: "-"}[fails.get((r["pair"], 1000))]] for r in d["frames"]]  # fmt: skip
    out = [_table(["subjects", "frames", "frames per row at N = 1000", "repeated rows at N = 1000",
                   "lfdkit ll >= GPy at N = 1000 (gplvm_vs_gpy)"], rows)]  # fmt: skip
    starts = [k for k in d["basins_400"][0] if k.startswith("noise_init_")]
    rows = [[r["pair"], _f(r["gpy_ll"], 0)] + [("**" if r[k]["ll"] >= r["gpy_ll"] else "") + _f(r[k]["ll"], 0)
            + ("**" if r[k]["ll"] >= r["gpy_ll"] else "") for k in starts] for r in d["basins_400"]]  # fmt: skip
    out.append(_table(["subjects (N = 400)", "GPy ll"] + [f"lfdkit ll, noise_init {k.split('_')[-1]}" for k in starts], rows))
    rp = d["repeated_frames_1000"]
    rows = [[name, _f(rp[k]["ll"], 0), f"{rp[k]['noise_variance']:.2g}", _f(rp[k]["s"], 1)]
            for name, k in (("GPy (direct from PCA)", "gpy"), ("lfdkit default (multiscale)", "lfdkit_multiscale"),
                            ("lfdkit, schedule='direct' (GPy's procedure)", "lfdkit_direct"))]  # fmt: skip
    out.append(_table([f"{rp['pair']}, N = {rp['N']} ({rp['distinct_rows']} distinct rows)", "log-likelihood",
                       "noise variance", "s"], rows))  # fmt: skip
    sm = d["summary"]
    out.append(f"N = 400: the default start reaches GPy on {sm['default_at_least_gpy_400']} of {sm['pairs']} pairs; "
               f"the best of the three starts on {sm['best_start_at_least_gpy_400']} of {sm['pairs']}.")  # fmt: skip
    return "\n\n".join(out)


def gplvm_starts() -> str:
    """How the multiscale fit starts: regret, evaluations and time per rule on the selection set."""
    d = load("gplvm_starts")

    def rule(r: dict) -> str:
        at = "the coarsest level" if r["compare_rows"] == 0 else f"{r['compare_rows']} rows"
        return f"{r['n_restarts']} starts, compared at {at}, coarsest level to {r['coarse_tol']:g}"

    rows = [[rule(r), _f(r["mean_regret"], 1), _f(r["worst_regret"], 1), f"{r['at_best']} / {r['recordings']}",
             str(r["mean_evals"]), f"{r['time_ratio']:.2f}x"] for r in d["summary"]]  # fmt: skip
    return (_table(["rule", "mean regret (nats)", "worst regret", "at the best", "evaluations", "time"], rows)
            + f"\n\nChosen ({d['rule']}): {rule(d['chosen'])}.\n")  # fmt: skip


def gplvm_final_iter() -> str:
    """The finest multiscale level run further (``final_iter``), beside the default fit and GPy, per pair."""
    d, base = load("gplvm_final_iter"), {(r["pair"], r["N"]): r for r in load("gplvm_vs_gpy")["rows"]}
    rows = []
    for r in d["rows"]:
        b = base.get((r["pair"], r["N"]), {})
        rows.append([r["pair"], str(r["N"]), _f(r["gpy_ll"], 0), _f(b.get("lfdkit_ll"), 0), _f(r["lfdkit_ll"], 0),
                     _f(r["gpy_s"], 1), _f(r["lfdkit_s"], 1), _f(r["speedup"], 1) + "x",
                     "yes" if r["ll_at_least_as_good"] else "**no**"])  # fmt: skip
    k = d["rows"][0].get("final_iter")
    return _table(["subjects", "N", "GPy ll", "lfdkit ll (default)", f"lfdkit ll (final_iter={k})", "GPy (s)",
                   "lfdkit (s)", "speedup", "ll >= GPy"], rows) + "\n"


def feasibility() -> str:
    """Per robot: what the limits layer found in the retargeted clips and what it wrote."""
    d = load("feasibility")
    rows = [[k.upper(), v["mode"], str(v["clips"]), str(v["clips_needing_retiming"]), str(v["input_velocity_violations"]),
             str(v["joint_limit_violations"] + v["velocity_limit_violations"] + v["acceleration_limit_violations"]),
             f"{v['max_required_time_scale']:.2f} / {v['its_applied_time_scale']:.2f} ({v['worst_clip']})",
             str(v["branch_resolves"]), f"{100 * v['overhead_fraction']:.1f} %"] for k, v in d["robots"].items()]  # fmt: skip
    return _table(["robot", "mode", "clips", "needed re-timing", "input velocity violations", "violations written",
                   "worst: required / applied time scale", "branch re-solves", "layer time / retargeting time"],
                  rows) + "\n"  # fmt: skip


def hyperspace() -> str:
    """ERROR_Traj per action and model, each robot, new demonstrators (the lowest per robot and row in bold)."""
    d = load("hyperspace_tables")["robots"]
    cfgs = {"paper-hyper": "new_demonstrator_paper", "learned": "new_demonstrator_learned",
            "warp": "new_demonstrator_paper_warp", "warp + bc": "new_demonstrator_paper_warp_bc2"}  # fmt: skip
    robots = ("jaco", "nao")
    head = ["action"] + [f"{r.upper()} {c}" for r in robots for c in cfgs]

    def cells(get, fmt) -> list[str]:
        out = []
        for r in robots:
            vals = [get(d[r][k]) for k in cfgs.values()]
            lo = min(v if isinstance(v, float) else v[0] for v in vals)
            for v in vals:
                key = v if isinstance(v, float) else v[0]
                out.append(f"**{fmt(v)}**" if key == lo else fmt(v))
        return out

    def one(v):
        return f"{v:.3f}"

    acts = list(d["jaco"]["new_demonstrator_paper"]["actions"])
    rows = [[a.replace("cmu_141_16_wave", "CMU 141_16 wave (real clip)"),
             *cells(lambda c, a=a: c["actions"][a]["error_traj_m"], one)] for a in acts]  # fmt: skip
    for label, key, nd in (("three new demonstrators, ERROR_Traj mean / max (m)", "error_traj_m", 3),
                           ("ERROR_Latent, three demonstrators: mean / max", "error_latent", 2),
                           ("path length / the wrist's, three demonstrators: mean / max", "path_length_ratio", 2)):
        rows.append([label, *cells(lambda c, k=key: (c["three_demonstrators"][f"mean_{k}"], c["three_demonstrators"][f"max_{k}"]),
                                   lambda v, nd=nd: f"{v[0]:.{nd}f} / {v[1]:.{nd}f}")])  # fmt: skip
    hrc = "; ".join(f"{r.upper()} " + ", ".join(f"{k} {v['success']}" for k, v in d[r]["hrc"].items()) for r in robots)
    return _table(head, rows) + f"\n\nHRC, 20 seeds each (paper-hyper model): {hrc}.\n"


def hyperspace_limits() -> str:
    """What limits the hyperspace goals: the mapped reproduction beside the robot's own joints through its
    latent space, and the map's residual on its own training pairs (paper model and warp + bc)."""
    d = load("hyperspace_tables")["robots"]
    cols = [(r, c) for r in ("jaco", "nao") for c in ("new_demonstrator_paper", "new_demonstrator_paper_warp_bc2")]
    name = {"new_demonstrator_paper": "paper", "new_demonstrator_paper_warp_bc2": "warp + bc"}
    seeds = [a for a in d["jaco"]["new_demonstrator_paper"]["actions"] if a != "cmu_141_16_wave"]

    def span(r, c, key):
        v = [d[r][c]["actions"][a][key] for a in seeds]
        return f"{min(v):.3f}-{max(v):.3f}"

    def three(r, c, key, nd=3):
        t = d[r][c]["three_demonstrators"]
        return f"{t['mean_' + key]:.{nd}f} / {t['max_' + key]:.{nd}f}"

    rows = [["ERROR_Traj, seed 999, five actions (m)", *(span(r, c, "error_traj_m") for r, c in cols)],
            ["the robot's own joints through its latent space and INV-Tr, same five (m)",
             *(span(r, c, "error_traj_own_joints_m") for r, c in cols)],
            ["the same, three demonstrators: mean / max (m)", *(three(r, c, "error_traj_own_joints_m") for r, c in cols)],
            ["ERROR_Latent on the map's own training correspondences (`map_residual_latent`)",
             *(f"{d[r][c]['map_residual_latent']:.2f}" for r, c in cols)],
            ["ERROR_Latent squared (`error_latent_sq`, Eq. 16 as printed), three demonstrators: mean / max",
             *(three(r, c, "error_latent_sq", 2) for r, c in cols)]]  # fmt: skip
    return _table(["", *(f"{r.upper()} {name[c]}" for r, c in cols)], rows) + "\n"


def readme() -> str:
    """The README's benchmark table: one line per benchmark from its JSON, details in the linked doc."""
    rows = []
    if d := _maybe("load_fk"):
        rows.append([f"AMC load + FK, {d['amc_frames']} frames", "`python bench/load_fk.py`",
                     f"{d['amc_load_fk_s']} s ({d['amc_frames_per_s']} frames/s)", "< 1 s", "[motion](docs/motion.md)"])  # fmt: skip
    if (g := _gplvm_row()) is not None:
        rows.append(g)
    if (d := _maybe("gplvm_vs_gpy")) and "sparse" in d:
        c = d["sparse"]["corpus_20000"]
        rows.append([f"sparse GPLVM, {c['frames']} frames, M = 100", "same script",
                     f"{c['fit_s']} s, peak memory {c['peak_rss_gib']:.2f} GiB", "< 60 s, < 2 GiB",
                     "[latent](docs/latent.md)"])  # fmt: skip
    if d := _maybe("retarget_speed"):
        r = d["robots"]
        rows.append(["retargeting CMU walks (NAO / HOAP-2 full body, JACO arm)", "`python bench/retarget_speed.py`",
                     " / ".join(f"{r[k]['single_process_fps']:.0f}" for k in ("nao", "hoap2", "jaco")) + " frames/s one "
                     f"process; {sum(r[k]['joint_limit_violations'] for k in r)} limit violations",
                     ">= 500 frames/s full body (GMR: 35-70)", "[robots](docs/robots.md)"])  # fmt: skip
        if g := d.get("g1_120hz"):
            c = g["clips"]
            rows.append(["Unitree G1 full body at 120 Hz (16_11 / 141_16), plants and self-collision on",
                         "same script", " / ".join(f"{c[k]['fps_best']:.0f}" for k in c) + " frames/s one process ("
                         f"{g['ratio_to_gmr_worst']:.1f}x GMR's best); key error "
                         + " / ".join(f"{c[k]['key_position_error_m'] * 100:.1f}" for k in c) + " cm",
                         f">= {g['goal_fps']} frames/s, >= {g['goal_ratio_to_gmr']:.0f}x GMR ({g['gmr_fps'][0]:.0f}-"
                         f"{g['gmr_fps'][1]:.0f})", "[robots](docs/robots.md)"])  # fmt: skip
    if d := _maybe("feasibility"):
        r = d["robots"]
        bad = sum(v["joint_limit_violations"] + v["velocity_limit_violations"] + v["acceleration_limit_violations"]
                  for v in r.values())  # fmt: skip
        rows.append([f"limits layer, {d['clips']} clips (CMU + procedural) to NAO, HOAP-2, JACO", "`python bench/feasibility.py`",
                     f"{bad} violations written; layer time {max(100 * v['overhead_fraction'] for v in r.values()):.1f} % "
                     "of retargeting at most", "0; <= 10 %", "[robots](docs/robots.md)"])  # fmt: skip
    if d := _maybe("gpcca_paper"):
        r = d["robots"]
        rows.append(["GPCCA, CMU 35: train 37 frames of 35_01, test 35_02/05 (NAO / HOAP-2)", "`python bench/gpcca_paper.py`",
                     " / ".join(f"{r[k]['decomposed_rmse_deg']:.2f}" for k in ("nao", "hoap2")) + " deg (ridge "
                     + " / ".join(f"{r[k]['ridge_rmse_deg']:.2f}" for k in ("nao", "hoap2")) + ", 1-NN "
                     + " / ".join(f"{r[k]['nearest_neighbour_rmse_deg']:.2f}" for k in ("nao", "hoap2"))
                     + f"), p99 {max(r[k]['latency_ms_p99_decomposed'] for k in r):.2f} ms",
                     "<= 4 deg, better than both baselines", "[gpcca](docs/gpcca.md)"])  # fmt: skip
    if d := _maybe("hyperspace_tables"):
        r = d["robots"]
        cfg = "new_demonstrator_paper_warp_bc2"
        three = {k: r[k][cfg]["three_demonstrators"] for k in ("jaco", "nao")}
        hrc = ", ".join(f"{k.upper()} " + " ".join(v["success"] for v in r[k]["hrc"].values()) for k in ("jaco", "nao"))
        rows.append(["hyperspace, procedural actions of new demonstrators (warp + back-constraint)",
                     "`python bench/hyperspace_tables.py`",
                     "ERROR_Traj mean / max " + "; ".join(f"{k.upper()} {v['mean_error_traj_m']:.3f} / {v['max_error_traj_m']:.3f} m"
                                                         for k, v in three.items()) + f"; HRC (drawer, closet, cabinet, 20 seeds) {hrc}",
                     "<= 0.03 m; every HRC trial", "[hyperspace](docs/hyperspace.md)"])  # fmt: skip
    if d := _maybe("hyperspace_decoders"):
        r = d["robots"]
        cell = "; ".join(f"{k.upper()} " + ", ".join(f"{dec} {r[k][dec]['leave_one_person_out_all']['error_traj_m_mean']:.3f}"
                         f" / {r[k][dec]['leave_one_person_out_all']['error_traj_m_worst']:.3f}"
                         for dec in _decoders(r[k])) for k in r)  # fmt: skip
        names = " / ".join(_decoders(next(iter(r.values()))))
        rows.append([f"hyperspace on real people's arms, leave one person out (decoders {names})",
                     "`python bench/hyperspace_decoders.py`", f"ERROR_Traj mean / worst clip (m): {cell}",
                     "<= 0.05 / 0.08 m", "[hyperspace](docs/hyperspace.md)"])  # fmt: skip
    if d := _maybe("balance"):
        sm = d["summary"]
        rows.append(["balance, one-leg balances on HOAP-2 and NAO that fall open loop", "`python bench/balance.py`",
                     f"{sm['one_leg_falls_after']} of {sm['one_leg_naive_falls']} fall after; {sm['one_leg_stable_runs']} "
                     f"stable over exploration seeds; tracking <= {sm['max_tracking_rmse_deg']:.1f} deg",
                     "0 falls, <= 8 deg", "[balance](docs/balance.md)"])  # fmt: skip
    if d := _maybe("monocular"):
        c = d["clips"]
        rows.append(["monocular, CMU 141_16 wave / 35_01 walk in the colour suit, 320x240", "`python bench/monocular.py`",
                     " / ".join(f"{v['fps_end_to_end']:.0f}" for v in c.values()) + " fps, MPJPE "
                     + " / ".join(f"{v['mpjpe_m']:.3f}" for v in c.values()) + " m",
                     ">= 60 fps, <= 0.05 m", "[vision](docs/vision.md)"])  # fmt: skip
    if d := _maybe("monocular_clips"):
        sm = d["summary"]
        h = sm["height_and_clicked_joints"]
        rows.append([f"monocular, the README's path on every shared clip ({sm['clips']})", "`python bench/monocular_clips.py`",
                     f"{sm['succeeded']} of {sm['clips']} succeed; MPJPE {sm['mpjpe_m_mean']:.3f} mean / {sm['mpjpe_m_worst']:.3f} "
                     f"worst (body from clicked joints + height: {h['mpjpe_m_mean']:.3f} / {h['mpjpe_m_worst']:.3f}); "
                     f"min {sm['fps_min']:.0f} fps", "every clip; <= 0.05 / 0.07 m; >= 60 fps", "[vision](docs/vision.md)"])  # fmt: skip
    if d := _maybe("monocular_prior"):
        sm = d["summary"]
        rows.append([f"monocular, the pose prior left out per subject ({sm['subjects']} subjects, {sm['clips']} clips)",
                     "`python bench/monocular_prior.py`",
                     f"MPJPE {sm['mpjpe_m_held_out_prior']['mean']:.3f} mean, worst subject {sm['worst_subject']['mpjpe_m']:.3f} "
                     f"(without: {sm['mpjpe_m_current']['mean']:.3f}); wave {sm['wave_141_16']:.3f}",
                     "<= 0.05 mean / 0.07 worst; wave <= 0.05", "[vision](docs/vision.md)"])  # fmt: skip
    if d := _maybe("retarget_quality"):
        r = d["robots"]
        full = [k for k in r if r[k]["mode"] == "full"]
        rows.append([f"retargeting quality, every shared clip ({' / '.join(full)})", "`python bench/retarget_quality.py`",
                     "lowest sole median " + " / ".join(f"{r[k]['summary']['stance_foot_height_median_m']['mean']:.3f}" for k in full)
                     + " m; standing sole-frames sliding " + " / ".join(f"{r[k]['summary']['foot_sliding_share']['mean']:.2f}" for k in full)
                     + "; clips with self-contact " + " / ".join(str(r[k]["summary"]["clips_with_self_contact"]) for k in full),
                     "G1: median within 1 cm, sliding < 0.20, no self-contact (GMR on the G1: 0.04 m floating, 0.40 "
                     "sliding, hands in the hips)",
                     "[robots](docs/robots.md)"])  # fmt: skip
    if d := _maybe("interaction_lopo"):
        sm = d["summary"]
        o = sm["ours"]
        rows.append(["interaction, leave one pair out (4 real pairs, 32 online runs)", "`python bench/interaction_lopo.py`",
                     f"selection {o['mean_diagonal']:.2f} (paper's HMM {sm['paper_hmm']['mean_diagonal']:.2f}, Euclidean "
                     f"{sm['euclidean']['mean_diagonal']:.2f}"
                     + f"; phase HMM {sm['phase_hmm']['mean_diagonal']:.2f}"
                     + f"), worst interaction {min(o['per_interaction'].values()):.2f}, time to decision "
                     f"{o['time_to_decision_mean']:.2f}; "
                     f"partner arm {sm['partner_responder']['arm_mse_m2_mean']:.3f} m^2 (nearest demonstration "
                     f"{sm['partner_nearest_demo_dtw']['arm_mse_m2_mean']:.3f}), hand "
                     f"{sm['partner_responder']['contact_hand_error_m']:.2f} m per frame, "
                     f"{sm['partner_responder']['hand_error_at_contact_m']:.2f} m at contact",
                     ">= 0.93, none < 0.85; decision <= 0.40; <= 0.03 m^2; hand <= 0.15 m per frame, <= 0.10 m at contact", "[interaction](docs/interaction.md)"])  # fmt: skip
    if d := _maybe("live_load"):
        m = d["load"]
        rows.append([f"live responder server, {d['clients']} clients at 30 Hz + garbage + flaky client ({d['robot'].upper()})",
                     "`python bench/live_load.py`", f"round trip p50 {m['latency_ms_p50']:.2f} / p99 {m['latency_ms_p99']:.2f} ms; "
                     f"{m['lost_sessions']} sessions lost; memory +{d['server_rss_mib']['growth_after_warmup']:.1f} MiB",
                     "p99 <= 5 ms; 0 lost; flat", "[live](docs/live.md)"])  # fmt: skip
    if d := _maybe("interaction_paper"):
        lo, hi = d["spatial"]["topologies"]["correlation"]["meets_range_m"]
        rows.append(["interaction, hand-over raised or lowered (correlation mesh)", "`python bench/interaction_paper.py`",
                     f"meets the partner's hand from {lo * 100:+.0f} to {hi * 100:+.0f} cm (paper -25..+25)",
                     "-35..+35 cm", "[interaction](docs/interaction.md)"])  # fmt: skip
    return _table(["benchmark", "command", "measured (from docs/bench/*.json)", "target", "details"], rows)


TABLES: dict[str, Callable[[], str]] = {"threads": threads, "balance": balance, "interaction_lopo": interaction_lopo,
                                        "readme": readme, "gplvm": gplvm,
                                        "gplvm_final_iter": gplvm_final_iter, "feasibility": feasibility,
                                        "hyperspace": hyperspace,
                                        "hyperspace_limits": hyperspace_limits, "live_load": live_load,
                                        "gpcca_paper": gpcca_paper, "gpcca_ablation": gpcca_ablation,
                                        "gpcca_fig3": gpcca_fig3, "monocular": monocular,
                                        "monocular_ablation": monocular_ablation, "monocular_noise": monocular_noise,
                                        "interaction_spatial": interaction_spatial, "interaction_pairs": interaction_pairs,
                                        "interaction_latency": interaction_latency,
                                        "hyperspace_variants": hyperspace_variants,
                                        "monocular_details": monocular_details, "monocular_clips": monocular_clips,
                                        "monocular_prior": monocular_prior, "monocular_calib_frames": monocular_calib_frames,
                                        "retarget_quality": retarget_quality, "retarget_speed": retarget_speed,
                                        "gplvm_basins": gplvm_basins, "gplvm_starts": gplvm_starts, "hyperspace_real": hyperspace_real,
                                        "hyperspace_decoders": hyperspace_decoders,
                                        "interaction_demo": interaction_demo}


# ---------------------------------------------------------------------------- documents
_BLOCK = re.compile(r"(<!-- bench:(\w+) -->\n)(.*?)(<!-- /bench:\2 -->)", re.S)


def render(text: str) -> str:
    """The document with every bench block regenerated."""

    def one(m: re.Match) -> str:
        name = m.group(2)
        if name not in TABLES:
            raise SystemExit(f"unknown bench table {name!r}; known: {', '.join(TABLES)}")
        return m.group(1) + TABLES[name]().rstrip() + "\n" + m.group(4)

    return _BLOCK.sub(one, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="report out-of-date documents, change nothing")
    a = ap.parse_args(argv)
    stale = []
    for doc in DOCS:
        text = doc.read_text()
        new = render(text)
        if new != text:
            stale.append(doc.relative_to(ROOT))
            if not a.check:
                doc.write_text(new)
    if a.check and stale:
        print("out of date (run python scripts/bench_tables.py):", ", ".join(map(str, stale)))
        return 1
    if not a.check:
        print(f"updated {len(stale)} document(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
