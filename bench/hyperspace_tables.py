"""Paper 001, Tables I-II: ERROR_Traj and ERROR_Latent of the five actions reproduced as novel actions.

For each action kind, the hyperspace is trained on procedural demonstrations of the four other kinds
(``--seeds`` per kind) and the held-out kind is reproduced (seed 999, another person); robots JACO and
NAO. Also reports the CMU 141_16 wave reproduced by a model trained on all five kinds.
Usage: ``python bench/hyperspace_tables.py [--seeds 6] [--out FILE]``. (The HRC scenarios of issue 6
are not implemented yet.)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--robots", nargs="+", default=["jaco", "nao"])
    ap.add_argument("--out")
    a = ap.parse_args()
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.synth import ARM_ACTIONS, synth
    from lfdkit.robots import load_robot
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions

    out = {
        "benchmark": "hyperspace_tables",
        "machine": machine(),
        "protocol": "held-out action kind, seed 999",
        "paper": {"error_traj_m": [0.040, 0.089], "error_latent": [0.073, 0.099]},
        "goal": {"error_traj_m": 0.03, "error_latent": 0.05},
        "robots": {},
    }
    for name in a.robots:
        robot = load_robot(name)
        acts = {k: paired_actions([synth(k, s) for s in range(1, a.seeds + 1)], robot) for k in ARM_ACTIONS}
        table = {}
        for held in ARM_ACTIONS:
            train = [x for k in ARM_ACTIONS if k != held for x in acts[k]]
            hs = Hyperspace().fit(train, robot)
            novel = paired_actions([synth(held, 999)], robot)[0]
            e = hs.errors(hs.reproduce(novel.human), robot, novel.ee_target, novel.robot)
            table[held] = {k: round(v, 4) for k, v in e.items()} | {
                "ransac_inlier_ratio": round(hs.map_.inlier_ratio, 3)
            }
            print(name, held, table[held], file=sys.stderr, flush=True)
        hs = Hyperspace().fit([x for k in ARM_ACTIONS for x in acts[k]], robot)
        if CMU.exists():
            w = paired_actions([load_motion(CMU / "bvh/141_16.bvh")], robot)[0]
            e = hs.errors(hs.reproduce(w.human), robot, w.ee_target, w.robot)
            table["cmu_141_16_wave"] = {k: round(v, 4) for k, v in e.items()}
        out["robots"][name] = table
    emit(out, a.out)


if __name__ == "__main__":
    main()
