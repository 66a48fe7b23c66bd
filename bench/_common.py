"""Benchmark helpers: paths to the shared data and JSON output."""

from __future__ import annotations

import json
import os
import platform
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("LFDKIT_SHARED", ROOT.parent / "shared"))
CMU = SHARED / "data" / "cmu"
INTERACTION = SHARED / "data" / "interaction" / "buetepage_hri" / "data4"


def commit() -> str | None:
    """The git commit of the code measured (with ``+dirty`` when the tree has uncommitted changes)."""
    import subprocess

    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, check=True)  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return None
    return sha.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")


def machine() -> dict[str, Any]:
    """The machine, the library versions and the BLAS threads a figure was measured with."""
    from lfdkit.report import environment

    env = environment()
    return {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform(),
            "threads": env["threads"], "versions": env["versions"]}  # fmt: skip


def emit(result: dict[str, Any], out: str | None = None) -> None:
    """Print the result as JSON (and write it to ``out``), with the commit, library versions and machine."""
    from lfdkit.report import to_jsonable

    result = {**result, "commit": commit()}
    result.setdefault("machine", machine())
    text = json.dumps(to_jsonable(result), indent=2)
    print(text)
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text + "\n")


def need(path: Path) -> None:
    if not path.exists():
        print(json.dumps({"skipped": f"shared data not found at {path}"}))
        sys.exit(0)


def shared_clips() -> list[tuple[str, Path, Path | None, str]]:
    """Every shared CMU clip: (label, motion file, its ASF or None, subject), the ASF/AMC walks first, then the
    BVH files (whose subject is the number before the underscore)."""
    out = []
    for amc in sorted(CMU.glob("asfamc/*/*.amc")):
        asf = sorted(amc.parent.glob("*.asf"))
        out.append((amc.stem, amc, asf[0] if asf else None, amc.parent.name))
    return out + [(b.stem, b, None, b.stem.split("_")[0]) for b in sorted(CMU.glob("bvh/*.bvh"))]


#: the head joint above the ankle joint per metre of stature (0.936 - 0.039, Drillis & Contini 1966)
HEAD_ANKLE_PER_STATURE = 0.9


def head_ankle_span(joints3d, names: list[str]) -> float:
    """The median height (m) of the head joint above the lower ankle of world joints (T, J, 3), z up: with
    :data:`HEAD_ANKLE_PER_STATURE`, what stands in for a performer's measured height."""
    import numpy as np

    i = {n: k for k, n in enumerate(names)}
    z = np.asarray(joints3d)[..., 2]
    return float(np.median(z[:, i["head"]] - np.minimum(z[:, i["l_ankle"]], z[:, i["r_ankle"]])))
