"""Detection (paper 002, II-A/B): per-pixel part probability maps from the suit's RGB Gaussians, and joint
maps = the normalised product of the Gaussian-blurred maps of the two adjoining parts, blurred in the
frequency domain (FFT) as the paper; the lower-body joints from their colour patches directly."""

from __future__ import annotations

import numpy as np

from lfdkit.errors import DataError
from lfdkit.vision.suit import JOINTS, PATCHES, SuitModel

__all__ = ["Detector", "joint_positions"]


class Detector:
    """Part and joint maps for frames of the calibrated size.

    ``sigma`` : blur of the part maps before their product (full-resolution pixels); ``prior`` : pixel
    prior of each part against the background; ``downsample`` : the maps are computed on the frame
    averaged over ``downsample`` x ``downsample`` pixel blocks (2: four times fewer pixels for the
    posteriors and the FFTs; :func:`joint_positions` maps peaks back to full-resolution pixels).
    """

    def __init__(self, suit: SuitModel, *, sigma: float = 3.0, prior: float = 0.05, downsample: int = 2) -> None:
        self.suit, self.sigma, self.k = suit, sigma, max(1, int(downsample))
        self.index = {n: i + 1 for i, n in enumerate(suit.labels)}
        inv = np.linalg.inv(suit.covs)
        logc = -0.5 * np.log(np.linalg.det(suit.covs))
        logprior = np.log(np.r_[1.0 - prior * len(suit.labels), np.full(len(suit.labels), prior)].clip(1e-6))
        # -1/2 (x-mu)' S^-1 (x-mu) + const as one matrix product over the monomials of x:
        # [x0^2, x1^2, x2^2, x0x1, x0x2, x1x2, x0, x1, x2, 1] @ W  (10, L+1)
        W = np.empty((10, len(inv)))
        for k, (A, mu) in enumerate(zip(inv, suit.means, strict=True)):
            b = A @ mu
            W[:, k] = [-0.5 * A[0, 0], -0.5 * A[1, 1], -0.5 * A[2, 2], -A[0, 1], -A[0, 2], -A[1, 2], *b,
                       -0.5 * mu @ b + logc[k] + logprior[k]]  # fmt: skip
        self._W = W
        w, h = suit.size
        hs, ws = h // self.k, w // self.k
        fy, fx = np.fft.fftfreq(hs)[:, None], np.fft.rfftfreq(ws)[None]
        sd = sigma / self.k
        self._kernel = np.exp(-2 * (np.pi * sd) ** 2 * (fx**2 + fy**2))  # Gaussian in the frequency domain

    def _check(self, frame: np.ndarray) -> np.ndarray:
        frame = np.asarray(frame)
        w, h = self.suit.size
        if frame.shape[:2] != (h, w):
            raise DataError(f"frame size {frame.shape[1]}x{frame.shape[0]} does not match the calibration {w}x{h}")
        x = frame[..., :3].astype(float) / (255.0 if frame.dtype == np.uint8 else 1.0)
        k = self.k
        if k > 1:
            hs, ws = h // k, w // k
            x = x[: hs * k, : ws * k].reshape(hs, k, ws, k, 3).mean((1, 3))
        return x

    def part_maps(self, frame: np.ndarray) -> np.ndarray:
        """Posterior probability of each label per (downsampled) pixel, (L+1, H/k, W/k); index 0 = background."""
        x = self._check(frame)
        h, w = x.shape[:2]
        r, g, b = x[..., 0].ravel(), x[..., 1].ravel(), x[..., 2].ravel()
        F = np.stack([r * r, g * g, b * b, r * g, r * b, g * b, r, g, b, np.ones_like(r)], axis=1)
        ll = F @ self._W  # (HW, L+1)
        ll -= ll.max(1, keepdims=True)
        p = np.exp(ll)
        p /= p.sum(1, keepdims=True)
        return p.T.reshape(-1, h, w)

    def blur(self, maps: np.ndarray) -> np.ndarray:
        """Gaussian blur of (..., H, W) maps by multiplication in the frequency domain."""
        from scipy import fft

        h, w = maps.shape[-2:]
        return fft.irfft2(fft.rfft2(maps, workers=-1) * self._kernel, s=(h, w), workers=-1)

    def joint_maps(self, parts: np.ndarray) -> dict[str, np.ndarray]:
        """Joint name -> probability map (H/k, W/k), summing to 1 (all zeros when the joint is not visible);
        ``"_scale"`` -> the downsampling factor k."""
        B = self.blur(parts)
        out = {}
        for j, (a, b) in JOINTS.items():
            m = np.maximum(B[self.index[a]], 0) * np.maximum(B[self.index[b]], 0)
            s = m.sum()
            out[j] = m / s if s > 1e-9 else np.zeros_like(m)
        for j in PATCHES:
            m = np.maximum(B[self.index[j]], 0)
            s = m.sum()
            out[j] = m / s if s > 1e-9 else np.zeros_like(m)
        head = np.maximum(B[self.index["head"]], 0)
        out["head"] = head / head.sum() if head.sum() > 1e-9 else np.zeros_like(head)
        out["_scale"] = self.k
        return out


def joint_positions(maps: dict[str, np.ndarray], names: list[str], min_mass: float = 1e-12) -> np.ndarray:
    """The peak of each joint map, (J, 2) full-resolution pixels (x right, y down); NaN where the map is empty."""
    s = maps.get("_scale", 1)
    out = np.full((len(names), 2), np.nan)
    for k, n in enumerate(names):
        m = maps[n]
        if m.max() > min_mass:
            y, x = np.unravel_index(int(np.argmax(m)), m.shape)
            out[k] = ((x + 0.5) * s - 0.5, (y + 0.5) * s - 0.5)
    return out
