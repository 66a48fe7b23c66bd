"""Paper 002, III: dynamic balance by PDB constrained exploration (5 bootstrap + 20 constrained trials, then
up to 25 more until one stays up).

One-leg balance (procedural, seeds 0-2, retargeted full-body) on HOAP-2 and NAO, chosen so that naive
open-loop replay falls; and two arm gestures, a procedural wave and the CMU 141_16 wave (which also steps) to
show the method leaves it nearly unchanged. Each one-leg balance is explored with several exploration seeds
(``--explore-seeds``): the success rate, not one lucky run. Every executed candidate is within the robot's
joint and velocity limits (lfdkit.robots.feasibility).
Usage: ``python bench/balance.py [--seeds 0 1 2] [--explore-seeds 0 1 2 3 4] [--out FILE]`` (about 15 minutes).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--explore-seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--out")
    a = ap.parse_args()
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget
    from lfdkit.systems.balance import stabilize

    out = {
        "benchmark": "balance",
        "machine": machine(),
        "paper": {"variance_explained_d4": 0.96, "wall": "about 1 minute per 10 frames (MATLAB)"},
        "goal": {"falls_after": 0, "tracking_rmse_deg": 8.0, "wall_s_per_100_frames": 10.0},
        "runs": {},
    }
    for name in ("hoap2", "nao"):
        robot = load_robot(name)
        clips = {f"one_leg_balance_seed{s}": synth("one_leg_balance", s) for s in a.seeds}
        clips["procedural_wave_seed2"] = synth("wave", 2)
        if CMU.exists():
            clips["cmu_141_16_wave"] = load_motion(CMU / "bvh/141_16.bvh")
        for label, motion in clips.items():
            traj = retarget(motion, robot, mode="full", fps=30.0).trajectory
            seeds = a.explore_seeds if "one_leg" in label else [0]
            results = []
            for sd in seeds:
                res = stabilize(robot, traj, seed=sd)
                results.append({k: (round(v, 4) if isinstance(v, float) else v) for k, v in res.metrics.items()})
            m = dict(results[0])  # exploration seed 0, and the rate over the seeds
            m["frames"] = traj.n_frames
            m["explore_seeds"] = len(results)
            m["stable_runs"] = sum(not r["fell"] for r in results)
            m["tracking_rmse_deg_stable_runs"] = [r["tracking_rmse_deg"] for r in results if not r["fell"]]
            m["trials_per_run"] = [r["trials"] for r in results]
            out["runs"][f"{name}/{label}"] = m
            print(name, label, m, file=sys.stderr, flush=True)
    runs = out["runs"].values()
    lift = [r for k, r in out["runs"].items() if "one_leg" in k]
    out["summary"] = {
        "one_leg_naive_falls": sum(r["naive_fell"] for r in lift),
        "one_leg_falls_after": sum(r["fell"] for r in lift),
        "one_leg_stable_runs": f"{sum(r['stable_runs'] for r in lift)} / {sum(r['explore_seeds'] for r in lift)}",
        "max_tracking_rmse_deg": max(r["tracking_rmse_deg"] for r in lift),
        "max_wall_s_per_100_frames": max(r["wall_s_per_100_frames"] for r in runs),
    }
    emit(out, a.out)


if __name__ == "__main__":
    main()
