"""Paper 002, II: suit videos rendered from real CMU clips at 320x240 -> tracked 3-D poses -> robot.

Clips: the 141_16 wave (BVH) and the subject-35 walk 35_01 (ASF/AMC), 30 Hz. Reports end-to-end fps
(video frames to robot commands), MPJPE after pelvis alignment (path search and each frame's best
candidate alone), PCK 2-D (within 5 % of the image height), joint-limit violations and smoothness.
Usage: ``python bench/monocular.py [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    ap.add_argument("--frames", type=int, default=150)
    a = ap.parse_args()
    need(CMU)
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import resample, trim
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget
    from lfdkit.systems.monocular import mpjpe, to_motion, track, truth_in_camera
    from lfdkit.vision import SuitRenderer, calibrate
    from lfdkit.vision.lift import BodyProportions
    from lfdkit.vision.render import TRACKED

    out = {"benchmark": "monocular", "machine": machine(), "size": "320x240",
           "goal": {"fps": 60, "mpjpe_m": 0.05, "joint_limit_violations": 0}, "paper_fps": 17, "clips": {}}  # fmt: skip
    clips = {"141_16_wave": CMU / "bvh/141_16.bvh", "35_01_walk": CMU / "asfamc/35/35_01.amc"}
    robots = {n: load_robot(n) for n in ("hoap2", "nao")}
    for label, path in clips.items():
        m = resample(load_motion(path), 30.0)
        m = trim(m, 0, min(a.frames, m.n_frames))
        r = SuitRenderer(m, size=(320, 240), seed=0)
        frames, _ = r.render()
        f0, lab = r.render([0], labels=True)
        truth = r.truth()
        cam = truth_in_camera(truth)
        body = BodyProportions.from_points(cam, TRACKED + ["pelvis"])
        t0 = time.perf_counter()
        res = track(frames, calibrate(f0[0], lab[0]), body=body, fovy=float(truth["fovy"]))
        row = {"frames": len(frames), "lost_frames": len(res["lost"]), "candidates_per_frame": res["candidates_per_frame"],
               "mpjpe_m": round(mpjpe(res["poses3d"], cam), 4), "mpjpe_best_candidate_m": round(mpjpe(res["best3d"], cam), 4),
               "pck_2d": round(float(np.nanmean(np.linalg.norm(res["poses2d"] - truth["joints2d"], axis=2) < 12.0)), 4),
               "pose_step_m_path": round(float(np.nanmean(np.linalg.norm(np.diff(res["poses3d"], axis=0), axis=2))), 5),
               "pose_step_m_best": round(float(np.nanmean(np.linalg.norm(np.diff(res["best3d"], axis=0), axis=2))), 5)}  # fmt: skip
        for name, robot in robots.items():
            rr = retarget(to_motion(res["poses3d"], 30.0), robot, mode="full", fps=30.0)
            q = rr.trajectory.positions
            row[name] = {
                "joint_limit_violations": robot.limit_violations(q),
                "smoothness_rad": round(float(np.abs(np.diff(q, axis=0)).mean()), 5),
            }
        row["fps_end_to_end"] = round(len(frames) / (time.perf_counter() - t0), 1)
        row["fps_tracking_only"] = round(len(frames) / res["wall_s"], 1)
        out["clips"][label] = row
        print(label, row, file=sys.stderr, flush=True)
    emit(out, a.out)


if __name__ == "__main__":
    main()
