"""Gaussian-process latent variable models: GPLVM and the shared, scaled GPLVM of GPCCA.

Model (Lawrence 2005; shared and scaled as in Ek et al. / Grochow et al.): latent points
``X`` (N, Q) generate each observation space ``s`` through a GP with kernel ``k_s`` and noise
``sigma_s^2``, independently per output dimension::

    p(Y_s | X) = prod_d N(w_sd y_sd | 0, K_s(X, X) + sigma_s^2 I) * |W_s|^N

``W_s = diag(w_s)`` are per-dimension scales (only when ``scaled``; then the RBF variance is fixed
to 1 because the overall scale of ``W`` and of the kernel are not separately identifiable).
``X`` and all hyperparameters are maximum-likelihood estimates found by L-BFGS on exact analytic
gradients. ``log_likelihood_`` is ``sum_s ln p(Y_s | X, theta_s)`` on the normalised data, the
same quantity as GPy's ``GPLVM.log_likelihood()`` for one unscaled space.

Shapes: ``Y`` (N, D) observations, ``X`` (N, Q) latent points, predictions (M, D) with one
variance (M,) per point (the GP variance is shared by the output dimensions).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from lfdkit.base import Model, nest, unnest
from lfdkit.errors import DataError, InvalidArgument
from lfdkit.latent._linalg import cho_solve, gp_objective, single_blas_thread
from lfdkit.latent.kernels import RBF, Kernel, Sum, kernel_from_dict, make_kernel

__all__ = ["GPLVM", "SharedGPLVM", "check_observations", "check_back_constraint"]

_NOISE_BOUNDS = (np.log(1e-6), np.log(10.0))


def check_observations(Y: np.ndarray, name: str = "Y", min_rows: int = 2, constant_ok: bool = False) -> np.ndarray:
    """Validate an observation matrix: 2-D, finite, enough rows, no constant columns (``constant_ok``: some
    constant columns are fine, not all of them)."""
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2:
        raise DataError(f"{name} must be a 2-D array (N, D), got shape {Y.shape}")
    if Y.shape[0] < min_rows:
        raise DataError(f"{name} has {Y.shape[0]} rows; need at least {min_rows}")
    bad = ~np.isfinite(Y)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise DataError(f"{name} has a non-finite value at row {r}, column {c}")
    const = np.flatnonzero(Y.std(axis=0) < 1e-12)
    if constant_ok and const.size < Y.shape[1]:
        return Y
    if const.size:
        raise DataError(
            f"{name} has zero-variance column(s) {const.tolist()[:10]}: drop constant columns before fitting"
        )
    return Y


def check_back_constraint(value: float | None) -> float | None:
    """A back-constraint lengthscale: ``None`` or a positive number (else :class:`InvalidArgument`)."""
    if value is not None and not float(value) > 0:
        raise InvalidArgument(f"back_constraint must be a positive lengthscale or None, got {value!r}")
    return None if value is None else float(value)


@dataclass
class _Space:
    """One observation space. ``mean``, ``std``, ``log_w`` and ``Yn`` cover the modelled (non-constant)
    columns ``keep`` of the D given; the constant ones are predicted at their value ``const``."""

    kernel: Kernel
    log_noise: float
    log_w: np.ndarray | None  # scaled spaces only
    mean: np.ndarray
    std: np.ndarray
    Yn: np.ndarray  # normalised observations, (N, kept columns)
    keep: np.ndarray | None = None  # (D,) bool, None = every column
    const: np.ndarray | None = None  # (D,) the columns' values where not kept

    @property
    def n_dims(self) -> int:
        """D, the number of columns the space was given (constant ones included)."""
        return self.Yn.shape[1] if self.keep is None else int(self.keep.size)

    def modelled(self, Y: np.ndarray) -> np.ndarray:
        """Rows (M, D) -> their modelled columns (M, kept)."""
        return Y if self.keep is None else Y[:, self.keep]

    def full(self, Ym: np.ndarray) -> np.ndarray:
        """Modelled columns (M, kept) -> rows (M, D) with the constant columns filled in."""
        if self.keep is None:
            return Ym
        out = np.tile(self.const, (len(Ym), 1))
        out[:, self.keep] = Ym
        return out


class SharedGPLVM(Model):
    """One latent space shared by several observation spaces (paper 000's GPCCA when there are two).

    Parameters
    ----------
    latent_dim : Q
    kernel : "rbf", "linear" or "rbf+linear" (each with a bias term), or a ``Kernel`` instance (copied
        for every space; its frozen parameters stay frozen)
    ard : one lengthscale per latent dimension
    scaled : learn per-dimension scales W for every space
    max_iter : L-BFGS iterations of a direct fit, or of the coarsest level of a multiscale fit
    noise_init : initial noise variance (normalised units)
    seed : random state for the (rare) random parts: padding latent dimensions beyond the data's rank
    tol : relative tolerance on the objective for stopping
    schedule : ``"multiscale"`` or ``"direct"``. Direct optimises all points from the PCA
        initialisation (GPy's procedure). Multiscale first fits an evenly spaced subset of about
        ``min_points`` rows (to ``coarse_tol``), then doubles the subset level by level: the new rows are
        placed by projecting them into the previous level's model, and every level refines all
        points and hyperparameters for ``refine_iter`` iterations. The model and its likelihood are
        the same; multiscale reaches better optima in a fraction of the evaluations at O(N^3) cost.
    min_points, refine_iter : multiscale settings
    final_iter, final_gain : the finest level may continue past ``refine_iter`` (in rounds of ``refine_iter``,
        up to ``final_iter`` in all) while a round gains more than ``final_gain`` x |log-likelihood|; for large
        N, where 50 iterations leave that level short of its optimum (docs/latent.md). Default: no rounds
    level_ratio : the factor between successive multiscale subset sizes (2: doubling)
    back_constraint : ``None`` (free latent points) or the lengthscale ``l`` of a back-constraint
        (Lawrence & Quinonero-Candela 2006): the latent points are a kernel regression of space 0's
        observations, ``x_n = sum_m a_m exp(-|y_n - y_m|^2 / (2 l^2 D))`` on the standardised data (D its
        dimension), and the weights ``a`` are optimised instead of ``X`` (through the kernel matrix's leading
        eigenvectors, for conditioning). Similar observations then get
        similar latent points (a free GPLVM may place them apart), and :meth:`project` of space 0 starts from
        the back-mapping. The fit is direct (no multiscale levels).
    n_restarts : the coarsest level (or the direct fit) starts from up to 3 noise levels
        (``noise_init`` x 1, 0.3, 0.1; default the first two); GPLVM likelihoods have many
        local optima and the noise level decides which basin the optimiser falls into
    compare_rows : a multiscale fit carries every start through the levels and keeps the best likelihood at
        the first level of at least this many rows (at the latest the one before the finest; 0: the coarsest).
        Compared on a few dozen rows the better start often ends in the worse basin; chosen on recordings
        outside the GPy benchmark's subjects, at no extra time (docs/latent.md)
    coarse_tol : relative tolerance of the coarsest multiscale level's fits (``tol`` for every other fit): every
        finer level refines them, and a loose stop there saves most of a fit's evaluations without a worse
        optimum on those recordings (docs/latent.md)
    """

    def __init__(
        self,
        latent_dim: int = 2,
        *,
        kernel: str = "rbf",
        ard: bool = True,
        scaled: bool = True,
        max_iter: int = 1000,
        noise_init: float = 1.0,
        seed: int = 0,
        tol: float = 1e-9,
        schedule: str = "multiscale",
        min_points: int = 48,
        refine_iter: int = 50,
        n_restarts: int = 2,
        back_constraint: float | None = None,
        final_iter: int | None = None,
        level_ratio: float = 2.0,
        final_gain: float = 2e-3,
        compare_rows: int = 100,
        coarse_tol: float = 0.1,
    ) -> None:
        check_back_constraint(back_constraint)  # stored as given (scikit-learn's clone compares by identity)
        self.back_constraint = back_constraint
        self.latent_dim = latent_dim
        self.kernel = kernel
        self.ard = ard
        self.scaled = scaled
        self.max_iter = max_iter
        self.noise_init = noise_init
        self.seed = seed
        self.tol = tol
        self.schedule = schedule
        self.min_points = min_points
        self.refine_iter = refine_iter
        self.final_iter = final_iter
        self.level_ratio = level_ratio
        self.final_gain = final_gain
        self.n_restarts = n_restarts
        self.compare_rows = compare_rows
        self.coarse_tol = coarse_tol

    # ------------------------------------------------------------------ fitting
    def _init_spaces(self, Ys: list[np.ndarray]) -> None:
        Q = self.latent_dim
        if not isinstance(Q, (int, np.integer)) or Q < 1:
            raise InvalidArgument(f"latent_dim must be a positive integer, got {Q!r}")
        Ys = [check_observations(Y, f"space {i}", min_rows=Q + 1, constant_ok=True) for i, Y in enumerate(Ys)]
        N = Ys[0].shape[0]
        for i, Y in enumerate(Ys[1:], start=1):
            if Y.shape[0] != N:
                raise DataError(f"all spaces need the same number of rows: space 0 has {N}, space {i} has {Y.shape[0]}")
        self.spaces_: list[_Space] = []
        for Y in Ys:
            varies = Y.std(0) >= 1e-12  # constant columns (a fixed finger, a locked joint) carry no information
            keep = None if varies.all() else varies
            Ym = Y if keep is None else Y[:, keep]
            mu, sd = Ym.mean(0), Ym.std(0)
            self.spaces_.append(
                _Space(
                    self._fresh_kernel(),
                    float(np.log(self.noise_init)),
                    np.zeros(Ym.shape[1]) if self.scaled else None,
                    mu,
                    sd,
                    (Ym - mu) / sd,
                    keep,
                    None if keep is None else np.where(keep, 0.0, Y[0]),
                )
            )

    def _fresh_kernel(self) -> Kernel:
        """The initial kernel of a space; scaled spaces fix the RBF variance (W carries the scale)."""
        if isinstance(self.kernel, Kernel):
            return self.kernel.copy()
        if isinstance(self.kernel, dict):  # a Kernel instance as saved in a model file
            return kernel_from_dict(self.kernel)
        k = make_kernel(self.kernel, self.latent_dim, ard=self.ard)
        if self.scaled:
            rbf = k.part(RBF) if isinstance(k, Sum) else k
            if isinstance(rbf, RBF):
                rbf.fixed = ("variance",)
        return k

    def _pca_init(self) -> np.ndarray:
        Z = np.concatenate([s.Yn / np.sqrt(s.Yn.shape[1]) for s in self.spaces_], axis=1)
        U, S, _ = np.linalg.svd(Z - Z.mean(0), full_matrices=False)
        Q = self.latent_dim
        X = U[:, :Q] * S[:Q]
        if X.shape[1] < Q:  # fewer data dimensions than latent ones
            rng = np.random.default_rng(self.seed)
            X = np.concatenate([X, rng.normal(0, 1e-3, (X.shape[0], Q - X.shape[1]))], axis=1)
        for q in range(Q):  # deterministic sign: largest-magnitude entry positive
            if X[np.argmax(np.abs(X[:, q])), q] < 0:
                X[:, q] = -X[:, q]
        X = X - X.mean(0)
        return X / np.where(X.std(0) > 0, X.std(0), 1.0)

    def _back_kernel(self, Yn: np.ndarray, Ytr: np.ndarray) -> np.ndarray:
        """Back-constraint kernel between standardised observations (M, D) and the training ones (N, D).

        Mathematically ``RBF(D, 1, back_constraint * sqrt(D)).K``; kept in this form because the benchmark's
        figures were measured with it and the back-constrained fit is sensitive to rounding: with RBF.K (which
        scales before taking distances) the JACO hyperspace lands in another optimum (docs/hyperspace.md)."""
        d2 = np.sum(Yn**2, 1)[:, None] + np.sum(Ytr**2, 1)[None] - 2.0 * Yn @ Ytr.T
        return np.exp(-np.maximum(d2, 0.0) / (2.0 * self.back_constraint**2 * Ytr.shape[1]))

    def _init_back_constraint(self) -> None:
        """X = Kb A, parameterised on Kb's leading eigenvectors (X = U sqrt(lam) B, A = U B / sqrt(lam)): the
        same latent points, but well conditioned (a smooth Kb has eigenvalues down to 1e-16)."""
        Yb = self.spaces_[0].Yn
        lam, U = np.linalg.eigh(self._back_kernel(Yb, Yb))
        keep = lam > 1e-8 * lam[-1]
        self._bc_U, self._bc_s = U[:, keep], np.sqrt(lam[keep])
        self._bc_Us = self._bc_U * self._bc_s

    def _pack(self, X: np.ndarray) -> np.ndarray:
        if self.back_constraint is not None:  # X -> the coefficients B giving it (least squares)
            X = self._bc_U.T @ X / self._bc_s[:, None]
        parts = [X.ravel()]
        for s in self.spaces_:
            parts.append(s.kernel.log_params[s.kernel.free_mask])
            parts.append([s.log_noise])
            if s.log_w is not None:
                parts.append(s.log_w)
        return np.concatenate(parts)

    def _n_latent_params(self, N: int) -> int:
        return (self._bc_s.size if self.back_constraint is not None else N) * self.latent_dim

    def _bounds(self, N: int) -> list[tuple[float | None, float | None]]:
        b: list[tuple[float | None, float | None]] = [(None, None)] * self._n_latent_params(N)
        for s in self.spaces_:
            b += [(-12.0, 12.0)] * int(s.kernel.free_mask.sum())
            b.append(_NOISE_BOUNDS)
            if s.log_w is not None:
                b += [(-10.0, 10.0)] * s.log_w.size
        return b

    def _unpack(self, theta: np.ndarray, N: int) -> np.ndarray:
        Q = self.latent_dim
        i = self._n_latent_params(N)
        X = theta[:i].reshape(-1, Q)
        if self.back_constraint is not None:
            X = self._bc_Us @ X
        for s in self.spaces_:
            m = s.kernel.free_mask
            lp = s.kernel.log_params
            lp[m] = theta[i : i + m.sum()]
            s.kernel.log_params = lp
            i += int(m.sum())
            s.log_noise = float(theta[i])
            i += 1
            if s.log_w is not None:
                s.log_w = theta[i : i + s.log_w.size].copy()
                i += s.log_w.size
        return X

    def _objective(self, theta: np.ndarray, N: int) -> tuple[float, np.ndarray]:
        X = self._unpack(theta, N)
        total = 0.0
        gX = np.zeros_like(X)
        g_rest = []
        for s in self.spaces_:
            Kf, parts = s.kernel.K_parts(X)
            w = None if s.log_w is None else np.exp(s.log_w)
            nll, dK, g_logw, _ = gp_objective(Kf, s.Yn, w, np.exp(s.log_noise))
            total += nll
            gk, gx, _ = s.kernel.grads(X, None, dK, parts)
            gX += gx
            g_rest.append(gk[s.kernel.free_mask])
            g_rest.append([np.exp(s.log_noise) * np.trace(dK)])  # d/dlog noise
            if g_logw is not None:
                g_rest.append(g_logw)
        if self.back_constraint is not None:
            gX = self._bc_Us.T @ gX
        return total, np.concatenate([gX.ravel()] + [np.asarray(g, float) for g in g_rest])

    def fit(self, Ys: list[np.ndarray], X_init: np.ndarray | None = None) -> SharedGPLVM:
        """Fit the latent points and hyperparameters to observation spaces ``Ys`` (each (N, D_s))."""
        if isinstance(Ys, np.ndarray):
            raise InvalidArgument("SharedGPLVM.fit takes a list of observation arrays, one per space")
        if self.schedule not in ("multiscale", "direct"):
            raise InvalidArgument(f"schedule must be 'multiscale' or 'direct', got {self.schedule!r}")
        self._forget()
        t0 = time.perf_counter()
        Ys = list(Ys)
        self._init_spaces(Ys)
        Ys = [np.asarray(Y, float) for Y in Ys]
        N = self.spaces_[0].Yn.shape[0]
        self.n_fev_ = 0
        if self.back_constraint is not None:
            self._init_back_constraint()
        if X_init is not None:
            X0 = np.asarray(X_init, float).copy()
            if X0.shape != (N, self.latent_dim):
                raise DataError(f"X_init must have shape {(N, self.latent_dim)}, got {X0.shape}")
            self._optimize(X0, self.max_iter)
        elif self.schedule == "direct" or N < 2 * self.min_points or self.back_constraint is not None:
            self._optimize_restarts()
        else:
            self._fit_multiscale(Ys, N, t0)
        self._refresh()
        self.fit_time_ = time.perf_counter() - t0
        return self

    def _refine_final(self, X0: np.ndarray, t0: float) -> None:
        """The finest level: ``refine_iter`` iterations, then (when ``final_iter`` > ``refine_iter``) more in
        rounds of ``refine_iter`` while a round still gains more than ``final_gain`` x |log-likelihood|, up to
        ``final_iter`` in all. On the CMU walks 50 iterations leave the finest level of a large fit short of its
        optimum; the rounds recover it where it matters and stop early where it does not (docs/latent.md).
        The default (``final_iter=None``) is ``refine_iter`` alone, so every system's figures are unchanged."""
        budget = self.final_iter if self.final_iter is not None else self.refine_iter
        done = min(self.refine_iter, budget)
        self._optimize(X0, done, trace_from=t0)
        trace = list(self.trace_)
        while done < budget:
            before = self.log_likelihood_
            step = min(self.refine_iter, budget - done)
            self._optimize(self.X_, step, trace_from=t0)
            trace += self.trace_
            done += step
            if self.log_likelihood_ - before <= self.final_gain * abs(self.log_likelihood_):
                break
        self.trace_ = trace

    def _fit_multiscale(self, Ys: list[np.ndarray], N: int, t0: float) -> None:
        """Levels of evenly spaced rows, doubling up to all N. The coarsest level is fitted from each
        noise-level start (:attr:`n_restarts`); every start is carried through the levels below
        ``compare_rows`` rows and the best likelihood kept at the first level with at least that many
        (at the latest the level before the finest), so starts are compared on more than a few dozen rows."""
        sizes = [N]
        r = float(self.level_ratio)
        while int(sizes[0] / r) >= self.min_points:
            sizes.insert(0, int(sizes[0] / r))
        compare = next((i for i, n in enumerate(sizes) if n >= self.compare_rows), len(sizes) - 1)
        compare = min(compare, len(sizes) - 2)
        cands: list[tuple[SharedGPLVM, np.ndarray]] = []
        for level, n in enumerate(sizes):
            rows = np.linspace(0, N - 1, n).round().astype(int)
            if level == 0:
                for f in self._noise_starts():
                    m = self._clone_settings()
                    m._init_spaces([Y[rows] for Y in Ys])
                    m.tol = self.coarse_tol  # refined by every finer level: stop it early
                    m._fit_from_pca(f)
                    cands.append((m, rows))
            else:
                cands = [(self._next_level(prev, prev_rows, rows, Ys, t0), rows) for prev, prev_rows in cands]
            self.n_fev_ += sum(m.n_fev_ for m, _ in cands if m is not self)  # each level's own clone
            if level == compare:  # at the latest the level before the finest: one start reaches ``self``
                cands = [max(cands, key=lambda c: c[0].log_likelihood_)]
        self.levels_ = sizes

    def _next_level(
        self, prev: SharedGPLVM, prev_rows: np.ndarray, rows: np.ndarray, Ys: list[np.ndarray], t0: float
    ) -> SharedGPLVM:
        """The level of ``rows`` from the fitted coarser level ``prev``: old rows keep their latent points,
        new rows are projected into ``prev``, hyperparameters are carried over; then refined (the finest
        level, ``self``, by :meth:`_refine_final`)."""
        n = rows.size
        m = self if n == self.spaces_[0].Yn.shape[0] else self._clone_settings()
        if m is not self:
            m._init_spaces([Y[rows] for Y in Ys])
        X0 = np.empty((n, self.latent_dim))
        old = np.isin(rows, prev_rows)
        X0[old] = prev.X_[np.searchsorted(prev_rows, rows[old])]
        with single_blas_thread():
            X0[~old] = prev.project(Ys[0][rows[~old]], 0, max_iter=50)
        for dst, src in zip(m.spaces_, prev.spaces_, strict=True):
            dst.kernel = src.kernel.copy()
            dst.log_noise = src.log_noise
            if src.log_w is not None:
                dst.log_w = src.log_w.copy()
        if m is self:
            self._refine_final(X0, t0)
        else:
            m._optimize(X0, self.refine_iter)
        return m

    def _clone_settings(self) -> SharedGPLVM:
        m = type(self).__new__(type(self))
        m.__dict__.update({k: v for k, v in self.__dict__.items() if not k.endswith("_")})
        m.n_fev_ = 0
        return m

    def _noise_starts(self) -> tuple[float, ...]:
        """The initial noise variances tried: ``noise_init`` x (1, 0.3, 0.1), the first ``n_restarts``."""
        return tuple(self.noise_init * f for f in (1.0, 0.3, 0.1)[: max(1, int(self.n_restarts))])

    def _fit_from_pca(self, noise: float) -> None:
        """A fresh kernel, noise variance ``noise``, unit scales; L-BFGS from the PCA initialisation."""
        for s in self.spaces_:
            s.kernel = self._fresh_kernel()
            s.log_noise = float(np.log(noise))
            if s.log_w is not None:
                s.log_w = np.zeros_like(s.log_w)
        self._optimize(self._pca_init(), self.max_iter)

    def _optimize_restarts(self) -> None:
        """Fit from the PCA initialisation at each noise-level start; keep the best likelihood."""
        best = None
        for noise in self._noise_starts():
            self._fit_from_pca(noise)
            if best is None or self.log_likelihood_ > best[0]:
                best = (
                    self.log_likelihood_,
                    (self.X_.copy(), getattr(self, "A_", None)),
                    [(s.kernel.copy(), s.log_noise, None if s.log_w is None else s.log_w.copy()) for s in self.spaces_],
                )
        _, (self.X_, self.A_), states = best
        for s, (k, ln, lw) in zip(self.spaces_, states, strict=True):
            s.kernel, s.log_noise, s.log_w = k, ln, lw
        self._refresh()

    def _optimize(self, X0: np.ndarray, max_iter: int, trace_from: float | None = None) -> None:
        """L-BFGS from X0; with ``trace_from`` (a perf_counter time) records ``trace_``: (seconds since then,
        log-likelihood) of every evaluation, for time-to-quality comparisons."""
        N = X0.shape[0]
        fun = self._objective
        if trace_from is not None:
            self.trace_ = []

            def fun(theta: np.ndarray, n: int) -> tuple[float, np.ndarray]:
                f, g = self._objective(theta, n)
                self.trace_.append((time.perf_counter() - trace_from, -f))
                return f, g

        with single_blas_thread():
            res = minimize(
                fun,
                self._pack(X0),
                args=(N,),
                jac=True,
                method="L-BFGS-B",
                bounds=self._bounds(N),
                options={
                    "maxiter": max_iter,
                    "maxfun": 2 * max_iter + 20,
                    "ftol": self.tol,
                    "gtol": 1e-6,
                    "maxcor": 30,
                },
            )
        self.X_ = self._unpack(res.x, N).copy()
        if self.back_constraint is not None:  # the weights of x* = k_b(y*, Y) A
            self.A_ = self._bc_U @ (
                res.x[: self._n_latent_params(N)].reshape(-1, self.latent_dim) / self._bc_s[:, None]
            )
        self.n_iter_ = int(res.nit)
        self.n_fev_ = getattr(self, "n_fev_", 0) + int(res.nfev)
        self.converged_ = bool(res.success)
        self._refresh()

    def _refresh(self) -> None:
        """Recompute the per-space Cholesky factors and weights used by predictions."""
        total = 0.0
        self._caches = []
        for s in self.spaces_:
            w = None if s.log_w is None else np.exp(s.log_w)
            nll, _, _, cache = gp_objective(s.kernel.K(self.X_), s.Yn, w, np.exp(s.log_noise))
            total += nll
            self._caches.append(cache)
        self.log_likelihood_ = -float(total)

    # ------------------------------------------------------------------ prediction
    @property
    def n_spaces(self) -> int:
        return len(self.spaces_)

    def _check_fitted(self) -> None:
        if not hasattr(self, "X_"):
            raise InvalidArgument(f"{type(self).__name__} is not fitted: call fit() first")

    def _space(self, space: int) -> tuple[_Space, dict]:
        self._check_fitted()
        if not (0 <= space < self.n_spaces):
            raise InvalidArgument(f"space must be in 0..{self.n_spaces - 1}, got {space}")
        return self.spaces_[space], self._caches[space]

    def _latent(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.latent_dim:
            raise DataError(f"latent points must have {self.latent_dim} columns, got {X.shape[1]}")
        if not np.isfinite(X).all():
            raise DataError("latent points contain NaN or inf")
        return X

    def predict_normalized(self, X: np.ndarray, space: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Mean in the space's normalised, scaled units (M, D) and predictive variance (M,) incl. noise."""
        s, c = self._space(space)
        X = self._latent(X)
        Ks = s.kernel.K(X, self.X_)
        mean = Ks @ c["alpha"]
        v = cho_solve(c["L"], Ks.T)
        var = s.kernel.Kdiag(X) - np.einsum("mn,nm->m", Ks, v) + np.exp(s.log_noise)
        return mean, np.maximum(var, 1e-12)

    def predict(self, X: np.ndarray, space: int = 0, return_var: bool = True):
        """Predict observations at latent points.

        Returns
        -------
        mean : array, shape (M, D), original units of the space
        var : array, shape (M,), predictive variance in the space's normalised, scaled units
            (the quantity the certainty uses); only with ``return_var``
        """
        m, var = self.predict_normalized(X, space)
        mean = self._original_units(m, space)
        return (mean, var) if return_var else mean

    def _original_units(self, m: np.ndarray, space: int) -> np.ndarray:
        """A mean in the space's normalised, scaled units (M, D) -> original units (the inverse of _normalize)."""
        s, _ = self._space(space)
        w = 1.0 if s.log_w is None else np.exp(s.log_w)
        return s.full(m / w * s.std + s.mean)

    def manifold_distance(
        self, Y: np.ndarray, X: np.ndarray, space: int = 0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """How far observations Y (M, D) (original units) with latent points X (M, Q) lie from the training
        manifold: the predictive variance at X over the kernel's prior variance, noise removed (M,) in [0, 1]
        (0 on the training latents, 1 far from all), the root mean square over the dimensions of the
        decoding's miss in predictive standard deviations (M,), and the decoding itself (M, D) in original
        units (as :meth:`predict`'s mean, without predicting twice)."""
        s, _ = self._space(space)
        Yn = self._normalize(Y, space)
        if len(Yn) != len(np.atleast_2d(X)):
            raise DataError(f"{len(Yn)} observations but {len(np.atleast_2d(X))} latent points")
        mean, var = self.predict_normalized(X, space)
        prior = np.maximum(s.kernel.Kdiag(self._latent(X)), 1e-12)
        v = np.clip((var - np.exp(s.log_noise)) / prior, 0.0, 1.0)
        z = np.sqrt(np.mean((mean - Yn) ** 2, axis=1) / var)
        return v, z, self._original_units(mean, space)

    def certainty(self, X: np.ndarray) -> np.ndarray:
        """``1 / sum_s sigma_s^2(x)`` (paper 000: ``1 / (sigma_Y^2 + sigma_Z^2)``), shape (M,)."""
        return 1.0 / sum(self.predict_normalized(X, s)[1] for s in range(self.n_spaces))

    # ------------------------------------------------------------------ projection
    def _normalize(self, Y: np.ndarray, space: int) -> np.ndarray:
        s, _ = self._space(space)
        Y = np.atleast_2d(np.asarray(Y, dtype=float))
        if Y.shape[1] != s.n_dims:
            raise DataError(f"space {space} has {s.n_dims} dimensions, got {Y.shape[1]}")
        if not np.isfinite(Y).all():
            raise DataError("observations contain NaN or inf")
        Yn = (s.modelled(Y) - s.mean) / s.std
        return Yn if s.log_w is None else Yn * np.exp(s.log_w)

    def project(
        self,
        Y: np.ndarray,
        space: int = 0,
        *,
        X_init: np.ndarray | None = None,
        refine: bool = True,
        max_iter: int = 100,
    ) -> np.ndarray:
        """Latent points for new observations of one space, shape (M, Q).

        Each point starts from whichever explains its observation best (``ln N(y | mu(x), sigma^2(x) I)``)
        of the nearest training point, the inverse GP when one was fitted (:meth:`fit_inverse`; alone it
        averages across the branches of a multi-valued map) and, for space 0 of a back-constrained model,
        the back-mapping (alone it extrapolates poorly far from the training data: measured on the real
        CMU wave through a JACO hyperspace, ERROR_Traj 0.162 back-mapping only, 0.138 m the best start);
        then it is refined by maximising that likelihood.
        """
        Yw = self._normalize(Y, space)
        if X_init is not None:
            X0 = self._latent(X_init)
        else:
            s, c = self._space(space)
            Ytr = s.Yn if s.log_w is None else s.Yn * np.exp(s.log_w)
            d = np.sum(Yw**2, 1)[:, None] + np.sum(Ytr**2, 1)[None] - 2 * Yw @ Ytr.T
            starts = [self.X_[np.argmin(d, axis=1)]]
            if getattr(self, "inverse_", {}).get(space) is not None:
                starts.append(self.inverse_[space].predict(s.modelled(np.atleast_2d(np.asarray(Y, float)))))
            if self.back_constraint is not None and space == 0:
                Yn = Yw if s.log_w is None else Yw / np.exp(s.log_w)
                starts.append(self._back_kernel(Yn, s.Yn) @ self.A_)
            nll = np.array([self._point_nll(Yw, X, space) for X in starts])  # (starts, M)
            X0 = np.stack(starts)[np.argmin(nll, axis=0), np.arange(len(Yw))]
        if not refine:
            return X0
        return self._refine(Yw, X0, space, max_iter)

    def _point_nll(self, Yw: np.ndarray, X: np.ndarray, space: int) -> np.ndarray:
        """Per-point ``-ln N(y | mu(x), sigma^2(x) I)`` up to a constant, shape (M,)."""
        s, c = self._space(space)
        Ks = s.kernel.K(X, self.X_)
        mu = Ks @ c["alpha"]
        v = cho_solve(c["L"], Ks.T).T
        var = np.maximum(s.kernel.Kdiag(X) - np.sum(Ks * v, 1) + np.exp(s.log_noise), 1e-12)
        return 0.5 * Yw.shape[1] * np.log(var) + 0.5 * np.sum((Yw - mu) ** 2, 1) / var

    def _refine(self, Yw: np.ndarray, X0: np.ndarray, space: int, max_iter: int) -> np.ndarray:
        s, c = self._space(space)
        M, Q = X0.shape
        D = Yw.shape[1]
        noise = np.exp(s.log_noise)

        def f(x: np.ndarray) -> tuple[float, np.ndarray]:
            Xs = x.reshape(M, Q)
            Ks = s.kernel.K(Xs, self.X_)
            mu = Ks @ c["alpha"]
            v = cho_solve(c["L"], Ks.T).T  # (M, N) = K^-1 k*
            var = np.maximum(s.kernel.Kdiag(Xs) - np.sum(Ks * v, 1) + noise, 1e-12)
            r = Yw - mu
            rr = np.sum(r * r, 1)
            obj = 0.5 * D * np.log(var) + 0.5 * rr / var
            d_mu = -r / var[:, None]
            d_var = 0.5 * D / var - 0.5 * rr / var**2
            dKs = d_mu @ c["alpha"].T - 2.0 * d_var[:, None] * v
            _, gX, _ = s.kernel.grads(Xs, self.X_, dKs)
            _, gdiag = s.kernel.grads_diag(Xs, d_var)
            return float(obj.sum()), (gX + gdiag).ravel()

        res = minimize(f, X0.ravel(), jac=True, method="L-BFGS-B", options={"maxiter": max_iter})
        return res.x.reshape(M, Q)

    def observations(self, space: int = 0) -> np.ndarray:
        """The training observations of ``space`` (N, D) in original units, constant columns included."""
        s, _ = self._space(space)
        return s.full(s.Yn * s.std + s.mean)

    # ------------------------------------------------------------------ inverse GP
    def fit_inverse(self, space: int = 0, **gp_kwargs) -> SharedGPLVM:
        """Fit a GP regression from observations of ``space`` to the latent points (the "inverse" map)."""
        from lfdkit.latent.gp import GPRegression

        s, _ = self._space(space)
        Y = s.Yn * s.std + s.mean
        if not hasattr(self, "inverse_"):
            self.inverse_ = {}
        self.inverse_[space] = GPRegression(**gp_kwargs).fit(Y, self.X_)
        return self

    # ------------------------------------------------------------------ persistence
    def _params_for_file(self) -> dict:
        p = self.get_params()
        if isinstance(p["kernel"], Kernel):
            p["kernel"] = p["kernel"].to_dict()
        return p

    def to_state(self) -> tuple[dict[str, np.ndarray], dict]:
        self._check_fitted()
        arrays: dict[str, np.ndarray] = {"X": self.X_}
        if self.back_constraint is not None:
            arrays["A"] = self.A_
        meta_spaces = []
        for i, s in enumerate(self.spaces_):
            arrays[f"space{i}/Yn"] = s.Yn
            arrays[f"space{i}/mean"] = s.mean
            arrays[f"space{i}/std"] = s.std
            if s.log_w is not None:
                arrays[f"space{i}/log_w"] = s.log_w
            if s.keep is not None:
                arrays[f"space{i}/keep"], arrays[f"space{i}/const"] = s.keep, s.const
            meta_spaces.append({"kernel": s.kernel.to_dict(), "log_noise": s.log_noise})
        inv = {str(sp): nest(f"inverse{sp}", gp, arrays) for sp, gp in getattr(self, "inverse_", {}).items()}
        return arrays, {"spaces": meta_spaces, "inverse": inv, "log_likelihood": self.log_likelihood_}

    @classmethod
    def from_state(cls, arrays: dict[str, np.ndarray], meta: dict):
        from lfdkit.latent.gp import GPRegression

        m = cls._from_params(meta)
        m.X_ = arrays["X"]
        if m.back_constraint is not None:
            m.A_ = arrays["A"]
        m.spaces_ = []
        for i, ms in enumerate(meta["spaces"]):
            m.spaces_.append(
                _Space(
                    kernel_from_dict(ms["kernel"]),
                    float(ms["log_noise"]),
                    arrays.get(f"space{i}/log_w"),
                    arrays[f"space{i}/mean"],
                    arrays[f"space{i}/std"],
                    arrays[f"space{i}/Yn"],
                    arrays.get(f"space{i}/keep"),
                    arrays.get(f"space{i}/const"),
                )
            )
        m.inverse_ = {int(sp): unnest(GPRegression, f"inverse{sp}", arrays, im) for sp, im in meta.get("inverse", {}).items()}
        m._refresh()
        return m


class GPLVM(SharedGPLVM):
    """GPLVM of one observation space (Lawrence 2005), with PCA initialisation.

    ``GPLVM(latent_dim=2, kernel="rbf", ard=True, max_iter=1000, seed=0)``; ``fit(Y)`` with Y (N, D).
    Unscaled by default, so ``log_likelihood_`` matches GPy's ``GPLVM.log_likelihood()`` (RBF + Bias
    kernel, Gaussian noise) on the same normalised data.
    """

    def __init__(
        self,
        latent_dim: int = 2,
        *,
        kernel: str = "rbf",
        ard: bool = True,
        scaled: bool = False,
        max_iter: int = 1000,
        noise_init: float = 1.0,
        seed: int = 0,
        tol: float = 1e-9,
        schedule: str = "multiscale",
        min_points: int = 48,
        refine_iter: int = 50,
        n_restarts: int = 2,
        back_constraint: float | None = None,
        final_iter: int | None = None,
        level_ratio: float = 2.0,
        final_gain: float = 2e-3,
        compare_rows: int = 100,
        coarse_tol: float = 0.1,
    ) -> None:
        super().__init__(
            latent_dim,
            kernel=kernel,
            ard=ard,
            scaled=scaled,
            max_iter=max_iter,
            noise_init=noise_init,
            seed=seed,
            tol=tol,
            schedule=schedule,
            min_points=min_points,
            refine_iter=refine_iter,
            n_restarts=n_restarts,
            back_constraint=back_constraint,
            final_iter=final_iter,
            level_ratio=level_ratio,
            final_gain=final_gain,
            compare_rows=compare_rows,
            coarse_tol=coarse_tol,
        )

    def fit(self, Y: np.ndarray, X_init: np.ndarray | None = None) -> GPLVM:  # type: ignore[override]
        if isinstance(Y, (list, tuple)):
            raise InvalidArgument("GPLVM.fit takes one array (N, D); use SharedGPLVM for several spaces")
        return super().fit([Y], X_init)  # type: ignore[return-value]
