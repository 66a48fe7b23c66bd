"""Paper 003's figures: global posture space with key poses (Fig. 3), interaction meshes of the three
topologies (Fig. 4), hand heights of validation, demonstration and adaptation (Fig. 8), and marker videos."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lfdkit.viz._figure import save_figure  # noqa: E402

__all__ = ["plot_posture_space", "plot_meshes", "plot_hand_heights", "marker_bones", "render_pair_frames"]

_BONES = [("torso", "head"), ("torso", "r_shoulder"), ("torso", "l_shoulder"), ("r_shoulder", "r_elbow"),
          ("r_elbow", "r_hand"), ("l_shoulder", "l_elbow"), ("l_elbow", "l_hand")]  # fmt: skip


def plot_posture_space(model, out: str | Path) -> Path:
    """Demonstrations as trajectories in the first two dimensions of G, GMM key poses as 2-sigma ellipses."""
    from lfdkit.systems.interaction import posture_features

    fig, ax = plt.subplots(figsize=(5.2, 4.4))
    for d in model.demos_:
        Z = model.G_.transform(posture_features(d.observed, model.markers_, model._use))
        ax.plot(Z[:, 0], Z[:, 1], "-", lw=1.2, label=d.label)
    for mu, pc in zip(model.keys_.means, model.keys_.prec_chol, strict=True):
        cov = np.linalg.inv(pc @ pc.T)[:2, :2]
        w, V = np.linalg.eigh(cov)
        t = np.linspace(0, 2 * np.pi, 60)
        e = (V @ (2 * np.sqrt(np.maximum(w, 0))[:, None] * np.array([np.cos(t), np.sin(t)]))).T + mu[:2]
        ax.plot(e[:, 0], e[:, 1], "k-", lw=0.6, alpha=0.6)
    ax.set_title(f"global posture space ({model.G_.dim}-D, first 2 shown), {model.keys_.k} key poses", fontsize=9)
    ax.set_xlabel("G1 (arm lengths)", fontsize=8)
    ax.set_ylabel("G2 (arm lengths)", fontsize=8)
    ax.grid(alpha=0.25)
    ax.legend(fontsize=7)
    return save_figure(fig, out)


def plot_meshes(model, out: str | Path, demo: int = 0, frame: int | None = None) -> Path:
    """The interaction mesh of one demonstration frame under each topology (Fig. 4)."""
    from lfdkit.interact.mesh import TOPOLOGIES, mesh_edges

    d = model.demos_[demo]
    if frame is None:  # the moment the two gesture hands are closest
        h = model.markers_.index("r_hand")
        frame = int(np.argmin(np.linalg.norm(d.observed[:, h] - d.controlled[:, h], axis=1)))
    Po, Pc = d.observed[frame], d.controlled[frame]
    seg = int(np.searchsorted(model.seg_starts_[demo], frame, side="right") - 1)
    P = np.concatenate([Po, Pc])
    fig = plt.figure(figsize=(12, 4))
    for k, topo in enumerate(TOPOLOGIES):
        ax = fig.add_subplot(1, 3, k + 1, projection="3d")
        E = mesh_edges(Po, Pc, topo, model.seg_corr_[demo][seg])
        for a, b in E:
            ax.plot(*P[[a, b]].T, color="0.6", lw=0.8)
        ax.scatter(*Po.T, color="tab:blue", s=14, label="observed")
        ax.scatter(*Pc.T, color="tab:red", s=14, label="controlled")
        ax.set_title(f"{topo}: {len(E)} edges", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_zticks([])
    fig.axes[0].legend(fontsize=7)
    fig.suptitle(f"interaction meshes, {d.label} frame {frame}", fontsize=9)
    return save_figure(fig, out)


def plot_hand_heights(res: dict, out: str | Path) -> Path:
    """Gesture-hand heights over time (Fig. 8): observed agent, real partner, the matched demonstration
    frame's controlled hand, the adapted controlled hand, and the robot's end effector mapped back into
    the pair frame (``replay["ee_pair"]``)."""
    rep, h, model = res["replay"], res["hand"], res["model"]
    demo_h = np.array([model.demos_[i].controlled[t, h, 2] for i, t in zip(rep["demos"], rep["frames"], strict=True)])
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.plot(res["observed"][:, h, 2], label="observed hand", color="0.5")
    if res["partner"] is not None:
        ax.plot(res["partner"][:, h, 2], label="partner (validation)", color="tab:blue")
    ax.plot(demo_h, label="demonstration (matched frame)", color="tab:red")
    ax.plot(rep["controlled"][:, h, 2], label="adapted", color="tab:green")
    if "ee_pair" in rep:
        ax.plot(rep["ee_pair"][:, 2], label="robot hand (mapped back)", color="k", lw=1, ls="--")
    ax.set_xlabel("frame")
    ax.set_ylabel("height in the pair frame (m)")
    ax.legend(fontsize=7)
    return save_figure(fig, out)


def marker_bones(markers: list[str]) -> list[tuple[int, int]]:
    """The bones (index pairs) between a recording's markers that are present (torso-head, arms)."""
    idx = {n: i for i, n in enumerate(markers)}
    return [(idx[a], idx[b]) for a, b in _BONES if a in idx and b in idx]


def render_pair_frames(observed: np.ndarray, controlled: np.ndarray, markers: list[str], size=(320, 240)) -> np.ndarray:
    """RGB frames (T, H, W, 3) of both agents in the pair frame seen from the side (x: towards the partner),
    observed blue, adapted controlled red, captioned (:mod:`lfdkit.viz.frames`)."""
    from lfdkit.viz.frames import Person, skeleton_frames

    bones = marker_bones(markers)
    people = [Person(observed, bones, (31, 119, 180)), Person(controlled, bones, (214, 39, 40))]
    return skeleton_frames(people, size, azimuth=90.0, follow=False, text="observed (blue) | adapted partner (red)")
