"""Paper 001, Tables I-II and the HRC scenarios: ERROR_Traj / ERROR_Latent and task success.

Protocols (the paper's two kinds of novel action, section IV-A):
* ``new_demonstrator``: trained on the five action kinds (``--seeds`` demonstrations each, the paper's
  30 actions), each kind reproduced from a demonstration by another person (seed 999: other height,
  targets and speed);
* ``held_out_kind``: each kind reproduced by a model trained on the four other kinds.
Hyperparameters: ``paper`` (alpha = 1, gamma = 2, the default) and ``learned`` (ML-II), new-demonstrator only;
and the ``warp`` map (the RANSAC homography plus a thin-plate-spline warp of its residuals) with the paper's;
back-constrained GPLVMs (lengthscale 2, ``_bc2``) with the warp and with the homography, and the warp + bc with
3-frame smoothing (``_smooth3``). Every configuration
also reports mean and max over three new demonstrators (seeds 997-999, ``three_demonstrators``), including the
end effector's path length over the human wrist's (``path_length_ratio``: above 1 = jitter), the mean squared
Mahalanobis distance (``error_latent_sq``: Eq. 16 as the paper prints it, squared) and
``error_traj_own_joints_m``, the ERROR_Traj of the robot's own paired joints through its latent space and INV-Tr
(how well the latent space holds the motion, whatever the map); per configuration ``map_residual_latent``, ERROR_Latent on the map's own
training correspondences.
Also the CMU 141_16 wave, and the three HRC scenarios over ``--hrc-seeds`` seeds with the paper model.
Usage: ``python bench/hyperspace_tables.py [--seeds 6] [--hrc-seeds 20] [--robots jaco nao] [--ik-start JSON] [--out FILE]``
(``--robots jaco --ik-start "[0, 2.9, 1.5, 0, 1.0, 0]"`` measures the elbow-branch choice, docs/hyperspace.md).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine  # noqa: E402


def _row(hs, robot, act) -> dict:
    e = hs.errors(hs.reproduce(act.human), robot, act.ee_target, act.robot)
    return {k: round(v, 4) for k, v in e.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--hrc-seeds", type=int, default=20)
    ap.add_argument("--robots", nargs="+", default=["jaco", "nao"])
    ap.add_argument("--skip-held-out", action="store_true")
    ap.add_argument("--ik-start", help="JSON joint angles: the arm mapping's ik_start for every robot run")
    ap.add_argument("--out")
    a = ap.parse_args()
    import numpy as np

    from lfdkit.motion.io import load_motion
    from lfdkit.motion.synth import ARM_ACTIONS, synth
    from lfdkit.robots import load_robot
    from lfdkit.systems.hrc import SCENARIOS, run_scenario
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions

    out = {
        "benchmark": "hyperspace_tables",
        "machine": machine(),
        "training": f"{len(ARM_ACTIONS)} kinds x {a.seeds} procedural demonstrations (seeds 1..{a.seeds})",
        "paper": {"error_traj_m": [0.040, 0.089], "error_latent": [0.073, 0.099]},
        "goal": {"error_traj_m": 0.03, "error_latent": 0.05, "hrc_success": "all, 20 seeds"},
        "robots": {},
    }
    for name in a.robots:
        robot = load_robot(name)
        if a.ik_start:
            robot.mapping["arms"]["right"]["ik_start"] = json.loads(a.ik_start)
        acts = {k: paired_actions([synth(k, s) for s in range(1, a.seeds + 1)], robot) for k in ARM_ACTIONS}
        novel = {k: paired_actions([synth(k, 999)], robot)[0] for k in ARM_ACTIONS}
        others = [paired_actions([synth(k, s)], robot)[0] for s in (997, 998) for k in ARM_ACTIONS]
        every = [x for k in ARM_ACTIONS for x in acts[k]]
        res: dict = {}
        configs = [
            ("paper", "homography", None, 1.0),
            ("learned", "homography", None, 1.0),
            ("paper", "warp", None, 1.0),
        ]
        configs += [("paper", "warp", 2.0, 1.0), ("paper", "homography", 2.0, 1.0), ("paper", "warp", 2.0, 3.0)]
        for hyper, kind, bc, smooth in configs:
            t0 = time.perf_counter()
            hs = Hyperspace(hyper=hyper, map_kind=kind, back_constraint=bc, smooth=smooth).fit(every, robot)
            fit_s = time.perf_counter() - t0
            table = {k: _row(hs, robot, novel[k]) for k in ARM_ACTIONS}
            if CMU.exists():
                table["cmu_141_16_wave"] = _row(
                    hs, robot, paired_actions([load_motion(CMU / "bvh/141_16.bvh")], robot)[0]
                )
            tag = f"new_demonstrator_{hyper}" + ("_warp" if kind == "warp" else "") + (f"_bc{bc:g}" if bc else "")
            tag += f"_smooth{smooth:g}" if smooth != 1.0 else ""
            three = list(table.values())[: len(ARM_ACTIONS)] + [_row(hs, robot, x) for x in others]
            res[tag] = {
                "fit_s": round(fit_s, 1),
                "ransac_inlier_ratio": round(hs.map_.inlier_ratio, 3),
                "map_residual_latent": round(hs.map_residual(), 4),  # ERROR_Latent on the training pairs
                "intrinsic_dimension": {k: round(v, 2) for k, v in hs.intrinsic_dim_.items()},
                "actions": table,
                "max_error_traj_m": max(r["error_traj_m"] for k, r in table.items() if k in ARM_ACTIONS),
                "three_demonstrators": {  # seeds 997-999, 15 reproductions
                    f"{m}_{k}": round(float(f([r[k] for r in three])), 4)
                    for k in ("error_traj_m", "error_latent", "error_latent_sq", "path_length_ratio", "error_traj_own_joints_m")
                    for m, f in (("mean", np.mean), ("max", np.max))
                },
            }
            print(name, tag, res[tag], file=sys.stderr, flush=True)
            if (hyper, kind, bc, smooth) == ("paper", "homography", None, 1.0):
                models = {"hrc": hs}  # the HRC runs use the paper's model, and the back-constrained warp one
            if (hyper, kind, bc, smooth) == ("paper", "warp", 2.0, 1.0):
                models["hrc_warp_bc2"] = hs
        if not a.skip_held_out:
            for kind, bc in (("homography", None), ("warp", None), ("warp", 2.0)):
                table = {}
                for held in ARM_ACTIONS:
                    train = [x for k in ARM_ACTIONS if k != held for x in acts[k]]
                    hs = Hyperspace(map_kind=kind, back_constraint=bc).fit(train, robot)
                    table[held] = _row(hs, robot, novel[held])
                tag = "held_out_kind_paper" + ("_warp" if kind == "warp" else "") + (f"_bc{bc:g}" if bc else "")
                res[tag] = {"actions": table}
                print(name, "held out", kind, table, file=sys.stderr, flush=True)
        for key, model in models.items():
            hrc = {}
            for scen in SCENARIOS:
                runs = [run_scenario(model, robot, scen, seed=s)[0] for s in range(a.hrc_seeds)]
                times = [r.time_to_close_s for r in runs if r.success]
                hrc[scen] = {
                    "success": f"{sum(r.success for r in runs)}/{len(runs)}",
                    "detected_correctly": sum(r.detected == scen for r in runs),
                    "time_to_close_s_mean": round(float(np.mean(times)), 2) if times else None,
                    "close_error_max": round(max(r.close_error for r in runs), 4),
                }
            res[key] = hrc
            print(name, key, hrc, file=sys.stderr, flush=True)
        out["robots"][name] = res
    emit(out, a.out)


if __name__ == "__main__":
    main()
