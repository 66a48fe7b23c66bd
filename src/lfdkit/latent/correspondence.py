"""Mapping between two latent spaces from corresponding points (paper 001, Alg. 1), and the
maximum-likelihood intrinsic dimension (Levina & Bickel 2004).

The homography / affine map is estimated by scikit-learn's ``RANSACRegressor`` around a small
direct-linear-transform estimator written here (scikit-learn has none for projective maps).

``warp`` (beyond the paper): the RANSAC homography plus a smoothed thin-plate-spline warp of its
residuals on the inliers (scipy's ``RBFInterpolator``). Two GPLVM latent spaces learned separately are
not related by a homography in general: on the paper's 30 procedural actions the homography leaves a
mean residual of 0.7-0.8 latent units (latent std ~2.1) on the training correspondences themselves.
"""

from __future__ import annotations

import numpy as np

from lfdkit.errors import DataError, InvalidArgument

__all__ = ["LatentMap", "MAP_KINDS", "fit_latent_map", "intrinsic_dimension"]


def _dlt_class():
    from sklearn.base import BaseEstimator, RegressorMixin

    class _DLT(RegressorMixin, BaseEstimator):
        """Projective (``kind="homography"``) or affine map between q-D spaces, fitted by least squares (a scikit-learn estimator)."""

        def __init__(self, kind: str = "homography") -> None:
            self.kind = kind

        fit = _dlt_fit
        predict = _dlt_predict

        def score(self, X: np.ndarray, Y: np.ndarray) -> float:
            return -float(np.mean(np.sum((self.predict(X) - Y) ** 2, 1)))

    return _DLT


def _dlt_fit(self, X: np.ndarray, Y: np.ndarray):
    X, Y = np.asarray(X, float), np.asarray(Y, float)
    # normalise both point sets (Hartley) for a well-conditioned solve
    self.Tx, self.Ty = _norm(X), _norm(Y)
    Xn, Yn = _apply(self.Tx, X), _apply(self.Ty, Y)
    n, q = X.shape
    Xh = np.column_stack([Xn, np.ones(n)])
    if self.kind == "affine":
        P, *_ = np.linalg.lstsq(Xh, Yn, rcond=None)
        Hn = np.vstack([P.T, np.eye(q + 1)[-1]])
    else:
        # projective map in q dimensions: for each point and output i, h_i . x~ - y_i (h_last . x~) = 0
        A = np.zeros((n * q, (q + 1) ** 2))
        for i in range(q):
            A[i::q, i * (q + 1) : (i + 1) * (q + 1)] = -Xh
            A[i::q, q * (q + 1) :] = Yn[:, i : i + 1] * Xh
        _, _, Vt = np.linalg.svd(A)  # full: with the minimal sample A has fewer rows than unknowns
        Hn = Vt[-1].reshape(q + 1, q + 1)
    H = np.linalg.solve(self.Ty, Hn @ self.Tx)
    self.H_ = H / H[-1, -1] if abs(H[-1, -1]) > 1e-12 else H
    return self


def _dlt_predict(self, X: np.ndarray) -> np.ndarray:
    return _apply(self.H_, np.asarray(X, float))


def _norm(P: np.ndarray) -> np.ndarray:
    q = P.shape[1]
    c = P.mean(0)
    s = np.sqrt(q) / max(float(np.mean(np.linalg.norm(P - c, axis=1))), 1e-12)
    T = np.eye(q + 1) * s
    T[:q, q] = -s * c
    T[q, q] = 1.0
    return T


def _apply(H: np.ndarray, P: np.ndarray) -> np.ndarray:
    Ph = np.column_stack([P, np.ones(len(P))]) @ H.T
    w = Ph[:, -1:]
    w = np.where(np.abs(w) < 1e-12, 1e-12, w)
    return Ph[:, :-1] / w


MAP_KINDS = ("homography", "affine", "warp")


