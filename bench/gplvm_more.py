"""The parts of ``bench/gplvm_vs_gpy.py`` beyond the per-pair GPLVM: shared GPLVM vs GPy's MRD, held-out
quality across people (leave one subject out) and the sparse GPLVM at scale (time, peak memory)."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU  # noqa: E402


def _walk(subject: str):
    from lfdkit.motion.io import load_motion

    return load_motion(sorted((CMU / "asfamc" / subject).glob("*.amc"))[0])


def _subjects() -> list[str]:
    return sorted(p.name for p in (CMU / "asfamc").iterdir() if p.is_dir() and any(p.glob("*.amc")))


def _standard(Y: np.ndarray) -> np.ndarray:
    Y = Y[:, Y.std(0) > 1e-9]
    return (Y - Y.mean(0)) / Y.std(0)


def _exact_ll(X: np.ndarray, Y: np.ndarray, variance: float, lengthscale: np.ndarray, noise: float) -> float:
    """ln p(Y | X) under an RBF GP with these hyperparameters, every column independent."""
    from lfdkit.latent._linalg import gp_objective
    from lfdkit.latent.kernels import RBF

    K = RBF(X.shape[1], variance, lengthscale).K(X)
    return -float(gp_objective(K, Y, None, noise)[0])


def mrd() -> dict:
    """Two views of the same frames (a walk of subjects 35 and 02: human joint angles, and NAO's joints from
    reference retargeting), shared 2-D latent space, unscaled RBF per view: lfdkit's SharedGPLVM against
    GPy's MRD (variational, 30 inducing inputs, optimize(max_iters=1000)), one BLAS thread each."""
    import GPy
    from threadpoolctl import threadpool_limits

    from lfdkit.latent import SharedGPLVM
    from lfdkit.motion.ops import at_rate, joint_angles
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget

    nao = load_robot("nao")
    H, R = [], []
    for s in ("35", "02"):
        m = at_rate(_walk(s), 30.0)
        H.append(joint_angles(m)[0])
        R.append(retarget(m, nao).trajectory.positions)
    Yh, Yr = _standard(np.concatenate(H)), _standard(np.concatenate(R))
    with threadpool_limits(limits=1, user_api="blas"):
        t = time.perf_counter()
        ours = SharedGPLVM(2, scaled=False, max_iter=1000, seed=0).fit([Yh, Yr])
        ours_s = time.perf_counter() - t
        np.random.seed(0)
        g = GPy.models.MRD([Yh, Yr], 2, num_inducing=30, kernel=[GPy.kern.RBF(2, ARD=True) for _ in range(2)])
        t = time.perf_counter()
        g.optimize(max_iters=1000, messages=False)
        gpy_s = time.perf_counter() - t
    X = np.asarray(g.X.mean)
    gll = 0.0
    for Y, name in ((Yh, "Y0"), (Yr, "Y1")):
        part = getattr(g, name) if hasattr(g, name) else g.bgplvms[int(name[1])]
        k = part.kern
        var, noise = (float(np.asarray(v).ravel()[0]) for v in (k.variance, part.likelihood.variance))
        gll += _exact_ll(X, Y, var, np.asarray(k.lengthscale, float).ravel(), noise)
    return {
        "frames": int(len(Yh)),
        "dims": [int(Yh.shape[1]), int(Yr.shape[1])],
        "lfdkit_s": round(ours_s, 2),
        "lfdkit_ll": round(ours.log_likelihood_, 1),
        "gpy_mrd_s": round(gpy_s, 2),
        "gpy_mrd_bound": round(-float(np.ravel(g.objective_function())[0]), 1),
        "gpy_mrd_exact_ll_at_its_means": round(gll, 1),
        "speedup": round(gpy_s / ours_s, 1),
        "ll_at_least_as_good": bool(ours.log_likelihood_ >= gll),
        "note": "lfdkit's RBF has a bias term; MRD's bound is a lower bound on a different quantity (X integrated)",
    }


