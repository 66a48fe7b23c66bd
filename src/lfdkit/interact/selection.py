"""Interaction selection (paper 003, IV-B and V): an HMM over key-pose sequences, and the Euclidean
nearest-pose baseline (the paper's DSTC), our phase HMM (ordered phases per interaction, Gaussian
emissions on posture and velocity, filtered over the whole history) and the nearest demonstrated moments
(k nearest neighbours of the pose and its recent change, filtered over time: the default)."""

from __future__ import annotations

from collections import deque

import numpy as np

from lfdkit.base import Model
from lfdkit.errors import DataError, InvalidArgument, ModelFileError

__all__ = ["collapse", "causal_velocity", "delay_embed", "HMMSelector", "PhaseHMMSelector", "MomentsSelector",
           "EuclideanSelector"]  # fmt: skip


def collapse(seq: np.ndarray) -> np.ndarray:
    """Drop consecutive repeats: a key pose is appended when the most probable one changes."""
    seq = np.asarray(seq, int)
    if seq.size == 0:
        return seq
    keep = np.concatenate([[True], seq[1:] != seq[:-1]])
    return seq[keep]


class HMMSelector(Model):
    """One hidden state per interaction; discrete observations = key-pose indices.

    Emissions and transitions are estimated by counting over the demonstrations' collapsed key-pose
    sequences (as the paper does, each interaction recorded separately); inference is hmmlearn's
    ``CategoricalHMM`` forward-backward, whose posterior at the last observation is the filtered one.
    """

    def __init__(self, stay: float = 0.95, smoothing: float = 0.5) -> None:
        self.stay, self.smoothing = stay, smoothing

    def fit(self, sequences: list[np.ndarray], n_symbols: int) -> HMMSelector:
        S = len(sequences)
        if S < 1:
            raise DataError("the HMM needs at least one interaction")
        self._forget()
        E = np.full((S, n_symbols), self.smoothing)
        for s, seq in enumerate(sequences):
            np.add.at(E[s], collapse(seq), 1.0)
        self.emission_ = E / E.sum(1, keepdims=True)
        self.transmat_ = np.full((S, S), (1 - self.stay) / max(S - 1, 1)) if S > 1 else np.ones((1, 1))
        np.fill_diagonal(self.transmat_, self.stay if S > 1 else 1.0)
        self._build()
        return self

    def _build(self) -> None:
        from hmmlearn.hmm import CategoricalHMM

        S, K = self.emission_.shape
        h = CategoricalHMM(S, init_params="", params="", implementation="scaling")
        h.n_features = K
        h.startprob_ = np.full(S, 1.0 / S)
        h.transmat_ = self.transmat_
        h.emissionprob_ = self.emission_
        self.hmm_ = h

    def posterior(self, keys: np.ndarray) -> np.ndarray:
        """Key-pose indices of the recent window (H,) -> P(interaction | window), shape (S,).

        The filtered posterior at the last observation by a numpy forward pass: identical to
        hmmlearn's ``predict_proba(...)[-1]`` (tested) but much cheaper per runtime step: hmmlearn validates its
        input on every call, a large part of the step's budget."""
        seq = collapse(keys)
        a = self.hmm_.startprob_ * self.emission_[:, seq[0]]
        a /= a.sum()
        for o in seq[1:]:
            a = (a @ self.transmat_) * self.emission_[:, o]
            a /= a.sum()
        return a

    def posterior_hmmlearn(self, keys: np.ndarray) -> np.ndarray:
        """The same posterior computed by hmmlearn (reference for :meth:`posterior`)."""
        return self.hmm_.predict_proba(collapse(keys).reshape(-1, 1))[-1]

    def to_state(self) -> tuple[dict[str, np.ndarray], dict]:
        self._check_is_fitted()
        return {"emission": self.emission_, "transmat": self.transmat_}, {}

    @classmethod
    def from_state(cls, s: dict[str, np.ndarray], meta: dict | None = None) -> HMMSelector:
        h = cls._from_params(meta or {})
        h.emission_, h.transmat_ = s["emission"], s["transmat"]
        h._build()
        return h


