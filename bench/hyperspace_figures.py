"""Paper 001's figures for docs/: latent spaces with the repertoire and a novel action (Fig. 5/6),
end-effector trajectories of actor, JACO and NAO (Fig. 8), and HRC snapshots.
Usage: ``python bench/hyperspace_figures.py [--out-dir docs/img]`` (about 1 minute)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out-dir", default="docs/img")
    ap.add_argument("--seeds", type=int, default=6)
    a = ap.parse_args()
    from lfdkit.motion.synth import ARM_ACTIONS, synth
    from lfdkit.robots import load_robot
    from lfdkit.systems.hrc import run_scenario
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions
    from lfdkit.viz.hyperspace_plots import plot_ee_trajectories, plot_latent_spaces

    out = Path(a.out_dir)
    panels: dict[str, dict[str, dict[str, np.ndarray]]] = {"reach_side": {}, "push_forward": {}}
    for name in ("jaco", "nao"):
        robot = load_robot(name)
        hs = Hyperspace().fit(
            paired_actions([synth(k, s) for k in ARM_ACTIONS for s in range(1, a.seeds + 1)], robot), robot
        )
        arm = robot.mapping["arms"]["right"]
        for kind in panels:
            novel = paired_actions([synth(kind, 999)], robot)[0]
            rep = hs.reproduce(novel.human)
            if kind == "push_forward":
                plot_latent_spaces(hs, out / f"hyperspace_latent_{name}.png", rep)
            ee = robot.fk(hs.full_joints(rep["joints"], robot), [arm["end_effector"]])[:, 0]
            err = float(np.linalg.norm(ee - novel.ee_target, axis=1).mean())
            panels[kind][f"{name.upper()} (ERROR_Traj {err:.3f} m)"] = {
                "actor (aligned)": novel.ee_target,
                name.upper(): ee,
            }
        for scen in ("closet", "drawer"):
            res, frames = run_scenario(hs, robot, scen, seed=0, video_size=(320, 240))
            pick = [int(len(frames) * f) for f in (0.05, 0.2, 0.3, 0.45)]
            import matplotlib.image as mpimg

            mpimg.imsave(out / f"hrc_{name}_{scen}.png", np.concatenate([frames[i] for i in pick], axis=1))
            print(name, scen, res.metrics())
    for kind, p in panels.items():
        plot_ee_trajectories(p, out / f"hyperspace_ee_{kind}.png")


if __name__ == "__main__":
    main()
