"""A learned 3-D body pose prior for the monocular lift (ours, beyond paper 002).

One camera gives every joint's ray, not its depth: the lift (:mod:`lfdkit.vision.lift`) puts each joint
on its ray at its bone's length from its parent, which leaves a front/back choice per bone and turns a
pixel of 2-D error into centimetres of depth where a bone points at the camera. :class:`PosePrior` is a
probabilistic PCA (Tipping & Bishop 1999; scikit-learn's ``PCA`` with its noise variance) over joint
positions in a **gravity frame**: origin the pelvis (mid-hips), z the world's up, x the body's forward
(the hip line turned level), y its left, in units of the subject's torso length; so it holds how people
lean, swing their arms and bend their knees, not where they stand or face. The lift uses its
marginals (:meth:`PosePrior.cost` with ``joints``) to choose each leg's solution among the four on its
rays and to weigh each arm's front/back candidates (:func:`lfdkit.systems.monocular.lift_sequence`).

Tried and left out (docs/vision.md has the figures): moving every joint along its ray to the depths most
likely under the prior (Gauss-Newton with soft bone lengths) pulled held-out walks toward the mean walk and
a raised arm toward a hanging one: a prior is a better judge among the lift's exact solutions than a
replacement for them.

Fitted from any Motion with the tracked landmarks (:meth:`PosePrior.fit`, :func:`fit_prior_from_files`,
``lfdkit video prior``); judged leave-one-subject-out (``bench/monocular_prior.py``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lfdkit.errors import FormatError, InvalidArgument

__all__ = [
    "PosePrior",
    "gravity_frame",
    "motion_joints",
    "fit_prior_from_files",
    "fit_procedural_prior",
    "procedural_prior",
]

#: file format tag of a saved prior
FORMAT = "lfdkit-pose-prior"


def _index(names: list[str]) -> dict[str, int]:
    return {n: k for k, n in enumerate(names)}


def gravity_frame(P: np.ndarray, names: list[str], up: np.ndarray) -> np.ndarray:
    """Rotations (N, 3, 3) whose columns are the body's forward, left and the world's ``up`` (3,) for poses
    (N, J, 3) named ``names`` (``l_hip``, ``r_hip`` among them): left = the hip line made level."""
    j = _index(names)
    up = np.asarray(up, float) / np.linalg.norm(up)
    left = P[:, j["l_hip"]] - P[:, j["r_hip"]]
    left = left - (left @ up)[:, None] * up
    n = np.linalg.norm(left, axis=1, keepdims=True)
    left = np.where(n > 1e-9, left / np.maximum(n, 1e-12), np.array([0.0, 1.0, 0.0]))
    fwd = np.cross(left, up)
    return np.stack([fwd, left, np.broadcast_to(up, fwd.shape)], axis=2)


def _features(P: np.ndarray, names: list[str], up: np.ndarray, torso: np.ndarray | float) -> np.ndarray:
    """Poses (N, J, 3) -> prior features (N, D): the joints but the pelvis in the gravity frame per torso
    length, without the coordinates the frame fixes (the left hip's forward one, the right hip: its mirror)."""
    j = _index(names)
    R = gravity_frame(P, names, up)
    Y = np.einsum("nji,nik->njk", P - P[:, j["pelvis"]][:, None], R) / np.reshape(torso, (-1, 1, 1))
    keep = _kept(names)
    return Y.reshape(len(P), -1)[:, keep]


def _kept(names: list[str]) -> np.ndarray:
    """Flat indices (into J x 3) of the feature coordinates."""
    j = _index(names)
    drop = {3 * j["pelvis"] + c for c in range(3)} | {3 * j["r_hip"] + c for c in range(3)} | {3 * j["l_hip"]}
    return np.array([k for k in range(3 * len(names)) if k not in drop])


def motion_joints(motion, names: list[str]) -> np.ndarray:
    """A Motion's landmarks (T, J, 3) metres (world, z up) for ``names``; ``pelvis`` = the hips' midpoint."""
    out = []
    for n in names:
        if n == "pelvis":
            out.append(0.5 * (motion.landmark("l_hip") + motion.landmark("r_hip")))
        else:
            out.append(motion.landmark(n))
    return np.stack(out, axis=1)


@dataclass
class PosePrior:
    """Probabilistic PCA over gravity-frame joint positions (see the module docstring).

    names : the joints (the lift's: the tracked ones + ``pelvis``); mean (D,), components (k, D),
    variances (k,) in torso lengths squared, noise : the residual variance; sources : what it was fitted on.
    """

    names: list[str]
    mean: np.ndarray
    components: np.ndarray
    variances: np.ndarray
    noise: float
    sources: list[str]

    @classmethod
    def fit(
        cls, poses: list[np.ndarray], names: list[str], *, n_components: int = 12, up=(0.0, 0.0, 1.0),
        sources: list[str] | None = None, max_frames: int = 20000, seed: int = 0,
    ) -> PosePrior:  # fmt: skip
        """Fit on joint sequences (each (T, J, 3) metres, ``up`` the world's up): each sequence is scaled by
        its own median torso length (pelvis to neck). At most ``max_frames`` frames (evenly spaced)."""
        from sklearn.decomposition import PCA

        for k in ("pelvis", "neck", "l_hip", "r_hip"):
            if k not in names:
                raise InvalidArgument(f"a pose prior needs the joint {k!r}")
        j = _index(names)
        feats = []
        for P in poses:
            P = np.asarray(P, float)
            if P.ndim != 3 or P.shape[1:] != (len(names), 3):
                raise InvalidArgument(f"poses must be (frames, {len(names)}, 3), got {P.shape}")
            P = P[np.isfinite(P).all(axis=(1, 2))]
            if not len(P):
                continue
            torso = float(np.median(np.linalg.norm(P[:, j["neck"]] - P[:, j["pelvis"]], axis=1)))
            feats.append(_features(P, names, np.asarray(up, float), torso))
        if not feats:
            raise InvalidArgument("no finite poses to fit a pose prior on")
        Y = np.concatenate(feats)
        if len(Y) > max_frames:
            Y = Y[np.linspace(0, len(Y) - 1, max_frames).round().astype(int)]
        k = int(min(n_components, Y.shape[1] - 1, len(Y) - 1))
        if k < 1:
            raise InvalidArgument(f"need at least 3 poses to fit a pose prior, got {len(Y)}")
        pca = PCA(n_components=k, random_state=seed).fit(Y)
        return cls(list(names), pca.mean_, pca.components_, pca.explained_variance_,
                   float(max(pca.noise_variance_, 1e-6)), list(sources or []))  # fmt: skip

    def precision(self) -> np.ndarray:
        """The Gaussian's precision (D, D): (W W^T + noise I)^-1 by Woodbury."""
        W, s2 = self.components, self.noise
        D = W.shape[1]
        return (np.eye(D) - W.T @ np.diag(self.variances - s2) @ np.diag(1.0 / self.variances) @ W) / s2

    def covariance(self) -> np.ndarray:
        """The Gaussian's covariance (D, D): W^T diag(variances - noise) W + noise I."""
        W = self.components
        return W.T @ np.diag(self.variances - self.noise) @ W + self.noise * np.eye(W.shape[1])

    def cost(
        self, P: np.ndarray, torso_m: float, up=(0.0, 1.0, 0.0), joints: tuple[str, ...] | None = None
    ) -> np.ndarray:
        """Half the squared Mahalanobis distance (N,) of poses (N, J, 3) (metres; ``up`` the world's up in
        their frame; the camera's y by default) from the prior, for a body whose torso is ``torso_m``;
        ``joints``: under the prior's marginal over those joints' coordinates only (e.g. one arm)."""
        e = _features(np.asarray(P, float), self.names, np.asarray(up, float), torso_m) - self.mean
        if joints is None:
            return 0.5 * np.einsum("nd,de,ne->n", e, self.precision(), e)
        sel, prec = self.marginal(joints)
        e = e[:, sel]
        return 0.5 * np.einsum("nd,de,ne->n", e, prec, e)

    def marginal(self, joints: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """(feature indices (d,), precision (d, d)) of the prior's marginal over ``joints``' coordinates."""
        key = tuple(joints)
        cache = self.__dict__.setdefault("_marginals", {})
        if key not in cache:
            j = _index(self.names)
            unknown = [n for n in joints if n not in j]
            if unknown:
                raise InvalidArgument(f"the pose prior has no joint(s) {', '.join(unknown)}")
            flat = {3 * j[n] + c for n in joints for c in range(3)}
            sel = np.array([k for k, f in enumerate(_kept(self.names)) if f in flat])
            cache[key] = (sel, np.linalg.inv(self.covariance()[np.ix_(sel, sel)]))
        return cache[key]

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps({
            "format": FORMAT, "names": self.names, "mean": self.mean.tolist(), "components": self.components.tolist(),
            "variances": self.variances.tolist(), "noise": self.noise, "sources": self.sources}) + "\n")  # fmt: skip

    @classmethod
    def load(cls, path: str | Path) -> PosePrior:
        from lfdkit.vision.tagged_json import load_tagged

        p = Path(path)
        out = load_tagged(p, FORMAT, "pose prior", "lfdkit video prior", lambda d: cls(
            list(d["names"]), np.array(d["mean"], float), np.array(d["components"], float),
            np.array(d["variances"], float), float(d["noise"]), list(d.get("sources", []))))  # fmt: skip
        D = len(_kept(out.names))
        if out.mean.shape != (D,) or out.components.shape[1:] != (D,) or len(out.variances) != len(out.components):
            raise FormatError(f"{p}: pose prior arrays disagree with its {len(out.names)} joints")
        return out


def fit_prior_from_files(
    paths: list[str | Path], *, asf: str | Path | None = None, n_components: int = 12, fps: float = 30.0
) -> PosePrior:
    """A prior fitted on mocap files (BVH, ASF/AMC, C3D: :func:`lfdkit.motion.io.load_motion`, which finds an
    AMC's ASF beside it; or ``asf``), each resampled to ``fps``. A file without the tracked landmarks is
    refused naming it."""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import resample
    from lfdkit.vision.render import TRACKED

    names = TRACKED + ["pelvis"]
    seqs, sources = [], []
    for p in paths:
        p = Path(p)
        m = load_motion(p, asf=asf)
        missing = [n for n in names if n != "pelvis" and not m.has_landmarks(n)]
        if missing:
            raise InvalidArgument(f"{p}: lacks the landmark(s) {', '.join(missing)} a pose prior needs")
        seqs.append(motion_joints(resample(m, fps), names))
        sources.append(p.name)
    if not seqs:
        raise InvalidArgument("no motion files to fit a pose prior on")
    return PosePrior.fit(seqs, names, n_components=n_components, sources=sources)


#: the packaged prior of procedural performers (``scripts/make_pose_prior.py`` writes it)
PROCEDURAL_PRIOR = Path(__file__).resolve().parents[1] / "data" / "pose_prior_procedural.json"
#: the procedural performers it is fitted on: seeds far from the demo's (which uses 1-3)
PROCEDURAL_SEEDS = range(100, 120)


def fit_procedural_prior(seeds=PROCEDURAL_SEEDS, n_components: int = 12) -> PosePrior:
    """A prior of lfdkit's procedural performers (every single-person kind of :func:`lfdkit.motion.synth.synth`,
    one performer per seed, at 30 Hz): what ships as :func:`procedural_prior`."""
    from lfdkit.motion.ops import resample
    from lfdkit.motion.synth import SINGLE_KINDS, synth
    from lfdkit.vision.render import TRACKED

    names = TRACKED + ["pelvis"]
    seqs = [motion_joints(resample(synth(kind, seed), 30.0), names) for seed in seeds for kind in SINGLE_KINDS]
    return PosePrior.fit(seqs, names, n_components=n_components,
                         sources=[f"synth:{k}" for k in SINGLE_KINDS] + [f"seeds {min(seeds)}-{max(seeds)}"])  # fmt: skip


def procedural_prior() -> PosePrior:
    """The packaged prior of procedural performers (:func:`fit_procedural_prior`). Measured on the real CMU
    clips it chooses worse than no prior (``bench/monocular_prior.py``): for real people fit one on real
    mocap of other people (``lfdkit video prior``); the demo, whose performer is procedural, uses it."""
    return PosePrior.load(PROCEDURAL_PRIOR)
