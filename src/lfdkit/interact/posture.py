"""Posture spaces (PCA), GMM key poses with K chosen by BIC, and Hotelling-T^2 segmentation (paper 003, IV-A/B)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lfdkit.base import Model
from lfdkit.errors import DataError, InvalidArgument

__all__ = ["PostureSpace", "fit_key_poses", "KeyPoses", "segment_trajectory"]


class PostureSpace(Model):
    """PCA of flattened marker poses (T, 3J) -> (T, d); ``d`` an int or a variance fraction in (0, 1)."""

    def __init__(self, d: int | float = 0.95) -> None:
        self.d = d

    def fit(self, Y: np.ndarray) -> PostureSpace:
        from sklearn.decomposition import PCA

        Y = np.asarray(Y, float)
        if Y.ndim != 2 or len(Y) < 3:
            raise DataError(f"a posture space needs at least 3 poses (T, D), got {Y.shape}")
        d = self.d
        if isinstance(d, float) and not 0 < d < 1:
            raise InvalidArgument(f"posture-space dimension must be an int or a fraction in (0, 1), got {d}")
        if isinstance(d, int):
            d = min(d, Y.shape[1], len(Y) - 1)
        self._forget()
        pca = PCA(d, svd_solver="full").fit(Y)
        self.mean_, self.components_ = pca.mean_, pca.components_
        self.explained_ = float(pca.explained_variance_ratio_.sum())
        return self

    @property
    def dim(self) -> int:
        return int(self.components_.shape[0])

    def transform(self, Y: np.ndarray) -> np.ndarray:
        return (np.asarray(Y, float) - self.mean_) @ self.components_.T

    def inverse(self, Z: np.ndarray) -> np.ndarray:
        return np.asarray(Z, float) @ self.components_ + self.mean_

    def to_state(self) -> tuple[dict[str, np.ndarray], dict]:
        self._check_is_fitted()
        return {"mean": self.mean_, "components": self.components_, "explained": np.array(self.explained_)}, {}

    @classmethod
    def from_state(cls, s: dict[str, np.ndarray], meta: dict | None = None) -> PostureSpace:
        # files without parameters (lfdkit 0.1): the fitted dimension stands for d
        p = cls._from_params(meta) if meta and "params" in meta else cls(int(s["components"].shape[0]))
        p.mean_, p.components_, p.explained_ = s["mean"], s["components"], float(s["explained"])
        return p


@dataclass
class KeyPoses:
    """A fitted GMM: means (K, d), precision Cholesky factors (K, d, d), log weights (K,)."""

    means: np.ndarray
    prec_chol: np.ndarray
    log_weights: np.ndarray
    bic: dict[int, float]

    @property
    def k(self) -> int:
        return len(self.means)

    def log_prob(self, Z: np.ndarray) -> np.ndarray:
        """(M, d) -> (M, K) weighted component log densities (up to a shared constant).

        Own numpy code instead of ``GaussianMixture.predict``: one pose per runtime step, where
        scikit-learn's input validation costs more than the arithmetic."""
        Z = np.atleast_2d(Z)
        diff = Z[:, None, :] - self.means[None]  # (M, K, d)
        y = np.einsum("mkd,kde->mke", diff, self.prec_chol)
        logdet = np.log(np.abs(np.diagonal(self.prec_chol, axis1=1, axis2=2))).sum(1)
        return -0.5 * np.sum(y * y, 2) + logdet + self.log_weights

    def assign(self, Z: np.ndarray) -> np.ndarray:
        """Index of the most likely key pose per pose (paper Eq. 3), shape (M,)."""
        return np.argmax(self.log_prob(Z), axis=1)


def fit_key_poses(Z: np.ndarray, k: int | None = None, k_range: tuple[int, int] = (2, 20), seed: int = 0) -> KeyPoses:
    """GMM key poses of posture-space points (T, d); K given, or chosen by BIC over ``k_range``."""
    from sklearn.mixture import GaussianMixture

    Z = np.asarray(Z, float)
    ks = [k] if k is not None else list(range(k_range[0], min(k_range[1], len(Z) // 5) + 1))
    if not ks or ks[0] < 1:
        raise DataError(f"too few poses ({len(Z)}) for key-pose extraction")
    best, bic = None, {}
    for kk in ks:
        g = GaussianMixture(kk, covariance_type="full", reg_covar=1e-4, random_state=seed, n_init=2).fit(Z)
        bic[kk] = float(g.bic(Z))
        if best is None or bic[kk] < bic[best.n_components]:
            best = g
    return KeyPoses(best.means_, best.precisions_cholesky_, np.log(best.weights_), bic)


def segment_trajectory(Z: np.ndarray, *, min_len: int = 10, quantile: float = 0.999) -> np.ndarray:
    """Split a posture-space trajectory (T, d) into segments by Hotelling's T^2.

    A segment grows while each next point is consistent with it: T^2 of the point under the
    segment's mean and covariance below the chi^2_d ``quantile``; segments are at least ``min_len``
    long. Returns the segment start indices (M,), first 0.
    """
    from scipy.stats import chi2

    Z = np.asarray(Z, float)
    T, d = Z.shape
    tau = float(chi2.ppf(quantile, d))
    scale = np.var(Z, axis=0).mean() + 1e-12
    starts = [0]
    r = 0
    for t in range(min_len, T):
        if t - r < min_len:
            continue
        S = Z[r:t]
        mu = S.mean(0)
        C = np.cov(S.T) + 1e-3 * scale * np.eye(d)
        diff = Z[t] - mu
        t2 = float(diff @ np.linalg.solve(C, diff))
        if t2 > tau and T - t >= min_len:
            starts.append(t)
            r = t
    return np.array(starts, dtype=int)
