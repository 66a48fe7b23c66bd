"""Shared fixtures: paths to the real shared recordings (skipped when absent) and small project-made files."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("LFDKIT_SHARED", ROOT.parent / "shared"))
CMU = SHARED / "data" / "cmu"
INTERACTION = SHARED / "data" / "interaction" / "buetepage_hri" / "data4"


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", help="also run the tests marked slow (or LFDKIT_SLOW=1)")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: minutes-long end-to-end runs left out of the default suite")


def pytest_collection_modifyitems(config, items):
    """Slow tests run with ``--runslow`` (or ``LFDKIT_SLOW=1``); the default suite stays under 10 minutes on
    2 cores. Each slow test names the faster test that covers the same code in the default suite."""
    if config.getoption("--runslow") or os.environ.get("LFDKIT_SLOW") == "1":
        return
    skip = pytest.mark.skip(reason="slow end-to-end run: python -m pytest --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def _need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"real data not present at {path} (the shared recordings live outside the repository)")
    return path


@pytest.fixture(scope="session")
def cmu_dir() -> Path:
    return _need(CMU)


@pytest.fixture(scope="session")
def interaction_dir() -> Path:
    return _need(INTERACTION)


@pytest.fixture(scope="session")
def synth_files(tmp_path_factory) -> dict[str, Path]:
    """A small procedural ASF/AMC pair and BVH written by lfdkit itself (for fuzzing and CLI tests)."""
    from lfdkit.motion.io import write_amc, write_asf, write_bvh
    from lfdkit.motion.ops import trim
    from lfdkit.motion.synth import make_skeleton, synth

    d = tmp_path_factory.mktemp("synth")
    m = trim(synth("wave", seed=3, height=1.7), 0, 40)
    asf = make_skeleton(1.7)
    write_asf(asf, d / "77.asf")
    write_amc(asf.motion_from_channels(m.channels, 120.0, {"path": "x", "format": "synth"}), asf, d / "77_01.amc")
    write_bvh(m, d / "77_01.bvh")
    return {"asf": d / "77.asf", "amc": d / "77_01.amc", "bvh": d / "77_01.bvh", "dir": d}


def suit_wave():
    """A short procedural wave (performer 1, 45 frames) filmed in the suit at 160 x 120 and the suit
    calibrated on its first frame: (renderer, frames (T, H, W, 3), suit); skipped without offscreen GL."""
    from lfdkit.motion.ops import resample, trim
    from lfdkit.motion.synth import synth
    from lfdkit.vision import SuitRenderer, calibrate

    r = SuitRenderer(trim(resample(synth("wave", 1), 30.0), 0, 45), size=(160, 120), seed=0)
    try:
        frames, _ = r.render()
        f0, lab = r.render([0], labels=True)
    except Exception as e:  # noqa: BLE001 - no GL backend
        pytest.skip(f"no offscreen rendering here: {e}")
    return r, frames, calibrate(f0[0], lab[0], joints2d=r.truth()["joints2d"][0])
