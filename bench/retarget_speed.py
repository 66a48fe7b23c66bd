"""Retargeting throughput on the real CMU walks: NAO full body and JACO arm (kinesthetic pairing).

Per robot: frames/s of one process (IK only, after loading), and of the batch engine with two worker
processes over the clips repeated ``--copies`` times (wall clock, including start-up). Peer for
scale: GMR reports 35-70 fps for full-body retargeting. Usage: ``python bench/retarget_speed.py``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--copies", type=int, default=4)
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
    emit(
        {
            "benchmark": "retarget_speed",
            "machine": machine(),
            "robots": rows,
            "goal_fps_full_body": 500,
            "peer": "GMR reports 35-70 fps",
        },
        a.out,
    )


if __name__ == "__main__":
    main()
