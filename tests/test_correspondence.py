"""RANSAC latent-space maps and the intrinsic-dimension estimate (paper 001 building blocks)."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import DataError, InvalidArgument
from lfdkit.latent.correspondence import fit_latent_map, intrinsic_dimension

H_TRUE = np.array([[1.2, 0.3, 0.5], [-0.2, 0.9, -1.0], [0.05, 0.02, 1.0]])


def _project(H, A):
    P = np.column_stack([A, np.ones(len(A))]) @ H.T
    return P[:, :2] / P[:, 2:]


def test_homography_recovered_despite_outliers():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(200, 2))
    B = _project(H_TRUE, A)
    B[:30] += rng.normal(0, 3, (30, 2))  # 15 % gross outliers
    m = fit_latent_map(A, B, threshold=0.05)
    np.testing.assert_allclose(m.H / m.H[2, 2], H_TRUE, atol=1e-9)
    assert m.inlier_ratio == pytest.approx(170 / 200, abs=0.01)
    np.testing.assert_allclose(m.apply(A[50:60]), B[50:60], atol=1e-9)


def test_affine_option():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(50, 2))
    M = np.array([[0.7, -0.4, 2.0], [0.3, 1.1, -0.5], [0, 0, 1]])
    m = fit_latent_map(A, _project(M, A), kind="affine")
    np.testing.assert_allclose(m.H, M, atol=1e-9)


def test_degenerate_inputs():
    with pytest.raises(DataError, match="at least 4 correspondences"):
        fit_latent_map(np.zeros((3, 2)), np.zeros((3, 2)))
    t = np.linspace(0, 1, 20)
    line = np.column_stack([t, 2 * t])
    with pytest.raises(DataError, match="collinear"):
        fit_latent_map(line, np.random.default_rng(0).normal(size=(20, 2)))
    with pytest.raises(InvalidArgument, match="map kind must be one of homography, affine, warp"):
        fit_latent_map(line, line, kind="spline")
    with pytest.raises(DataError, match="two \\(N, q\\) arrays"):
        fit_latent_map(np.zeros((10, 3)), np.zeros((10, 2)))
    flat = np.column_stack([t, t**2, t + t**2])  # 3-D points on a plane
    with pytest.raises(DataError, match="lower-dimensional subspace"):
        fit_latent_map(flat, np.random.default_rng(1).normal(size=(20, 3)))


def test_homography_in_four_dimensions():
    """q-D projective maps (latent dimension above the paper's 2) are recovered exactly."""
    rng = np.random.default_rng(2)
    H = np.eye(5) + rng.normal(0, 0.1, (5, 5))
    H[-1, -1] = 1.0
    A = rng.normal(size=(150, 4))
    Ph = np.column_stack([A, np.ones(150)]) @ H.T
    B = Ph[:, :4] / Ph[:, 4:]
    B[:20] += rng.normal(0, 2, (20, 4))
    m = fit_latent_map(A, B, threshold=0.05)
    np.testing.assert_allclose(m.H / m.H[-1, -1], H, atol=1e-8)
    assert m.inlier_ratio == pytest.approx(130 / 150, abs=0.01)


def test_intrinsic_dimension():
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 6, 600)
    helix = np.column_stack([np.cos(t), np.sin(t), 0.3 * t])
    assert intrinsic_dimension(helix) == pytest.approx(1.0, abs=0.25)
    flat3 = rng.normal(size=(800, 3)) @ rng.normal(size=(3, 9))
    assert intrinsic_dimension(flat3) == pytest.approx(3.0, abs=0.6)
    held = np.repeat(helix[:100], 5, axis=0)  # repeated rows do not break it
    assert np.isfinite(intrinsic_dimension(held))


def test_warp_follows_a_curved_correspondence():
    """Two latent spaces related by a homography plus a smooth bend: the homography alone leaves the bend,
    the warp (homography + thin-plate spline on the inliers) removes most of it on held-out points, and
    its inverse maps back; the 10 % outliers do not enter the spline."""
    rng = np.random.default_rng(3)
    A = rng.uniform(-2, 2, (300, 2))
    bend = lambda P: 0.4 * np.column_stack([np.sin(P[:, 1]), np.cos(P[:, 0])])  # noqa: E731
    B = _project(H_TRUE, A) + bend(A)
    B[:30] += rng.normal(0, 4, (30, 2))
    hom = fit_latent_map(A[:250], B[:250], threshold=0.6)
    warp = fit_latent_map(A[:250], B[:250], kind="warp", threshold=0.6, smoothing=1e-3)
    test = slice(250, 300)
    e_hom = np.linalg.norm(hom.apply(A[test]) - B[test], axis=1).mean()
    e_warp = np.linalg.norm(warp.apply(A[test]) - B[test], axis=1).mean()
    assert e_warp < 0.1 * e_hom and e_warp < 0.02
    assert len(warp.src) == warp.inliers.sum() and not warp.inliers[:30].any()
    back = np.linalg.norm(warp.inverse(warp.apply(A[test])) - A[test], axis=1)
    assert back.mean() < 0.01 and back.max() < 0.05


def test_map_kind_and_warp_arguments_are_checked():
    from lfdkit.latent.correspondence import LatentMap

    A = np.random.default_rng(0).normal(size=(20, 2))
    with pytest.raises(InvalidArgument, match="map kind"):
        fit_latent_map(A, A, kind="spline")
    with pytest.raises(InvalidArgument, match="smoothing"):
        fit_latent_map(A, A, kind="warp", smoothing=-1.0)
    with pytest.raises(DataError, match="inlier correspondences"):
        LatentMap(np.eye(3), "warp", np.ones(20, bool))
