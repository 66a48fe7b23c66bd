"""Paper 003: learning continuous human-robot interaction from human-human demonstrations.

Model learning (:class:`InteractionModel`): the observed agent's markers in the pair frame
(:mod:`lfdkit.interact.frames`) -> global posture space G (PCA over all demonstrations) -> GMM key
poses (K by BIC) -> an HMM with one state per interaction (the paper's) and our phase HMM (ordered
phases of each demonstration, Gaussian emissions on G and its velocity) and the nearest demonstrated moments
(k nearest neighbours of the posture features and their recent change); per interaction a local posture space L_i
(PCA, 4-D) segmented by Hotelling's T^2, per-segment weights (Eq. 5) and marker correlations for the
interaction-mesh topology (Eq. 4).

Runtime (:class:`Responder`, one ``step`` per observed pose): the nearest demonstrated moments' filtered
posterior -> interaction i (``selector="phase"``: the phase HMM's; ``selector="paper"``: the window of H
key poses -> the paper's HMM), and the phase HMM's filtered posterior -> where in each demonstration the
person is;
the window in L_i aligned by subsequence DTW (dtaidistance) within the phase HMM's current phase (the
paper's selector: segment matching first) -> the demonstration frame t; the interaction mesh of frame t deformed to the live
observed pose (Eq. 6, observed markers hard constraints) -> the controlled agent's markers -> robot IK
(mink) on the gesture hand, shoulder-aligned and scaled to the robot's reach -> joint command.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.base import Model
from lfdkit.errors import DataError, InvalidArgument, ModelFileError
from lfdkit.interact.demos import (
    MARKERS,
    Demo,
    demo_from_pair,
    marker_positions,
    phase_features,
    posture_features,
)
from lfdkit.interact.frames import PairFrame, facing, recording_frame
from lfdkit.interact.mesh import TOPOLOGIES, marker_correlation, mesh_edges, segment_weights
from lfdkit.interact.posture import KeyPoses, PostureSpace, fit_key_poses, segment_trajectory
from lfdkit.interact.selection import EuclideanSelector, HMMSelector, MomentsSelector, PhaseHMMSelector
from lfdkit.motion.motion import Motion
from lfdkit.systems.interaction_runtime import Replay, Responder, ResponseStep, replay  # noqa: F401  (re-exported)
from lfdkit.systems.interaction_scoring import evaluate_run, prepare_observed  # noqa: F401  (one import for users)

__all__ = [
    "MARKERS",
    "Demo",
    "demo_from_pair",
    "InteractionModel",
    "Responder",
    "ResponseStep",
    "Replay",
    "replay",
    "prepare_observed",
    "evaluate_run",
]

MODEL_KIND = "InteractionModel"
SELECTORS = ("moments", "phase", "paper")
#: how the controlled agent's pose is predicted before the interaction mesh adapts it (``prediction``)
PREDICTIONS = ("moments", "demo")

class InteractionModel(Model):
    """The interaction model of paper 003 (section IV).

    Parameters
    ----------
    g_dim : global posture space dimension (int) or variance fraction (paper: 18 -> 6 dims)
    l_dim : local posture space dimension (paper: 4)
    k : number of key poses (None: BIC over 2..20)
    window : runtime pose history H (paper: 30)
    topology : interaction-mesh topology, one of ``correlation``, ``delaunay``, ``full``
    weight_scale : scale of the soft positional constraints of Eq. 6
    features : the observed markers the posture spaces use (torso-relative, arm-length units); the default,
        the gesture arm's elbow and hand, selected interactions across people twice as well as all eight
        markers on the real recordings (``None``: all markers)
    selector : what picks the interaction at run time: ``moments`` (default: the nearest demonstrated
        moments, :class:`~lfdkit.interact.selection.MomentsSelector`; on people it has not seen the best of
        the three, taught by one pair of people or several: docs/interaction.md), ``phase`` (our phase HMM:
        ordered phases per interaction, :class:`~lfdkit.interact.selection.PhaseHMMSelector`) or ``paper``
        (one state per interaction over the window's key poses); all three are fitted and reported, and the
        phase HMM always tells where in the demonstration the person is (it bounds the DTW search)
    phase_len, phase_floor : the phase HMM's phase length (frames) and variance floor (x global variance)
    moments_k, moments_lags, moments_stay, moments_floor : the nearest moments' neighbours per demonstration, the
        lags (frames) of the features' change, the filter's probability of keeping its belief per frame, and the
        share of the evidence every interaction gets each frame (its smoothing: one frame's odds are at most
        (1 + floor) / floor); the defaults are what the inner leave-one-pair-out chose (docs/interaction.md)
    prediction : the demonstration frame the mesh adapts to the live pose: ``moments`` (default: both agents'
        markers averaged over the chosen interaction's demonstrations, each at its moment nearest to the live
        one: a k-nearest-neighbour regression of the partner, which on people it has not seen predicts the
        partner's arm better than following one of them: docs/interaction.md) or ``demo`` (the paper: the
        followed demonstration's frame matched by subsequence DTW in its local posture space)
    mesh_reach : with ``moments``, how far (m) the averaged frame's gesture hands may be apart for the mesh to
        adapt it to the live pose: in full where they meet, fading as exp(-(distance / mesh_reach)^2); apart
        (a wave), the partner keeps its demonstrated motion instead of copying the live person's
    """

    def __init__(
        self,
        *,
        g_dim: int | float = 0.95,
        l_dim: int = 4,
        k: int | None = None,
        window: int = 30,
        topology: str = "correlation",
        weight_scale: float = 1.0,
        min_segment: int = 10,
        features: tuple[str, ...] = ("r_elbow", "r_hand"),
        selector: str = "moments",
        phase_len: int = 15,
        phase_floor: float = 0.05,
        moments_k: int = 1,
        moments_lags: tuple[int, ...] = (5, 15, 30),
        moments_stay: float = 0.995,
        moments_floor: float = 0.5,
        prediction: str = "moments",
        mesh_reach: float = 0.4,
        seed: int = 0,
    ) -> None:
        if not mesh_reach > 0:
            raise InvalidArgument(f"mesh_reach must be > 0 metres, got {mesh_reach}")
        if prediction not in PREDICTIONS:
            raise InvalidArgument(f"prediction must be one of {', '.join(PREDICTIONS)}, got {prediction!r}")
        if selector not in SELECTORS:
            raise InvalidArgument(f"selector must be one of {', '.join(SELECTORS)}, got {selector!r}")
        if topology not in TOPOLOGIES:
            raise InvalidArgument(f"topology must be one of {', '.join(TOPOLOGIES)}, got {topology!r}")
        if window < 2:
            raise InvalidArgument(f"window must be >= 2 poses, got {window}")
        self.g_dim, self.l_dim, self.k, self.window = g_dim, l_dim, k, window
        self.topology, self.weight_scale, self.min_segment, self.seed = topology, weight_scale, min_segment, seed
        self.features = features
        self.selector, self.phase_len, self.phase_floor = selector, phase_len, phase_floor
        self.prediction, self.mesh_reach = prediction, float(mesh_reach)
        MomentsSelector(moments_k, moments_lags, moments_stay, moments_floor)  # refuses bad settings now, not at fit
        self.moments_k, self.moments_lags, self.moments_stay = moments_k, tuple(moments_lags), moments_stay
        self.moments_floor = moments_floor

    MODEL_KIND = "InteractionModel"

    # ------------------------------------------------------------------ fitting
    def fit(self, demos: list[Demo], markers: list[str] | None = None) -> InteractionModel:
        """Learn from demonstrations (one or more per interaction label: the paper uses one; each
        demonstration keeps its own phases, key-pose state, local posture space and meshes, and the
        selectors sum the probabilities of an interaction's demonstrations)."""
        if not demos:
            raise DataError("no demonstrations")
        self._forget()
        self.markers_ = list(markers or MARKERS)
        shapes = {d.observed.shape[1:] for d in demos} | {d.controlled.shape[1:] for d in demos}
        if len(shapes) != 1:
            raise DataError(f"demonstrations disagree on the marker set: shapes {sorted(shapes)}")
        self.labels_ = [d.label for d in demos]
        self._index_interactions()
        use = list(self.features) if self.features else None
        missing = [n for n in use or [] if n not in self.markers_]
        if missing:
            raise InvalidArgument(f"feature markers {missing} are not in the marker set {self.markers_}")
        flat = [posture_features(d.observed, self.markers_, use) for d in demos]
        self.G_ = PostureSpace(self.g_dim).fit(np.concatenate(flat))
        Zs = [self.G_.transform(f) for f in flat]
        self.keys_ = fit_key_poses(np.concatenate(Zs), self.k, seed=self.seed)
        self.hmm_ = HMMSelector().fit([self.keys_.assign(z) for z in Zs], self.keys_.k)
        self.phase_hmm_ = PhaseHMMSelector(self.phase_len, self.phase_floor).fit([phase_features(z) for z in Zs])
        self.moments_selector_ = MomentsSelector(
            self.moments_k, self.moments_lags, self.moments_stay, self.moments_floor
        ).fit(flat, self.demo_class_)
        self.euclid_ = EuclideanSelector().fit(
            np.concatenate(Zs), np.concatenate([np.full(len(z), i) for i, z in enumerate(Zs)])
        )
        self.demos_ = demos
        self.local_, self.seg_starts_, self.seg_w_, self.seg_corr_, self.demo_L_ = [], [], [], [], []
        self._vel_scale = None
        for d, f in zip(demos, flat, strict=True):
            L = PostureSpace(self.l_dim).fit(f)
            ZL = L.transform(f)
            starts = segment_trajectory(ZL, min_len=self.min_segment)
            ends = np.append(starts[1:], len(ZL))
            self.local_.append(L)
            self.demo_L_.append(ZL)
            self.seg_starts_.append(starts)
            # Eq. 5 over each segment widened by min_segment frames: a hold (a still hand at the hand-over) is
            # judged together with its approach, not pinned as a motionless marker
            pad = self.min_segment
            self.seg_w_.append(
                np.array(
                    [
                        segment_weights(d.controlled[max(a - pad, 0) : b + pad])
                        for a, b in zip(starts, ends, strict=True)
                    ]
                )
            )
            self.seg_corr_.append(
                np.array(
                    [marker_correlation(d.controlled[max(a - 1, 0) : b]) for a, b in zip(starts, ends, strict=True)]
                )
            )
        # which way the shoulder line faces relative to the partner (the data's "right" may be mirrored)
        ti, ri, li = (self.markers_.index(n) for n in ("torso", "r_shoulder", "l_shoulder"))
        dots = [float(facing(d.observed[:10], ti, ri, li) @ np.array([1.0, 0, 0])) for d in demos]
        self.facing_sign_ = 1.0 if np.median(dots) >= 0 else -1.0
        return self

    @property
    def vel_scale_(self) -> list[float]:
        """Per demonstration: ratio of the local trajectory's position to frame-step spread (velocity units).
        Computed once (it is read on every runtime step)."""
        if getattr(self, "_vel_scale", None) is None:
            self._vel_scale = [float(np.std(z) / max(np.std(np.diff(z, axis=0)), 1e-9)) for z in self.demo_L_]
        return self._vel_scale

    @property
    def _use(self) -> list[str] | None:
        return list(self.features) if self.features else None

    def _index_interactions(self) -> None:
        """``interactions_``: the distinct labels in order of first appearance; ``demo_class_`` (n_demos,):
        each demonstration's index into them (several demonstrations may show one interaction)."""
        self.interactions_ = list(dict.fromkeys(self.labels_))
        self.demo_class_ = np.array([self.interactions_.index(lab) for lab in self.labels_], dtype=int)

    @property
    def n_interactions(self) -> int:
        return len(self.interactions_)

    def by_interaction(self, p_demo: np.ndarray) -> np.ndarray:
        """Per-demonstration probabilities (n_demos,) -> per-interaction sums (n_interactions,)."""
        return np.bincount(self.demo_class_, np.asarray(p_demo, float), minlength=self.n_interactions)

    def choose(self, p_demo: np.ndarray) -> tuple[int, int]:
        """(interaction, demonstration): the most probable interaction, and its most probable demonstration."""
        c = int(np.argmax(self.by_interaction(p_demo)))
        return c, self.best_demo(c, p_demo)

    def best_demo(self, c: int, p_demo: np.ndarray) -> int:
        """Interaction ``c``'s most probable demonstration under per-demonstration probabilities (n_demos,)."""
        return int(np.argmax(np.where(self.demo_class_ == c, p_demo, -1.0)))

    def frame_for(self, observed: Motion, partner: Motion | None = None, frames: int = 10) -> PairFrame:
        """The pair frame of a new recording: toward the partner when given, else along the observed
        agent's facing direction (sign learned from the demonstrations)."""
        O = marker_positions(observed, self.markers_, "observed")
        P = None if partner is None else marker_positions(partner, self.markers_, "partner")
        return recording_frame(O, self.markers_, P, facing_sign=self.facing_sign_, frames=frames)

    def frame_edges(self, i: int, t: int, topology: str) -> np.ndarray:
        """The interaction mesh's edges (E, 2) of demonstration ``i``'s frame ``t``, computed once per frame
        (a pure function of the demonstration: every live session shares them)."""
        cache = self.__dict__.setdefault("_edges", {})
        key = (topology, i, t)
        if key not in cache:
            d, starts = self.demos_[i], self.seg_starts_[i]
            seg = int(np.searchsorted(starts, t, side="right") - 1)
            cache[key] = mesh_edges(d.observed[t], d.controlled[t], topology, self.seg_corr_[i][seg])
        return cache[key]

    def warm_edges(self, topology: str | None = None) -> int:
        """Compute every demonstration frame's mesh edges now (a server's memory is then flat from its first
        session, and no first visit of a frame costs a step more); returns the number of frames."""
        topology = topology or self.topology
        for i, d in enumerate(self.demos_):
            for t in range(len(d.observed)):
                self.frame_edges(i, t, topology)
        return sum(len(d.observed) for d in self.demos_)

    def check_markers(self, n_markers: int) -> None:
        if n_markers != len(self.markers_):
            raise DataError(
                f"the model was trained on {len(self.markers_)} markers ({', '.join(self.markers_)}), got {n_markers}"
            )

    # ------------------------------------------------------------------ files
    def _params_for_file(self) -> dict[str, Any]:
        p = self.get_params()
        p["features"] = list(p["features"]) if p["features"] else None
        p["moments_lags"] = list(p["moments_lags"])
        return p

    def to_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._check_is_fitted()
        a: dict[str, np.ndarray] = {}

        def put(prefix: str, state: dict[str, np.ndarray]) -> None:
            a.update({f"{prefix}/{k}": v for k, v in state.items()})

        put("G", self.G_.to_state()[0])
        put("keys", {"means": self.keys_.means, "prec_chol": self.keys_.prec_chol, "log_weights": self.keys_.log_weights})
        put("hmm", self.hmm_.to_state()[0])
        put("phase_hmm", self.phase_hmm_.to_state()[0])
        put("moments", self.moments_selector_.to_state()[0])
        put("euclid", {"Z": self.euclid_.Z_, "labels": self.euclid_.labels_})
        for i, d in enumerate(self.demos_):
            put(f"demo{i}", {"observed": d.observed, "controlled": d.controlled, "starts": self.seg_starts_[i],
                             "w": self.seg_w_[i], "corr": self.seg_corr_[i]})  # fmt: skip
            put(f"demo{i}/L", self.local_[i].to_state()[0])
        meta = {
            "labels": self.labels_,
            "markers": self.markers_,
            "fps": [d.fps for d in self.demos_],
            "facing_sign": self.facing_sign_,
            "bic": {str(k): v for k, v in self.keys_.bic.items()},
        }
        return a, meta

    @classmethod
    def from_state(cls, a: dict[str, np.ndarray], meta: dict[str, Any]) -> InteractionModel:
        def get(prefix: str) -> dict[str, np.ndarray]:
            n = len(prefix) + 1
            return {k[n:]: v for k, v in a.items() if k.startswith(prefix + "/")}

        m = cls._from_params(meta)
        m.labels_, m.markers_, m.facing_sign_ = meta["labels"], meta["markers"], float(meta["facing_sign"])
        m._index_interactions()
        m.G_ = PostureSpace.from_state(get("G"))
        m.keys_ = KeyPoses(
            a["keys/means"], a["keys/prec_chol"], a["keys/log_weights"], {int(k): v for k, v in meta["bic"].items()}
        )
        m.hmm_ = HMMSelector.from_state(get("hmm"))
        if "phase_hmm/params" not in a:
            raise ModelFileError("an interaction model from an older lfdkit (no phase HMM); fit it again")
        m.phase_hmm_ = PhaseHMMSelector.from_state(get("phase_hmm"))
        if "moments/params" not in a:
            raise ModelFileError("an interaction model from an older lfdkit (no nearest-moments selector); fit it again")
        moments = get("moments")
        if "lengths" not in moments:  # files before the partner prediction: one run of moments per demonstration
            moments["lengths"] = np.array([len(a[f"demo{i}/observed"]) for i in range(len(m.labels_))])
        m.moments_selector_ = MomentsSelector.from_state(moments)
        m.euclid_ = EuclideanSelector().fit(a["euclid/Z"], a["euclid/labels"])
        m.demos_, m.local_, m.seg_starts_, m.seg_w_, m.seg_corr_, m.demo_L_ = [], [], [], [], [], []
        for i, lab in enumerate(m.labels_):
            d = Demo(lab, a[f"demo{i}/observed"], a[f"demo{i}/controlled"], float(meta["fps"][i]))
            L = PostureSpace.from_state(get(f"demo{i}/L"))
            m.demos_.append(d)
            m.local_.append(L)
            m.demo_L_.append(L.transform(posture_features(d.observed, m.markers_, m._use)))
            m.seg_starts_.append(a[f"demo{i}/starts"])
            m.seg_w_.append(a[f"demo{i}/w"])
            m.seg_corr_.append(a[f"demo{i}/corr"])
        return m
