"""Paper 000's figures: latent certainty maps (Fig. 2, 3c, 4) and per-frame weighted SSE (Fig. 3a/b)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lfdkit.viz._figure import save_figure  # noqa: E402

__all__ = ["plot_certainty_maps", "plot_wsse"]


def plot_certainty_maps(model, out: str | Path, test_latents: list[np.ndarray] | None = None, grid: int = 80) -> Path:
    """One grayscale certainty map per component (dark = uncertain), training points and a test path.

    For latent spaces above 2-D the map is the slice through the first two dimensions with the others
    at the training mean.
    """
    comps = model.components_
    fig, axes = plt.subplots(1, len(comps), figsize=(3.6 * len(comps), 3.5), squeeze=False)
    for c, (comp, ax) in enumerate(zip(comps, axes[0], strict=True)):
        X = comp.model.X_
        shown = X[:, :2] if test_latents is None else np.vstack([X[:, :2], test_latents[c][:, :2]])
        lo, hi = shown.min(0), shown.max(0)  # the map covers the test path too
        pad = 0.25 * (hi - lo) + 1e-6
        gx = np.linspace(lo[0] - pad[0], hi[0] + pad[0], grid)
        gy = np.linspace(lo[1] - pad[1], hi[1] + pad[1], grid)
        G = np.tile(X.mean(0), (grid * grid, 1))
        G[:, 0], G[:, 1] = np.repeat(gx, grid), np.tile(gy, grid)
        var = comp.forward(G, 0)[1] + comp.forward(G, 1)[1]
        cert = (1.0 / var).reshape(grid, grid).T
        im = ax.imshow(np.log10(cert), origin="lower", extent=(gx[0], gx[-1], gy[0], gy[-1]), cmap="gray", aspect="auto")
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.03).set_label("log10 certainty", fontsize=7)
        ax.plot(X[:, 0], X[:, 1], "o", ms=4, mfc="none", mec="red", label="training")
        if test_latents is not None:
            T = test_latents[c]
            ax.plot(T[:, 0], T[:, 1], "-", color="tab:blue", lw=1)
            ax.plot(T[::10, 0], T[::10, 1], "D", ms=3, color="tab:blue", label="test")
        ax.set_title(comp.name, fontsize=9)
        ax.set_xlabel("latent x1", fontsize=8)
        ax.set_ylabel("latent x2", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=7, loc="lower left")
    fig.suptitle("GPCCA latent spaces: certainty 1/(sigma_Y^2 + sigma_Z^2), light = certain", fontsize=9)
    return save_figure(fig, out)


def plot_wsse(series: dict[str, dict[str, np.ndarray]], out: str | Path) -> Path:
    """``series[space][label]`` = per-frame weighted SSE; one panel per space, log scale."""
    fig, axes = plt.subplots(1, len(series), figsize=(5.5 * len(series), 3.2), squeeze=False)
    for ax, (space, lines) in zip(axes[0], series.items(), strict=True):
        for label, v in lines.items():
            ax.plot(np.log(np.maximum(v, 1e-12)), "-" if "decomposed" in label else "--", label=label)
        ax.set_title(f"{space} skeleton: log weighted SSE per frame", fontsize=9)
        ax.set_xlabel("frame")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    return save_figure(fig, out)
