"""Interaction meshes (paper 003, IV-C and Eq. 6): topologies, correlation weights, Laplacian deformation.

Vertices are the observed agent's markers (indices ``0 .. No-1``) followed by the controlled agent's
(``No .. No+Nc-1``). The observed markers are hard constraints (set to the live pose); the controlled
markers minimise ``1/2 ||L x - L p||^2 + sum_i W_i ||x_i - p_i||^2`` (Laplacian coordinates of the
demonstration frame ``p`` preserved, soft positional constraints ``W``): one small linear solve.
"""

from __future__ import annotations

import numpy as np

from lfdkit.errors import InvalidArgument

__all__ = ["TOPOLOGIES", "mesh_edges", "marker_correlation", "segment_weights", "laplacian", "deform"]

TOPOLOGIES = ("correlation", "delaunay", "full")


def marker_correlation(P: np.ndarray) -> np.ndarray:
    """|correlation| between markers' displacement series, (T, N, 3) -> (N, N), diagonal 1."""
    P = np.asarray(P, float)
    V = np.diff(P, axis=0) if len(P) > 2 else P - P.mean(0)
    V = V.reshape(len(V), P.shape[1], 3)
    V = V - V.mean(0)
    num = np.einsum("tid,tjd->ij", V, V)
    nrm = np.sqrt(np.maximum(np.diag(num), 1e-18))
    C = np.abs(num) / np.outer(nrm, nrm)
    np.fill_diagonal(C, 1.0)
    return C


def mesh_edges(
    Po: np.ndarray,
    Pc: np.ndarray,
    topology: str = "correlation",
    corr: np.ndarray | None = None,
    n_pairs: int = 1,
) -> np.ndarray:
    """Mesh edges (E, 2) for one frame: observed markers (No, 3), controlled markers (Nc, 3).

    ``correlation`` (Eq. 4): the ``n_pairs`` closest observed-controlled marker pairs ``(u, l)`` (distinct
    ``u``), each with the two controlled markers most correlated with ``l`` (``corr`` (Nc, Nc)), form
    tetrahedra ``(u, l, j1, j2)``: a sparse mesh that ties the interacting limbs together and leaves the
    rest of the controlled body to its soft constraints; ``delaunay``: scipy's Delaunay
    tetrahedralisation of all markers; ``full``: every pair.
    """
    No, Nc = len(Po), len(Pc)
    n = No + Nc
    if topology == "full":
        i, j = np.triu_indices(n, 1)
        return np.column_stack([i, j])
    if topology == "delaunay":
        from scipy.spatial import Delaunay

        tets = Delaunay(np.concatenate([Po, Pc]), qhull_options="QJ").simplices
    elif topology == "correlation":
        if corr is None:
            raise InvalidArgument("the correlation topology needs the controlled markers' correlation matrix")
        d = np.linalg.norm(Po[:, None] - Pc[None], axis=2)
        tets = []
        for u in np.argsort(d.min(1))[: max(1, n_pairs)]:
            lc = int(np.argmin(d[u]))
            order = [j for j in np.argsort(-corr[lc]) if j != lc][:2]
            tets.append([u, No + lc, No + order[0], No + order[1]])
        tets = np.array(tets)
    else:
        raise InvalidArgument(f"topology must be one of {', '.join(TOPOLOGIES)}, got {topology!r}")
    e = np.concatenate([tets[:, [a, b]] for a in range(4) for b in range(a + 1, 4)])
    e = np.sort(e, axis=1)
    return np.unique(e, axis=0)


def laplacian(n: int, edges: np.ndarray) -> np.ndarray:
    """Uniform graph Laplacian (n, n): ``x_i - mean of its neighbours`` (isolated vertices: 0 rows)."""
    A = np.zeros((n, n))
    A[edges[:, 0], edges[:, 1]] = 1.0
    A[edges[:, 1], edges[:, 0]] = 1.0
    deg = A.sum(1)
    L = np.eye(n) - A / np.maximum(deg, 1.0)[:, None]
    L[deg == 0] = 0.0
    return L


def segment_weights(Pc: np.ndarray) -> np.ndarray:
    """Eq. 5: ``W = 1 - |E[(p_t - mu)(p_{t+1} - mu)]| / sigma^2`` per controlled marker over a segment (T, Nc, 3).

    Markers whose motion is strongly (temporally) correlated get a weight near 0 (free to adapt);
    still or jittering markers near 1 (held at the demonstrated position). Shape (Nc,), in [0, 1].
    """
    P = np.asarray(Pc, float)
    if len(P) < 3:
        return np.ones(P.shape[1])
    c = P - P.mean(0)
    lag = np.abs(np.sum(c[:-1] * c[1:], axis=(0, 2)) / (len(P) - 1))
    var = np.sum(c * c, axis=(0, 2)) / len(P)
    w = 1.0 - lag / np.maximum(var, 1e-12)
    return np.clip(np.where(var < 1e-8, 1.0, w), 0.0, 1.0)


def deform(
    Po_demo: np.ndarray,
    Pc_demo: np.ndarray,
    Po_live: np.ndarray,
    edges: np.ndarray,
    W: np.ndarray,
    *,
    weight_scale: float = 1.0,
    reg: float = 1e-4,
) -> tuple[np.ndarray, float, float]:
    """Adapt the controlled markers to the live observed pose (Eq. 6).

    Returns the controlled markers (Nc, 3), the deformation energy before (demonstrated controlled pose
    with the live observed pose) and after the optimisation (Laplacian term, m^2).
    """
    No, Nc = len(Po_demo), len(Pc_demo)
    L = laplacian(No + Nc, edges)
    P = np.concatenate([Po_demo, Pc_demo])
    delta = L @ P
    Lo, Lc = L[:, :No], L[:, No:]
    rhs0 = delta - Lo @ Po_live
    w = weight_scale * np.asarray(W, float) + reg
    A = Lc.T @ Lc + 2.0 * np.diag(w)
    X = np.linalg.solve(A, Lc.T @ rhs0 + 2.0 * w[:, None] * Pc_demo)

    def energy(Xc: np.ndarray) -> float:
        r = Lc @ Xc - rhs0
        return 0.5 * float(np.sum(r * r))

    return X, energy(Pc_demo), energy(X)
