"""Sparse GPLVM for long recordings: Titsias' collapsed variational bound with M inducing inputs.

Objective (maximised over latent points X (N, Q), inducing inputs Z (M, Q), kernel and noise)::

    F = log N(Y | 0, Q_nn + s2 I) - D / (2 s2) tr(K_nn - Q_nn) + log N(X | 0, I),   Q_nn = K_nm K_mm^-1 K_mn

computed in O(N M^2 + N M D) with ``A = s2 K_mm + K_mn K_nm``; gradients are analytic. 20 000 frames
with M = 100 fit in well under a minute on two cores (``bench/gplvm_vs_gpy.py --sparse``).
Prediction is the DTC predictive: mean ``k*^T A^-1 K_mn Y``, variance
``k** - k*^T (K_mm^-1 - s2 A^-1) k* + s2``.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import minimize

from lfdkit.base import Model
from lfdkit.errors import InvalidArgument
from lfdkit.latent._linalg import LOG2PI, cho_solve, chol_inverse, jitter_cholesky, single_blas_thread
from lfdkit.latent.gplvm import check_observations
from lfdkit.latent.kernels import kernel_from_dict, make_kernel

__all__ = ["SparseGPLVM"]


class SparseGPLVM(Model):
    """GPLVM with inducing points (one observation space).

    Parameters
    ----------
    latent_dim : Q
    n_inducing : M (capped at N)
    kernel : "rbf", "linear", "rbf+linear" (with a bias term)
    max_iter : L-BFGS iterations
    noise_init : initial noise variance (normalised units)
    seed : random state of the inducing-input initialisation
    """

    def __init__(
        self,
        latent_dim: int = 2,
        *,
        n_inducing: int = 100,
        kernel: str = "rbf",
        ard: bool = True,
        max_iter: int = 500,
        noise_init: float = 0.1,
        seed: int = 0,
    ) -> None:
        self.latent_dim = latent_dim
        self.n_inducing = n_inducing
        self.kernel = kernel
        self.ard = ard
        self.max_iter = max_iter
        self.noise_init = noise_init
        self.seed = seed

    # ------------------------------------------------------------------ objective
    def _terms(self, X: np.ndarray, Z: np.ndarray, noise: float, Y: np.ndarray):
        k = self.kernel_
        N, D = Y.shape
        M = Z.shape[0]
        C, Cparts = k.K_parts(Z)
        C = C + 1e-5 * np.eye(M)  # fixed jitter (a jitter scaled by the kernel would need its own gradient)
        P, Pparts = k.K_parts(Z, X)
        knn = k.Kdiag(X)
        Lc, _ = jitter_cholesky(C)
        Ci = chol_inverse(Lc)
        Psi = P @ P.T
        A = noise * C + Psi
        La, _ = jitter_cholesky(A)
        Ai = chol_inverse(La)
        B = P @ Y
        H = cho_solve(La, B)
        beta = 1.0 / noise
        trYY = float(np.sum(Y * Y))
        trBH = float(np.sum(B * H))
        trCiPsi = float(np.sum(Ci * Psi))
        logdetA = 2 * np.sum(np.log(np.diag(La)))
        logdetC = 2 * np.sum(np.log(np.diag(Lc)))
        F = (
            -0.5 * N * D * LOG2PI
            - 0.5 * D * ((N - M) * np.log(noise) + logdetA - logdetC)
            - 0.5 * beta * (trYY - trBH)
            - 0.5 * beta * D * (knn.sum() - trCiPsi)
        )
        return dict(
            C=C,
            Cparts=Cparts,
            P=P,
            Pparts=Pparts,
            knn=knn,
            Ci=Ci,
            Psi=Psi,
            Ai=Ai,
            B=B,
            H=H,
            beta=beta,
            trYY=trYY,
            trBH=trBH,
            trCiPsi=trCiPsi,
            F=F,
            Lc=Lc,
            La=La,
        )

    def _objective(self, theta: np.ndarray, N: int, M: int) -> tuple[float, np.ndarray]:
        Q = self.latent_dim
        X = theta[: N * Q].reshape(N, Q)
        Z = theta[N * Q : (N + M) * Q].reshape(M, Q)
        mask = self.kernel_.free_mask
        lp = self.kernel_.log_params
        nk = int(mask.sum())
        lp[mask] = theta[(N + M) * Q : (N + M) * Q + nk]
        self.kernel_.log_params = lp
        noise = float(np.exp(theta[-1]))
        Y = self.Yn_
        D = Y.shape[1]
        t = self._terms(X, Z, noise, Y)
        beta, Ai, H, Ci = t["beta"], t["Ai"], t["H"], t["Ci"]
        dA = -0.5 * D * Ai - 0.5 * beta * (H @ H.T)
        dB = beta * H
        dC = 0.5 * D * Ci - 0.5 * beta * D * (Ci @ t["Psi"] @ Ci) + noise * dA
        dPsi = dA + 0.5 * beta * D * Ci
        dP = 2.0 * dPsi @ t["P"] + dB @ Y.T
        dknn = np.full(N, -0.5 * beta * D)
        dnoise = (
            -0.5 * D * (N - t["P"].shape[0]) / noise
            + float(np.sum(dA * t["C"]))
            - beta**2 * (-0.5 * (t["trYY"] - t["trBH"]) - 0.5 * D * (t["knn"].sum() - t["trCiPsi"]))
        )
        k = self.kernel_
        gP, gZ1, gX1 = k.grads(Z, X, dP, t["Pparts"])
        gC, gZ2, _ = k.grads(Z, None, 0.5 * (dC + dC.T), t["Cparts"])
        gD, gX2 = k.grads_diag(X, dknn)
        gk = (gP + gC + gD)[mask]
        # unit Gaussian prior on X (Lawrence 2005): removes the latent-scale / lengthscale degeneracy
        logprior = -0.5 * float(np.sum(X * X))
        grad = np.concatenate([(gX1 + gX2 - X).ravel(), (gZ1 + gZ2).ravel(), gk, [dnoise * noise]])
        return -float(t["F"]) - logprior, -grad

    # ------------------------------------------------------------------ fit / predict
    def fit(self, Y: np.ndarray) -> SparseGPLVM:
        """Fit to Y (N, D); sets ``X_`` (N, Q), ``Z_`` (M, Q), ``kernel_``, ``noise_``, ``bound_``."""
        t0 = time.perf_counter()
        Q = self.latent_dim
        Y = check_observations(Y, "Y", min_rows=Q + 1)
        self._forget()
        self.mean_, self.std_ = Y.mean(0), Y.std(0)
        self.Yn_ = (Y - self.mean_) / self.std_
        N = Y.shape[0]
        M = int(min(self.n_inducing, N))
        if M < 1:
            raise InvalidArgument(f"n_inducing must be positive, got {self.n_inducing}")
        U, S, _ = np.linalg.svd(self.Yn_ - self.Yn_.mean(0), full_matrices=False)
        X0 = U[:, :Q] * S[:Q]
        X0 = (X0 - X0.mean(0)) / np.where(X0.std(0) > 0, X0.std(0), 1.0)
        rng = np.random.default_rng(self.seed)
        Z0 = X0[np.sort(rng.choice(N, M, replace=False))] + rng.normal(0, 1e-3, (M, Q))
        self.kernel_ = make_kernel(self.kernel, Q, ard=self.ard)
        theta0 = np.concatenate(
            [X0.ravel(), Z0.ravel(), self.kernel_.log_params[self.kernel_.free_mask], [np.log(self.noise_init)]]
        )
        nk = int(self.kernel_.free_mask.sum())
        # kernel log-parameters bounded: with X ~ N(0, I) larger lengthscales or variances only reach the
        # linear-kernel limit, where K_mm becomes numerically singular
        bounds = [(None, None)] * ((N + M) * Q) + [(-8.0, 5.0)] * nk + [(np.log(1e-6), np.log(10.0))]
        with single_blas_thread(keep="numpy"):
            res = minimize(
                self._objective,
                theta0,
                args=(N, M),
                jac=True,
                method="L-BFGS-B",
                bounds=bounds,
                options={
                    "maxiter": self.max_iter,
                    "maxfun": 2 * self.max_iter + 20,
                    "maxcor": 30,
                    "ftol": 1e-12,
                    "gtol": 1e-8,
                },
            )
        self._objective(res.x, N, M)  # leave the kernel at the optimum
        self.X_ = res.x[: N * Q].reshape(N, Q).copy()
        self.Z_ = res.x[N * Q : (N + M) * Q].reshape(M, Q).copy()
        self.noise_ = float(np.exp(res.x[-1]))
        self.n_iter_, self.n_fev_ = int(res.nit), int(res.nfev)
        self._refresh()
        self.fit_time_ = time.perf_counter() - t0
        return self

    def _refresh(self) -> None:
        t = self._terms(self.X_, self.Z_, self.noise_, self.Yn_)
        self.bound_ = float(t["F"])
        self._alpha = cho_solve(t["La"], t["B"])  # (M, D)
        self._W = t["Ci"] - self.noise_ * t["Ai"]

    def predict(self, X: np.ndarray, return_var: bool = True):
        """Mean (M, D) in data units and variance (M,) in normalised units (with noise)."""
        if not hasattr(self, "X_"):
            raise InvalidArgument("model is not fitted: call fit() first")
        X = np.atleast_2d(np.asarray(X, float))
        Ks = self.kernel_.K(X, self.Z_)
        mean = (Ks @ self._alpha) * self.std_ + self.mean_
        if not return_var:
            return mean
        var = self.kernel_.Kdiag(X) - np.sum((Ks @ self._W) * Ks, 1) + self.noise_
        return mean, np.maximum(var, 1e-12)

    def project(self, Y: np.ndarray, max_iter: int = 100) -> np.ndarray:
        """Latent points (M, Q) of new observations Y (M, D): the nearest training point's, then refined by
        maximising each point's predictive density ``ln N(y | mu(x), sigma^2(x) I)`` (analytic gradients)."""
        self._check_is_fitted()
        Y = np.atleast_2d(np.asarray(Y, float))
        if Y.shape[1] != self.Yn_.shape[1]:
            raise InvalidArgument(f"the model has {self.Yn_.shape[1]} dimensions, got {Y.shape[1]}")
        Yn = (Y - self.mean_) / self.std_
        d = np.sum(Yn**2, 1)[:, None] + np.sum(self.Yn_**2, 1)[None] - 2 * Yn @ self.Yn_.T
        X0 = self.X_[np.argmin(d, axis=1)]
        M, Q = X0.shape
        D, k, Z = Yn.shape[1], self.kernel_, self.Z_

        def f(x: np.ndarray) -> tuple[float, np.ndarray]:
            X = x.reshape(M, Q)
            Ks = k.K(X, Z)
            mu = Ks @ self._alpha
            KW = Ks @ self._W
            var = np.maximum(k.Kdiag(X) - np.sum(KW * Ks, 1) + self.noise_, 1e-12)
            r = Yn - mu
            rr = np.sum(r * r, 1)
            d_mu = -r / var[:, None]
            d_var = 0.5 * D / var - 0.5 * rr / var**2
            dKs = d_mu @ self._alpha.T - 2.0 * d_var[:, None] * KW
            _, gX, _ = k.grads(X, Z, dKs)
            _, gdiag = k.grads_diag(X, d_var)
            return float(np.sum(0.5 * D * np.log(var) + 0.5 * rr / var)), (gX + gdiag).ravel()

        res = minimize(f, X0.ravel(), jac=True, method="L-BFGS-B", options={"maxiter": max_iter})
        return res.x.reshape(M, Q)

    def to_state(self) -> tuple[dict[str, np.ndarray], dict]:
        self._check_is_fitted()
        arrays = {"X": self.X_, "Z": self.Z_, "Yn": self.Yn_, "mean": self.mean_, "std": self.std_}
        return arrays, {"kernel_state": self.kernel_.to_dict(), "noise": self.noise_}

    @classmethod
    def from_state(cls, a: dict[str, np.ndarray], meta: dict) -> SparseGPLVM:
        m = cls._from_params(meta)
        m.X_, m.Z_, m.Yn_, m.mean_, m.std_ = a["X"], a["Z"], a["Yn"], a["mean"], a["std"]
        m.kernel_ = kernel_from_dict(meta["kernel_state"])
        m.noise_ = float(meta["noise"])
        m._refresh()
        return m
