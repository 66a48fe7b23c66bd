"""lfdkit's GP core against GPy across people: GPLVM per pair of subjects, shared GPLVM vs GPy's MRD,
held-out reconstruction and GPCCA across subjects, and the sparse GPLVM at scale.

GPLVM (the issue's protocol): for each pair of shared CMU subjects (their walks, every AMC channel
value, stacked), constant channels dropped, N evenly spaced frames (N = 400, 1000), each channel
standardised; GPy ``GPLVM(Y, 2, RBF(2, ARD=True))`` with ``optimize(max_iters=1000)`` and lfdkit
``GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0)`` (its RBF has a bias term: a
model that contains GPy's), in one process, one after the other, with one BLAS thread each (lfdkit's
default; GPy is given the same). lfdkit's time counts every restart and level. Also reported: lfdkit's
time to reach GPy's final log-likelihood (its final level's objective trace), the worst pair.

Shared GPLVM vs MRD: human joint angles and NAO joints (reference retargeting) of one walk, both
models unscaled RBF per view, 2-D; MRD (a variational model) is scored by the exact log-likelihood of
its latent means under its own kernels (the quantity lfdkit maximises), beside its own bound.

Usage: ``python bench/gplvm_vs_gpy.py [--sizes 400 1000] [--pairs 02,05 ...] [--gpy-cache F] [--final-iter K]
[--skip mrd heldout sparse] [--out F]``. ``--final-iter 150 --sizes 1000 --skip mrd heldout sparse --out
docs/bench/gplvm_final_iter.json`` measures the finest level run further (docs/latent.md).
``--gpy-cache`` reuses GPy's rows for the same data (they do not depend on lfdkit).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402


def subjects() -> list[str]:
    return sorted(p.name for p in (CMU / "asfamc").iterdir() if p.is_dir() and any(p.glob("*.amc")))


def pairs() -> list[tuple[str, str]]:
    s = subjects()
    return [(s[i], s[i + 1]) for i in range(0, len(s) - 1, 2)]


def walk_channels(subject: str) -> np.ndarray:
    from lfdkit.motion.io import load_motion

    amc = sorted((CMU / "asfamc" / subject).glob("*.amc"))[0]
    return load_motion(amc).channels


def pair_data(pair: tuple[str, str], n: int) -> np.ndarray:
    Y = np.concatenate([walk_channels(s) for s in pair])
    Y = Y[:, Y.std(0) > 1e-9]
    Y = Y[np.linspace(0, len(Y) - 1, n).round().astype(int)]
    Y = Y[:, Y.std(0) > 1e-12]
    return (Y - Y.mean(0)) / Y.std(0)


def run_gpy(Y: np.ndarray) -> dict:
    import GPy
    from threadpoolctl import threadpool_limits

    np.random.seed(0)
    with threadpool_limits(limits=1, user_api="blas"):
        m = GPy.models.GPLVM(Y, 2, kernel=GPy.kern.RBF(2, ARD=True))
        t = time.perf_counter()
        m.optimize(max_iters=1000, messages=False)
        s = time.perf_counter() - t
    return {"gpy_s": round(s, 2), "gpy_ll": round(float(m.log_likelihood()), 2),
            "gpy_noise_variance": float(np.asarray(m.Gaussian_noise.variance).ravel()[0])}  # fmt: skip


def run_lfdkit(Y: np.ndarray, target: float | None, final_iter: int | None = None) -> dict:
    from lfdkit.latent import GPLVM

    t = time.perf_counter()
    m = GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0, final_iter=final_iter).fit(Y)
    s = time.perf_counter() - t
    row = {"lfdkit_s": round(s, 2), "lfdkit_ll": round(m.log_likelihood_, 2), "lfdkit_evals": m.n_fev_,
           "lfdkit_levels": getattr(m, "levels_", None)}  # fmt: skip
    trace = getattr(m, "trace_", None)  # (time since the fit began, log-likelihood) of the final level
    if target is not None and trace:
        reach = [tt for tt, ll in trace if ll >= target]
        row["lfdkit_s_to_gpy_ll"] = round(reach[0], 2) if reach else None
    return row


def gplvm_rows(sizes: list[int], chosen: list[tuple[str, str]], cache: dict, final_iter: int | None = None) -> list[dict]:
    rows = []
    for pair in chosen:
        for n in sizes:
            Y = pair_data(pair, n)
            key = f"{pair[0]}+{pair[1]}/{n}/{Y.shape[1]}"
            g = cache.get(key) or run_gpy(Y)
            cache[key] = g
            row = {"pair": "+".join(pair), "N": n, "D": Y.shape[1], **g, **run_lfdkit(Y, g["gpy_ll"], final_iter)}
            if final_iter is not None:
                row["final_iter"] = final_iter
            row["speedup"] = round(row["gpy_s"] / row["lfdkit_s"], 1)
            row["ll_at_least_as_good"] = bool(row["lfdkit_ll"] >= row["gpy_ll"])
            if row.get("lfdkit_s_to_gpy_ll"):
                row["speedup_to_gpy_ll"] = round(row["gpy_s"] / row["lfdkit_s_to_gpy_ll"], 1)
            rows.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    return rows


def worst(rows: list[dict]) -> dict:
    out = {}
    for n in sorted({r["N"] for r in rows}):
        rs = [r for r in rows if r["N"] == n]
        out[str(n)] = {
            "pairs": len(rs),
            "ll_at_least_as_good": sum(r["ll_at_least_as_good"] for r in rs),
            "min_ll_margin": round(min(r["lfdkit_ll"] - r["gpy_ll"] for r in rs), 1),
            "min_speedup": min(r["speedup"] for r in rs),
            "median_speedup": float(np.median([r["speedup"] for r in rs])),
            "worst_pair_ll": min(rs, key=lambda r: r["lfdkit_ll"] - r["gpy_ll"])["pair"],
        }
    return out


def peak_rss_gib(code: str) -> tuple[float, float, dict]:
    """Run ``code`` in a fresh process: (wall s, peak RSS GiB, the dict it prints as JSON)."""
    t = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t
    ru = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20  # KiB -> GiB (the largest child)
    return wall, ru, json.loads(p.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[400, 1000])
    ap.add_argument("--pairs", nargs="*", help="pairs like 02,05 (default: every shared subject, two at a time)")
    ap.add_argument("--gpy-cache", help="JSON of GPy rows to reuse (written back)")
    ap.add_argument("--skip", nargs="*", default=[], choices=["gplvm", "mrd", "heldout", "sparse"])
    ap.add_argument("--final-iter", type=int, help="lfdkit's GPLVM(final_iter=...): the finest level continues "
                    "while it gains (default: off, the library's default)")  # fmt: skip
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    import importlib.metadata as md

    cache = json.loads(Path(a.gpy_cache).read_text()) if a.gpy_cache and Path(a.gpy_cache).exists() else {}
    chosen = [tuple(p.split(",")) for p in a.pairs] if a.pairs else pairs()
    res: dict = {"benchmark": "gplvm_vs_gpy", "machine": machine(), "gpy_version": md.version("GPy"),
                 "protocol": __doc__.split("\n\n")[1].replace("\n", " ")}  # fmt: skip
    if "gplvm" not in a.skip:
        rows = gplvm_rows(a.sizes, chosen, cache, a.final_iter)
        res.update(rows=rows, worst=worst(rows))
        if a.gpy_cache:
            Path(a.gpy_cache).write_text(json.dumps(cache, indent=1))
    from gplvm_more import heldout, mrd, sparse_at_scale  # noqa: E402  (the other parts, bench/gplvm_more.py)

    if "mrd" not in a.skip:
        res["mrd"] = mrd()
    if "heldout" not in a.skip:
        res["heldout"] = heldout()
    if "sparse" not in a.skip:
        res["sparse"] = sparse_at_scale(peak_rss_gib)
    res["goal"] = {"ll_at_least_gpy": "every pair at N = 400 and 1000", "speedup_400": 10, "speedup_1000": 30,
                   "mrd_speedup": 10, "sparse_20000_s": 60, "sparse_20000_gib": 2.0, "gpcca_cross_subject_deg": 5.0}  # fmt: skip
    emit(res, a.out)


if __name__ == "__main__":
    main()
