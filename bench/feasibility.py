"""Issue 21's goals: every retargeted trajectory is feasible after the limits layer, and what it costs.

Every shared CMU clip (ASF/AMC and BVH) and every procedural kind (seeds 0 and 1; the two-person kinds'
observed person) retargeted to NAO and HOAP-2 (full body) and JACO (arm), then through
``make_feasible(policy="scale")``. Per robot: clips, the input's velocity / acceleration / position
violations, the written trajectory's (the goal: 0), the required and the applied time scale, the branch
re-solves of arm-mode IK, and the layer's time as a fraction of the retargeting time (the goal: <= 10 %).
Usage: ``python bench/feasibility.py [--out FILE]`` (about 3 minutes).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402

ROBOTS = {"nao": "full", "hoap2": "full", "jaco": "arm"}


def _single(made):
    """A procedural single-person motion, or the observed person of a two-person one."""
    return made[0] if isinstance(made, tuple) else made


def clips() -> list[tuple[str, object]]:
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.synth import PAIR_KINDS, SINGLE_KINDS, synth

    out = []
    for amc in sorted((CMU / "asfamc").glob("*/*.amc")):
        out.append((f"cmu/{amc.stem}", lambda amc=amc: load_motion(amc)))
    for bvh in sorted((CMU / "bvh").glob("*.bvh")):
        out.append((f"cmu/{bvh.stem}.bvh", lambda bvh=bvh: load_motion(bvh)))
    for kind in SINGLE_KINDS + PAIR_KINDS:
        for seed in (0, 1):
            out.append((f"synth/{kind}/{seed}", lambda k=kind, s=seed: _single(synth(k, s))))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    from lfdkit.robots import load_robot
    from lfdkit.robots.feasibility import make_feasible
    from lfdkit.robots.retarget import retarget

    motions = [(name, load()) for name, load in clips()]
    out: dict = {"benchmark": "feasibility", "machine": machine(), "clips": len(motions), "robots": {}}
    for rname, mode in ROBOTS.items():
        robot = load_robot(rname)
        rows = []
        for name, m in motions:
            t0 = time.perf_counter()
            tr = retarget(m, robot, mode=mode).trajectory
            t1 = time.perf_counter()
            fixed, rep = make_feasible(tr, robot, "scale")
            t2 = time.perf_counter()
            rows.append({"clip": name, "frames": tr.n_frames, "retarget_s": t1 - t0, "feasible_s": t2 - t1,
                         **rep.metrics(), "branch_resolves": int(tr.meta.get("branch_resolves", 0))})  # fmt: skip
        worst = max(rows, key=lambda r: r["required_time_scale"])
        out["robots"][rname] = {
            "mode": mode,
            "clips": len(rows),
            "input_velocity_violations": int(sum(r["input_velocity_limit_violations"] for r in rows)),
            "input_position_violations": int(sum(r["input_joint_limit_violations"] for r in rows)),
            "clips_needing_retiming": int(sum(r["input_velocity_limit_violations"] + r["input_acceleration_limit_violations"] > 0
                                              for r in rows)),
            "velocity_limit_violations": int(sum(r["velocity_limit_violations"] for r in rows)),
            "acceleration_limit_violations": int(sum(r["acceleration_limit_violations"] for r in rows)),
            "joint_limit_violations": int(sum(r["joint_limit_violations"] for r in rows)),
            "max_required_time_scale": round(worst["required_time_scale"], 2),
            "its_applied_time_scale": round(worst["time_scale"], 2),
            "worst_clip": worst["clip"],
            "branch_resolves": int(sum(r["branch_resolves"] for r in rows)),
            "overhead_fraction": round(sum(r["feasible_s"] for r in rows) / sum(r["retarget_s"] for r in rows), 4),
            "rows": [{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()} for r in rows],
        }
        print(rname, {k: v for k, v in out["robots"][rname].items() if k != "rows"}, file=sys.stderr, flush=True)
    out["goal"] = {"violations_after": 0, "overhead_fraction": 0.10}
    emit(out, a.out)


if __name__ == "__main__":
    main()
