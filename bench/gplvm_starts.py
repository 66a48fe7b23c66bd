"""How a multiscale GPLVM fit starts: where it compares its noise-level starts and how far it fits the coarsest
level, chosen on data the GPy benchmark does not use.

Selection set: recordings outside bench/gplvm_vs_gpy.py's subject pairs' walks: the two shared BVH clips
(141_16 + 16_11), subject 35's other two walks (35_02 + 35_05), and each shared two-person recording
(four interactions x four pairs, both people's marker positions stacked). Each is prepared as that benchmark
prepares a pair (constant channels dropped, N = 400 evenly spaced frames, standardised) and fitted with
``GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0)`` under each rule. Regret: the best
log-likelihood any rule reached on the recording minus the rule's; time relative to the old rule (2 starts
compared at the coarsest level, coarsest tolerance 1e-9) in the same run.

Stage 1, the starts: ``n_restarts`` (2 or 3) x ``compare_rows`` (0 the coarsest level, 100, 200: at N = 400 the
level before the finest), coarsest tolerance 1e-9; chosen: the least mean regret among the rules no slower than
1.1x the old one. Stage 2, the coarsest level's tolerance (``coarse_tol``) for that rule: 1e-9, 1e-7, 1e-5,
1e-3, 1e-2, 1e-1 (a tenth: a few iterations); chosen: the fewest objective evaluations among those whose mean regret is no worse than 1e-9's.

Usage: ``python bench/gplvm_starts.py [--out docs/bench/gplvm_starts.json]`` (about 6 minutes).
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
START_RULES = [(2, 0), (3, 0), (2, 100), (3, 100), (2, 200), (3, 200)]
TOLS = [1e-9, 1e-7, 1e-5, 1e-3, 1e-2, 1e-1]
OLD = (2, 0, 1e-9)
REC = {1: 0, 2: 0, 3: 1, 4: 0}  # the recording of each pair that is shared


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


def _fit_all(sets: dict[str, np.ndarray], rules: list[tuple[int, int, float]]) -> list[dict]:
    from lfdkit.latent import GPLVM

    rows = []
    for name, Y0 in sets.items():
        Y = prepare(Y0)
        for nr, cr, tol in rules:
            t = time.perf_counter()
            m = GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0, n_restarts=nr, compare_rows=cr,
                      coarse_tol=tol).fit(Y)  # fmt: skip
            rows.append({"recording": name, "frames": len(Y0), "n_restarts": nr, "compare_rows": cr, "coarse_tol": tol,
                         "ll": round(m.log_likelihood_, 1), "evals": m.n_fev_, "s": round(time.perf_counter() - t, 2)})  # fmt: skip
            print(rows[-1], file=sys.stderr, flush=True)
    return rows


def _key(r: dict) -> tuple[int, int, float]:
    return r["n_restarts"], r["compare_rows"], r["coarse_tol"]


def summarise(rows: list[dict]) -> list[dict]:
    """Per rule: mean and worst regret against the best of every rule, recordings at the best, mean evaluations and
    the mean time relative to the old rule on the same recording."""
    best: dict[str, float] = {}
    for r in rows:
        best[r["recording"]] = max(best.get(r["recording"], -np.inf), r["ll"])
    base = {r["recording"]: r["s"] for r in rows if _key(r) == OLD}
    out = []
    for rule in dict.fromkeys(_key(r) for r in rows):
        mine = [r for r in rows if _key(r) == rule]
        regret = np.array([best[r["recording"]] - r["ll"] for r in mine])
        out.append({"n_restarts": rule[0], "compare_rows": rule[1], "coarse_tol": rule[2],
                    "mean_regret": round(float(regret.mean()), 1), "worst_regret": round(float(regret.max()), 1),
                    "at_best": int(np.sum(regret < 1e-6)), "recordings": len(mine),
                    "mean_evals": round(float(np.mean([r["evals"] for r in mine]))),
                    "time_ratio": round(float(np.mean([r["s"] / base[r["recording"]] for r in mine])), 2)})  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    args = ap.parse_args()
    need(CMU)
    need(INTERACTION)
    sets = selection_set()
    rows = _fit_all(sets, [(nr, cr, 1e-9) for nr, cr in START_RULES])
    stage1 = summarise(rows)
    start = min((s for s in stage1 if s["time_ratio"] <= 1.1), key=lambda s: s["mean_regret"])
    rows += _fit_all(sets, [(start["n_restarts"], start["compare_rows"], tol) for tol in TOLS if tol != 1e-9])
    summary = summarise(rows)
    tols = [s for s in summary if (s["n_restarts"], s["compare_rows"]) == (start["n_restarts"], start["compare_rows"])]
    ref = next(s for s in tols if s["coarse_tol"] == 1e-9)
    tol = min((s for s in tols if s["mean_regret"] <= ref["mean_regret"]), key=lambda s: s["mean_evals"])
    emit({"benchmark": "gplvm_starts", "N": N, "rows": rows, "summary": summary,
          "chosen": {"n_restarts": start["n_restarts"], "compare_rows": start["compare_rows"], "coarse_tol": tol["coarse_tol"]},
          "rule": "starts: least mean regret among the rules no slower than 1.1x the old one; coarsest tolerance: "
                  "fewest evaluations with a mean regret no worse than 1e-9's"}, args.out)  # fmt: skip


if __name__ == "__main__":
    main()
