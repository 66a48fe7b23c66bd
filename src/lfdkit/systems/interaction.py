"""Paper 003: learning continuous human-robot interaction from human-human demonstrations.

Model learning (:class:`InteractionModel`): the observed agent's markers in the pair frame
(:mod:`lfdkit.interact.frames`) -> global posture space G (PCA over all demonstrations) -> GMM key
poses (K by BIC) -> an HMM with one state per interaction (the paper's) and our phase HMM (ordered
phases of each demonstration, Gaussian emissions on G and its velocity); per interaction a local posture space L_i
(PCA, 4-D) segmented by Hotelling's T^2, per-segment weights (Eq. 5) and marker correlations for the
interaction-mesh topology (Eq. 4).

Runtime (:class:`Responder`, one ``step`` per observed pose): the pose in G -> the phase HMM's filtered
posterior (or, with ``selector="paper"``, the window of H key poses -> the paper's HMM) -> interaction i;
the window in L_i aligned by subsequence DTW (dtaidistance) within the phase HMM's current phase (the
paper's selector: segment matching first) -> the demonstration frame t; the interaction mesh of frame t deformed to the live
observed pose (Eq. 6, observed markers hard constraints) -> the controlled agent's markers -> robot IK
(mink) on the gesture hand, shoulder-aligned and scaled to the robot's reach -> joint command.
"""

from __future__ import annotations

import copy
import time
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from lfdkit.base import Model, Result
from lfdkit.errors import DataError, InvalidArgument, ModelFileError
from lfdkit.interact.demos import (
    MARKERS,
    VELOCITY_LAG,
    Demo,
    align_rates,
    at_pair_rate,
    demo_from_pair,
    marker_positions,
    phase_features,
    posture_features,
)
from lfdkit.interact.frames import PairFrame, facing, pair_frame
from lfdkit.interact.mesh import TOPOLOGIES, deform, marker_correlation, mesh_edges, segment_weights
from lfdkit.interact.posture import KeyPoses, PostureSpace, fit_key_poses, segment_trajectory
from lfdkit.interact.robot_arm import RobotArm
from lfdkit.interact.selection import EuclideanSelector, HMMSelector, PhaseHMMSelector
from lfdkit.motion.motion import Motion
from lfdkit.progress import bar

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
SELECTORS = ("phase", "paper")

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
    selector : which HMM picks the interaction at run time: ``phase`` (ours, default: ordered phases per
        interaction, see :class:`~lfdkit.interact.selection.PhaseHMMSelector`) or ``paper`` (one state per
        interaction over the window's key poses); both are fitted and reported
    phase_len, phase_floor : the phase HMM's phase length (frames) and variance floor (x global variance)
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
        selector: str = "phase",
        phase_len: int = 15,
        phase_floor: float = 0.05,
        seed: int = 0,
    ) -> None:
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
        return c, int(np.argmax(np.where(self.demo_class_ == c, p_demo, -1.0)))

    def frame_for(self, observed: Motion, partner: Motion | None = None, frames: int = 10) -> PairFrame:
        """The pair frame of a new recording: toward the partner when given, else along the observed
        agent's facing direction (sign learned from the demonstrations)."""
        O = marker_positions(observed, self.markers_, "observed")
        ti = self.markers_.index("torso")
        if partner is not None:
            return pair_frame(O, ti, marker_positions(partner, self.markers_, "partner"), frames=frames)
        f = facing(O[:frames], ti, self.markers_.index("r_shoulder"), self.markers_.index("l_shoulder"))
        return pair_frame(O, ti, direction=self.facing_sign_ * f, frames=frames)

    def check_markers(self, n_markers: int) -> None:
        if n_markers != len(self.markers_):
            raise DataError(
                f"the model was trained on {len(self.markers_)} markers ({', '.join(self.markers_)}), got {n_markers}"
            )

    # ------------------------------------------------------------------ files
    def _params_for_file(self) -> dict[str, Any]:
        p = self.get_params()
        p["features"] = list(p["features"]) if p["features"] else None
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


