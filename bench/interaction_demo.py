"""The demo's raised hand-over (issue 19): why the answer "missed the partner's hand by 0.150 m".

The demo (``lfdkit demo``, ``interaction/report.json``) fits three procedural two-person demonstrations
(hand-over, hand-shake, high-five; seed s) and answers another pair's hand-over (seed s + 5) whose meeting
point is moved, with NAO's arm. Here the same run over seeds 0-7 and meeting points moved by 0 and +20 cm
(up), scored over the interaction's segment (the observed agent's first move to the end of both
retractions), with the hand error split by where it comes from:

* ``hand_error_m``: the answer's hand against the real partner's, mean over the segment (the demo's old
  headline); ``rest_hand_error_m`` over the segment's frames outside the hold, ``partner_placement_error_m``
  the torsos (where the partner stands is not in the observed agent's motion);
* ``hold_hand_error_m``: the same over the hold (the real hands within 5 cm of their closest approach),
  ``contact_hand_error_m`` at the closest frame alone;
* ``hold_answer_gap_m`` / ``hold_partner_gap_m``: how near the observed hand the answer and the real partner
  came over the hold (did the answer meet the hand?); ``rise_m``: how far the answer's hand at the hold
  moved with the meeting point, against the observed hand's rise.

Usage: ``python bench/interaction_demo.py [--seeds 8] [--out F]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import emit  # noqa: E402

KINDS = ("handover", "handshake", "high_five")
OFFSETS = {"0": (0.0, 0.0, 0.0), "+20cm": (0.0, 0.0, 0.2)}


def run(seed: int) -> dict[str, dict]:
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair, evaluate_run
    from lfdkit.systems.interaction_scoring import hold_mask, synth_segment

    model = InteractionModel(seed=seed).fit([demo_from_pair(*synth(k, seed), k) for k in KINDS])
    nao = load_robot("nao")
    out: dict[str, dict] = {}
    for name, off in OFFSETS.items():
        obs, par = synth("handover", seed + 5, offset=list(off))
        seg = synth_segment(obs)
        res = evaluate_run(model, obs, nao, partner=par, segment=seg, truth_label="handover")
        m, h, sl = res["metrics"], res["hand"], res["segment"]
        O, P, C = res["observed"][sl, h], res["partner"][sl, h], res["replay"]["controlled"][sl, h]
        hold = hold_mask(O, P)
        out[name] = {
            "segment": seg,
            "selection_accuracy": m["selection_accuracy"],
            "phase_selection_accuracy": m["phase_hmm_accuracy"],  # the phase HMM, for comparison
            "hand_error_m": m["hand_error_m"],
            "rest_hand_error_m": float(np.mean(np.linalg.norm(C[~hold] - P[~hold], axis=1))),
            "partner_placement_error_m": m["partner_placement_error_m"],
            "contact_hand_error_m": m["contact_hand_error_m"],
            **{k: m[k] for k in ("hold_frames", "hold_hand_error_m", "hold_answer_gap_m", "hold_partner_gap_m")},
            "hold_z_m": {"observed": float(O[hold, 2].mean()), "answer": float(C[hold, 2].mean()),
                         "partner": float(P[hold, 2].mean())},  # fmt: skip
            "joint_limit_violations": m["joint_limit_violations"],
        }
    for who in ("observed", "answer", "partner"):
        out["+20cm"][f"rise_{who}_m"] = out["+20cm"]["hold_z_m"][who] - out["0"]["hold_z_m"][who]
    return out


def summary(runs: dict[int, dict]) -> dict:
    keys = ("selection_accuracy", "phase_selection_accuracy", "hand_error_m", "rest_hand_error_m", "partner_placement_error_m",
            "contact_hand_error_m", "hold_hand_error_m", "hold_answer_gap_m", "hold_partner_gap_m")  # fmt: skip
    s: dict[str, dict] = {}
    for name in OFFSETS:
        rows = [r[name] for r in runs.values()]
        s[name] = {k: {"mean": float(np.mean([r[k] for r in rows])), "worst": float(np.max([r[k] for r in rows]))
                       if "selection" not in k else float(np.min([r[k] for r in rows]))} for k in keys}  # fmt: skip
    up = [r["+20cm"] for r in runs.values()]
    s["+20cm"].update({f"rise_{w}_m": float(np.mean([r[f"rise_{w}_m"] for r in up])) for w in ("observed", "answer", "partner")})
    sel = [r for r in runs.values() if r["+20cm"]["selection_accuracy"] >= 0.5]
    s["+20cm"]["hold_hand_error_m_where_selected"] = float(np.mean([r["+20cm"]["hold_hand_error_m"] for r in sel]))
    s["+20cm"]["runs_selected"] = len(sel)
    return s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    runs = {s: run(s) for s in range(a.seeds)}
    emit({"bench": "interaction_demo", "protocol": "demo's setup: fit on seed s, answer seed s + 5's hand-over, NAO",
          "hold_margin_m": 0.05, "runs": runs, "summary": summary(runs)}, a.out)  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
