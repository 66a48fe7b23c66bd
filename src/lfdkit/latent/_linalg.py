"""Cholesky with jitter and the exact-GP objective shared by every GP model.

Written here (not taken from a GP library) because the GPLVM's speed rests on it: one LAPACK
``potrf`` + ``potri`` per evaluation and every gradient from ``dL/dK`` in O(N^2 (D + Q)).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from lfdkit.errors import DataError

__all__ = ["jitter_cholesky", "chol_inverse", "cho_solve", "gp_objective", "single_blas_thread"]


def single_blas_thread(keep: str = "scipy"):
    """Context that stops numpy's and scipy's OpenBLAS pools from fighting over the cores.

    numpy and scipy wheels each bundle their own OpenBLAS; with two threads each, every switch between
    a numpy product and a scipy LAPACK call makes the idle pool's spinning threads steal the cores.
    Inside this context only the pool named by ``keep`` stays multi-threaded: ``"scipy"`` for the exact
    GP (O(N^3) Cholesky and inverse in scipy's LAPACK; numpy mostly does element-wise work) and
    ``"numpy"`` for the sparse GP (large products in numpy, tiny M x M factorisations in scipy).
    The kept pool has at most :func:`lfdkit.threads.get_threads` threads (1 by default: see
    :mod:`lfdkit.threads`); with ``auto`` it keeps the library's own count.
    """
    from contextlib import ExitStack

    from threadpoolctl import ThreadpoolController

    from lfdkit.threads import blas_limits

    stack = ExitStack()
    stack.enter_context(blas_limits())
    ctl = ThreadpoolController()
    for lib in ctl.lib_controllers:
        in_scipy = "scipy.libs" in (lib.filepath or "")
        if lib.user_api == "blas" and in_scipy != (keep == "scipy"):
            stack.enter_context(_limit_one(lib))
    return stack


class _limit_one:
    def __init__(self, lib) -> None:
        self.lib = lib

    def __enter__(self):
        self.old = self.lib.num_threads
        self.lib.set_num_threads(1)
        return self

    def __exit__(self, *exc) -> None:
        self.lib.set_num_threads(self.old)


LOG2PI = float(np.log(2.0 * np.pi))


def jitter_cholesky(K: np.ndarray, max_tries: int = 6, add_diag: float = 0.0) -> tuple[np.ndarray, float]:
    """Lower Cholesky factor of ``K + (add_diag + j) I``, adding jitter ``j`` (0, then 1e-8 x mean diag, x10 ...).

    ``K`` must be symmetric; it is not modified.

    Returns
    -------
    L : array, shape (N, N), lower triangular (upper part zero), Fortran order
    jitter : float, the jitter that was added
    """
    N = K.shape[0]
    base = float(np.mean(np.diag(K))) + add_diag if K.size else 1.0
    if not np.isfinite(base):
        raise DataError("covariance matrix has non-finite entries")
    jit = 0.0
    for k in range(max_tries):
        A = np.array(K.T, order="F", copy=True)  # K symmetric: K.T is the same matrix, already Fortran-ordered
        A.flat[:: N + 1] += add_diag + jit
        L, info = lapack.dpotrf(A, lower=1, clean=1, overwrite_a=1)
        if info == 0:
            return L, jit
        jit = base * 1e-8 * (10.0**k) if jit == 0.0 else jit * 10.0
    raise DataError(f"covariance matrix is not positive definite even with jitter {jit:.2g}")


def chol_inverse(L: np.ndarray) -> np.ndarray:
    """``K^-1`` from the lower Cholesky factor of K (LAPACK potri), full symmetric."""
    Ki, info = lapack.dpotri(L, lower=1, overwrite_c=0)
    if info != 0:  # pragma: no cover
        raise DataError("matrix inverse failed")
    d = np.diag(Ki).copy()
    Ki = Ki + Ki.T  # potri fills the lower triangle; the upper one is the zero upper part of L
    Ki.flat[:: Ki.shape[0] + 1] = d
    return Ki


def cho_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    X, info = lapack.dpotrs(L, B, lower=1)
    if info != 0:  # pragma: no cover
        raise DataError("triangular solve failed")
    return X


def gp_objective(Kf: np.ndarray, Y: np.ndarray, w: np.ndarray | None = None, noise: float = 0.0):
    """Negative log marginal likelihood of ``Y W`` under ``N(0, Kf + noise I)`` per column, and ``dL/dK``.

    ``L = 0.5 D N log 2 pi + 0.5 D log|K| + 0.5 tr(K^-1 Y W^2 Y^T) - N sum log w``.

    Parameters
    ----------
    Kf : array, shape (N, N), symmetric covariance (noise not included)
    Y : array, shape (N, D)
    w : array, shape (D,) or None, per-dimension scales (scaled GPLVM)
    noise : float, added to the diagonal

    Returns
    -------
    nll : float
    dK : array, shape (N, N), dL/dK (symmetric)
    g_logw : array, shape (D,) or None, dL/dlog w
    cache : dict with ``L`` (Cholesky), ``alpha`` (K^-1 Y W), ``jitter``
    """
    N, D = Y.shape
    L, jit = jitter_cholesky(Kf, add_diag=noise)
    Yw = Y if w is None else Y * w
    alpha = cho_solve(L, Yw)
    logdet = 2.0 * np.sum(np.log(np.diag(L)))
    quad = np.einsum("nd,nd->d", Yw, alpha)
    nll = 0.5 * D * N * LOG2PI + 0.5 * D * logdet + 0.5 * quad.sum()
    g_logw = None
    if w is not None:
        nll -= N * np.sum(np.log(w))
        g_logw = quad - N
    dK = chol_inverse(L)
    dK *= 0.5 * D
    aat = alpha @ alpha.T
    aat *= 0.5
    dK -= aat
    return nll, dK, g_logw, {"L": L, "alpha": alpha, "jitter": jit}
