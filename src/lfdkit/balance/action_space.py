"""The latent action space (Eq. 4-5): PCA of the kinematic covariance of the target poses."""

from __future__ import annotations

import numpy as np

from lfdkit.errors import DataError

__all__ = ["ActionSpace"]


class ActionSpace:
    """``q = mean + C a``: joint poses (T, n) <-> actions (T, d); ``C`` = the first d eigenvectors of the
    poses' covariance (Eq. 5). ``explained_`` is the variance fraction the d components cover."""

    def __init__(self, d: int = 4) -> None:
        self.d = int(d)

    def fit(self, Q: np.ndarray) -> ActionSpace:
        Q = np.asarray(Q, float)
        if Q.ndim != 2 or len(Q) < 3:
            raise DataError(f"an action space needs at least 3 poses (T, n), got {Q.shape}")
        self.mean_ = Q.mean(0)
        cov = np.cov((Q - self.mean_).T)  # Eq. 4
        w, V = np.linalg.eigh(cov)  # Eq. 5, ascending
        order = np.argsort(w)[::-1]
        w, V = np.maximum(w[order], 0.0), V[:, order]
        d = min(self.d, Q.shape[1])
        self.C_ = V[:, :d]  # (n, d)
        self.eigvals_ = w
        self.explained_ = float(w[:d].sum() / max(w.sum(), 1e-18))
        self.scale_ = np.sqrt(np.maximum(w[:d], 1e-12))  # std of each action coordinate over the demonstration
        return self

    def encode(self, Q: np.ndarray) -> np.ndarray:
        return (np.asarray(Q, float) - self.mean_) @ self.C_

    def decode(self, A: np.ndarray) -> np.ndarray:
        return np.asarray(A, float) @ self.C_.T + self.mean_
