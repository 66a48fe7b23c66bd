"""lfdkit's GPLVM against GPy's on real CMU walking data, plus the sparse GPLVM on 20k frames.

Data: the AMC channel values of CMU 35_01, 35_02, 35_05 (1191 frames), constant channels dropped,
standardised; N evenly spaced frames, re-standardised; Q = 2; ARD RBF + bias kernel; PCA init.
GPy runs ``GPy.models.GPLVM(Y, 2)`` (its default RBF-ARD + Bias kernel, PCA init) with
``optimize(max_iters=1000)``, in the same process as lfdkit, with the machine's default threading and,
where ``--gpy-fair`` (default for N <= 400), also inside lfdkit's BLAS-thread fix, so the speedup is
not only that fix. Usage: ``python bench/gplvm_vs_gpy.py [--sizes 37 140 400 1000] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402


def walking_channels() -> np.ndarray:
    from lfdkit.motion.io import load_motion

    ms = [load_motion(CMU / f"asfamc/35/{t}.amc") for t in ("35_01", "35_02", "35_05")]
    Y = np.concatenate([m.channels for m in ms])
    return Y[:, Y.std(0) > 1e-9]


def subset(Y: np.ndarray, n: int) -> np.ndarray:
    Yn = Y[np.linspace(0, len(Y) - 1, n).round().astype(int)]
    return (Yn - Yn.mean(0)) / np.where(Yn.std(0) > 1e-12, Yn.std(0), 1.0)


def run_gpy(Y: np.ndarray, fair: bool) -> tuple[float, float]:
    import GPy

    from lfdkit.latent._linalg import single_blas_thread

    np.random.seed(0)
    m = GPy.models.GPLVM(Y, 2)
    t = time.perf_counter()
    if fair:
        with single_blas_thread():
            m.optimize(max_iters=1000, messages=False)
    else:
        m.optimize(max_iters=1000, messages=False)
    return time.perf_counter() - t, float(m.log_likelihood())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[37, 140, 400, 1000])
    ap.add_argument("--no-gpy", action="store_true")
    ap.add_argument("--sparse-frames", type=int, default=20000)
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    from lfdkit.latent import GPLVM
    from lfdkit.latent.sparse import SparseGPLVM

    Yall = walking_channels()
    rows = []
    for n in a.sizes:
        Y = subset(Yall, n)
        t = time.perf_counter()
        m = GPLVM(2).fit(Y)
        ours = time.perf_counter() - t
        row = {
            "N": n,
            "D": Y.shape[1],
            "lfdkit_s": round(ours, 3),
            "lfdkit_ll": round(m.log_likelihood_, 2),
            "lfdkit_evals": m.n_fev_,
            "lfdkit_levels": getattr(m, "levels_", None),
        }
        if not a.no_gpy:
            gs, gll = run_gpy(Y, fair=False)
            row.update(
                gpy_s=round(gs, 3),
                gpy_ll=round(gll, 2),
                speedup=round(gs / ours, 1),
                ll_at_least_as_good=bool(m.log_likelihood_ >= gll),
            )
            if n <= 400:
                fs, fll = run_gpy(Y, fair=True)
                row.update(
                    gpy_thread_fixed_s=round(fs, 3),
                    gpy_thread_fixed_ll=round(fll, 2),
                    speedup_vs_thread_fixed=round(fs / ours, 1),
                )
        rows.append(row)
        print(row, file=sys.stderr, flush=True)
    # sparse: 20k frames = the real walks tiled, with 1 % noise so no two rows are identical
    rng = np.random.default_rng(0)
    reps = int(np.ceil(a.sparse_frames / len(Yall)))
    Yb = np.concatenate([Yall] * reps)[: a.sparse_frames]
    Yb = Yb + rng.normal(0, 0.01, Yb.shape) * Yall.std(0)
    t = time.perf_counter()
    sp = SparseGPLVM(2, n_inducing=100).fit(Yb)
    sp_s = time.perf_counter() - t
    rec = sp.predict(sp.X_[:2000], return_var=False)
    rel = float(np.sqrt(np.mean((rec - Yb[:2000]) ** 2)) / np.sqrt(np.mean((Yb[:2000] - Yb.mean(0)) ** 2)))
    import importlib.metadata as md

    emit(
        {
            "benchmark": "gplvm_vs_gpy",
            "machine": machine(),
            "gpy_version": None if a.no_gpy else md.version("GPy"),
            "rows": rows,
            "goal": ">= 10x faster than GPy at N=400 and N=1000 with a log-likelihood at least as good",
            "sparse": {
                "frames": a.sparse_frames,
                "inducing": 100,
                "fit_s": round(sp_s, 2),
                "evals": sp.n_fev_,
                "bound": round(sp.bound_, 1),
                "relative_reconstruction_rmse": round(rel, 4),
                "target_s": 60,
            },
        },
        a.out,
    )


if __name__ == "__main__":
    main()
