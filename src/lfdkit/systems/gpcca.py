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


class _Component:
    """One shared GPLVM over a group of human and robot columns, with a numpy fast path for one frame."""

    def __init__(self, name: str, hcols: np.ndarray, rcols: np.ndarray, model: SharedGPLVM) -> None:
        from lfdkit.latent._linalg import chol_inverse

        self.name, self.hcols, self.rcols, self.model = name, hcols, rcols, model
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

    def latent(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latent points (M, Q) of human rows h (M, Dg) and the inverse GP's variance (M,)."""
        v = self.inv
        z = (h - v["mu"]) / v["sd"]
        d2 = np.sum(z * z, 1)[:, None] + np.sum(v["X"] ** 2, 1)[None] - 2 * z @ v["X"].T
        k = v["s2"] * np.exp(-0.5 * np.maximum(d2, 0)) + v["b"]
        x = (k @ v["alpha"]) * v["ysd"] + v["ymu"]
        var = v["s2"] + v["b"] + v["noise"] - np.sum((k @ v["Kinv"]) * k, 1)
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
        self.hidx = np.zeros((C, Dh), dtype=int)
        self.hmask = np.zeros((C, Dh))
        self.mu = np.zeros((C, Dh))
        self.sd = np.ones((C, Dh))
        self.Xi = np.zeros((C, N, Dh))
        self.ai = np.zeros((C, N, Q))
        self.Ki = np.zeros((C, N, N))
        self.ymu, self.ysd = np.zeros((C, Q)), np.ones((C, Q))
        self.s2i, self.bi = np.zeros((C, 1)), np.zeros((C, 1))
        self.Xf = np.zeros((2, C, N, Q))
        self.lsf = np.ones((2, C, Q))
        self.s2f, self.bf, self.prior = np.zeros((2, C, 1)), np.zeros((2, C, 1)), np.zeros((2, C))
        self.Kf = np.zeros((2, C, N, N))
        self.ar = np.zeros((C, N, Rm))
        self.rmean = np.zeros((C, Rm))
        self.rdst = np.full((C, Rm), n_robot, dtype=int)  # padded outputs land in a scratch slot
        for c, comp in enumerate(comps):
            d = comp.inv["X"].shape[1]
            self.hidx[c, :d] = comp.hcols
            self.hmask[c, :d] = 1.0
            self.mu[c, :d], self.sd[c, :d] = comp.inv["mu"], comp.inv["sd"]
            self.Xi[c, :, :d], self.ai[c], self.Ki[c] = comp.inv["X"], comp.inv["alpha"], comp.inv["Kinv"]
            self.ymu[c], self.ysd[c] = comp.inv["ymu"], comp.inv["ysd"]
            self.s2i[c], self.bi[c] = comp.inv["s2"], comp.inv["b"]
            for s in (0, 1):
                f = comp.fwd[s]
                self.Xf[s, c], self.lsf[s, c], self.Kf[s, c] = f["X"], f["ls"], f["Kinv"]
                self.s2f[s, c], self.bf[s, c], self.prior[s, c] = f["s2"], f["b"], f["prior"]
            r = len(comp.rcols)
            self.ar[c, :, :r], self.rmean[c, :r] = comp.fwd[1]["alpha"], comp.fwd[1]["mean"]
            self.rdst[c, :r] = comp.rcols
        self.inv_prior = np.array([c.inv_prior for c in comps])
        self.xx_i = np.sum(self.Xi**2, 2)
        self.xx_f = np.sum(self.Xf**2, 3)

    def step(self, h: np.ndarray, out: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = (h[self.hidx] - self.mu) / self.sd * self.hmask  # (C, Dh)
        d2 = np.sum(z * z, 1)[:, None] + self.xx_i - 2 * np.einsum("cd,cnd->cn", z, self.Xi)
        k = self.s2i * np.exp(-0.5 * np.maximum(d2, 0)) + self.bi  # (C, N)
        x = np.einsum("cn,cnq->cq", k, self.ai) * self.ysd + self.ymu
        iv = (self.s2i[:, 0] + self.bi[:, 0] - np.einsum("cn,cnm,cm->c", k, self.Ki, k)) / self.inv_prior
        zf = x[None] / self.lsf  # (2, C, Q)
        d2 = np.sum(zf * zf, 2)[..., None] + self.xx_f - 2 * np.einsum("scq,scnq->scn", zf, self.Xf)
        kf = self.s2f * np.exp(-0.5 * np.maximum(d2, 0)) + self.bf  # (2, C, N)
        var = self.prior - np.einsum("scn,scnm,scm->sc", kf, self.Kf, kf)
        out[self.rdst] = np.einsum("cn,cnr->cr", kf[1], self.ar) + self.rmean
        return 1.0 / np.maximum(var.sum(0), 1e-12), iv


class GPCCA:
    """Shared-latent imitation model (paper 000).

    Parameters
    ----------
    kind : "decomposed" (five segments, 2-D latents) or "comprehensive" (one 10-D latent)
    latent_dim : override the latent dimension
    max_iter, seed : passed to the shared GPLVMs
    """

    def __init__(
        self, kind: str = "decomposed", *, latent_dim: int | None = None, max_iter: int = 1000, seed: int = 0
    ) -> None:
        if kind not in ("decomposed", "comprehensive"):
            raise InvalidArgument(f"model must be 'decomposed' or 'comprehensive', got {kind!r}")
        self.kind = kind
        self.latent_dim = latent_dim or (2 if kind == "decomposed" else 10)
        self.max_iter = max_iter
        self.seed = seed

    # ------------------------------------------------------------------ fit
    def _groups(self, data: PairedData, robot: Robot) -> list[tuple[str, list[int], list[int]]]:
        if self.kind == "comprehensive":
            return [("all", list(range(len(data.human_names))), list(range(len(data.robot_joints))))]
        segs = robot.mapping.get("segments")
        if not segs:
            raise InvalidArgument(f"robot {robot.name!r} mapping has no 'segments'; the decomposed model needs them")
        out = []
        for seg in SEGMENTS:
            h = segment_channels(data.motion, seg, data.human_names)
            r = [data.robot_joints.index(j) for j in segs.get(seg, []) if j in data.robot_joints]
            out.append((seg, h, r))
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
        for name, h, r in self._groups(data, robot):
            hv = [c for c in h if data.human[:, c].std() > 1e-8]
            rv = [c for c in r if data.robot[:, c].std() > 1e-8]
            if not hv or not rv:
                continue  # nothing moves in this segment: it keeps its mean
            m = SharedGPLVM(self.latent_dim, max_iter=self.max_iter, seed=self.seed)
            m.fit([data.human[:, hv], data.robot[:, rv]])
            m.fit_inverse(0)
            self.components_.append(_Component(name, np.array(hv), np.array(rv), m))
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
            x, iv = comp.latent(H[:, comp.hcols])
            hm, vh = comp.forward(x, 0)
            rm, vr = comp.forward(x, 1)
            R[:, comp.rcols] = rm
            Hr[:, comp.hcols] = hm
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
        cert, iv = self._batched.step(np.asarray(h, float).ravel(), out)
        r = out[:-1]
        self._couple(r[None])
        return r, cert, iv

    def _couple(self, R: np.ndarray) -> None:
        for a, b in self.coupled_:
            if a in self.robot_joints_ and b in self.robot_joints_:
                R[:, self.robot_joints_.index(a)] = R[:, self.robot_joints_.index(b)]

    def _human_mean(self) -> np.ndarray:
        mu = np.zeros(len(self.human_names_))
        for comp in self.components_:
            mu[comp.hcols] = comp.model.spaces_[0].mean
        return mu

    def weighted_sse(self, est: np.ndarray, true: np.ndarray, space: str) -> np.ndarray:
        """Eq. 14 per frame, over the DOFs the components model, weighted by the training variances."""
        cols = np.concatenate([c.hcols if space == "human" else c.rcols for c in self.components_])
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
            arrays[f"c{i}/hcols"], arrays[f"c{i}/rcols"] = c.hcols, c.rcols
            comps.append({"name": c.name, "model": m})
        meta = {
            "kind": self.kind,
            "latent_dim": self.latent_dim,
            "max_iter": self.max_iter,
            "seed": self.seed,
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
            g = cls(meta["kind"], latent_dim=meta["latent_dim"], max_iter=meta["max_iter"], seed=meta["seed"])
            g.robot_, g.human_names_, g.robot_joints_ = meta["robot"], meta["human_names"], meta["robot_joints"]
            g.fps_, g.coupled_ = meta["fps"], [tuple(c) for c in meta["coupled"]]
            g.robot_fill_, g.human_var_, g.robot_var_ = a["robot_fill"], a["human_var"], a["robot_var"]
            g.lower_, g.upper_, g.velocity_limits_ = a["lower"], a["upper"], a["velocity_limits"]
            g.components_ = []
            for i, cm in enumerate(meta["components"]):
                sub = {k.split("/", 1)[1]: v for k, v in a.items() if k.startswith(f"c{i}/")}
                model = SharedGPLVM._from_state(sub, cm["model"])
                g.components_.append(_Component(cm["name"], sub["hcols"], sub["rcols"], model))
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

    def __init__(self, model: GPCCA, *, gain: float = 0.6, gate: float = 2.0, inverse_gate: float = 0.5) -> None:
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
    lat = latency_ms(lambda h: model.step(h), H)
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
