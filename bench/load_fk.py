"""Load + forward kinematics of a 10k-frame AMC (target < 1 s), and BVH for comparison.

The 10k-frame file is built in a temporary folder by repeating the frames of CMU 35_01 (renumbered);
nothing is written into the project. Usage: ``python bench/load_fk.py [--out FILE.json]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402


def _big_amc(src: Path, dst: Path, frames: int) -> None:
    lines = src.read_text().splitlines()
    head = [ln for ln in lines[:5] if ln.startswith((":", "#"))]
    body = lines[len(head) :]
    blocks = []
    cur: list[str] = []
    for ln in body:
        if ln.strip().isdigit():
            if cur:
                blocks.append(cur)
            cur = []
        else:
            cur.append(ln)
    blocks.append(cur)
    out = list(head)
    for i in range(frames):
        out.append(str(i + 1))
        out.extend(blocks[i % len(blocks)])
    dst.write_text("\n".join(out) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=10_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    from lfdkit.motion.io import load_amc, load_bvh

    with tempfile.TemporaryDirectory() as d:
        amc = Path(d) / "35_99.amc"
        (Path(d) / "35.asf").write_bytes((CMU / "asfamc/35/35.asf").read_bytes())
        _big_amc(CMU / "asfamc/35/35_01.amc", amc, a.frames)
        times = []
        for _ in range(a.repeats):
            t = time.perf_counter()
            m = load_amc(amc)
            times.append(time.perf_counter() - t)
        bt = []
        for _ in range(a.repeats):
            t = time.perf_counter()
            b = load_bvh(CMU / "bvh/16_11.bvh")
            bt.append(time.perf_counter() - t)
    best = min(times)
    emit(
        {
            "benchmark": "load_fk",
            "machine": machine(),
            "amc_frames": m.n_frames,
            "amc_joints": len(m.joints),
            "amc_load_fk_s": round(best, 4),
            "amc_frames_per_s": round(m.n_frames / best),
            "target_s": 1.0,
            "meets_target": best < 1.0,
            "bvh_frames": b.n_frames,
            "bvh_load_fk_s": round(min(bt), 4),
        },
        a.out,
    )


if __name__ == "__main__":
    main()
