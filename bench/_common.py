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


def machine() -> dict[str, Any]:
    return {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform()}


def emit(result: dict[str, Any], out: str | None = None) -> None:
    from lfdkit.report import to_jsonable

    text = json.dumps(to_jsonable(result), indent=2)
    print(text)
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text + "\n")


def need(path: Path) -> None:
    if not path.exists():
        print(json.dumps({"skipped": f"shared data not found at {path}"}))
        sys.exit(0)