@dataclass(frozen=True)
class ResponseStep(Result):
    """One :meth:`Responder.step`.

    label : the chosen interaction (the model's selector); phase_label : the phase HMM's choice;
        baseline_label : the Euclidean baseline's (the paper's HMM: :meth:`Responder.paper_label`)
    posterior : (n_interactions,) the selector's P(interaction)
    demo, frame : the demonstration followed (the chosen interaction's most probable one) and its matched frame
    controlled : (Nc, 3) m, the controlled agent's markers adapted to the live pose (pair frame)
    energy_before, energy_after : the interaction mesh's deformation energy before / after adaptation
    q : (n,) rad robot joint command; ee_target : (3,) m its end-effector target (robot world frame);
        ik_error_m : the IK's remaining position error (None without a robot)
    """

    label: str
    posterior: np.ndarray
    phase_label: str
    baseline_label: str
    demo: int
    frame: int
    controlled: np.ndarray
    energy_before: float
    energy_after: float
    q: np.ndarray | None = None
    ee_target: np.ndarray | None = None
    ik_error_m: float | None = None


class Responder:
    """Online responses: ``step(observed_pose)`` with the observed markers (No, 3) in the pair frame -> a
    :class:`ResponseStep` (the robot's joint command with a robot)."""

    def __init__(
        self,
        model: InteractionModel,
        robot=None,
        *,
        side: str = "right",
        topology: str | None = None,
        fps: float = 30.0,
        velocity_weight: float = 1.0,
    ) -> None:
        self.model = model
        self.velocity_weight = velocity_weight
        self.topology = topology or model.topology
        if self.topology not in TOPOLOGIES:
            raise InvalidArgument(f"topology must be one of {', '.join(TOPOLOGIES)}, got {self.topology!r}")
        self.arm = RobotArm(robot, model, side, fps) if robot is not None else None
        self.dt = 1.0 / fps
        self.reset()

    def reset(self) -> None:
        H = self.model.window
        self._poses: deque[np.ndarray] = deque(maxlen=H)
        self._feats: deque[np.ndarray] = deque(maxlen=H)
        self._last: tuple[int, int] | None = None
        self._z: deque[np.ndarray] = deque(maxlen=VELOCITY_LAG + 1)
        self._phase = copy.copy(self.model.phase_hmm_)
        self._phase.reset()
        if self.arm is not None:
            self.arm.reset()

    def _match_frame(self, i: int) -> int:
        """The demonstration frame matching the recent window: subsequence DTW in L_i over the frames of
        the phase HMM's most probable phase widened by the window; with the paper's selector, segment
        matching (Euclidean) first and, once locked on interaction i, the search stays near the last
        match (the demonstration runs forward)."""
        from dtaidistance.subsequence.dtw import subsequence_alignment

        m = self.model
        WL = m.local_[i].transform(np.array(self._feats))
        ZL = m.demo_L_[i]
        H = len(WL)
        if H < 3:
            return int(np.argmin(np.sum((ZL - WL[-1]) ** 2, axis=1)))
        if m.selector == "phase":  # the phase HMM knows where in the demonstration we are
            p0, p1 = self._phase.phase_frames(i)
            a, b = max(p0 - H, 0), min(p1 + H, len(ZL))
        elif self._last is not None and self._last[0] == i:
            t0 = self._last[1]
            a, b = max(t0 - H - 5, 0), min(t0 + 2 * m.window, len(ZL))
        else:
            starts = m.seg_starts_[i]
            tail = WL[-min(H, 10) :]
            d = np.sqrt(np.sum((tail[:, None] - ZL[None]) ** 2, axis=2))  # (k, T_i)
            s = int(np.argmin(np.minimum.reduceat(d, starts, axis=1).mean(0)))  # segment matching
            a = max(int(starts[s]) - H, 0)
            b = min((int(starts[s + 1]) if s + 1 < len(starts) else len(ZL)) + H, len(ZL))
        if self.velocity_weight > 0:  # shape + motion: the hold at another height still reads as a hold
            c = self.velocity_weight * m.vel_scale_[i]
            WL = np.hstack([WL[1:], c * np.diff(WL, axis=0)])
            ZLv = np.hstack([ZL[1:], c * np.diff(ZL, axis=0)])
            a = max(a - 1, 0)
            match = subsequence_alignment(WL, ZLv[a : b - 1], use_c=True).best_match()
            return a + 1 + int(match.segment[1])
        match = subsequence_alignment(WL, ZL[a:b], use_c=True).best_match()
        return a + int(match.segment[1])

    def paper_label(self) -> str:
        """The paper's HMM's choice for the current window of key poses (for comparisons; with
        ``selector="phase"`` the step itself does not compute it: 0.2 ms of a 3 ms budget)."""
        return self.model.interactions_[self.model.choose(self._paper_posterior())[0]]

    def _paper_posterior(self) -> np.ndarray:
        """The paper's HMM posterior per demonstration over the window's key poses (from the window's features)."""
        m = self.model
        return m.hmm_.posterior(m.keys_.assign(m.G_.transform(np.array(self._feats))))

    def step(self, observed_pose: np.ndarray) -> ResponseStep:
        m = self.model
        pose = np.asarray(observed_pose, float)
        if pose.ndim != 2 or pose.shape[1] != 3:
            raise DataError(f"an observed pose must be (n_markers, 3), got {pose.shape}")
        m.check_markers(len(pose))
        self._poses.append(pose)
        feat = posture_features(pose, m.markers_, m._use)
        self._feats.append(feat[0])
        z = m.G_.transform(feat)
        self._z.append(z[0])
        post_phase = self._phase.step(np.concatenate([z[0], (z[0] - self._z[0]) / VELOCITY_LAG]))
        post_demo = post_phase if m.selector == "phase" else self._paper_posterior()
        c, i = m.choose(post_demo)  # interaction c, followed through its demonstration i
        c_phase = c if m.selector == "phase" else m.choose(post_phase)[0]
        t = self._match_frame(i)
        self._last = (i, t)
        demo = m.demos_[i]
        starts = m.seg_starts_[i]
        seg = int(np.searchsorted(starts, t, side="right") - 1)
        edges = mesh_edges(demo.observed[t], demo.controlled[t], self.topology, m.seg_corr_[i][seg])
        X, e0, e1 = deform(
            demo.observed[t], demo.controlled[t], pose, edges, m.seg_w_[i][seg], weight_scale=m.weight_scale
        )
        q = tgt = err = None
        if self.arm is not None:
            tgt = self.arm.target(X)
            q, err = self.arm.solve(tgt, self.dt)
        label, baseline = m.interactions_[c], m.labels_[m.euclid_.select(z[0])]
        return ResponseStep(label, m.by_interaction(post_demo), m.interactions_[c_phase], baseline, i, t, X, e0, e1,
                            q, tgt, err)  # fmt: skip


