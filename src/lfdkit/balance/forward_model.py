"""The GP sensorimotor forward model of paper 002, III: P(s_t | s_{t-1}, a_t), learned from physics trials."""

from __future__ import annotations

import numpy as np

from lfdkit.errors import DataError
from lfdkit.latent.gp import GPRegression

__all__ = ["ForwardModel"]


class ForwardModel:
    """GP of the state change: (s_{t-1}, a_t) -> s_t - s_{t-1}, on at most ``max_points`` transitions."""

    def __init__(self, max_points: int = 400, seed: int = 0) -> None:
        self.max_points, self.rng = max_points, np.random.default_rng(seed)
        self.X: list[np.ndarray] = []
        self.Y: list[np.ndarray] = []

    def add(self, S: np.ndarray, A: np.ndarray) -> None:
        """One trial: states (T, ds) and the actions (T, d) that produced them (s_t from a_t)."""
        if len(S) < 2:
            return
        X, Y = np.hstack([S[:-1], A[1:]]), S[1:] - S[:-1]
        ok = np.all(np.isfinite(X), 1) & np.all(np.isfinite(Y), 1) & (np.abs(X).max(1) < 50.0)  # drop blow-ups
        if ok.sum() >= 2:
            self.X.append(X[ok])
            self.Y.append(Y[ok])

    def fit(self) -> ForwardModel:
        X, Y = np.concatenate(self.X), np.concatenate(self.Y)
        if len(X) > self.max_points:  # a random subset of every trial's transitions (seeded)
            keep = self.rng.choice(len(X), self.max_points, replace=False)
            X, Y = X[keep], Y[keep]
        try:
            self.gp_ = GPRegression(max_iter=40, noise_init=0.01).fit(X, Y)
        except DataError:  # ill-conditioned hyperparameters: fall back to fixed, well-conditioned ones
            self.gp_ = GPRegression(optimize=False, noise_init=0.1, lengthscale_init=1.0).fit(X, Y)
        return self

    def predict(self, S: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Next states (M, ds) and per-output standard deviations (M, ds) for states (M, ds), actions (M, d)."""
        mean, var = self.gp_.predict(np.hstack([S, A]), return_var=True)
        sd = np.sqrt(np.maximum(var, 1e-12))[:, None] * self.gp_.y_std_[None]
        return S + mean, sd

    def error(self, S: np.ndarray, A: np.ndarray) -> float:
        """RMS one-step prediction error on a held-out trial, per state dimension averaged."""
        pred, _ = self.predict(S[:-1], A[1:])
        return float(np.sqrt(np.mean((pred - S[1:]) ** 2)))
