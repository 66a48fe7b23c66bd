"""Fast prediction through shared GPLVMs with RBF + Bias kernels (the GPCCA control loop's hot path).

:class:`ComponentPredictor` wraps one fitted :class:`~lfdkit.latent.SharedGPLVM` (two spaces: space 0 the
input, space 1 the output) and its inverse GP: input rows -> latent points (inverse GP, then damped
Gauss-Newton steps, :func:`refine_latent`) -> both spaces' means and variances, in plain numpy.
:class:`BatchedPredictor` stacks several of them (padded to common sizes) so that one input row costs
about 15 numpy calls in total; it gives the same numbers as the components one by one (tested).

These are written here rather than taken from a GP library because a frame of the control loop has a
0.2 ms budget, where any library's per-call validation costs more than the arithmetic.
"""

from __future__ import annotations

import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.latent.gplvm import SharedGPLVM
from lfdkit.latent.kernels import RBF, Bias, Sum

__all__ = ["ComponentPredictor", "BatchedPredictor", "refine_latent", "lm_layout", "rbf_bias"]


def rbf_bias(kernel) -> tuple[float, np.ndarray, float]:
    """(variance, lengthscales, bias) of an RBF + Bias kernel."""
    if (
        isinstance(kernel, Sum)
        and len(kernel.parts) == 2
        and isinstance(kernel.parts[0], RBF)
        and isinstance(kernel.parts[1], Bias)
    ):
        r, b = kernel.parts
        return r.variance, r.lengthscale, float(np.exp(b.log_params[0]))
    raise InvalidArgument("the fast predictor needs RBF + Bias kernels")


def refine_latent(x: np.ndarray, h: np.ndarray, p: dict[str, np.ndarray], iters: int, damping: float) -> np.ndarray:
    """Levenberg-Marquardt steps towards ``argmin_x |W (h - mu_h(x))|^2`` (the human pose's ML latent point).

    x (B, Q) start (the inverse GP's estimate), h (B, D) human rows; ``p`` holds the human space's
    forward GP (:func:`_lm_layout`) with a leading axis of size B or 1. Each step solves
    ``(J^T J + damping I) dx = J^T r`` for the weighted residual r; the damping keeps a pose unlike the
    training poses near the inverse GP's answer instead of running off the data. This runs once per
    frame in the control loop, so the steps are taken in the units ``v = x / (sqrt(2) ls)`` where the
    RBF is ``exp(-|v - v_n|^2)`` (the same steps, fewer numpy calls).
    """
    B, Q = x.shape
    lam = 0.5 * damping * p["ls"] ** 2  # damping in v units, absorbing the factor 2 of d exp(-d^2)
    v = x / p["vs"]
    r0 = h * p["wsd"] - p["c0"]  # weighted observation minus the constant part of the mean
    G = np.empty((B, 1 + Q, p["VT"].shape[2]))
    for _ in range(iters):
        dz = v[:, :, None] - p["VT"]  # (B, Q, N)
        np.exp(-np.einsum("bqn,bqn->bn", dz, dz), out=G[:, 0])  # kernel row / variance
        np.multiply(G[:, :1], dz, out=G[:, 1:])
        M = G @ p["alpha"]  # row 0: weighted mean; rows 1..Q: -1/2 its derivatives in v, (B, 1 + Q, D)
        jt = M[:, 1:]
        A = jt @ np.swapaxes(jt, 1, 2)
        g = (jt @ (r0 - M[:, 0])[..., None])[..., 0]  # the step is -1/2 (A + diag(lam))^-1 g
        if Q == 2:  # closed form: np.linalg.solve costs as much as the rest of the iteration
            ad = A.diagonal(0, 1, 2) + lam
            off = A[:, 0, 1:]
            v = v - 0.5 * (ad[:, ::-1] * g - off * g[:, ::-1]) / (ad[:, :1] * ad[:, 1:] - off * off)
        else:
            v = v - 0.5 * np.linalg.solve(A + lam[:, :, None] * np.eye(Q), g[..., None])[..., 0]
    return v * p["vs"]


def lm_layout(
    X: np.ndarray,
    ls: np.ndarray,
    s2: np.ndarray,
    bias: np.ndarray,
    alpha: np.ndarray,
    mean: np.ndarray,
    wsd: np.ndarray,
) -> dict[str, np.ndarray]:
    """The human space's forward GP as :func:`_refine_latent` takes it, leading axis B.

    X (B, N, Q) latent points / lengthscales ls (B, Q); s2, bias (B,) RBF variance and bias; alpha
    (B, N, D) and mean (B, D) in original units; wsd (B, D) = scale W / std (0 on padded dimensions).
    """
    vs = np.sqrt(2.0) * ls
    return dict(
        VT=np.ascontiguousarray(np.swapaxes(X * (ls / vs)[:, None, :], 1, 2)),  # (B, Q, N)
        ls=ls,
        vs=vs,
        alpha=alpha * wsd[:, None, :] * s2[:, None, None],
        c0=(bias[:, None] * alpha.sum(1) + mean) * wsd,
        wsd=wsd,
    )