def heldout(n_train: int = 400) -> dict:
    """Leave one subject out: joint angles of the others (30 Hz, n_train evenly spaced frames) -> GPLVM and
    sparse GPLVM; the held-out walk projected and reconstructed (RMSE, degrees). GPCCA on the paper's
    37 training frames of 35_01 (NAO) imitating every other subject's first 140 frames (joint RMSE against
    reference retargeting, degrees)."""
    from lfdkit.latent import GPLVM
    from lfdkit.latent.sparse import SparseGPLVM
    from lfdkit.motion.ops import at_rate, joint_angles, trim
    from lfdkit.robots import load_robot
    from lfdkit.systems.gpcca import GPCCA, evaluate, paired_data

    subs = _subjects()
    A = {s: joint_angles(at_rate(_walk(s), 30.0))[0] for s in subs}
    rows = []
    for s in subs:
        tr = np.concatenate([A[o] for o in subs if o != s])
        keep = tr.std(0) > 1e-9
        tr = tr[np.linspace(0, len(tr) - 1, n_train).round().astype(int)][:, keep]
        te = A[s][:, keep]
        base = float(np.rad2deg(np.sqrt(np.mean((te - tr.mean(0)) ** 2))))
        g = GPLVM(2, seed=0).fit(tr)
        rec = g.predict(g.project(te, 0), 0, return_var=False)
        sp = SparseGPLVM(2, n_inducing=50, seed=0).fit(tr)
        rec_s = sp.predict(sp.project(te), return_var=False)
        rows.append({"subject": s, "mean_pose_rmse_deg": round(base, 2),
                     "gplvm_rmse_deg": round(float(np.rad2deg(np.sqrt(np.mean((rec - te) ** 2)))), 2),
                     "sparse_rmse_deg": round(float(np.rad2deg(np.sqrt(np.mean((rec_s - te) ** 2)))), 2)})  # fmt: skip
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    nao = load_robot("nao")
    model = GPCCA("decomposed", seed=0).fit(paired_data(_walk("35"), nao, fps=30.0, start=30, frames=37), nao)
    gp = []
    for s in subs:
        if s == "35":
            continue
        m = at_rate(_walk(s), 30.0)
        _, met, _ = evaluate(model, trim(m, 0, min(140, m.n_frames)), nao)
        gp.append({"subject": s, "joint_rmse_deg": round(met["joint_rmse_deg"], 2)})
    return {
        "train_frames": n_train,
        "rows": rows,
        "gplvm_mean_deg": round(float(np.mean([r["gplvm_rmse_deg"] for r in rows])), 2),
        "gplvm_worst_deg": max(r["gplvm_rmse_deg"] for r in rows),
        "sparse_mean_deg": round(float(np.mean([r["sparse_rmse_deg"] for r in rows])), 2),
        "sparse_worst_deg": max(r["sparse_rmse_deg"] for r in rows),
        "gpcca_cross_subject": {"train": "35_01 frames 30..66 at 30 Hz, NAO", "rows": gp,
                                "mean_deg": round(float(np.mean([r["joint_rmse_deg"] for r in gp])), 2),
                                "worst_deg": max(r["joint_rmse_deg"] for r in gp)},  # fmt: skip
    }


_SPARSE = """
import json, resource, time, numpy as np
from pathlib import Path
from lfdkit.motion.io import load_motion
from lfdkit.latent.sparse import SparseGPLVM
C = Path({cmu!r}) / "asfamc"
Y = np.concatenate([load_motion(sorted(d.glob("*.amc"))[0]).channels for d in sorted(C.iterdir()) if d.is_dir()])
Y = Y[:, Y.std(0) > 1e-9]
n = {n}
if n > len(Y):
    rng = np.random.default_rng(0)
    Y = np.concatenate([Y] * int(np.ceil(n / len(Y))))[:n] + rng.normal(0, 0.01, (n, Y.shape[1])) * Y.std(0)
elif n > 0:
    Y = Y[:n]
t = time.perf_counter()
m = SparseGPLVM(2, n_inducing=100).fit(Y)
s = time.perf_counter() - t
rec = m.predict(m.X_[:2000], return_var=False)
rel = float(np.sqrt(np.mean((rec - Y[:2000]) ** 2)) / np.sqrt(np.mean((Y[:2000] - Y.mean(0)) ** 2)))
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
print(json.dumps({{"frames": len(Y), "fit_s": round(s, 2), "evals": m.n_fev_, "relative_reconstruction_rmse": round(rel, 4),
                  "peak_rss_gib": round(rss, 3)}}))
"""


def sparse_at_scale(peak_rss) -> dict:
    """Every shared subject's walk at 120 Hz (about 10 000 frames, every AMC channel) and a 20 000-frame
    corpus (those walks repeated with 1 % noise), M = 100 inducing inputs, one process each."""
    out = {}
    for name, n in (("all_walks_120hz", 0), ("corpus_20000", 20000)):
        wall, _, d = peak_rss(_SPARSE.format(cmu=str(CMU), n=n))
        out[name] = {**d, "process_wall_s": round(wall, 1)}
    return out