@dataclass(frozen=True)
class Replay(Result):
    """A :class:`Responder` run over a recording (:func:`replay`), per frame (T rows).

    labels, phase, paper, baseline : (T,) interaction indices into ``model.interactions_`` chosen by the
        model's selector, the phase HMM, the paper's HMM and the Euclidean baseline
    demos, frames : (T,) the demonstration followed and its matched frame
    controlled : (T, Nc, 3) m adapted controlled markers (pair frame)
    energy_before, energy_after : (T,) deformation energies; latency_ms : (T,) the step's wall time
    q : (T, n) rad; ee, ee_target : (T, 3) m robot end effector and its target (robot world frame); ee_pair :
        (T, 3) m the end effector mapped back into the pair frame (None without a robot)
    """

    labels: np.ndarray
    phase: np.ndarray
    paper: np.ndarray
    baseline: np.ndarray
    demos: np.ndarray
    frames: np.ndarray
    controlled: np.ndarray
    energy_before: np.ndarray
    energy_after: np.ndarray
    latency_ms: np.ndarray
    q: np.ndarray | None = None
    ee_target: np.ndarray | None = None
    ee: np.ndarray | None = None
    ee_pair: np.ndarray | None = None


def replay(
    model: InteractionModel,
    observed: np.ndarray,
    *,
    robot=None,
    side: str = "right",
    topology: str | None = None,
    fps: float = 30.0,
    velocity_weight: float = 1.0,
) -> Replay:
    """Run a :class:`Responder` over an observed trajectory (T, No, 3) in the pair frame: a :class:`Replay`."""
    r = Responder(model, robot, side=side, topology=topology, fps=fps, velocity_weight=velocity_weight)
    T = len(observed)
    lab = {n: i for i, n in enumerate(model.interactions_)}
    out: dict[str, list] = {
        k: []
        for k in (
            "labels",
            "phase",
            "paper",
            "baseline",
            "demos",
            "frames",
            "controlled",
            "energy_before",
            "energy_after",
            "latency_ms",
            "q",
            "ee_target",
        )
    }
    for t in bar(range(T), desc="responding", unit="frame"):
        t0 = time.perf_counter()
        s = r.step(observed[t])
        out["latency_ms"].append((time.perf_counter() - t0) * 1e3)
        out["labels"].append(lab[s.label])
        out["baseline"].append(lab[s.baseline_label])
        out["phase"].append(lab[s.phase_label])
        out["paper"].append(lab[r.paper_label()])  # after the timing: not part of the step
        for k in ("demos", "frames", "controlled", "energy_before", "energy_after"):
            out[k].append(getattr(s, {"frames": "frame", "demos": "demo"}.get(k, k)))
        if robot is not None:
            out["q"].append(s.q)
            out["ee_target"].append(s.ee_target)
    res = {k: np.array(v) for k, v in out.items() if v}
    if robot is not None:
        arm = robot.mapping["arms"][side]
        res["ee"] = robot.fk(res["q"], [arm["end_effector"]])[:, 0]
        res["ee_pair"] = r.arm.to_pair(res["ee"], res["controlled"])
    return Replay(**res)


