"""Paper 003, runtime (section V): the online :class:`Responder` (one ``step`` per observed pose: selection,
the partner's predicted frame, the interaction mesh deformed to the live pose, robot IK) and :func:`replay` over a
recording (scored by :mod:`lfdkit.systems.interaction_scoring`). The model it runs is
:class:`lfdkit.systems.interaction.InteractionModel`."""

from __future__ import annotations

import copy
import time
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lfdkit.base import Result
from lfdkit.errors import DataError, InvalidArgument
from lfdkit.interact.demos import VELOCITY_LAG, posture_features
from lfdkit.interact.mesh import TOPOLOGIES, deform
from lfdkit.interact.robot_arm import RobotArm
from lfdkit.progress import bar

if TYPE_CHECKING:
    from lfdkit.systems.interaction import InteractionModel

__all__ = ["Responder", "ResponseStep", "Replay", "replay"]


def _match_end(query: np.ndarray, series: np.ndarray) -> int:
    """The last series index of the best subsequence-DTW match of ``query`` (k, d) in ``series`` (n, d):
    dtaidistance's ``best_match().segment[1]``, without tracing the match's path back in Python (a quarter
    of the step's time) unless the best end could be a one-frame match, which ``best_match`` skips."""
    from dtaidistance.subsequence.dtw import subsequence_alignment

    sa = subsequence_alignment(query, series, use_c=True)
    sa.align()
    i = int(np.argmin(sa.matching))
    cost = sa.paths[-1, i + 1]  # accumulated squared distance of the best path ending on frame i
    # ... of the path that stays on frame i (length 1): every step but the first is off the diagonal
    one_frame = np.sum((query - series[i]) ** 2) + (len(query) - 1) * sa.settings.penalty**2
    if not np.isfinite(cost) or abs(cost - one_frame) <= 1e-12 + 1e-9 * abs(one_frame):  # np.isclose, cheaper
        return int(sa.best_match().segment[1])
    return i