class ComponentPredictor:
    """One shared GPLVM over a group of human and robot columns, with a numpy fast path for one frame."""

    def __init__(
        self, name: str, hcols: np.ndarray, rcols: np.ndarray, model: SharedGPLVM, own: np.ndarray | None = None
    ) -> None:
        from lfdkit.latent._linalg import chol_inverse

        self.name, self.hcols, self.rcols, self.model = name, hcols, rcols, model
        # which of hcols are the segment's own DOFs (the rest are ancestors' DOFs it reads as input)
        self.own = np.ones(len(hcols), dtype=bool) if own is None else np.asarray(own, dtype=bool)
        inv = model.inverse_[0]
        s2, ls, b = rbf_bias(inv.kernel_)
        self.inv = dict(
            mu=inv.x_mean_,
            sd=inv.x_std_ * ls,
            X=inv.Xn_ / ls,
            s2=s2,
            b=b,
            alpha=inv.alpha_,
            ymu=inv.y_mean_,
            ysd=inv.y_std_,
            noise=float(np.exp(inv.log_noise_)),
            Kinv=chol_inverse(inv.L_),
        )
        self.fwd = []
        for sp, cache in zip(model.spaces_, model._caches, strict=True):
            s2, ls, b = rbf_bias(sp.kernel)
            w = 1.0 if sp.log_w is None else np.exp(sp.log_w)
            self.fwd.append(
                dict(
                    X=model.X_ / ls,
                    ls=ls,
                    s2=s2,
                    b=b,
                    alpha=cache["alpha"] / w * sp.std,
                    mean=sp.mean,
                    Kinv=chol_inverse(cache["L"]),
                    noise=float(np.exp(sp.log_noise)),
                    prior=s2 + b + float(np.exp(sp.log_noise)),
                )
            )
        self.prior_certainty = 1.0 / sum(f["prior"] for f in self.fwd)
        self.inv_prior = self.inv["s2"] + self.inv["b"] + self.inv["noise"]
        h = model.spaces_[0]
        f = self.fwd[0]
        wsd = (1.0 if h.log_w is None else np.exp(h.log_w)) / h.std
        self.lm = lm_layout(
            f["X"][None],
            f["ls"][None],
            np.array([f["s2"]]),
            np.array([f["b"]]),
            f["alpha"][None],
            f["mean"][None],
            wsd[None],
        )

    def latent(self, h: np.ndarray, refine_iter: int = 0, damping: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Latent points (M, Q) of human rows h (M, Dg) and the inverse GP's variance (M,).

        The inverse GP's estimate, then ``refine_iter`` damped Gauss-Newton steps on the human
        reconstruction error (:func:`_refine_latent`).
        """
        v = self.inv
        z = (h - v["mu"]) / v["sd"]
        d2 = np.sum(z * z, 1)[:, None] + np.sum(v["X"] ** 2, 1)[None] - 2 * z @ v["X"].T
        k = v["s2"] * np.exp(-0.5 * np.maximum(d2, 0)) + v["b"]
        x = (k @ v["alpha"]) * v["ysd"] + v["ymu"]
        var = v["s2"] + v["b"] + v["noise"] - np.sum((k @ v["Kinv"]) * k, 1)
        if refine_iter:
            x = refine_latent(x, h, self.lm, refine_iter, damping)
        return x, var

    def forward(self, x: np.ndarray, space: int) -> tuple[np.ndarray, np.ndarray]:
        f = self.fwd[space]
        z = x / f["ls"]
        d2 = np.sum(z * z, 1)[:, None] + np.sum(f["X"] ** 2, 1)[None] - 2 * z @ f["X"].T
        k = f["s2"] * np.exp(-0.5 * np.maximum(d2, 0)) + f["b"]
        mean = k @ f["alpha"] + f["mean"]
        var = f["prior"] - np.sum((k @ f["Kinv"]) * k, 1)
        return mean, np.maximum(var, 1e-12)


class BatchedPredictor:
    """All components stacked (padded to common sizes) so one frame costs a few numpy calls in total."""

    def __init__(self, comps: list[ComponentPredictor], n_robot: int) -> None:
        C = len(comps)
        N = comps[0].inv["X"].shape[0]
        Dh = max(c.inv["X"].shape[1] for c in comps)
        Q = comps[0].fwd[0]["X"].shape[1]
        Rm = max(len(c.rcols) for c in comps)
        # the kernels as step() evaluates them: k = exp(X.z - |z|^2 / 2 + log s2 - |X|^2 / 2) + bias;
        # padded human dimensions have za = zb = 0 and wsd = 0, so they add nothing
        self.hidx = np.zeros((C, Dh), dtype=int)
        self.za, self.zb = np.zeros((C, Dh)), np.zeros((C, Dh))  # z = h * za + zb, standardised
        self.Xi, self.ci, self.bi = np.zeros((C, N, Dh)), np.zeros((C, N)), np.zeros((C, 1))
        self.ai_y, self.ymu = np.zeros((C, N, Q)), np.zeros((C, Q))  # inverse GP -> latent
        self.Ki_p, self.iv0 = np.zeros((C, N, N)), np.zeros(C)  # its variance / prior variance
        self.Xf, self.lsf, self.cf = np.zeros((2, C, N, Q)), np.ones((2, C, Q)), np.zeros((2, C, N))
        self.bf, self.prior, self.Kf = np.zeros((2, C, 1)), np.zeros((2, C)), np.zeros((2, C, N, N))
        self.ar, self.rmean = np.zeros((C, N, Rm)), np.zeros((C, Rm))
        self.rdst = np.full((C, Rm), n_robot, dtype=int)  # padded outputs land in a scratch slot
        s2h = np.zeros(C)
        alpha_h, mean_h, wsd_h = np.zeros((C, N, Dh)), np.zeros((C, Dh)), np.zeros((C, Dh))
        for c, comp in enumerate(comps):
            v, d = comp.inv, comp.inv["X"].shape[1]
            self.hidx[c, :d] = comp.hcols
            self.za[c, :d], self.zb[c, :d] = 1.0 / v["sd"], -v["mu"] / v["sd"]
            self.Xi[c, :, :d] = v["X"]
            self.ci[c] = np.log(v["s2"]) - 0.5 * np.sum(v["X"] ** 2, 1)
            self.bi[c] = v["b"]
            self.ai_y[c], self.ymu[c] = v["alpha"] * v["ysd"], v["ymu"]
            self.Ki_p[c], self.iv0[c] = v["Kinv"] / comp.inv_prior, (v["s2"] + v["b"]) / comp.inv_prior
            for sp in (0, 1):
                f = comp.fwd[sp]
                self.Xf[sp, c], self.lsf[sp, c], self.Kf[sp, c] = f["X"], f["ls"], f["Kinv"]
                self.cf[sp, c] = np.log(f["s2"]) - 0.5 * np.sum(f["X"] ** 2, 1)
                self.bf[sp, c], self.prior[sp, c] = f["b"], f["prior"]
            r = len(comp.rcols)
            self.ar[c, :, :r], self.rmean[c, :r] = comp.fwd[1]["alpha"], comp.fwd[1]["mean"]
            self.rdst[c, :r] = comp.rcols
            s2h[c] = comp.fwd[0]["s2"]
            alpha_h[c, :, :d], mean_h[c, :d] = comp.fwd[0]["alpha"], comp.fwd[0]["mean"]
            wsd_h[c, :d] = comp.lm["wsd"][0]
        self.lm = lm_layout(self.Xf[0], self.lsf[0], s2h, self.bf[0, :, 0], alpha_h, mean_h, wsd_h)

    def step(self, h: np.ndarray, out: np.ndarray, refine_iter: int, damping: float) -> tuple[np.ndarray, np.ndarray]:
        # batched matmuls and folded constants: at these sizes numpy's per-call overhead is the cost
        hc = h[self.hidx]
        z = hc * self.za + self.zb  # (C, Dh) standardised, 0 on padded dimensions
        e = (self.Xi @ z[:, :, None])[..., 0] - 0.5 * np.einsum("cd,cd->c", z, z)[:, None]
        k = np.exp(e + self.ci) + self.bi  # (C, N) inverse-GP kernel row
        kr = k[:, None, :]
        x = (kr @ self.ai_y)[:, 0] + self.ymu
        iv = self.iv0 - np.sum((kr @ self.Ki_p)[:, 0] * k, 1)
        if refine_iter:
            x = refine_latent(x, hc, self.lm, refine_iter, damping)
        zf = x[None] / self.lsf  # (2, C, Q)
        e = (self.Xf @ zf[..., None])[..., 0] - 0.5 * np.einsum("scq,scq->sc", zf, zf)[..., None]
        kf = np.exp(e + self.cf) + self.bf  # (2, C, N)
        kfr = kf[..., None, :]
        var = self.prior - np.sum((kfr @ self.Kf)[..., 0, :] * kf, 2)
        out[self.rdst] = (kfr[1] @ self.ar)[:, 0] + self.rmean
        return 1.0 / np.maximum(var.sum(0), 1e-12), iv
