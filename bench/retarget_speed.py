"""Retargeting throughput on the real CMU walks: NAO, HOAP-2 full body, JACO arm (kinesthetic pairing),
and the Unitree G1 full body at 120 Hz beside GMR.

Per robot: frames/s of one process (IK only, after loading and one warm-up clip: the first call in a
process also pays imports and caches), and of the batch engine with two worker
processes over the clips repeated ``--copies`` times (wall clock, including start-up). The G1 (from
../shared, skipped without it): the two clips GMR was run on here (16_11, 141_16, 120 Hz input, one
process, foot plants and self-collision avoidance on as by default), the best of ``--repeats`` runs per
clip (the machine is shared: on these VMs the same run's CPU time varies up to 2x from run to run), with the key-position error and the quality figures of the run. Peer: GMR
(``YanjieZe/GMR``, mink-based) measured 85-112 frames/s on this machine for these clips (issue 24); its
README says 35-70. Usage: ``python bench/retarget_speed.py [--repeats 5] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, SHARED, emit, machine, need  # noqa: E402

GMR_FPS = (85.0, 112.0)  # GMR on 16_11 and 141_16 to the G1 at 120 Hz, measured here (issue 24)
G1_QUALITY = ("penetration_frames_share", "stance_foot_height_median_m", "foot_sliding_share", "self_contact_frames",
              "joint_limit_violations", "velocity_limit_violations", "key_position_error_m")  # fmt: skip


def _g1(repeats: int) -> dict | None:
    """The G1 at 120 Hz on the clips GMR was run on: best-of-``repeats`` frames/s and the run's figures."""
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget

    model = SHARED / "robots" / "unitree_g1"
    if not (model / "g1_mocap_29dof.xml").exists():
        return None
    robot = load_robot("g1", model_dir=model)
    retarget(load_motion(CMU / "bvh" / "141_16.bvh"), robot, mode="full", fps=120.0)  # warm-up, not counted
    clips = {}
    for name in ("16_11", "141_16"):
        m = load_motion(CMU / "bvh" / f"{name}.bvh")
        runs = [retarget(m, robot, mode="full", fps=120.0) for _ in range(repeats)]
        best = min(runs, key=lambda r: r.metrics["wall_s"])
        clips[name] = {"frames": best.metrics["frames"], "fps_best": round(best.metrics["frames"] / best.metrics["wall_s"], 1),
                       "fps_runs": [round(r.metrics["frames"] / r.metrics["wall_s"], 1) for r in runs],
                       **{k: best.metrics[k] for k in G1_QUALITY}}  # fmt: skip
        print("g1", name, clips[name], file=sys.stderr, flush=True)
    worst = min(c["fps_best"] for c in clips.values())
    return {"mode": "full", "input_fps": 120.0, "repeats": repeats, "clips": clips, "fps_worst_clip": worst,
            "gmr_fps": list(GMR_FPS), "ratio_to_gmr_worst": round(worst / max(GMR_FPS), 2), "goal_fps": 500,
            "goal_ratio_to_gmr": 5.0}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--copies", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot
    from lfdkit.robots.batch import retarget_batch
    from lfdkit.robots.retarget import retarget

    clips = [CMU / f"asfamc/35/{t}.amc" for t in ("35_01", "35_02", "35_05")]
    motions = [load_motion(c) for c in clips]
    rows = {}
    for robot, mode in (("nao", "full"), ("hoap2", "full"), ("jaco", "arm")):
        r = load_robot(robot)
        retarget(motions[0], r, mode=mode)  # warm-up, not counted
        frames, wall, viol, err, pen = 0, 0.0, 0, [], []
        for m in motions:
            res = retarget(m, r, mode=mode)
            frames += res.metrics["frames"]
            wall += res.metrics["wall_s"]
            viol += res.metrics["joint_limit_violations"]
            err.append(res.metrics["key_position_error_m"])
            pen.append(res.metrics.get("foot_penetration_m", 0.0))
        with tempfile.TemporaryDirectory() as d:
            for k in range(a.copies):
                for c in clips:
                    shutil.copy(c, Path(d) / f"{c.stem}_{k}.amc".replace("35_", f"35_{k}"))
            shutil.copy(CMU / "asfamc/35/35.asf", Path(d) / "35.asf")
            files = sorted(Path(d).glob("*.amc"))
            t = time.perf_counter()
            res = retarget_batch(files, robot, Path(d) / "out", workers=2, progress=False, mode=mode)
            bwall = time.perf_counter() - t
        bframes = sum(x["frames"] for x in res if x["ok"])
        rows[robot] = {
            "mode": mode,
            "frames": frames,
            "single_process_fps": round(frames / wall, 1),
            "batch_clips": len(files),
            "batch_workers": 2,
            "batch_fps_wall": round(bframes / bwall, 1),
            "batch_failed": sum(not x["ok"] for x in res),
            "joint_limit_violations": viol,
            "key_position_error_m_mean": round(sum(err) / len(err), 4),
            "foot_penetration_m_max": max(pen),
        }
        print(robot, rows[robot], file=sys.stderr, flush=True)
    g1 = _g1(a.repeats)
    emit(
        {
            "benchmark": "retarget_speed",
            "machine": machine(),
            "robots": rows,
            "g1_120hz": g1,
            "goal_fps_full_body": 500,
            "peer": "GMR: 85-112 fps measured here on 16_11/141_16 to the G1 at 120 Hz; its README reports 35-70",
        },
        a.out,
    )


if __name__ == "__main__":
    main()
