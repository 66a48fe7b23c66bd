"""Retargeting quality on every shared CMU clip (`lfdkit.robots.quality`, in every retarget report).

Per robot (NAO, HOAP-2 and, from ../shared, the Unitree G1 full body at 30 Hz; JACO's right arm) and clip: penetration of any geom into
the floor (max depth, share of frames deeper than 1 cm), the lowest sole's height (median, p95: above 0 =
floating), foot sliding (mean horizontal speed of a sole within 2 cm of the floor, share faster than 0.1
m/s), self-contact (frames with a contact deeper than 1 cm between non-adjacent bodies, the deepest, the
pairs), joint-limit and velocity-limit violations. Summary per robot: the mean over clips and the worst
clip of each figure. Usage: ``python bench/retarget_quality.py [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, SHARED, emit, machine, need, shared_clips  # noqa: E402

FIGURES = ("penetration_max_m", "penetration_frames_share", "stance_foot_height_median_m", "stance_foot_height_p95_m",
           "foot_sliding_mean_m_per_s", "foot_sliding_share", "self_contact_frames", "self_contact_max_m",
           "joint_limit_violations", "velocity_limit_violations")  # fmt: skip


def _summary(rows: dict[str, dict]) -> dict:
    out = {}
    for f in FIGURES:
        vals = [(k, r[f]) for k, r in rows.items() if r.get(f) is not None]
        if not vals:
            continue
        worst = max(vals, key=lambda kv: abs(kv[1]))
        out[f] = {"mean": round(float(np.mean([v for _, v in vals])), 4), "worst": round(float(worst[1]), 4),
                  "worst_clip": worst[0]}  # fmt: skip
    out["clips_with_self_contact"] = sum(r["self_contact_frames"] > 0 for r in rows.values())
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget

    motions = {k: load_motion(p, asf=asf) for k, p, asf, _ in shared_clips()}
    robots = {}
    todo = [("nao", "full"), ("hoap2", "full"), ("jaco", "arm")]
    g1 = SHARED / "robots" / "unitree_g1"
    if (g1 / "g1_mocap_29dof.xml").exists():  # the shared copy of the Unitree G1 (not shipped with lfdkit)
        todo.insert(2, ("g1", "full"))
    for name, mode in todo:
        r = load_robot(name, model_dir=g1) if name == "g1" else load_robot(name)
        rows = {}
        for k, m in motions.items():
            res = retarget(m, r, mode=mode)
            rows[k] = {"frames": res.metrics["frames"], **{f: res.metrics.get(f) for f in FIGURES},
                       "self_contact_pairs": res.metrics.get("self_contact_pairs", [])}  # fmt: skip
            print(name, k, rows[k], file=sys.stderr, flush=True)
        robots[name] = {"mode": mode, "summary": _summary(rows), "clips": rows}
    emit({"benchmark": "retarget_quality", "machine": machine(), "fps": 30.0, "robots": robots}, a.out)


if __name__ == "__main__":
    main()