class EuclideanSelector(Model):
    """The baseline: the interaction of the nearest demonstrated pose in the global posture space."""

    def fit(self, Z: np.ndarray, labels: np.ndarray) -> EuclideanSelector:
        from scipy.spatial import cKDTree

        self._forget()
        self.Z_, self.labels_ = np.asarray(Z, float), np.asarray(labels, int)
        self._tree = cKDTree(self.Z_)
        return self

    def select(self, z: np.ndarray) -> int:
        return int(self.labels_[self._tree.query(np.asarray(z, float))[1]])


def causal_velocity(Z: np.ndarray, lag: int = 3) -> np.ndarray:
    """Per-frame velocity from the past only, (T, d) -> (T, d): ``(Z[t] - Z[t - lag]) / lag`` (the first
    frames difference against frame 0). The runtime computes the same row from its last ``lag + 1`` poses."""
    Z = np.asarray(Z, float)
    idx = np.maximum(np.arange(len(Z)) - lag, 0)
    return (Z - Z[idx]) / lag


class PhaseHMMSelector(Model):
    """Interaction selection by an HMM whose states are the ordered phases of each demonstration.

    The paper's HMM has one state per interaction and counts key poses, so it sees which poses occur but
    not in which order: the rocket fist-bump (bump low, rise together) and the parachute (bump high, sink
    together) visit the same poses in reverse order. Here each demonstration's feature trajectory
    (T_i, d) (posture-space coordinates plus their causal velocity) is cut into phases of
    ``phase_len`` frames; each phase is a state with a diagonal Gaussian (the phase's variance plus
    ``floor`` x the variance over all demonstrations, so another person's poses stay plausible); a phase
    stays with probability ``1 - 1/length`` (its demonstrated duration on average), moves on to the next
    phase, or with probability ``skip`` of moving on skips one (a faster person); a demonstration's last
    phase moves on to the first phase of any interaction (the next interaction). The posterior is
    filtered online over the whole history (forward algorithm), so the choice keeps the context of the
    whole interaction, not only the last H poses. P(interaction) = the sum over its phases.

    The model is an ordinary Gaussian HMM: :meth:`to_hmmlearn` builds the same one in hmmlearn, whose
    ``predict_proba`` on a prefix gives the same filtered posterior (tested); :meth:`step` is our numpy
    forward step because it runs once per pose in a 3 ms budget.
    """

    def __init__(self, phase_len: int = 15, floor: float = 0.05, skip: float = 0.1) -> None:
        if phase_len < 2:
            raise InvalidArgument(f"phase_len must be >= 2 frames, got {phase_len}")
        if not (floor > 0 and 0 <= skip < 1):
            raise InvalidArgument(f"need floor > 0 and 0 <= skip < 1, got floor={floor}, skip={skip}")
        self.phase_len, self.floor, self.skip = phase_len, floor, skip

    def fit(self, sequences: list[np.ndarray]) -> PhaseHMMSelector:
        """``sequences``: per interaction its feature trajectory (T_i, d)."""
        if not sequences:
            raise DataError("the phase HMM needs at least one interaction")
        seqs = [np.asarray(x, float) for x in sequences]
        if any(x.ndim != 2 or len(x) < 2 for x in seqs) or len({x.shape[1] for x in seqs}) != 1:
            raise DataError(f"feature trajectories must be (T >= 2, d) with one d, got {[x.shape for x in seqs]}")
        self._forget()
        g = np.concatenate(seqs).var(0) + 1e-12
        means, var, owner, length, bounds = [], [], [], [], []
        for i, x in enumerate(seqs):
            start = 0
            for chunk in np.array_split(x, max(len(x) // self.phase_len, 1)):
                means.append(chunk.mean(0))
                var.append(chunk.var(0) + self.floor * g)
                owner.append(i)
                length.append(len(chunk))
                bounds.append((start, start + len(chunk)))
                start += len(chunk)
        self.means_, self.var_, self.owner_ = np.array(means), np.array(var), np.array(owner)
        self.bounds_ = np.array(bounds, dtype=int)
        self.transmat_ = self._transitions(np.array(length), len(seqs))
        first = self.first_phases
        self.startprob_ = np.zeros(len(means))
        self.startprob_[first] = 1.0 / len(first)
        self._prep()
        return self

    @property
    def n_interactions(self) -> int:
        return int(self.owner_.max()) + 1

    @property
    def first_phases(self) -> np.ndarray:
        return np.flatnonzero(np.concatenate([[True], self.owner_[1:] != self.owner_[:-1]]))

    def _transitions(self, length: np.ndarray, S: int) -> np.ndarray:
        N, o = len(length), self.owner_
        first = self.first_phases
        A = np.zeros((N, N))
        for j in range(N):
            stay = 1.0 - 1.0 / max(length[j], 2)
            A[j, j] = stay
            if j + 1 < N and o[j + 1] == o[j]:
                if j + 2 < N and o[j + 2] == o[j]:
                    A[j, j + 1], A[j, j + 2] = (1 - stay) * (1 - self.skip), (1 - stay) * self.skip
                else:
                    A[j, j + 1] = 1 - stay
            else:
                A[j, first] = (1 - stay) / S
        return A

    def _prep(self) -> None:
        self._inv = 1.0 / self.var_
        self._c = -0.5 * np.log(self.var_).sum(1)
        # the same chain kept within each demonstration (its last phase stays or starts it again): the
        # filtered phase *given* that demonstration, for when another selector chose it
        W = self.transmat_ * (self.owner_[:, None] == self.owner_[None, :])
        last = np.flatnonzero(np.append(self.owner_[1:] != self.owner_[:-1], True))
        W[last, self.first_phases] += 1.0 - W[last].sum(1)
        self._within = W
        self._within_start = np.zeros(len(self.owner_))
        self._within_start[self.first_phases] = 1.0
        self.reset()

    def reset(self) -> None:
        """Forget the history (a new interaction session)."""
        self._alpha: np.ndarray | None = None
        self._alpha_within: np.ndarray | None = None

    def step(self, x: np.ndarray, within: bool = False) -> np.ndarray:
        """One feature vector (d,) -> P(interaction | all features since :meth:`reset`), shape (S,).
        ``within``: also filter each demonstration's own chain (for :meth:`phase_frames` ``within``; a
        second forward step, so only when a session asks for it on every step)."""
        d = np.asarray(x, float) - self.means_
        ll = self._c - 0.5 * np.einsum("nd,nd->n", d * d, self._inv)
        e = np.exp(ll - ll.max())
        a = (self.startprob_ if self._alpha is None else self._alpha @ self.transmat_) * e
        s = a.sum()
        self._alpha = a / s if s > 0 and np.isfinite(s) else self.startprob_.copy()
        if within:
            self._step_within(e)
        return np.bincount(self.owner_, self._alpha, minlength=self.n_interactions)

    def _step_within(self, e: np.ndarray) -> None:
        """The forward step of every demonstration's own chain, with this frame's emission ratios ``e`` (N,)."""
        w = (self._within_start if self._alpha_within is None else self._alpha_within @ self._within) * e
        z = np.bincount(self.owner_, w, minlength=self.n_interactions)[self.owner_]
        self._alpha_within = np.where(z > 0, w / np.where(z > 0, z, 1.0), self._within_start)

    def phase_frames(self, i: int, within: bool = False) -> tuple[int, int]:
        """Frames [start, end) of interaction ``i``'s demonstration in its most probable phase now: where
        the demonstration is, in time (the phases run forward, so the rest before an interaction is not
        mistaken for the rest after it). ``within``: the most probable phase given that the person performs
        this demonstration (its own chain filtered alone, by :meth:`step` with ``within``), not the joint one:
        for a demonstration another selector chose while this HMM believes a different one."""
        alpha = self._alpha_within if within else self._alpha
        if alpha is None:
            j = int(np.flatnonzero(self.owner_ == i)[0])
        else:
            j = int(np.argmax(np.where(self.owner_ == i, alpha, -1.0)))
        return int(self.bounds_[j, 0]), int(self.bounds_[j, 1])

    def filter(self, X: np.ndarray) -> np.ndarray:
        """Features (T, d) -> filtered P(interaction) per frame (T, S), from a fresh history."""
        self.reset()
        out = np.array([self.step(x) for x in np.asarray(X, float)])
        self.reset()
        return out

    def to_hmmlearn(self):
        """The same model as an hmmlearn ``GaussianHMM`` (diagonal covariances, fixed parameters)."""
        from hmmlearn.hmm import GaussianHMM

        h = GaussianHMM(len(self.means_), covariance_type="diag", init_params="", params="")
        h.startprob_, h.transmat_, h.means_, h.covars_ = self.startprob_, self.transmat_, self.means_, self.var_
        return h

    def to_state(self) -> tuple[dict[str, np.ndarray], dict]:
        self._check_is_fitted()
        return {
            "means": self.means_,
            "var": self.var_,
            "owner": self.owner_,
            "transmat": self.transmat_,
            "startprob": self.startprob_,
            "bounds": self.bounds_,
            "params": np.array([self.phase_len, self.floor, self.skip], float),
        }, {}

    @classmethod
    def from_state(cls, s: dict[str, np.ndarray], meta: dict | None = None) -> PhaseHMMSelector:
        p = s["params"]
        h = cls(int(p[0]), float(p[1]), float(p[2]))
        h.means_, h.var_, h.owner_ = s["means"], s["var"], s["owner"].astype(int)
        h.transmat_, h.startprob_, h.bounds_ = s["transmat"], s["startprob"], s["bounds"].astype(int)
        h._prep()
        return h


def delay_embed(F: np.ndarray, lags: tuple[int, ...]) -> np.ndarray:
    """Features (T, d) -> moments (T, d (1 + len(lags))): each frame's features and their change over each
    lag, ``F[t] - F[max(t - lag, 0)]`` (from the past only; the first frames difference against frame 0)."""
    F = np.asarray(F, float)
    t = np.arange(len(F))
    return np.hstack([F] + [F - F[np.maximum(t - lag, 0)] for lag in lags])


class MomentsSelector(Model):
    """Interaction selection by the nearest demonstrated moments, filtered over time.

    A *moment* is one frame's posture features and their change over the last ``lags`` frames
    (:func:`delay_embed`: where the hand is and where it came from, at 1/6, 1/2 and 1 s at 30 Hz), each
    dimension standardised over the demonstrations. Of the ``k`` x (number of demonstrations) nearest
    demonstrated moments (exhaustive: one matrix-vector product and a partial sort per step, which on these
    20-30-D moments beats both scipy's cKDTree query and scikit-learn's ``KNeighborsClassifier``, whose
    per-call input validation alone is a large part of the step's budget), each
    interaction's count divided by its number of moments is P(interaction | moment) up to normalisation
    (the k-nearest-neighbour density ratio with equal priors: a longer or more often demonstrated
    interaction does not win by its frame count; scikit-learn's ``predict_proba`` reweighted so, tested).
    A sticky forward filter then keeps the choice from flipping frame by frame: the belief stays with
    probability ``stay`` (else restarts uniformly) and is multiplied by each frame's probabilities plus
    ``floor`` (the same share for every interaction, so no interaction is ever ruled out for good, and one
    frame's odds are at most (1 + floor) / floor: a few frames whose neighbours are another interaction's,
    the hand coming down after a wave, do not overturn a belief built over many).

    Why not only the phase HMM: it scores a new person by how close they pass each demonstration's phase
    means in that demonstration's order, so a person who pumps a hand-shake three times where the
    demonstrator pumped twice, or holds the rocket fist-bump longer, runs out of phases; the nearest
    moments need no alignment, and the recent change tells the rising rocket from the sinking parachute
    (leave-one-pair-out on the real recordings: docs/interaction.md).
    """

    def __init__(
        self, k: int = 1, lags: tuple[int, ...] = (5, 15, 30), stay: float = 0.995, floor: float = 0.5
    ) -> None:
        lags = tuple(int(x) for x in lags)
        if not (np.isfinite(floor) and floor > 0):
            raise InvalidArgument(f"floor must be a positive share of the evidence, got {floor}")
        if k < 1:
            raise InvalidArgument(f"k must be >= 1 neighbours per demonstration, got {k}")
        if not lags or min(lags) < 1:
            raise InvalidArgument(f"lags must be one or more positive frame counts, got {lags}")
        if not 0 <= stay < 1:
            raise InvalidArgument(f"stay must be in [0, 1), got {stay}")
        self.k, self.lags, self.stay, self.floor = int(k), lags, float(stay), float(floor)

    def fit(self, sequences: list[np.ndarray], labels: np.ndarray) -> MomentsSelector:
        """``sequences``: per demonstration its posture features (T_i, d); ``labels`` (n_demos,): each
        one's interaction index (0..S-1; several demonstrations may share one)."""
        seqs = [np.asarray(x, float) for x in sequences]
        labels = np.asarray(labels, int)
        if not seqs or len(labels) != len(seqs):
            raise DataError(f"need one label per feature trajectory, got {len(labels)} for {len(seqs)}")
        if any(x.ndim != 2 or len(x) < 1 for x in seqs) or len({x.shape[1] for x in seqs}) != 1:
            raise DataError(f"feature trajectories must be (T, d) with one d, got {[x.shape for x in seqs]}")
        self._forget()
        E = np.concatenate([delay_embed(x, self.lags) for x in seqs])
        self.mean_ = E.mean(0)
        self.scale_ = np.where(E.std(0) > 1e-12, E.std(0), 1.0)
        self.moments_ = (E - self.mean_) / self.scale_
        self.moment_labels_ = np.concatenate([np.full(len(x), c) for x, c in zip(seqs, labels, strict=True)])
        self.lengths_ = np.array([len(x) for x in seqs], dtype=int)
        self.n_interactions_ = int(labels.max()) + 1
        self.n_demos_ = len(seqs)
        self._prep()
        return self

    def _prep(self) -> None:
        self._sq = np.einsum("nd,nd->n", self.moments_, self.moments_)
        self._starts = np.concatenate([[0], np.cumsum(self.lengths_)[:-1]]).astype(int)
        self._kk = min(self.k * self.n_demos_, len(self.moments_))
        count = np.bincount(self.moment_labels_, minlength=self.n_interactions_).astype(float)
        self._per_moment = 1.0 / np.maximum(count, 1.0)
        self.reset()

    def reset(self) -> None:
        """Forget the history (a new interaction session)."""
        self._belief: np.ndarray | None = None
        self._recent: deque[np.ndarray] = deque(maxlen=max(self.lags) + 1)
        self._last_d2: np.ndarray | None = None

    def nearest_frames(self, demos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """After :meth:`step`: for each demonstration index in ``demos`` (n,), its moment nearest to the
        last frame's, as (frame within that demonstration (n,), squared standardised distance (n,))."""
        if self._last_d2 is None:
            raise InvalidArgument("nearest_frames needs a step() first")
        frames, d2 = np.empty(len(demos), dtype=int), np.empty(len(demos))
        for n, j in enumerate(np.asarray(demos, int)):
            a = self._starts[j]
            f = int(np.argmin(self._last_d2[a : a + self.lengths_[j]]))
            frames[n], d2[n] = f, self._last_d2[a + f]
        return frames, d2

    def proba(self, moments: np.ndarray, *, keep: bool = False) -> np.ndarray:
        """Moments (T, D) (unstandardised, from :func:`delay_embed`) -> P(interaction | moment) (T, S), unfiltered
        (``keep``: remember the last row's squared distances to every moment, for :meth:`nearest_frames`)."""
        Q = (np.atleast_2d(moments) - self.mean_) / self.scale_
        S, k = self.n_interactions_, self._kk
        P = np.empty((len(Q), S))
        for a in range(0, len(Q), 1024):  # squared distances less |q|^2 (the same order), a block at a time
            D = self._sq[None] - 2.0 * (Q[a : a + 1024] @ self.moments_.T)
            if keep:
                self._last_d2 = np.maximum(D[-1] + Q[-1] @ Q[-1], 0.0)
            near = np.argpartition(D, k - 1, axis=1)[:, :k] if k < D.shape[1] else np.argsort(D, axis=1)
            lab = self.moment_labels_[near] + S * np.arange(len(D))[:, None]
            P[a : a + 1024] = np.bincount(lab.ravel(), minlength=S * len(D)).reshape(len(D), S)
        P *= self._per_moment
        return P / P.sum(1, keepdims=True)

    def _update(self, p: np.ndarray) -> np.ndarray:
        S = self.n_interactions_
        prior = np.full(S, 1.0 / S) if self._belief is None else self.stay * self._belief + (1 - self.stay) / S
        b = prior * (p + self.floor)
        self._belief = b / b.sum()
        return self._belief

    def step(self, f: np.ndarray) -> np.ndarray:
        """One frame's posture features (d,) -> filtered P(interaction | all frames since :meth:`reset`), (S,)."""
        self._recent.append(np.asarray(f, float))
        cur, n = self._recent[-1], len(self._recent)
        m = np.concatenate([cur] + [cur - self._recent[max(n - 1 - lag, 0)] for lag in self.lags])
        return self._update(self.proba(m, keep=True)[0]).copy()

    def filter(self, F: np.ndarray) -> np.ndarray:
        """Posture features (T, d) -> filtered P(interaction) per frame (T, S), from a fresh history (the
        same as :meth:`step` frame by frame, tested; the search batched)."""
        self.reset()
        P = self.proba(delay_embed(F, self.lags))
        out = np.array([self._update(p) for p in P])
        self.reset()
        return out

    def to_state(self) -> tuple[dict[str, np.ndarray], dict]:
        self._check_is_fitted()
        return {
            "moments": self.moments_,
            "labels": self.moment_labels_,
            "mean": self.mean_,
            "scale": self.scale_,
            "params": np.array([self.k, self.stay, self.n_interactions_, self.n_demos_, self.floor], float),
            "lags": np.array(self.lags, int),
            "lengths": self.lengths_,
        }, {}

    @classmethod
    def from_state(cls, s: dict[str, np.ndarray], meta: dict | None = None) -> MomentsSelector:
        p = s["params"]
        # a file from before the floor was a setting: half of one of the k x demonstrations neighbours' share
        floor = float(p[4]) if len(p) > 4 else 0.5 / min(int(p[0]) * int(p[3]), len(s["moments"]))
        h = cls(int(p[0]), tuple(int(x) for x in s["lags"]), float(p[1]), floor)
        if "lengths" not in s:
            raise ModelFileError("a nearest-moments state from an older lfdkit has no per-demonstration moment counts; "
                                 "fit it again")
        h.moments_, h.moment_labels_ = s["moments"], s["labels"].astype(int)
        h.lengths_ = s["lengths"].astype(int)
        h.mean_, h.scale_, h.n_interactions_, h.n_demos_ = s["mean"], s["scale"], int(p[2]), int(p[3])
        h._prep()
        return h
