"""JSON reports written by every system command (``--report FILE.json``)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from lfdkit import __version__

__all__ = ["write_report", "to_jsonable"]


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


def write_report(path: str | Path | None, system: str, inputs: dict[str, Any], metrics: dict[str, Any]) -> dict:
    """Write ``{"system", "version", "inputs", "metrics"}`` to ``path`` (when given) and return it."""
    rep = {"system": system, "version": __version__, "inputs": to_jsonable(inputs), "metrics": to_jsonable(metrics)}
    if path is not None:
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(rep, indent=2) + "\n")
    return rep
