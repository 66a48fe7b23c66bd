"""Covariance functions with analytic gradients; hyperparameters are optimised in log space.

Every kernel maps inputs ``X`` (N, Q) and ``X2`` (M, Q) to a covariance (N, M) and, given the
gradient of an objective with respect to that covariance, returns the gradients with respect to
its log-hyperparameters and to both inputs (the GPLVM needs the input gradients).

* ``RBF``:  ``k(x, x') = s2 exp(-0.5 sum_q (x_q - x'_q)^2 / l_q^2)``; params ``[log s2, log l_1..l_Q]``
  (one shared lengthscale unless ``ard``).
* ``Linear``: ``k(x, x') = sum_q a_q x_q x'_q``; params ``[log a_q]``.
* ``Bias``: ``k(x, x') = b``; params ``[log b]``.
* ``White``: ``k(x, x') = w [x is x']``, only on the training covariance; params ``[log w]``.
* ``Sum``: ``k1 + k2 + ...`` (``k1 + k2`` builds one).

Parameters can be frozen (``fixed``): they keep their value and get a zero gradient.
"""

from __future__ import annotations

import numpy as np

__all__ = ["Kernel", "RBF", "Linear", "Bias", "White", "Sum", "make_kernel"]


class Kernel:
    """Base class: ``log_params`` is a 1-D array; subclasses implement ``K``, ``Kdiag`` and ``grads``."""

    names: list[str]

    def __init__(self, log_params: np.ndarray, fixed: tuple[str, ...] = ()) -> None:
        self.log_params = np.asarray(log_params, dtype=float).copy()
        self.fixed = tuple(fixed)

    # -- interface
    def K(self, X: np.ndarray, X2: np.ndarray | None = None) -> np.ndarray:
        raise NotImplementedError

    def Kdiag(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def K_parts(self, X: np.ndarray, X2: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The covariance and what ``grads(..., K=...)`` accepts to skip recomputing it."""
        K = self.K(X, X2)
        return K, K

    def grads(
        self, X: np.ndarray, X2: np.ndarray | None, dK: np.ndarray, K=None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Gradients of ``sum(dK * K(X, X2))`` w.r.t. (log-params, X, X2).

        With ``X2 is None`` the covariance is ``K(X, X)``, ``dK`` must be symmetric, and the input
        gradient includes both arguments; the third value is then None.
        """
        raise NotImplementedError

    def grads_diag(self, X: np.ndarray, dKdiag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradients of ``sum(dKdiag * Kdiag(X))`` w.r.t. (log-params, X)."""
        raise NotImplementedError

    # -- helpers
    @property
    def n_params(self) -> int:
        return self.log_params.size

    @property
    def free_mask(self) -> np.ndarray:
        return np.array([n not in self.fixed for n in self.names], dtype=bool)

    def _mask(self, g: np.ndarray) -> np.ndarray:
        if self.fixed:
            g = g * self.free_mask
        return g

    def params(self) -> dict[str, np.ndarray]:
        return {n: float(np.exp(v)) for n, v in zip(self.names, self.log_params, strict=True)}

    def to_dict(self) -> dict:
        return {
            "type": type(self).__name__,
            "log_params": self.log_params.tolist(),
            "fixed": list(self.fixed),
            **self._extra(),
        }

    def _extra(self) -> dict:
        return {}

    def __add__(self, other: Kernel) -> Sum:
        parts = (self.parts if isinstance(self, Sum) else [self]) + (other.parts if isinstance(other, Sum) else [other])
        return Sum(parts)

    def copy(self) -> Kernel:
        return kernel_from_dict(self.to_dict())


class RBF(Kernel):
    def __init__(
        self,
        input_dim: int,
        variance: float = 1.0,
        lengthscale: float | np.ndarray = 1.0,
        ard: bool = True,
        fixed: tuple[str, ...] = (),
    ) -> None:
        self.input_dim = int(input_dim)
        self.ard = bool(ard)
        nl = self.input_dim if ard else 1
        ls = np.broadcast_to(np.asarray(lengthscale, dtype=float), (nl,))
        self.names = ["variance"] + [f"lengthscale{q}" for q in range(nl)]
        super().__init__(np.log(np.concatenate([[variance], ls])), fixed)

    def _extra(self) -> dict:
        return {"input_dim": self.input_dim, "ard": self.ard}

    @property
    def variance(self) -> float:
        return float(np.exp(self.log_params[0]))

    @property
    def lengthscale(self) -> np.ndarray:
        ls = np.exp(self.log_params[1:])
        return ls if self.ard else np.full(self.input_dim, ls[0])

    def _scaled(self, X: np.ndarray) -> np.ndarray:
        return X / self.lengthscale

    def K(self, X: np.ndarray, X2: np.ndarray | None = None) -> np.ndarray:
        A = self._scaled(X)
        B = A if X2 is None else self._scaled(X2)
        r2 = np.sum(A * A, 1)[:, None] + np.sum(B * B, 1)[None, :] - 2.0 * (A @ B.T)
        np.maximum(r2, 0.0, out=r2)
        r2 *= -0.5
        np.exp(r2, out=r2)
        r2 *= self.variance
        return r2

    def Kdiag(self, X: np.ndarray) -> np.ndarray:
        return np.full(X.shape[0], self.variance)

    def grads(self, X, X2, dK, K=None):
        Kx = self.K(X, X2) if K is None else K
        G = dK * Kx
        ls = self.lengthscale
        sym = X2 is None
        B = X if sym else X2
        g = np.empty(self.n_params)
        g[0] = G.sum()  # d/dlog s2 of sum(dK * K) = sum(dK * K)
        # d/dlog l_q = sum(G * r2_q) where r2_q = (x_q - x'_q)^2 / l_q^2
        Gr = G.sum(1)
        Gc = Gr if sym else G.sum(0)
        # sum_ij G_ij (x_iq - x'_jq)^2 = sum_i Gr_i x_iq^2 + sum_j Gc_j x'_jq^2 - 2 x_q^T G x'_q
        GB = G @ B  # (N, Q)
        r2sum = Gr @ (X * X) + Gc @ (B * B) - 2.0 * np.sum(X * GB, 0)
        r2sum /= ls**2
        if self.ard:
            g[1:] = r2sum
        else:
            g[1] = r2sum.sum()
        # dK_ij/dx_iq = -K_ij (x_iq - x'_jq) / l_q^2
        dX = -(Gr[:, None] * X - GB) / ls**2
        if sym:
            return self._mask(g), 2.0 * dX, None
        dX2 = -(Gc[:, None] * B - G.T @ X) / ls**2
        return self._mask(g), dX, dX2

    def grads_diag(self, X, dKdiag):
        g = np.zeros(self.n_params)
        g[0] = self.variance * dKdiag.sum()
        return self._mask(g), np.zeros_like(X)


class Linear(Kernel):
    def __init__(self, input_dim: int, variances: float | np.ndarray = 1.0, fixed: tuple[str, ...] = ()) -> None:
        self.input_dim = int(input_dim)
        self.names = [f"variance{q}" for q in range(self.input_dim)]
        super().__init__(np.log(np.broadcast_to(np.asarray(variances, float), (self.input_dim,))), fixed)

    def _extra(self) -> dict:
        return {"input_dim": self.input_dim}

    def K(self, X, X2=None):
        a = np.exp(self.log_params)
        return (X * a) @ (X if X2 is None else X2).T

    def Kdiag(self, X):
        return (X * X) @ np.exp(self.log_params)

    def grads(self, X, X2, dK, K=None):
        a = np.exp(self.log_params)
        B = X if X2 is None else X2
        GB = dK @ B
        g = a * np.sum(X * GB, 0)
        if X2 is None:
            return self._mask(g), 2.0 * GB * a, None
        return self._mask(g), GB * a, (dK.T @ X) * a

    def grads_diag(self, X, dKdiag):
        a = np.exp(self.log_params)
        return self._mask(a * (dKdiag @ (X * X))), 2.0 * dKdiag[:, None] * X * a


class Bias(Kernel):
    def __init__(self, variance: float = np.exp(-2.0), fixed: tuple[str, ...] = ()) -> None:
        self.names = ["variance"]
        super().__init__(np.log([variance]), fixed)

    def K(self, X, X2=None):
        return np.full((X.shape[0], (X if X2 is None else X2).shape[0]), np.exp(self.log_params[0]))

    def Kdiag(self, X):
        return np.full(X.shape[0], np.exp(self.log_params[0]))

    def grads(self, X, X2, dK, K=None):
        g = np.array([np.exp(self.log_params[0]) * dK.sum()])
        return self._mask(g), np.zeros_like(X), None if X2 is None else np.zeros_like(X2)

    def grads_diag(self, X, dKdiag):
        return self._mask(np.array([np.exp(self.log_params[0]) * dKdiag.sum()])), np.zeros_like(X)


class White(Kernel):
    def __init__(self, variance: float = 1e-6, fixed: tuple[str, ...] = ()) -> None:
        self.names = ["variance"]
        super().__init__(np.log([variance]), fixed)

    def K(self, X, X2=None):
        if X2 is None:
            return np.eye(X.shape[0]) * np.exp(self.log_params[0])
        return np.zeros((X.shape[0], X2.shape[0]))

    def Kdiag(self, X):
        return np.full(X.shape[0], np.exp(self.log_params[0]))

    def grads(self, X, X2, dK, K=None):
        g = np.array([np.exp(self.log_params[0]) * np.trace(dK)]) if X2 is None else np.zeros(1)
        return self._mask(g), np.zeros_like(X), None if X2 is None else np.zeros_like(X2)

    def grads_diag(self, X, dKdiag):
        return self._mask(np.array([np.exp(self.log_params[0]) * dKdiag.sum()])), np.zeros_like(X)


class Sum(Kernel):
    def __init__(self, parts: list[Kernel]) -> None:
        self.parts = list(parts)
        self.names = [f"{type(p).__name__.lower()}{i}.{n}" for i, p in enumerate(self.parts) for n in p.names]
        self.fixed = ()

    @property
    def log_params(self) -> np.ndarray:  # type: ignore[override]
        return np.concatenate([p.log_params for p in self.parts])

    @log_params.setter
    def log_params(self, v: np.ndarray) -> None:
        i = 0
        for p in self.parts:
            p.log_params = np.asarray(v[i : i + p.n_params], dtype=float).copy()
            i += p.n_params

    @property
    def free_mask(self) -> np.ndarray:
        return np.concatenate([p.free_mask for p in self.parts])

    def K(self, X, X2=None):
        out = self.parts[0].K(X, X2)
        for p in self.parts[1:]:
            out = out + p.K(X, X2)
        return out

    def Kdiag(self, X):
        return sum(p.Kdiag(X) for p in self.parts)

    def K_parts(self, X: np.ndarray, X2: np.ndarray | None = None) -> tuple[np.ndarray, list[np.ndarray | None]]:
        """The covariance and its parts (pass the parts to ``grads`` to avoid recomputing them). A bias part is
        added as its scalar (its part is None: its gradient needs no matrix), in the parts' order, so the sum is
        the same to the last bit as adding its constant matrix."""
        parts = [None if isinstance(p, Bias) else p.K(X, X2) for p in self.parts]
        out = None
        for p, P in zip(self.parts, parts, strict=True):
            if out is None:
                out = P.copy() if P is not None else p.K(X, X2)
            else:
                out += P if P is not None else float(np.exp(p.log_params[0]))
        return out, parts

    def grads(self, X, X2, dK, K=None):
        gs, dX, dX2 = [], np.zeros_like(X), None if X2 is None else np.zeros_like(X2)
        for i, p in enumerate(self.parts):
            g, a, b = p.grads(X, X2, dK, None if K is None else K[i])
            gs.append(g)
            dX += a
            if b is not None:
                dX2 += b
        return np.concatenate(gs), dX, dX2

    def grads_diag(self, X, dKdiag):
        gs, dX = [], np.zeros_like(X)
        for p in self.parts:
            g, a = p.grads_diag(X, dKdiag)
            gs.append(g)
            dX += a
        return np.concatenate(gs), dX

    def to_dict(self) -> dict:
        return {"type": "Sum", "parts": [p.to_dict() for p in self.parts]}

    def part(self, cls: type) -> Kernel | None:
        return next((p for p in self.parts if isinstance(p, cls)), None)


def kernel_from_dict(d: dict) -> Kernel:
    t = d["type"]
    if t == "Sum":
        return Sum([kernel_from_dict(p) for p in d["parts"]])
    if t == "RBF":
        k = RBF(d["input_dim"], ard=d["ard"])
    elif t == "Linear":
        k = Linear(d["input_dim"])
    elif t == "Bias":
        k = Bias()
    elif t == "White":
        k = White()
    else:
        from lfdkit.errors import ModelFileError

        raise ModelFileError(f"unknown kernel type {t!r}")
    k.log_params = np.asarray(d["log_params"], dtype=float)
    k.fixed = tuple(d.get("fixed", ()))
    return k


def make_kernel(name: str, input_dim: int, *, ard: bool = True, bias: bool = True) -> Kernel:
    """``"rbf"`` (RBF [+ Bias]) or ``"linear"`` (Linear [+ Bias]) or ``"rbf+linear"``."""
    from lfdkit.errors import InvalidArgument

    parts: list[Kernel] = []
    for n in name.split("+"):
        if n == "rbf":
            parts.append(RBF(input_dim, ard=ard))
        elif n == "linear":
            parts.append(Linear(input_dim))
        else:
            raise InvalidArgument(f"unknown kernel {name!r}; valid: rbf, linear, rbf+linear")
    if bias:
        parts.append(Bias())
    return parts[0] if len(parts) == 1 else Sum(parts)