class LatentMap:
    """A fitted map ``T`` between two q-D latent spaces: ``apply(X)`` (M, q) -> (M, q), ``inverse(X)`` back;
    ``H`` is the (q+1, q+1) homography / affine part. A ``warp`` also holds its inlier correspondences
    ``src`` (N, q), ``dst`` (N, q) and the thin-plate spline's ``smoothing``, from which the residual
    warps (forward and inverse) are rebuilt deterministically."""

    def __init__(
        self,
        H: np.ndarray,
        kind: str,
        inliers: np.ndarray,
        src: np.ndarray | None = None,
        dst: np.ndarray | None = None,
        smoothing: float = 0.03,
    ) -> None:
        self.H, self.kind, self.inliers = np.asarray(H, float), kind, np.asarray(inliers, bool)
        self.src = None if src is None else np.asarray(src, float)
        self.dst = None if dst is None else np.asarray(dst, float)
        self.smoothing = float(smoothing)
        if kind == "warp" and (self.src is None or self.dst is None or self.src.shape != self.dst.shape):
            raise DataError("a warp map needs its inlier correspondences src and dst of one shape")
        self._fwd = self._inv = None

    @property
    def inlier_ratio(self) -> float:
        return float(self.inliers.mean()) if self.inliers.size else 0.0

    def _spline(self, a: np.ndarray, b: np.ndarray, H: np.ndarray):
        """The thin-plate spline of the residuals b - H(a) over the points a."""
        from scipy.interpolate import RBFInterpolator

        return RBFInterpolator(a, b - _apply(H, a), kernel="thin_plate_spline", smoothing=self.smoothing)

    def apply(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, float))
        Y = _apply(self.H, X)
        if self.kind != "warp":
            return Y
        if self._fwd is None:  # built on first use (a model file stores the points, not the spline)
            self._fwd = self._spline(self.src, self.dst, self.H)
        return Y + self._fwd(X)

    def inverse(self, X: np.ndarray) -> np.ndarray:
        """Target-space points (M, q) -> source-space points (the warp's inverse is fitted the same way)."""
        X = np.atleast_2d(np.asarray(X, float))
        Hi = np.linalg.inv(self.H)
        Y = _apply(Hi, X)
        if self.kind != "warp":
            return Y
        if self._inv is None:
            self._inv = self._spline(self.dst, self.src, Hi)
        return Y + self._inv(X)


def fit_latent_map(
    Xa: np.ndarray,
    Xb: np.ndarray,
    *,
    kind: str = "homography",
    threshold: float | None = None,
    max_trials: int = 1000,
    smoothing: float = 0.03,
    seed: int = 0,
) -> LatentMap:
    """RANSAC estimate of the map from latent points ``Xa`` (N, q) to their correspondents ``Xb`` (N, q)
    (q = 2 in the paper: a 3x3 homography).

    kind : ``homography`` (the paper), ``affine`` or ``warp`` (the homography plus a thin-plate-spline
        warp of its residuals on the inliers, ``smoothing`` its regularisation); threshold : inlier
        distance in ``Xb`` units (default: the median absolute deviation of ``Xb``, as scikit-learn does);
        max_trials : RANSAC iterations.
    """
    from sklearn.linear_model import RANSACRegressor

    if kind not in MAP_KINDS:
        raise InvalidArgument(f"map kind must be one of {', '.join(MAP_KINDS)}, got {kind!r}")
    if not smoothing >= 0:
        raise InvalidArgument(f"warp smoothing must be >= 0, got {smoothing}")
    base = "affine" if kind == "affine" else "homography"
    Xa, Xb = np.asarray(Xa, float), np.asarray(Xb, float)
    if Xa.ndim != 2 or Xa.shape[1] < 1 or Xa.shape != Xb.shape:
        raise DataError(f"need two (N, q) arrays of corresponding latent points, got {Xa.shape} and {Xb.shape}")
    q = Xa.shape[1]
    need = q + 2 if base == "homography" else q + 1
    if len(Xa) < need:
        raise DataError(f"a {kind} needs at least {need} correspondences, got {len(Xa)}")
    for name, P in (("source", Xa), ("target", Xb)):
        c = P - P.mean(0)
        sv = np.linalg.svd(c, compute_uv=False)
        if sv[-1] < 1e-9 * max(sv[0], 1e-12):
            what = "collinear" if q == 2 else "degenerate (they lie in a lower-dimensional subspace)"
            raise DataError(f"the {name} latent points are {what} (or all equal): a {kind} is not determined")
    r = RANSACRegressor(
        _dlt_class()(base),
        min_samples=need,
        residual_threshold=threshold,
        max_trials=max_trials,
        random_state=seed,
        loss=lambda y, p: np.linalg.norm(y - p, axis=1),
    )
    try:
        r.fit(Xa, Xb)
    except ValueError as e:
        raise DataError(f"RANSAC found no consistent {kind}: {e}") from None
    if kind != "warp":
        return LatentMap(r.estimator_.H_, kind, r.inlier_mask_)
    inl = r.inlier_mask_
    src, idx = np.unique(Xa[inl], axis=0, return_index=True)  # a thin-plate spline needs distinct centres
    return LatentMap(r.estimator_.H_, kind, inl, src, Xb[inl][idx], smoothing)


def intrinsic_dimension(Y: np.ndarray, k: int = 10) -> float:
    """Levina-Bickel maximum-likelihood estimate of the intrinsic dimension of the rows of Y (N, D)."""
    from sklearn.neighbors import NearestNeighbors

    Y = np.unique(np.asarray(Y, float), axis=0)  # repeated rows (held poses) would give zero distances
    if len(Y) <= k + 1:
        raise DataError(f"intrinsic dimension with k={k} needs more than {k + 1} points, got {len(Y)}")
    d, _ = NearestNeighbors(n_neighbors=k + 1).fit(Y).kneighbors(Y)
    d = d[:, 1:]  # drop the point itself
    d = np.maximum(d, 1e-9 * max(float(d.max()), 1e-12))
    logs = np.log(d[:, -1:] / d[:, :-1])
    m = (k - 1) / np.maximum(logs.sum(1), 1e-12)
    return float(np.mean(m))
