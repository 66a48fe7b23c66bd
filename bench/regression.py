"""A fixed set of figures from every system on the shared data, as JSON: run it on two commits (two git
worktrees, ``PYTHONPATH=TREE/src``, the same ``LFDKIT_THREADS``) and compare, to show that a change
leaves the results bit for bit as they were (or which ones it moves).

Usage: ``python bench/regression.py [--out FILE]`` (about 2 minutes).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, INTERACTION, emit, need  # noqa: E402


def figures() -> dict:
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import resample, trim
    from lfdkit.motion.synth import ARM_ACTIONS, synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget
    from lfdkit.systems.hrc import run_scenario
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair, evaluate_run
    from lfdkit.systems.monocular import mpjpe, track, truth_in_camera
    from lfdkit.vision import SuitRenderer, calibrate

    out: dict = {}
    for rn, mode, f in (("nao", "full", "asfamc/35/35_01.amc"), ("hoap2", "full", "bvh/16_11.bvh"),
                        ("jaco", "arm", "bvh/141_16.bvh"), ("nao", "arm", "bvh/141_16.bvh")):  # fmt: skip
        res = retarget(load_motion(CMU / f), load_robot(rn), mode=mode)
        out[f"retarget/{rn}/{mode}"] = [round(res.metrics["key_position_error_m"], 9),
                                        float(np.abs(res.trajectory.positions).sum())]  # fmt: skip
    jaco = load_robot("jaco")
    acts = paired_actions([synth(k, s) for k in ARM_ACTIONS for s in (1, 2)], jaco)
    hs = Hyperspace(max_frames=300, grid_steps=5).fit(acts, jaco)
    nov = paired_actions([synth("push_forward", 999)], jaco)[0]
    e = hs.errors(hs.reproduce(nov.human), jaco, nov.ee_target, nov.robot)
    out["hyperspace/errors"] = {k: round(v, 9) for k, v in e.items()}
    for scen in ("drawer", "closet", "cabinet"):
        r, _ = run_scenario(hs, jaco, scen, seed=3)
        out[f"hrc/{scen}"] = [r.success, round(r.close_error, 9), r.time_to_close_s]
    D = INTERACTION
    kinds = ("waving", "shaking", "rocket", "parachute")
    demos = [demo_from_pair(load_motion(D / k / "pair_1_rec_0_user_1.txt"), load_motion(D / k / "pair_1_rec_0_user_2.txt"), k)
             for k in kinds]  # fmt: skip
    model = InteractionModel().fit(demos)
    res = evaluate_run(model, load_motion(D / "shaking/pair_2_rec_0_user_1.txt"), load_robot("jaco"),
                       partner=load_motion(D / "shaking/pair_2_rec_0_user_2.txt"), truth_label="shaking")  # fmt: skip
    out["interaction"] = {k: (round(v, 9) if isinstance(v, float) else v) for k, v in res["metrics"].items()
                          if "latency" not in k}  # fmt: skip
    m = trim(resample(load_motion(CMU / "bvh/141_16.bvh"), 30.0), 0, 40)
    r = SuitRenderer(m, size=(320, 240), seed=0)
    frames, _ = r.render()
    f0, lab = r.render([0, 10, 20], labels=True)
    truth = r.truth()
    suit = calibrate(f0, lab, joints2d=truth["joints2d"][[0, 10, 20]])
    tr = track(frames, suit, fovy=r.camera.fovy, robot=load_robot("hoap2"))
    out["monocular/mpjpe"] = round(mpjpe(tr["poses3d"], truth_in_camera(truth)), 9)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    emit({"benchmark": "regression", "figures": figures()}, a.out)


if __name__ == "__main__":
    main()
