"""Why lfdkit's GPLVM ends below GPy's log-likelihood on some pairs of subjects (issue 22): two measured causes.

Same data as ``bench/gplvm_vs_gpy.py`` (each pair of shared CMU subjects' walks, every AMC channel, N evenly
spaced frames, standardised).

1. **Repeated frames.** A pair with fewer frames than N gives an N-row subset in which some frames appear
   twice. Two identical rows at one latent point are explained by each other, and the likelihood then rises
   without bound as the noise variance falls, so the "optimum" is wherever an optimiser stops on the way to
   its noise floor. Per pair: frames, distinct rows at each N. For the worst pair (38+39, 730 frames, at
   N = 1000): GPy (direct from PCA, where copies start together and stay together), lfdkit's default
   (multiscale: copies are placed separately and it stops at a regular optimum) and lfdkit's direct
   schedule (GPy's procedure), each with its final noise variance.
2. **The basin.** Where every row is distinct (N = 400), the likelihood has many optima and the start's noise
   level decides which one the fit falls into: per pair, lfdkit with ``noise_init`` 1.0 (the default), 0.3 and
   0.1 beside GPy's likelihood (from ``--gpy-cache``, the rows of ``gplvm_vs_gpy.py``, or fitted here).

Usage: ``python bench/gplvm_basins.py [--gpy-cache docs/bench/gpy_cache.json] [--out F]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402
from gplvm_vs_gpy import pair_data, pairs, run_gpy, walk_channels  # noqa: E402

NOISE_STARTS = (1.0, 0.3, 0.1)


def _lfdkit(Y: np.ndarray, **kw) -> dict:
    from lfdkit.latent import GPLVM

    t = time.perf_counter()
    m = GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0, **kw).fit(Y)
    return {"ll": round(m.log_likelihood_, 1), "s": round(time.perf_counter() - t, 2), "evals": m.n_fev_,
            "noise_variance": float(np.exp(m.spaces_[0].log_noise))}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--gpy-cache")
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    cache = json.loads(Path(a.gpy_cache).read_text()) if a.gpy_cache and Path(a.gpy_cache).exists() else {}
    frames = []
    for pr in pairs():
        n_frames = sum(len(walk_channels(s)) for s in pr)
        row = {"pair": "+".join(pr), "frames": n_frames}
        for n in (400, 1000):
            row[f"distinct_rows_{n}"] = int(np.unique(pair_data(pr, n), axis=0).shape[0])
        frames.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)

    basins = []
    for pr in pairs():
        Y = pair_data(pr, 400)
        key = f"{pr[0]}+{pr[1]}/400/{Y.shape[1]}"
        g = cache.get(key) or run_gpy(Y)
        row = {"pair": "+".join(pr), "N": 400, "gpy_ll": g["gpy_ll"], "gpy_s": g["gpy_s"]}
        for f in NOISE_STARTS:
            row[f"noise_init_{f}"] = _lfdkit(Y, noise_init=f)
        lls = [row[f"noise_init_{f}"]["ll"] for f in NOISE_STARTS]
        row["default_at_least_gpy"] = bool(lls[0] >= g["gpy_ll"])
        row["best_start_at_least_gpy"] = bool(max(lls) >= g["gpy_ll"])
        row["best_start"] = NOISE_STARTS[int(np.argmax(lls))]
        basins.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)

    worst = min(frames, key=lambda r: r["distinct_rows_1000"])
    pr = tuple(worst["pair"].split("+"))
    Y = pair_data(pr, 1000)
    repeated = {"pair": worst["pair"], "N": 1000, "distinct_rows": worst["distinct_rows_1000"],
                "gpy": {"ll": (g := run_gpy(Y))["gpy_ll"], "s": g["gpy_s"], "noise_variance": g["gpy_noise_variance"]}, "lfdkit_multiscale": _lfdkit(Y),
                "lfdkit_direct": _lfdkit(Y, schedule="direct"),
                "noise_floor_lfdkit": 1e-6}  # fmt: skip
    print(json.dumps(repeated), file=sys.stderr, flush=True)
    emit(
        {
            "benchmark": "gplvm_basins",
            "machine": machine(),
            "frames": frames,
            "basins_400": basins,
            "repeated_frames_1000": repeated,
            "summary": {
                "pairs_with_repeats_at_1000": sum(r["distinct_rows_1000"] < 1000 for r in frames),
                "default_at_least_gpy_400": sum(r["default_at_least_gpy"] for r in basins),
                "best_start_at_least_gpy_400": sum(r["best_start_at_least_gpy"] for r in basins),
                "pairs": len(basins),
            },
        },
        a.out,
    )


if __name__ == "__main__":
    main()
