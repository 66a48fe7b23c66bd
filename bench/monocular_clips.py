"""Paper 002, II, the README's path on every shared CMU clip: ``video render --calib-out`` ->
``video calibrate --from`` -> ``video imitate`` (HOAP-2), run through the CLI as a user runs it (defaults:
320x240, the camera distance chosen to keep the body in view, the default calibration frames asked for:
``lfdkit.vision.calibrate.CALIB_FRAMES``).

Per clip: whether each step succeeded (and the error when not), the calibration frames chosen (clip frame
numbers), whether the clip's first frame alone (the earlier choice) would have refused to calibrate (a
part with fewer than 3 labelled pixels), and the imitation's figures: MPJPE (m; body proportions measured
from the ground truth, as ``--truth`` does), PCK 2-D, end-to-end fps, joint-limit violations; and the
MPJPE with the body as a user calibrates it (``--height``: the ratios from the clicked joints, the scale
from a height that stands in for the performer's measured one: the head-to-ankle span / 0.9), with the
clip's torso / head-to-ankle span (what ``TORSO_PER_STATURE`` is built on). Summary: clips that
succeeded, mean and worst MPJPE both ways. The calibration is the performer's own (the paper's
protocol), so this is not the leave-one-subject-out figure of the body prior.

Usage: ``python bench/monocular_clips.py [--out FILE] [--clips N]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, HEAD_ANKLE_PER_STATURE, emit, head_ankle_span, machine, need, shared_clips  # noqa: E402


def _first_frame_refuses(calib_dir: Path, motion: Path, asf: Path | None) -> bool:
    """Would the clip's first frame alone have had a part with < 3 labelled pixels?"""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import at_rate
    from lfdkit.vision import Camera, SuitRenderer
    from lfdkit.vision.calibrate import part_pixels

    dist = json.loads((calib_dir / "calib.json").read_text()).get("camera_distance_m", 4.0)
    m = at_rate(load_motion(motion, asf=asf), 30.0, rel_tol=1e-6)
    r = SuitRenderer(m, camera=Camera(distance=dist), size=(320, 240), seed=0)
    _, lab = r.render([0], labels=True)
    return bool((part_pixels(lab, len(r.spec.labels)) < 3).any())


def _span_and_torso_ratio(truth: Path) -> tuple[float, float]:
    """(median head-joint-above-lower-ankle span (m), median torso / span) of a rendered clip's truth."""
    from lfdkit.systems.monocular import truth_in_camera
    from lfdkit.vision.lift import BodyProportions
    from lfdkit.vision.render import TRACKED

    t = dict(np.load(truth))
    names = TRACKED + ["pelvis"]
    span = head_ankle_span(t["joints3d"], TRACKED)
    torso = BodyProportions.from_points(truth_in_camera(t), names).torso_m
    return span, torso / span


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    ap.add_argument("--clips", type=int, help="only the first N clips (a quick look)")
    a = ap.parse_args()
    need(CMU)
    from lfdkit.cli import main as cli

    clips = {label: (motion, asf) for label, motion, asf, _ in shared_clips()}
    if a.clips:
        clips = dict(list(clips.items())[: a.clips])
    rows: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, (motion, asf) in clips.items():
            d = Path(tmp) / label
            d.mkdir()
            row: dict = {"file": str(motion.relative_to(CMU))}
            render = ["video", "render", "--motion", str(motion), "--out", str(d / "v.mp4"), "--truth",
                      str(d / "t.npz"), "--calib-out", str(d / "cal"), "-q"] + (["--asf", str(asf)] if asf else [])  # fmt: skip
            steps = {
                "render": render,
                "calibrate": ["video", "calibrate", "--from", str(d / "cal"), "--out", str(d / "suit.json"), "-q"],
                "imitate": ["video", "imitate", str(d / "v.mp4"), "--suit", str(d / "suit.json"), "--robot", "hoap2",
                            "--truth", str(d / "t.npz"), "--out", str(d / "q.npz"), "--report", str(d / "r.json"), "-q"],
            }  # fmt: skip
            row["ok"] = True
            for step, args in steps.items():
                t0 = time.perf_counter()
                rc = cli(args)
                row[f"{step}_s"] = round(time.perf_counter() - t0, 2)
                if rc != 0:
                    row["ok"], row["failed_step"] = False, step
                    break
            if (d / "cal" / "calib.json").exists():
                cal = json.loads((d / "cal" / "calib.json").read_text())
                row["calibration_frames"] = [e["clip_frame"] for e in cal["frames"]]
                row["camera_distance_m"] = cal.get("camera_distance_m")
                row["first_frame_alone_refused"] = _first_frame_refuses(d / "cal", motion, asf)
            if row["ok"]:
                m = json.loads((d / "r.json").read_text())["metrics"]
                row.update({k: m[k] for k in ("frames", "mpjpe_m", "pck_2d", "fps", "joint_limit_violations", "frames_torso_turned",
                                              "lost_frames", "joints_out_of_view")})  # fmt: skip
                # the body as a user calibrates it: ratios from the clicked joints, scale from the height
                span, ratio = _span_and_torso_ratio(d / "t.npz")
                height = span / HEAD_ANKLE_PER_STATURE  # stands in for the performer's measured height
                row["torso_per_head_ankle_span"] = round(ratio, 4)
                row["height_m"] = round(height, 3)
                if cli(steps["imitate"] + ["--height", f"{height:.3f}"]) == 0:
                    row["mpjpe_m_height_and_clicked_joints"] = json.loads((d / "r.json").read_text())["metrics"]["mpjpe_m"]
            rows[label] = row
            print(label, row, file=sys.stderr, flush=True)
    done = [r for r in rows.values() if r["ok"]]
    mp = [r["mpjpe_m"] for r in done]
    worst = max(done, key=lambda r: r["mpjpe_m"]) if done else None
    summary = {
        "clips": len(rows),
        "succeeded": len(done),
        "first_frame_alone_would_refuse": sum(bool(r.get("first_frame_alone_refused")) for r in rows.values()),
        "mpjpe_m_mean": round(float(np.mean(mp)), 4) if mp else None,
        "mpjpe_m_worst": round(max(mp), 4) if mp else None,
        "worst_clip": next(k for k, r in rows.items() if r is worst) if worst else None,
        "fps_min": min(r["fps"] for r in done) if done else None,
        "joint_limit_violations": sum(r["joint_limit_violations"] for r in done),
        "calibration_frames_max": max((len(r.get("calibration_frames", [])) for r in rows.values()), default=0),
    }
    mh = [r["mpjpe_m_height_and_clicked_joints"] for r in done if "mpjpe_m_height_and_clicked_joints" in r]
    ratios = [r["torso_per_head_ankle_span"] for r in done if "torso_per_head_ankle_span" in r]
    summary["height_and_clicked_joints"] = {
        "clips": len(mh),
        "mpjpe_m_mean": round(float(np.mean(mh)), 4) if mh else None,
        "mpjpe_m_worst": round(max(mh), 4) if mh else None,
        "torso_per_head_ankle_span": {"median": round(float(np.median(ratios)), 4), "min": min(ratios),
                                      "max": max(ratios)} if ratios else None,
    }  # fmt: skip
    emit({"benchmark": "monocular_clips", "machine": machine(), "summary": summary,
          "goal": {"succeeded": "every clip", "mpjpe_m_mean": 0.05, "mpjpe_m_worst": 0.07, "fps": 60}, "clips": rows}, a.out)  # fmt: skip


if __name__ == "__main__":
    main()