def prepare_observed(
    model: InteractionModel,
    observed: Motion,
    partner: Motion | None = None,
    *,
    offset: np.ndarray | None = None,
    speed: float = 1.0,
    fps: float = 30.0,
) -> tuple[np.ndarray, np.ndarray | None]:
    """A new recording as the responder sees it: markers (T, No, 3) in its pair frame at ``fps``, played
    ``speed`` times faster and shifted by ``offset`` (3,) metres in the pair frame; the partner's markers
    likewise (shifted too: the meeting point moves with the observed agent), or None."""
    from lfdkit.motion.ops import resample

    if not (np.isfinite(speed) and 0.1 <= speed <= 10):
        raise InvalidArgument(f"speed must be within 0.1..10, got {speed}")
    if partner is not None:
        observed, partner = align_rates(observed, partner, fps)
    else:
        observed = at_pair_rate(observed, fps)
    if abs(speed - 1.0) > 1e-9:
        observed = resample(observed, observed.fps / speed).copy(fps=observed.fps)
        partner = None if partner is None else resample(partner, partner.fps / speed).copy(fps=partner.fps)
    frame = model.frame_for(observed, partner)
    O = frame.apply(marker_positions(observed, model.markers_, "observed"))
    P = None if partner is None else frame.apply(marker_positions(partner, model.markers_, "partner"))
    if offset is not None:
        O = O + np.asarray(offset, float)
        P = None if P is None else P + np.asarray(offset, float)
    return O, P


