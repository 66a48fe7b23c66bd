"""Interaction selection (paper 003, IV-B and V): an HMM over key-pose sequences, and the Euclidean
nearest-pose baseline (the paper's DSTC)."""

from __future__ import annotations

import numpy as np

from lfdkit.errors import DataError

__all__ = ["collapse", "HMMSelector", "EuclideanSelector"]


def collapse(seq: np.ndarray) -> np.ndarray:
    """Drop consecutive repeats: a key pose is appended when the most probable one changes."""
    seq = np.asarray(seq, int)
    if seq.size == 0:
        return seq
    keep = np.concatenate([[True], seq[1:] != seq[:-1]])
    return seq[keep]


class HMMSelector:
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
        hmmlearn's ``predict_proba(...)[-1]`` (tested) but 20x cheaper per runtime step (hmmlearn's input
        validation alone took 0.5 ms of the 3 ms step budget)."""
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

    def state(self) -> dict[str, np.ndarray]:
        return {"emission": self.emission_, "transmat": self.transmat_}

    @classmethod
    def from_state(cls, s: dict[str, np.ndarray]) -> HMMSelector:
        h = cls()
        h.emission_, h.transmat_ = s["emission"], s["transmat"]
        h._build()
        return h


class EuclideanSelector:
    """The baseline: the interaction of the nearest demonstrated pose in the global posture space."""

    def fit(self, Z: np.ndarray, labels: np.ndarray) -> EuclideanSelector:
        from scipy.spatial import cKDTree

        self.Z_, self.labels_ = np.asarray(Z, float), np.asarray(labels, int)
        self._tree = cKDTree(self.Z_)
        return self

    def select(self, z: np.ndarray) -> int:
        return int(self.labels_[self._tree.query(np.asarray(z, float))[1]])