@dataclass(frozen=True)
class ResponseStep(Result):
    """One :meth:`Responder.step`.

    label : the chosen interaction (the model's selector); phase_label : the phase HMM's choice;
        moments_label : the nearest moments' choice;
        baseline_label : the Euclidean baseline's (the paper's HMM: :meth:`Responder.paper_label`)
    posterior : (n_interactions,) the selector's P(interaction)
    demo, frame : the demonstration frame the mesh's edges and weights come from: with the model's
        ``prediction="moments"`` the chosen interaction's demonstration nearest to the live moment and its nearest
        frame; with ``"demo"`` its most probable demonstration and the DTW-matched frame
    controlled : (Nc, 3) m, the controlled agent's markers predicted and adapted to the live pose (pair frame)
    energy_before, energy_after : the interaction mesh's deformation energy before / after adaptation
    q : (n,) rad robot joint command; ee_target : (3,) m its end-effector target (robot world frame);
        ik_error_m : the IK's remaining position error (None without a robot)
    """

    label: str
    posterior: np.ndarray
    phase_label: str
    moments_label: str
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
        self._demos_of = [np.flatnonzero(model.demo_class_ == c) for c in range(model.n_interactions)]
        self._hand = model.markers_.index(f"{side[0]}_hand")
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
        self._moments = copy.copy(self.model.moments_selector_)
        self._moments.reset()
        if self.arm is not None:
            self.arm.reset()

    def _match_frame(self, i: int) -> int:
        """The demonstration frame matching the recent window: subsequence DTW in L_i over the frames of
        the phase HMM's most probable phase widened by the window (with the nearest moments: its most probable
        phase given demonstration i, which the phase HMM itself may not believe); with the paper's selector, segment
        matching (Euclidean) first and, once locked on interaction i, the search stays near the last
        match (the demonstration runs forward)."""
        m = self.model
        WL = m.local_[i].transform(np.array(self._feats))
        ZL = m.demo_L_[i]
        H = len(WL)
        if H < 3:
            return int(np.argmin(np.sum((ZL - WL[-1]) ** 2, axis=1)))
        if m.selector != "paper":  # the phase HMM knows where in the demonstration we are
            p0, p1 = self._phase.phase_frames(i, within=m.selector == "moments")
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
            return a + 1 + _match_end(WL, ZLv[a : b - 1])
        return a + _match_end(WL, ZL[a:b])

    def _nearest_moments(self, c: int) -> tuple[int, int, np.ndarray, np.ndarray]:
        """The demonstration frame the mesh adapts, predicted from the nearest moments: each of interaction
        ``c``'s demonstrations at its moment nearest to the live one, both agents' markers averaged over them
        (the k-nearest-neighbour regression of the partner; a mean over several people, which the partner
        error rewards over following one of them). Returns (the nearest demonstration, its frame: the mesh's
        edges and weights come from there, the averaged observed (No, 3) and controlled (Nc, 3) markers)."""
        m = self.model
        js = self._demos_of[c]
        frames, d2 = self._moments.nearest_frames(js)
        n = int(np.argmin(d2))
        ref_o = np.mean([m.demos_[j].observed[f] for j, f in zip(js, frames, strict=True)], axis=0)
        ref_c = np.mean([m.demos_[j].controlled[f] for j, f in zip(js, frames, strict=True)], axis=0)
        return int(js[n]), int(frames[n]), ref_o, ref_c

    def paper_label(self) -> str:
        """The paper's HMM's choice for the current window of key poses (for comparisons; with
        the other selectors the step itself does not compute it: a sizeable part of the step's budget)."""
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
        zv = np.concatenate([z[0], (z[0] - self._z[0]) / VELOCITY_LAG])
        post_phase = self._phase.step(zv, within=m.selector == "moments")
        post_moments = self._moments.step(feat[0])
        c_phase, i_phase = m.choose(post_phase)
        c_moments = int(np.argmax(post_moments))
        # interaction c, followed through its demonstration i
        if m.selector == "moments":  # the demonstration the phase HMM finds most probable
            c, i, posterior = c_moments, m.best_demo(c_moments, post_phase), post_moments
        elif m.selector == "phase":
            c, i, posterior = c_phase, i_phase, m.by_interaction(post_phase)
        else:
            post_paper = self._paper_posterior()
            c, i = m.choose(post_paper)
            posterior = m.by_interaction(post_paper)
        if m.prediction == "moments":
            i, t, ref_o, ref_c = self._nearest_moments(c)
        else:
            t = self._match_frame(i)
            ref_o, ref_c = m.demos_[i].observed[t], m.demos_[i].controlled[t]
        self._last = (i, t)
        seg = int(np.searchsorted(m.seg_starts_[i], t, side="right") - 1)
        edges = m.frame_edges(i, t, self.topology)
        X, e0, e1 = deform(ref_o, ref_c, pose, edges, m.seg_w_[i][seg], weight_scale=m.weight_scale)
        if m.prediction == "moments":  # the mesh carries the live pose over where the hands meet
            h = self._hand
            X = ref_c + np.exp(-((np.linalg.norm(ref_o[h] - ref_c[h]) / m.mesh_reach) ** 2)) * (X - ref_c)
        q = tgt = err = None
        if self.arm is not None:
            tgt = self.arm.target(X)
            q, err = self.arm.solve(tgt, self.dt)
        label, baseline = m.interactions_[c], m.labels_[m.euclid_.select(z[0])]
        return ResponseStep(label, posterior, m.interactions_[c_phase], m.interactions_[c_moments], baseline, i, t,
                            X, e0, e1, q, tgt, err)  # fmt: skip


@dataclass(frozen=True)
class Replay(Result):
    """A :class:`Responder` run over a recording (:func:`replay`), per frame (T rows).

    labels, moments, phase, paper, baseline : (T,) interaction indices into ``model.interactions_`` chosen by
        the model's selector, the nearest moments, the phase HMM, the paper's HMM and the Euclidean baseline
    demos, frames : (T,) each step's ``demo`` and ``frame`` (:class:`ResponseStep`)
    controlled : (T, Nc, 3) m adapted controlled markers (pair frame)
    energy_before, energy_after : (T,) deformation energies; latency_ms : (T,) the step's wall time
    q : (T, n) rad; ee, ee_target : (T, 3) m robot end effector and its target (robot world frame); ee_pair :
        (T, 3) m the end effector mapped back into the pair frame (None without a robot)
    """

    labels: np.ndarray
    moments: np.ndarray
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
            "moments",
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
        out["moments"].append(lab[s.moments_label])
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