def _segment(spec: str | None, T: int) -> slice:
    if spec is None:
        return slice(0, T)
    try:
        a, b = (int(x) for x in spec.split(":"))
    except ValueError:
        raise InvalidArgument(f"segment must be START:END frames, got {spec!r}") from None
    if not 0 <= a < b <= T:
        raise InvalidArgument(f"segment {a}:{b} is outside the recording's {T} frames")
    return slice(a, b)


def evaluate_run(
    model: InteractionModel,
    observed: Motion,
    robot,
    *,
    partner: Motion | None = None,
    truth_label: str | None = None,
    segment: str | None = None,
    offset: np.ndarray | None = None,
    speed: float = 1.0,
    side: str = "right",
    topology: str | None = None,
) -> dict[str, Any]:
    """Respond to a recording with a robot and score it (the ``lfdkit interact run`` metrics).

    Returns ``metrics``, ``trajectory`` (robot JointTrajectory), ``replay`` (per-frame arrays),
    ``observed`` / ``partner`` (pair-frame markers).
    """
    from lfdkit.robots.trajectory import JointTrajectory

    if truth_label is not None and truth_label not in model.interactions_:
        raise InvalidArgument(
            f"--truth-label {truth_label!r} is not one of the model's interactions {model.interactions_}"
        )
    O, P = prepare_observed(model, observed, partner, offset=offset, speed=speed)
    rep = replay(model, O, robot=robot, side=side, topology=topology)
    sl = _segment(segment, len(O))
    lat = rep["latency_ms"][5:] if len(O) > 10 else rep["latency_ms"]
    hand = model.markers_.index(f"{side[0]}_hand")
    metrics: dict[str, Any] = {"frames": int(len(O))}
    if truth_label is not None:
        k = model.interactions_.index(truth_label)
        metrics["selection_accuracy"] = float(np.mean(rep["labels"][sl] == k))
        metrics["baseline_accuracy"] = float(np.mean(rep["baseline"][sl] == k))
        metrics["phase_hmm_accuracy"] = float(np.mean(rep["phase"][sl] == k))
        metrics["paper_hmm_accuracy"] = float(np.mean(rep["paper"][sl] == k))
    if P is not None:
        C = rep["controlled"]
        metrics["hand_error_m"] = float(np.mean(np.linalg.norm(C[sl, hand] - P[sl, hand], axis=1)))
        # at the real hands' closest approach (the hand-over, the shake, the bump): what the answer is for
        t = sl.start + int(np.argmin(np.linalg.norm(O[sl, hand] - P[sl, hand], axis=1)))
        metrics["contact_hand_error_m"] = float(np.linalg.norm(C[t, hand] - P[t, hand]))
        # where the partner stands is not in the observed person's motion: the adapted agent keeps the
        # demonstration's placement, and at rest this offset is most of hand_error_m
        ti = model.markers_.index("torso")
        metrics["partner_placement_error_m"] = float(np.mean(np.linalg.norm(C[sl, ti] - P[sl, ti], axis=1)))
    metrics.update(
        robot_hand_error_m=float(np.mean(np.linalg.norm(rep["ee"][sl] - rep["ee_target"][sl], axis=1))),
        deformation_energy_before=float(np.mean(rep["energy_before"][sl])),
        deformation_energy_after=float(np.mean(rep["energy_after"][sl])),
        latency_ms_p50=float(np.percentile(lat, 50)),
        latency_ms_p99=float(np.percentile(lat, 99)),
        joint_limit_violations=int(robot.limit_violations(rep["q"])),
        interactions_selected={
            model.interactions_[i]: int(n)
            for i, n in enumerate(np.bincount(rep["labels"][sl], minlength=model.n_interactions))
        },
    )
    traj = JointTrajectory(
        rep["q"],
        robot.joints,
        30.0,
        robot.name,
        meta={"system": "interaction", "labels": [model.interactions_[i] for i in rep["labels"]]},
    )
    return {
        "metrics": metrics,
        "trajectory": traj,
        "replay": rep,
        "observed": O,
        "partner": P,
        "hand": hand,
        "model": model,
    }
