"""Where a multiscale GPLVM fit compares its noise-level starts, chosen on data the GPy benchmark does not use.

Selection set: recordings outside bench/gplvm_vs_gpy.py's subject pairs' walks: the two shared BVH clips
(141_16 + 16_11), subject 35's other two walks (35_02 + 35_05), and each shared two-person recording
(four interactions x four pairs, both people's marker positions stacked). Each is prepared as that benchmark
prepares a pair (constant channels dropped, N = 400 evenly spaced frames, standardised) and fitted with
``GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0)`` under each rule: ``n_restarts`` (2 or
3 noise-level starts) x ``compare_rows`` (the level where the carried starts are compared: 0 the coarsest,
100, 200, or the level before the finest). Regret: the best log-likelihood any rule reached on the recording
minus the rule's; time relative to the rule (2, 0) in the same run. The library's default is the rule with
the least mean regret among those no slower than 1.1x (2, 0) (the fits' time is the benchmark's other goal).

Usage: ``python bench/gplvm_starts.py [--out docs/bench/gplvm_starts.json]`` (about 4 minutes).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, INTERACTION, emit, need  # noqa: E402

N = 400
RULES = [(2, 0), (3, 0), (2, 100), (3, 100), (2, 200), (3, 200), (3, 10**9)]
REC = {1: 0, 2: 0, 3: 1, 4: 0}  # the recording of each pair that is shared
PRE_FINAL = 10**9  # compare_rows beyond every level: the level before the finest


def prepare(Y: np.ndarray, n: int = N) -> np.ndarray:
    """bench/gplvm_vs_gpy.py's preparation: constant channels dropped, n evenly spaced rows, standardised."""
    Y = Y[:, Y.std(0) > 1e-9]
    Y = Y[np.linspace(0, len(Y) - 1, n).round().astype(int)]
    Y = Y[:, Y.std(0) > 1e-12]
    return (Y - Y.mean(0)) / Y.std(0)


def selection_set() -> dict[str, np.ndarray]:
    from lfdkit.motion.io import load_motion

    sets = {
        "141_16+16_11 (bvh)": np.concatenate([load_motion(CMU / "bvh" / f).channels for f in ("141_16.bvh", "16_11.bvh")]),
        "35_02+35_05 (amc)": np.concatenate([load_motion(CMU / "asfamc/35" / f).channels for f in ("35_02.amc", "35_05.amc")]),
    }  # fmt: skip
    for k in ("waving", "shaking", "rocket", "parachute"):
        for p, r in REC.items():
            users = [load_motion(INTERACTION / k / f"pair_{p}_rec_{r}_user_{u}.txt").positions for u in (1, 2)]
            sets[f"{k} pair {p}"] = np.concatenate([u.reshape(len(u), -1) for u in users])
    return sets


def rule_name(n_restarts: int, compare_rows: int) -> str:
    return f"{n_restarts} starts, compared at {'the level before the finest' if compare_rows >= PRE_FINAL else compare_rows}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    args = ap.parse_args()
    need(CMU)
    need(INTERACTION)
    from lfdkit.latent import GPLVM

    rows = []
    for name, Y0 in selection_set().items():
        Y = prepare(Y0)
        for nr, cr in RULES:
            t = time.perf_counter()
            m = GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0, n_restarts=nr, compare_rows=cr).fit(Y)
            rows.append({"recording": name, "frames": len(Y0), "n_restarts": nr, "compare_rows": cr,
                         "ll": round(m.log_likelihood_, 1), "s": round(time.perf_counter() - t, 2)})  # fmt: skip
            print(rows[-1], file=sys.stderr, flush=True)
    best = {r["recording"]: max(q["ll"] for q in rows if q["recording"] == r["recording"]) for r in rows}
    base = {r["recording"]: r["s"] for r in rows if (r["n_restarts"], r["compare_rows"]) == (2, 0)}
    summary = []
    for nr, cr in RULES:
        mine = [r for r in rows if (r["n_restarts"], r["compare_rows"]) == (nr, cr)]
        regret = np.array([best[r["recording"]] - r["ll"] for r in mine])
        summary.append({"rule": rule_name(nr, cr), "n_restarts": nr, "compare_rows": cr,
                        "mean_regret": round(float(regret.mean()), 1), "worst_regret": round(float(regret.max()), 1),
                        "at_best": int(np.sum(regret < 1e-6)), "recordings": len(mine),
                        "time_ratio": round(float(np.mean([r["s"] / base[r["recording"]] for r in mine])), 2)})  # fmt: skip
    eligible = [s for s in summary if s["time_ratio"] <= 1.1]
    chosen = min(eligible, key=lambda s: s["mean_regret"])
    emit({"benchmark": "gplvm_starts", "N": N, "rows": rows, "summary": summary,
          "chosen": {"n_restarts": chosen["n_restarts"], "compare_rows": chosen["compare_rows"]},
          "rule": "least mean regret among the rules no slower than 1.1x (2 starts, compared at the coarsest)"}, args.out)  # fmt: skip


if __name__ == "__main__":
    main()
