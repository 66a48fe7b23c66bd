"""Exact GP regression with maximum-likelihood hyperparameters (the inverse map of GPCCA, the
sensorimotor forward model of the balance system).

``GPRegression().fit(X, Y)`` with inputs X (N, P) and targets Y (N, D); ``predict(Xs)`` returns the
mean (M, D) and, with ``return_var``, the variance (M,) in the targets' normalised units.
Inputs are standardised internally; targets are centred and scaled per column.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from lfdkit.base import Model
from lfdkit.errors import DataError, InvalidArgument
from lfdkit.latent._linalg import cho_solve, gp_objective, single_blas_thread
from lfdkit.latent.kernels import kernel_from_dict, make_kernel

__all__ = ["GPRegression"]


class GPRegression(Model):
    """GP regression; kernel ``"rbf"`` (ARD) + bias by default.

    Parameters
    ----------
    kernel : "rbf", "linear", "rbf+linear"
    ard : one lengthscale per input dimension
    max_iter : L-BFGS iterations for the hyperparameters
    noise_init : initial noise variance (normalised target units)
    optimize : fit hyperparameters (False keeps the initial ones)
    """

    def __init__(
        self,
        kernel: str = "rbf",
        *,
        ard: bool = True,
        max_iter: int = 200,
        noise_init: float = 0.01,
        optimize: bool = True,
        lengthscale_init: float | None = None,
    ) -> None:
        self.kernel = kernel
        self.ard = ard
        self.max_iter = max_iter
        self.noise_init = noise_init
        self.optimize = optimize
        self.lengthscale_init = lengthscale_init

    def fit(self, X: np.ndarray, Y: np.ndarray) -> GPRegression:
        X = np.asarray(X, float)
        Y = np.asarray(Y, float)
        if X.ndim != 2 or Y.ndim != 2 or X.shape[0] != Y.shape[0]:
            raise DataError(f"GPRegression needs X (N, P) and Y (N, D) with the same N; got {X.shape} and {Y.shape}")
        if X.shape[0] < 2:
            raise DataError("GPRegression needs at least 2 training points")
        if not (np.isfinite(X).all() and np.isfinite(Y).all()):
            raise DataError("GPRegression inputs contain NaN or inf")
        self._forget()
        self.x_mean_, self.x_std_ = X.mean(0), np.where(X.std(0) > 1e-12, X.std(0), 1.0)
        self.y_mean_, self.y_std_ = Y.mean(0), np.where(Y.std(0) > 1e-12, Y.std(0), 1.0)
        self.Xn_ = (X - self.x_mean_) / self.x_std_
        self.Yn_ = (Y - self.y_mean_) / self.y_std_
        P = X.shape[1]
        self.kernel_ = make_kernel(self.kernel, P, ard=self.ard)
        if self.lengthscale_init is not None:
            lp = self.kernel_.log_params
            lp[1 : 1 + (P if self.ard else 1)] = np.log(self.lengthscale_init)
            self.kernel_.log_params = lp
        self.log_noise_ = float(np.log(self.noise_init))
        if self.optimize:
            mask = self.kernel_.free_mask

            def f(theta: np.ndarray) -> tuple[float, np.ndarray]:
                lp = self.kernel_.log_params
                lp[mask] = theta[:-1]
                self.kernel_.log_params = lp
                Kf, parts = self.kernel_.K_parts(self.Xn_)
                nll, dK, _, _ = gp_objective(Kf, self.Yn_, noise=np.exp(theta[-1]))
                gk, _, _ = self.kernel_.grads(self.Xn_, None, dK, parts)
                return nll, np.concatenate([gk[mask], [np.exp(theta[-1]) * np.trace(dK)]])

            theta0 = np.concatenate([self.kernel_.log_params[mask], [self.log_noise_]])
            bounds = [(-12.0, 12.0)] * int(mask.sum()) + [(np.log(1e-8), np.log(10.0))]
            with single_blas_thread():
                res = minimize(
                    f, theta0, jac=True, method="L-BFGS-B", bounds=bounds, options={"maxiter": self.max_iter}
                )
            lp = self.kernel_.log_params
            lp[mask] = res.x[:-1]
            self.kernel_.log_params = lp
            self.log_noise_ = float(res.x[-1])
        self._refresh()
        return self

    def _refresh(self) -> None:
        nll, _, _, c = gp_objective(self.kernel_.K(self.Xn_), self.Yn_, noise=np.exp(self.log_noise_))
        self.L_, self.alpha_ = c["L"], c["alpha"]
        self.log_likelihood_ = -float(nll)

    def predict(self, X: np.ndarray, return_var: bool = False):
        """Mean (M, D) in target units; with ``return_var`` also the variance (M,) (normalised, with noise)."""
        if not hasattr(self, "alpha_"):
            raise InvalidArgument("GPRegression is not fitted: call fit() first")
        X = np.atleast_2d(np.asarray(X, float))
        if X.shape[1] != self.Xn_.shape[1]:
            raise DataError(f"expected inputs with {self.Xn_.shape[1]} columns, got {X.shape[1]}")
        Xn = (X - self.x_mean_) / self.x_std_
        Ks = self.kernel_.K(Xn, self.Xn_)
        mean = (Ks @ self.alpha_) * self.y_std_ + self.y_mean_
        if not return_var:
            return mean
        v = cho_solve(self.L_, Ks.T)
        var = self.kernel_.Kdiag(Xn) - np.einsum("mn,nm->m", Ks, v) + np.exp(self.log_noise_)
        return mean, np.maximum(var, 1e-12)

    def to_state(self) -> tuple[dict[str, np.ndarray], dict]:
        self._check_is_fitted()
        arrays = {k: getattr(self, k) for k in ("x_mean_", "x_std_", "y_mean_", "y_std_", "Xn_", "Yn_")}
        return arrays, {"kernel_state": self.kernel_.to_dict(), "log_noise": self.log_noise_}

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray], meta: dict) -> GPRegression:
        g = cls._from_params(meta)
        for k in ("x_mean_", "x_std_", "y_mean_", "y_std_", "Xn_", "Yn_"):
            setattr(g, k, arrays[k])
        g.kernel_ = kernel_from_dict(meta["kernel_state"])
        g.log_noise_ = float(meta["log_noise"])
        g._refresh()
        return g
