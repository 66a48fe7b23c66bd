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
    names = {"ours": "phase HMM (ours)", "paper_hmm": "paper's HMM", "euclidean": "Euclidean"}
    inter = list(sm["ours"]["per_interaction"])
    rows = [[names[k], _f(sm[k]["mean_diagonal"], 3), " / ".join(_f(x, 2) for x in sm[k]["mean_diagonal_per_fold"]),
             *(_f(sm[k]["per_interaction"][i], 2) for i in inter), _f(sm[k]["worst_run_accuracy"], 2),
             _f(sm[k]["time_to_decision_mean"], 2), str(sm[k]["never_settled"]), _f(sm[k]["flips_mean"], 1)]
            for k in names]  # fmt: skip
    sel = _table(["selector", "mean diagonal", "per held-out pair", *inter, "worst recording",
                  "time to decision", "never settled (of 32)", "flips"], rows)  # fmt: skip
    pn = {"responder": "responder (online)", "nearest_demo_dtw": "nearest demonstration, DTW (offline)",
          "mean_partner_oracle": "mean training partner (true label)"}  # fmt: skip
    rows = [[pn[k], *(_f(sm[f"partner_{k}"]["arm_mse_m2"][i], 3) for i in inter),
             _f(sm[f"partner_{k}"]["arm_mse_m2_mean"], 3), _f(sm[f"partner_{k}"]["contact_hand_error_m"], 3)]
            for k in pn]  # fmt: skip
    part = _table(["partner prediction", *(f"arm MSE {i} (m^2)" for i in inter), "mean (m^2)",
                   "hand error, contact (m)"], rows)  # fmt: skip
    rows = [[r.upper(), _f(sm[r]["robot_hand_vs_target_m"], 3), _f(sm[r]["robot_hand_vs_partner_contact_m"], 3),
             str(sm[r]["joint_limit_violations"]), str(sm[r]["velocity_limit_violations"]),
             _f(sm[r]["latency_ms_p50_median"], 2), _f(sm[r]["latency_ms_p99_max"], 2)]
            for r in ("jaco", "nao") if r in sm]  # fmt: skip
    rob = _table(["robot", "hand vs IK target (m)", "hand vs partner, contact (m)", "joint-limit violations",
                  "velocity-limit violations", "step p50 (ms)", "step p99, worst recording (ms)"], rows)  # fmt: skip
    chosen = "; ".join(f"pair {f['held_out_pair']}: features {'+'.join(f['settings']['features'])}, phase "
                       f"{f['settings']['phase_len']}, floor {f['settings']['phase_floor']}, both ways "
                       f"{f['settings']['both']}, K {f['settings']['k']}" for f in d["folds"])  # fmt: skip
    return f"{sel}\n\n{part}\n\n{rob}\n\nSettings chosen on the training pairs: {chosen}.\n"


TABLES: dict[str, Callable[[], str]] = {"threads": threads, "balance": balance, "interaction_lopo": interaction_lopo}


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
