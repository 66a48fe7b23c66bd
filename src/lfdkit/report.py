"""JSON reports written by every system command (``--report FILE.json``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from lfdkit import __version__

__all__ = ["write_report", "to_jsonable", "environment", "library_versions"]

#: the packages whose versions every report records (results can depend on them)
_PACKAGES = ("numpy", "scipy", "scikit-learn", "mujoco", "mink", "hmmlearn", "dtaidistance", "threadpoolctl")


def to_jsonable(x: Any) -> Any:
    """Numpy scalars/arrays and paths to plain JSON types; NaN/inf become None."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return to_jsonable(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, Path):
        return str(x)
    return x


def library_versions() -> dict[str, str | None]:
    """Installed versions of lfdkit's numerical dependencies (None: not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str | None] = {}
    for p in _PACKAGES:
        try:
            out[p] = version(p)
        except PackageNotFoundError:
            out[p] = None
    return out


def environment() -> dict[str, Any]:
    """What a result may depend on beyond its inputs: BLAS threads (lfdkit's setting and each BLAS
    library's count at this moment), library versions, Python, platform, CPU count."""
    import os
    import platform

    from threadpoolctl import threadpool_info

    from lfdkit.threads import get_threads

    blas = [
        {"library": i.get("internal_api"), "version": i.get("version"), "threads": i.get("num_threads")}
        for i in threadpool_info()
        if i.get("user_api") == "blas"
    ]
    return {
        "threads": get_threads() or "auto",
        "blas": blas,
        "versions": library_versions(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
    }


def write_report(
    path: str | Path | None,
    system: str,
    inputs: dict[str, Any],
    metrics: dict[str, Any],
    outputs: list[str | Path] | None = None,
) -> dict:
    """Write ``{"system", "version", "inputs", "metrics", "outputs", "environment"}`` to ``path`` (when given)
    and return it. ``outputs``: the files the run wrote (trajectories, plots, videos), relative to the
    report's folder where they are under it, so that ``lfdkit report`` finds them after the folder moves."""
    base = (Path(path).parent if path is not None else Path.cwd()).resolve()
    outs = []
    for f in outputs or []:
        fp = Path(f).resolve()
        outs.append(fp.relative_to(base).as_posix() if fp.is_relative_to(base) else str(fp))
    rep = {
        "system": system,
        "version": __version__,
        "inputs": to_jsonable(inputs),
        "metrics": to_jsonable(metrics),
        "outputs": outs,
        "environment": to_jsonable(environment()),
    }
    if path is not None:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(rep, indent=2) + "\n")
    return rep
