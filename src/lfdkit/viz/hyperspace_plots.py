"""Paper 001's figures: the actor and robot latent spaces with action trajectories and a novel action
(Fig. 5, 6), and end-effector 3-D trajectories of actor and robots (Fig. 8)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lfdkit.viz._figure import save_figure  # noqa: E402

__all__ = ["plot_latent_spaces", "plot_ee_trajectories"]


def plot_latent_spaces(hs, out: str | Path, novel: dict[str, np.ndarray] | None = None) -> Path:
    """Left: actor latent space; right: robot latent space. Each repertoire action's trajectory in colour
    (robot side: its own latent path); ``novel`` (``Hyperspace.reproduce`` output) as a black dashed line
    (actor latent, and mapped by T into the robot latent). First two latent dimensions."""
    fig, axes = plt.subplots(1, 2, figsize=(8.4, 3.9))
    colours = plt.cm.tab10(np.arange(10))
    Xh, Xr = hs.human_model_.X_, hs.robot_model_.X_
    axes[0].plot(Xh[:, 0], Xh[:, 1], ".", ms=2, color="0.75", label="training frames")
    axes[1].plot(Xr[:, 0], Xr[:, 1], ".", ms=2, color="0.75")
    for i, (name, lat) in enumerate(hs.repertoire_.items()):
        c = colours[i % 10]
        axes[1].plot(lat[:, 0], lat[:, 1], "-", color=c, lw=1.5, label=name)
        axes[0].plot(*hs.map_inverse(lat)[:, :2].T, "-", color=c, lw=1.5)
    if novel is not None:
        axes[0].plot(novel["human_latent"][:, 0], novel["human_latent"][:, 1], "k--", lw=1.5, label="novel action")
        axes[1].plot(
            novel["robot_latent"][:, 0], novel["robot_latent"][:, 1], "k--", lw=1.5, label="novel, mapped by T"
        )
    axes[0].set_title("actor latent space", fontsize=9)
    axes[1].set_title(f"{hs.robot_} latent space (RANSAC inliers {hs.map_.inlier_ratio:.0%})", fontsize=9)
    for ax in axes:
        ax.set_xlabel("latent x1", fontsize=8)
        ax.set_ylabel("latent x2", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.25)
    axes[0].legend(fontsize=7, loc="best")
    axes[1].legend(fontsize=7, loc="best")
    return save_figure(fig, out)


def plot_ee_trajectories(panels: dict[str, dict[str, np.ndarray]], out: str | Path) -> Path:
    """3-D end-effector trajectories, one panel per title; ``panels[title][label]`` = (T, 3) metres
    (e.g. the shoulder-aligned, arm-scaled actor wrist and the robot's end effector, in the robot frame)."""
    fig = plt.figure(figsize=(4.4 * len(panels), 4.2))
    for k, (title, paths) in enumerate(panels.items()):
        ax = fig.add_subplot(1, len(panels), k + 1, projection="3d")
        for label, p in paths.items():
            p = np.asarray(p)
            ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.8, label=label)
            ax.scatter(*p[0], s=12)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.legend(fontsize=7)
        ax.set_title(title, fontsize=9)
    return save_figure(fig, out)
