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
   (:class:`ImitationController`, in :mod:`lfdkit.systems.gpcca_control` with :func:`evaluate`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.base import Model, Result, nest, unnest
from lfdkit.errors import DataError, InvalidArgument
from lfdkit.latent import SharedGPLVM
from lfdkit.latent.batched import BatchedPredictor, ComponentPredictor
from lfdkit.metrics import weighted_sse
from lfdkit.motion.motion import Motion
from lfdkit.motion.ops import SEGMENTS, at_rate, joint_angles, segment_channels, trim
from lfdkit.progress import bar, stage
from lfdkit.robots.retarget import retarget
from lfdkit.robots.robot import Robot
from lfdkit.robots.trajectory import JointTrajectory
from lfdkit.systems.gpcca_control import ImitationController, evaluate  # noqa: F401  (re-exported: one import)

__all__ = ["PairedData", "Inference", "paired_data", "GPCCA", "ImitationController", "evaluate", "human_observation"]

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


@dataclass(frozen=True)
class Inference(Result):
    """Imitation of T human frames through C components (:meth:`GPCCA.infer`).

    robot : (T, n) rad, the robot joints (the forward GPs' means; joints no component predicts at their mean)
    human : (T, Dh) rad, the human frames reconstructed through the latent spaces
    certainty : (T, C), ``1 / (sigma_Y^2 + sigma_Z^2)`` per component
    inverse_var : (T, C), the inverse GP's variance over its prior variance (1 = unlike any training pose)
    latent : C arrays (T, Q), each component's latent trajectory
    prior_certainty : (C,), the certainty far from all training data
    """

    robot: np.ndarray
    human: np.ndarray
    certainty: np.ndarray
    inverse_var: np.ndarray
    latent: list[np.ndarray]
    prior_certainty: np.ndarray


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
    m = at_rate(motion, fps)
    if frames is not None:
        if start < 0 or frames < 1 or start + frames > m.n_frames:
            raise InvalidArgument(
                f"--start {start} --frames {frames} is outside the clip: it has {m.n_frames} frames at {fps:g} Hz"
            )
        m = trim(m, start, start + frames)
    with stage(f"reference retargeting of {m.n_frames} frames to {robot.name}"):
        ref = retarget(m, robot, fps=fps).trajectory
    H, names = human_observation(m)
    return PairedData(H, names, ref.positions, list(ref.joints), fps, m, ref)


class GPCCA(Model):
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
        self.latent_dim = latent_dim
        self.max_iter = max_iter
        self.seed = seed
        self.chain = chain
        self.refine_iter = refine_iter
        self.damping = damping
        self.schedule = schedule

    MODEL_KIND = "GPCCA"

    @property
    def q(self) -> int:
        """The latent dimension of each component: ``latent_dim``, else 2 (decomposed) or 10 (comprehensive)."""
        return int(self.latent_dim or (2 if self.kind == "decomposed" else 10))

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
        if T <= self.q:
            raise DataError(f"{T} training frames for a {self.q}-D latent space: need more frames than latent dimensions")
        self._forget()  # a refit must not keep the batched predictor or the coupling indices of the last fit
        self.robot_ = robot.name
        self.human_names_ = list(data.human_names)
        self.robot_joints_ = list(data.robot_joints)
        self.fps_ = data.fps
        self.lower_, self.upper_ = robot.lower.copy(), robot.upper.copy()
        self.velocity_limits_ = robot.velocity_limits.copy()
        self.coupled_ = [tuple(c) for c in robot.mapping.coupled]
        self.robot_fill_ = data.robot.mean(0)  # joints no group predicts keep their mean
        self.human_var_ = data.human.var(0)
        self.robot_var_ = data.robot.var(0)
        self.components_: list[ComponentPredictor] = []
        for name, h, own, r in bar(self._groups(data, robot), desc=f"GPCCA {self.kind}", unit="latent space"):
            hv = [c for c in h if data.human[:, c].std() > 1e-8]
            rv = [c for c in r if data.robot[:, c].std() > 1e-8]
            if not hv or not rv:
                continue  # nothing moves in this segment: it keeps its mean
            m = SharedGPLVM(self.q, max_iter=self.max_iter, seed=self.seed, schedule=self.schedule)
            m.fit([data.human[:, hv], data.robot[:, rv]])
            m.fit_inverse(0)
            self.components_.append(ComponentPredictor(name, np.array(hv), np.array(rv), m, np.isin(hv, own)))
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

    def infer(self, H: np.ndarray) -> Inference:
        """Imitate human frames H (T, Dh) rad (in ``human_names_`` order): see :class:`Inference`."""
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
        return Inference(R, Hr, cert, ivar, lat, np.array([c.prior_certainty for c in self.components_]))

    def step(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One human frame (Dh,) -> robot target (n,), certainty (C,), inverse-GP variance ratio (C,).

        The fast path of :meth:`infer` (same numbers): every component stacked into one batched
        computation, about 15 numpy calls per frame.
        """
        if not hasattr(self, "_batched"):
            self._batched = BatchedPredictor(self.components_, len(self.robot_joints_))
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
    def to_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._check_is_fitted()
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
            arrays[f"c{i}/hcols"], arrays[f"c{i}/rcols"], arrays[f"c{i}/own"] = c.hcols, c.rcols, c.own
            comps.append({"name": c.name, "model": nest(f"c{i}", c.model, arrays)})
        meta = {
            "robot": self.robot_,
            "human_names": self.human_names_,
            "robot_joints": self.robot_joints_,
            "fps": self.fps_,
            "coupled": self.coupled_,
            "components": comps,
        }
        return arrays, meta

    @classmethod
    def from_state(cls, a: dict[str, np.ndarray], meta: dict[str, Any]) -> GPCCA:
        if "params" not in meta:  # files of lfdkit 0.1 before the model protocol: parameters at the top level
            old = ("kind", "latent_dim", "max_iter", "seed", "chain", "refine_iter", "damping", "schedule")
            meta = {**meta, "params": {k: meta[k] for k in old if k in meta}}
        g = cls._from_params(meta)
        g.robot_, g.human_names_, g.robot_joints_ = meta["robot"], meta["human_names"], meta["robot_joints"]
        g.fps_, g.coupled_ = meta["fps"], [tuple(c) for c in meta["coupled"]]
        g.robot_fill_, g.human_var_, g.robot_var_ = a["robot_fill"], a["human_var"], a["robot_var"]
        g.lower_, g.upper_, g.velocity_limits_ = a["lower"], a["upper"], a["velocity_limits"]
        g.components_ = []
        for i, cm in enumerate(meta["components"]):
            model = unnest(SharedGPLVM, f"c{i}", a, cm["model"])
            g.components_.append(
                ComponentPredictor(cm["name"], a[f"c{i}/hcols"], a[f"c{i}/rcols"], model, a.get(f"c{i}/own"))
            )
        return g
