"""Paper 000, GPCCA: human mocap -> shared latent space -> humanoid joint angles.

Pipeline (Fig. 1 and 5 of the paper):

1. paired data: a human demonstration resampled to the robot rate and the robot's poses for the same
   frames from reference retargeting (:func:`paired_data`);
2. a scaled shared GPLVM per group of DOFs: one group with a 10-D latent (*comprehensive*) or the
   five body segments with 2-D latents each (*decomposed*), plus an inverse GP human pose -> latent
   (:class:`GPCCA`);
3. imitation: human frame -> latent (inverse GP) -> robot joints (forward GP), with the model
   certainty ``1 / (sigma_Y^2 + sigma_Z^2)`` (:meth:`GPCCA.infer`, :meth:`GPCCA.step`);
4. the control loop of Fig. 5: segment targets combined, the command integrated over time, frames
   mapping to uncertain regions held, hard joint-position and velocity limits enforced
   (:class:`ImitationController`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.errors import DataError, InvalidArgument, ModelFileError
from lfdkit.latent import SharedGPLVM
from lfdkit.latent.kernels import RBF, Bias, Sum
from lfdkit.metrics import weighted_sse
from lfdkit.motion.motion import Motion
from lfdkit.motion.ops import SEGMENTS, joint_angles, resample, segment_channels, trim
from lfdkit.robots.retarget import retarget
from lfdkit.robots.robot import Robot
from lfdkit.robots.trajectory import JointTrajectory

__all__ = ["PairedData", "paired_data", "GPCCA", "ImitationController", "human_observation"]

MODEL_KIND = "GPCCA"


@dataclass
class PairedData:
    """Corresponding human and robot frames.

    human : (T, Dh) human joint angles (rad, root removed), ``human_names`` their channels
    robot : (T, n) robot joint angles (rad), ``robot_joints`` their names
    """

    human: np.ndarray
    human_names: list[str]
    robot: np.ndarray
    robot_joints: list[str]
    fps: float
    motion: Motion
    reference: JointTrajectory


def human_observation(motion: Motion, names: list[str] | None = None) -> tuple[np.ndarray, list[str]]:
    """Human joint angles (T, D) in the order ``names`` (default: the motion's own)."""
    H, have = joint_angles(motion)
    if names is None:
        return H, have
    missing = [n for n in names if n not in have]
    if missing:
        raise DataError(
            f"motion {motion.source.get('path', '')!r} lacks joints the model needs: "
            f"{', '.join(missing[:8])}{' ...' if len(missing) > 8 else ''}"
        )
    idx = [have.index(n) for n in names]
    return H[:, idx], list(names)


def paired_data(
    motion: Motion, robot: Robot, *, fps: float = 30.0, start: int = 0, frames: int | None = None
) -> PairedData:
    """Resample to ``fps``, take ``frames`` frames from ``start``, and retarget them (reference poses)."""
    if robot.kind != "humanoid":
        raise InvalidArgument(f"GPCCA imitates whole bodies: robot {robot.name!r} is an arm")
    m = resample(motion, fps) if abs(motion.fps - fps) > 1e-9 else motion
    if frames is not None:
        if start < 0 or frames < 1 or start + frames > m.n_frames:
            raise InvalidArgument(
                f"--start {start} --frames {frames} is outside the clip: it has {m.n_frames} frames at {fps:g} Hz"
            )
        m = trim(m, start, start + frames)
    ref = retarget(m, robot, fps=fps).trajectory
    H, names = human_observation(m)
    return PairedData(H, names, ref.positions, list(ref.joints), fps, m, ref)


# ---------------------------------------------------------------------------- fast prediction
def _rbf_bias(kernel) -> tuple[float, np.ndarray, float]:
    """(variance, lengthscales, bias) of an RBF + Bias kernel."""
    if (
        isinstance(kernel, Sum)
        and len(kernel.parts) == 2
        and isinstance(kernel.parts[0], RBF)
        and isinstance(kernel.parts[1], Bias)
    ):
        r, b = kernel.parts
        return r.variance, r.lengthscale, float(np.exp(b.log_params[0]))
    raise InvalidArgument("GPCCA's fast path needs RBF + Bias kernels")


def _refine_latent(x: np.ndarray, h: np.ndarray, p: dict[str, np.ndarray], iters: int, damping: float) -> np.ndarray:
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


def _lm_layout(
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


class _Component:
    """One shared GPLVM over a group of human and robot columns, with a numpy fast path for one frame."""

    def __init__(
        self, name: str, hcols: np.ndarray, rcols: np.ndarray, model: SharedGPLVM, own: np.ndarray | None = None
    ) -> None:
        from lfdkit.latent._linalg import chol_inverse

        self.name, self.hcols, self.rcols, self.model = name, hcols, rcols, model
        # which of hcols are the segment's own DOFs (the rest are ancestors' DOFs it reads as input)
        self.own = np.ones(len(hcols), dtype=bool) if own is None else np.asarray(own, dtype=bool)
        inv = model.inverse_[0]
        s2, ls, b = _rbf_bias(inv.kernel_)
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
            s2, ls, b = _rbf_bias(sp.kernel)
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
        self.lm = _lm_layout(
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
            x = _refine_latent(x, h, self.lm, refine_iter, damping)
        return x, var

    def forward(self, x: np.ndarray, space: int) -> tuple[np.ndarray, np.ndarray]:
        f = self.fwd[space]
        z = x / f["ls"]
        d2 = np.sum(z * z, 1)[:, None] + np.sum(f["X"] ** 2, 1)[None] - 2 * z @ f["X"].T
        k = f["s2"] * np.exp(-0.5 * np.maximum(d2, 0)) + f["b"]
        mean = k @ f["alpha"] + f["mean"]
        var = f["prior"] - np.sum((k @ f["Kinv"]) * k, 1)
        return mean, np.maximum(var, 1e-12)


class _Batched:
    """All components stacked (padded to common sizes) so one frame costs a few numpy calls in total."""

    def __init__(self, comps: list[_Component], n_robot: int) -> None:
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
        self.lm = _lm_layout(self.Xf[0], self.lsf[0], s2h, self.bf[0, :, 0], alpha_h, mean_h, wsd_h)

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
            x = _refine_latent(x, hc, self.lm, refine_iter, damping)
        zf = x[None] / self.lsf  # (2, C, Q)
        e = (self.Xf @ zf[..., None])[..., 0] - 0.5 * np.einsum("scq,scq->sc", zf, zf)[..., None]
        kf = np.exp(e + self.cf) + self.bf  # (2, C, N)
        kfr = kf[..., None, :]
        var = self.prior - np.sum((kfr @ self.Kf)[..., 0, :] * kf, 2)
        out[self.rdst] = (kfr[1] @ self.ar)[:, 0] + self.rmean
        return 1.0 / np.maximum(var.sum(0), 1e-12), iv


class GPCCA:
    """Shared-latent imitation model (paper 000).

    Parameters
    ----------
    kind : "decomposed" (five segments, 2-D latents) or "comprehensive" (one 10-D latent)
    latent_dim : override the latent dimension
    max_iter, seed, schedule : passed to the shared GPLVMs (``schedule="direct"`` with a small
        ``max_iter`` is the paper's "10 iterations of gradient descent")
    chain : a decomposed segment's human DOFs include those of its joints' ancestors up to the
        pelvis (the spine for the arms). The robot's arm angles are measured from a torso that
        retargeting aligns with the human *pelvis*, so they depend on the spine as much as on the
        arm's own joints; without the spine the arm models must guess it (CMU walk, NAO, with the
        refinement below: joint RMSE 2.45 -> 1.77 deg).
    refine_iter, damping : after the inverse GP, this many damped Gauss-Newton steps move each
        latent point towards the maximum-likelihood point of the observed human pose (0 = the
        paper's inverse GP alone). On unseen walking frames the inverse GP averages towards the
        training mean; two steps cut the NAO joint RMSE from 2.63 to 1.77 deg with the spine chain
        (``bench/gpcca_paper.py``; 1, 3 and 4 steps: 1.77, 1.77, 1.78; HOAP-2 2.07, 2.02, 2.00 vs 1.98).
    """

    def __init__(
        self,
        kind: str = "decomposed",
        *,
        latent_dim: int | None = None,
        max_iter: int = 1000,
        seed: int = 0,
        chain: bool = True,
        refine_iter: int = 2,
        damping: float = 1.0,
        schedule: str = "multiscale",
    ) -> None:
        if kind not in ("decomposed", "comprehensive"):
            raise InvalidArgument(f"model must be 'decomposed' or 'comprehensive', got {kind!r}")
        if not (isinstance(refine_iter, (int, np.integer)) and refine_iter >= 0):
            raise InvalidArgument(f"refine_iter must be a non-negative integer, got {refine_iter!r}")
        if not damping > 0:
            raise InvalidArgument(f"damping must be positive, got {damping!r}")
        self.kind = kind
        self.latent_dim = latent_dim or (2 if kind == "decomposed" else 10)
        self.max_iter = max_iter
        self.seed = seed
        self.chain = chain
        self.refine_iter = int(refine_iter)
        self.damping = float(damping)
        self.schedule = schedule

    # ------------------------------------------------------------------ fit
    def _groups(self, data: PairedData, robot: Robot) -> list[tuple[str, list[int], list[int], list[int]]]:
        """(segment, human input columns, the segment's own human columns, robot columns) per group."""
        if self.kind == "comprehensive":
            every = list(range(len(data.human_names)))
            return [("all", every, every, list(range(len(data.robot_joints))))]
        segs = robot.mapping.get("segments")
        if not segs:
            raise InvalidArgument(f"robot {robot.name!r} mapping has no 'segments'; the decomposed model needs them")
        out = []
        for seg in SEGMENTS:
            h = segment_channels(data.motion, seg, data.human_names, chain=self.chain)
            own = segment_channels(data.motion, seg, data.human_names)
            r = [data.robot_joints.index(j) for j in segs.get(seg, []) if j in data.robot_joints]
            out.append((seg, h, own, r))
        return out

    def fit(self, data: PairedData, robot: Robot) -> GPCCA:
        """Fit one shared GPLVM (+ inverse GP) per DOF group on the paired frames."""
        T = data.human.shape[0]
        if T <= self.latent_dim:
            raise DataError(
                f"{T} training frames for a {self.latent_dim}-D latent space: need more frames than latent dimensions"
            )
        self.robot_ = robot.name
        self.human_names_ = list(data.human_names)
        self.robot_joints_ = list(data.robot_joints)
        self.fps_ = data.fps
        self.lower_, self.upper_ = robot.lower.copy(), robot.upper.copy()
        self.velocity_limits_ = robot.velocity_limits.copy()
        self.coupled_ = [tuple(c) for c in robot.mapping.get("coupled", [])]
        self.robot_fill_ = data.robot.mean(0)  # joints no group predicts keep their mean
        self.human_var_ = data.human.var(0)
        self.robot_var_ = data.robot.var(0)
        self.components_: list[_Component] = []
        for name, h, own, r in self._groups(data, robot):
            hv = [c for c in h if data.human[:, c].std() > 1e-8]
            rv = [c for c in r if data.robot[:, c].std() > 1e-8]
            if not hv or not rv:
                continue  # nothing moves in this segment: it keeps its mean
            m = SharedGPLVM(self.latent_dim, max_iter=self.max_iter, seed=self.seed, schedule=self.schedule)
            m.fit([data.human[:, hv], data.robot[:, rv]])
            m.fit_inverse(0)
            self.components_.append(_Component(name, np.array(hv), np.array(rv), m, np.isin(hv, own)))
        if not self.components_:
            raise DataError("no DOF moves in the training frames")
        return self

    # ------------------------------------------------------------------ inference
    def _check_human(self, H: np.ndarray) -> np.ndarray:
        H = np.atleast_2d(np.asarray(H, float))
        if H.shape[1] != len(self.human_names_):
            raise DataError(f"human frames have {H.shape[1]} channels, the model expects {len(self.human_names_)}")
        if not np.isfinite(H).all():
            raise DataError("human frames contain NaN or inf")
        return H

    def infer(self, H: np.ndarray) -> dict[str, Any]:
        """Imitate human frames H (T, Dh).

        Returns
        -------
        dict: ``robot`` (T, n) rad, ``human`` (T, Dh) reconstruction, ``certainty`` (T, C) per component,
        ``prior_certainty`` (C,), ``inverse_var`` (T, C), ``latent`` list of (T, Q)
        """
        H = self._check_human(H)
        T = H.shape[0]
        R = np.tile(self.robot_fill_, (T, 1))
        Hr = np.tile(self._human_mean(), (T, 1))
        cert = np.empty((T, len(self.components_)))
        ivar = np.empty_like(cert)
        lat = []
        for c, comp in enumerate(self.components_):
            x, iv = comp.latent(H[:, comp.hcols], self.refine_iter, self.damping)
            hm, vh = comp.forward(x, 0)
            rm, vr = comp.forward(x, 1)
            R[:, comp.rcols] = rm
            Hr[:, comp.hcols[comp.own]] = hm[:, comp.own]
            cert[:, c] = 1.0 / (vh + vr)
            ivar[:, c] = iv / comp.inv_prior
            lat.append(x)
        self._couple(R)
        return {
            "robot": R,
            "human": Hr,
            "certainty": cert,
            "inverse_var": ivar,
            "latent": lat,
            "prior_certainty": np.array([c.prior_certainty for c in self.components_]),
        }

    def step(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One human frame (Dh,) -> robot target (n,), certainty (C,), inverse-GP variance ratio (C,).

        The fast path of :meth:`infer` (same numbers): every component stacked into one batched
        computation, about 15 numpy calls per frame.
        """
        if not hasattr(self, "_batched"):
            self._batched = _Batched(self.components_, len(self.robot_joints_))
        out = np.append(self.robot_fill_, 0.0)
        cert, iv = self._batched.step(np.asarray(h, float).ravel(), out, self.refine_iter, self.damping)
        r = out[:-1]
        self._couple(r[None])
        return r, cert, iv

    def _couple(self, R: np.ndarray) -> None:
        if not hasattr(self, "_coupled_idx"):
            j = self.robot_joints_
            pairs = [(j.index(a), j.index(b)) for a, b in self.coupled_ if a in j and b in j]
            self._coupled_idx = np.array(pairs, dtype=int).T if pairs else None  # (2, P): target, source
        if self._coupled_idx is not None:
            R[:, self._coupled_idx[0]] = R[:, self._coupled_idx[1]]

    def _human_mean(self) -> np.ndarray:
        mu = np.zeros(len(self.human_names_))
        for comp in self.components_:
            mu[comp.hcols[comp.own]] = comp.model.spaces_[0].mean[comp.own]
        return mu

    def training_fit(self) -> tuple[np.ndarray, np.ndarray]:
        """Human (T, Dh) and robot (T, n) poses reconstructed at the learned latent points of the
        training frames: the training error of paper 000's Fig. 3."""
        T = self.components_[0].model.X_.shape[0]
        Hr, R = np.tile(self._human_mean(), (T, 1)), np.tile(self.robot_fill_, (T, 1))
        for comp in self.components_:
            hm = comp.model.predict(comp.model.X_, 0, return_var=False)
            Hr[:, comp.hcols[comp.own]] = hm[:, comp.own]
            R[:, comp.rcols] = comp.model.predict(comp.model.X_, 1, return_var=False)
        self._couple(R)
        return Hr, R

    def weighted_sse(self, est: np.ndarray, true: np.ndarray, space: str) -> np.ndarray:
        """Eq. 14 per frame, over the DOFs the components model, weighted by the training variances."""
        cols = np.concatenate([c.hcols[c.own] if space == "human" else c.rcols for c in self.components_])
        var = (self.human_var_ if space == "human" else self.robot_var_)[cols]
        return weighted_sse(est[:, cols], true[:, cols], var)

    # ------------------------------------------------------------------ files
    def save(self, path) -> None:
        from lfdkit.latent.modelio import save_model

        arrays: dict[str, np.ndarray] = {
            "robot_fill": self.robot_fill_,
            "human_var": self.human_var_,
            "robot_var": self.robot_var_,
            "lower": self.lower_,
            "upper": self.upper_,
            "velocity_limits": self.velocity_limits_,
        }
        comps = []
        for i, c in enumerate(self.components_):
            a, m = c.model._state()
            arrays.update({f"c{i}/{k}": v for k, v in a.items()})
            arrays[f"c{i}/hcols"], arrays[f"c{i}/rcols"], arrays[f"c{i}/own"] = c.hcols, c.rcols, c.own
            comps.append({"name": c.name, "model": m})
        meta = {
            "kind": self.kind,
            "latent_dim": self.latent_dim,
            "max_iter": self.max_iter,
            "seed": self.seed,
            "chain": self.chain,
            "refine_iter": self.refine_iter,
            "damping": self.damping,
            "schedule": self.schedule,
            "robot": self.robot_,
            "human_names": self.human_names_,
            "robot_joints": self.robot_joints_,
            "fps": self.fps_,
            "coupled": self.coupled_,
            "components": comps,
        }
        save_model(path, MODEL_KIND, arrays, meta)

    @classmethod
    def load(cls, path) -> GPCCA:
        from lfdkit.latent.modelio import load_model

        a, meta = load_model(path, MODEL_KIND)
        try:
            g = cls(
                meta["kind"],
                latent_dim=meta["latent_dim"],
                max_iter=meta["max_iter"],
                seed=meta["seed"],
                chain=meta.get("chain", False),  # files written before these options: the old behaviour
                refine_iter=meta.get("refine_iter", 0),
                damping=meta.get("damping", 1.0),
                schedule=meta.get("schedule", "multiscale"),
            )
            g.robot_, g.human_names_, g.robot_joints_ = meta["robot"], meta["human_names"], meta["robot_joints"]
            g.fps_, g.coupled_ = meta["fps"], [tuple(c) for c in meta["coupled"]]
            g.robot_fill_, g.human_var_, g.robot_var_ = a["robot_fill"], a["human_var"], a["robot_var"]
            g.lower_, g.upper_, g.velocity_limits_ = a["lower"], a["upper"], a["velocity_limits"]
            g.components_ = []
            for i, cm in enumerate(meta["components"]):
                sub = {k.split("/", 1)[1]: v for k, v in a.items() if k.startswith(f"c{i}/")}
                model = SharedGPLVM._from_state(sub, cm["model"])
                g.components_.append(_Component(cm["name"], sub["hcols"], sub["rcols"], model, sub.get("own")))
        except (KeyError, TypeError, ValueError) as e:
            raise ModelFileError(f"{path}: inconsistent GPCCA file ({e})") from None
        return g


class ImitationController:
    """Fig. 5: combine segment targets, integrate the command, hold uncertain segments, enforce limits.

    A component's target is *gated* (its joints keep the last confident target) when its certainty
    falls below ``gate`` x the prior certainty (the certainty far from all data) or when the inverse
    GP's variance exceeds ``inverse_gate`` x its prior variance (the human pose is unlike any training
    pose). The command moves towards the target by ``gain`` per frame, then is clipped to the joint
    position limits and to ``velocity_limit / fps`` per frame.
    """

    def __init__(self, model: GPCCA, *, gain: float = 0.8, gate: float = 2.0, inverse_gate: float = 0.5) -> None:
        if not 0 < gain <= 1:
            raise InvalidArgument(f"gain must be in (0, 1], got {gain}")
        self.model, self.gain, self.gate, self.inverse_gate = model, gain, gate, inverse_gate
        self.reset()

    def reset(self, command: np.ndarray | None = None) -> None:
        self.command = None if command is None else np.asarray(command, float).copy()
        self.target = None
        self.gated_frames = 0
        self.clamped = 0

    def step(self, h: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        m = self.model
        target, cert, iv = m.step(np.asarray(h, float))
        prior = np.array([c.prior_certainty for c in m.components_])
        bad = (cert < self.gate * prior) | (iv > self.inverse_gate)
        if self.target is None:
            self.target = target.copy()
            bad[:] = False
        for c in np.flatnonzero(~bad):
            cols = m.components_[c].rcols
            self.target[cols] = target[cols]
        if bad.any():
            self.gated_frames += 1
        if self.command is None:
            self.command = self.target.copy()
        new = self.command + self.gain * (self.target - self.command)
        step_max = m.velocity_limits_ / m.fps_
        new = np.clip(new, self.command - step_max, self.command + step_max)
        clipped = np.clip(new, m.lower_, m.upper_)
        self.clamped += int(np.sum(clipped != new))
        self.command = clipped
        return self.command.copy(), {"certainty": cert, "gated": bad}

    def run(self, H: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Commands (T, n), certainty (T, C) and gated flags (T, C) for human frames H (T, Dh)."""
        H = self.model._check_human(H)
        out, cs, gs = [], [], []
        for h in H:
            q, info = self.step(h)
            out.append(q)
            cs.append(info["certainty"])
            gs.append(info["gated"])
        return np.array(out), np.array(cs), np.array(gs)


def evaluate(
    model: GPCCA, motion: Motion, robot: Robot, *, controller: ImitationController | None = None
) -> tuple[JointTrajectory, dict[str, Any], dict[str, Any]]:
    """Imitate a human motion and score it against reference retargeting of the same frames.

    Returns the commanded trajectory, the metrics of ``lfdkit gpcca imitate`` and the raw inference.
    """
    from scipy.stats import spearmanr

    from lfdkit.metrics import joint_rmse_deg, latency_ms

    if robot.name != model.robot_:
        raise DataError(f"the model was trained for robot {model.robot_!r}, not {robot.name!r}")
    m = resample(motion, model.fps_) if abs(motion.fps - model.fps_) > 1e-9 else motion
    H, _ = human_observation(m, model.human_names_)
    ref = retarget(m, robot, fps=model.fps_).trajectory
    out = model.infer(H)
    ctl = controller or ImitationController(model)
    ctl.reset()
    Q, cert, gated = ctl.run(H)
    per_frame_err = np.sqrt(np.mean((out["robot"] - ref.positions) ** 2, axis=1))
    total_cert = 1.0 / np.sum(1.0 / out["certainty"], axis=1)
    rho = spearmanr(per_frame_err, 1.0 / total_cert).statistic if len(H) > 2 else float("nan")
    lat = latency_ms(lambda h: model.step(h), H, passes=3)
    metrics = {
        "frames": int(len(H)),
        "model": model.kind,
        "joint_rmse_deg": joint_rmse_deg(Q, ref.positions),
        "joint_rmse_deg_raw": joint_rmse_deg(out["robot"], ref.positions),
        "human_wsse_mean": float(model.weighted_sse(out["human"], H, "human").mean()),
        "robot_wsse_mean": float(model.weighted_sse(out["robot"], ref.positions, "robot").mean()),
        "certainty_mean": float(total_cert.mean()),
        "gated_frames": int(ctl.gated_frames),
        "error_certainty_spearman": float(rho),
        "latency_ms_p50": lat["p50"],
        "latency_ms_p99": lat["p99"],
        "joint_limit_violations": robot.limit_violations(Q),
        "clamped_commands": int(ctl.clamped),
    }
    traj = JointTrajectory(
        Q,
        model.robot_joints_,
        model.fps_,
        robot.name,
        ref.base_pos,
        ref.base_quat,
        {"system": "gpcca", "model": model.kind, "source": motion.source.get("path")},
    )
    return traj, metrics, {"inference": out, "reference": ref, "human": H}
