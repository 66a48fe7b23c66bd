"""The inverse of a GPLVM over a box of data space (paper 001's INV-Tr): a grid of data points projected
into the latent space, kept where the GPLVM reproduces them (they lie on the learned manifold), and
inverse-distance interpolation latent -> data over the nearest kept points."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

__all__ = ["ManifoldGrid", "manifold_grid", "idw_interpolate"]


@dataclass(frozen=True)
class ManifoldGrid:
    """values : (M, D) full data points (constant columns included); latent : (M, Q) their latent points;
    candidates : the grid's size before the manifold test."""

    values: np.ndarray
    latent: np.ndarray
    candidates: int


def manifold_grid(model, lower: np.ndarray, upper: np.ndarray, cols: list[int], const: np.ndarray, steps: int) -> ManifoldGrid:
    """A ``steps``-per-axis grid of the box ``lower``..``upper`` (D,) over the columns ``cols`` the GPLVM
    ``model`` was fitted on (the others held at ``const`` (D,)), plus the training points themselves.

    A grid point is kept when the GPLVM reproduces it (projected, then predicted) within twice the 95th
    percentile of its training points' reproduction error: a point off the manifold is never a useful
    neighbour and may be a harmful one (kept by a percentile instead, at 6 steps per JACO joint the kept
    5 % reproduced with a normalised error of ~19 against 0.03 for training poses).
    """
    axes = [np.linspace(a, b, steps) if j in cols else np.array([const[j]])
            for j, (a, b) in enumerate(zip(lower, upper, strict=True))]  # fmt: skip
    full = np.array(list(itertools.product(*axes)))
    grid = full[:, cols]
    sp = model.spaces_[0]
    X = model.project(grid, 0, refine=False)
    err = np.linalg.norm((model.predict(X, 0, return_var=False) - grid) / sp.std, axis=1)
    Y_train = sp.Yn * sp.std + sp.mean
    err_train = np.linalg.norm((model.predict(model.X_, 0, return_var=False) - Y_train) / sp.std, axis=1)
    keep = err < 2.0 * np.percentile(err_train, 95)
    train_full = np.tile(const, (len(Y_train), 1))
    train_full[:, cols] = Y_train
    return ManifoldGrid(np.concatenate([full[keep], train_full]), np.concatenate([X[keep], model.X_]), int(len(grid)))


def idw_interpolate(tree, values: np.ndarray, X: np.ndarray, k: int = 4) -> np.ndarray:
    """Latent points (M, Q) -> (M, D): inverse-distance weights over the ``k`` nearest of ``tree`` (a scipy
    cKDTree of the grid's latent points) applied to ``values`` (N, D)."""
    d, i = tree.query(np.atleast_2d(X), k=[*range(1, int(k) + 1)])  # (M, k) also for k = 1
    w = 1.0 / np.maximum(d, 1e-9)
    return np.sum(values[i] * w[..., None], 1) / w.sum(1, keepdims=True)
