"""Docs figures: key frames of a CMU walk on NAO and of a push-forward on JACO (docs/img/*.png)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
from _common import CMU  # noqa: E402


def strip(frames: np.ndarray, k: int = 4) -> np.ndarray:
    idx = np.linspace(0, len(frames) - 1, k).round().astype(int)
    return np.concatenate([frames[i] for i in idx], axis=1)


def main() -> None:
    import imageio.v2 as imageio

    from lfdkit.motion.io import load_motion
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget
    from lfdkit.robots.sim import render_trajectory

    out = ROOT / "docs" / "img"
    out.mkdir(parents=True, exist_ok=True)
    nao = load_robot("nao")
    res = retarget(load_motion(CMU / "asfamc/35/35_01.amc"), nao)
    imageio.imwrite(
        out / "nao_walk.png", strip(render_trajectory(nao, res.trajectory, size=(240, 240), follow="torso"))
    )
    jaco = load_robot("jaco")
    res = retarget(synth("push_forward", 0), jaco, mode="arm")
    imageio.imwrite(out / "jaco_push.png", strip(render_trajectory(jaco, res.trajectory, size=(240, 240))))
    print("wrote", out / "nao_walk.png", out / "jaco_push.png")


if __name__ == "__main__":
    main()
