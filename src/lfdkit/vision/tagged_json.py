"""Reading lfdkit's small tagged JSON files (pose priors, offset priors): one place for the refusals."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from lfdkit.errors import FormatError, InvalidArgument

T = TypeVar("T")

__all__ = ["load_tagged"]


def load_tagged(path: str | Path, fmt: str, what: str, writer: str, parse: Callable[[dict], T]) -> T:
    """``parse`` of the JSON object in ``path`` whose ``"format"`` is ``fmt``. A missing file raises
    InvalidArgument ("no such {what} (write one with `{writer}`)"); an unreadable file, another format, or
    ``parse`` failing on a missing or malformed entry raises FormatError ("not a(n) {what} (...)")."""
    p = Path(path)
    if not p.is_file():
        raise InvalidArgument(f"{p}: no such {what} (write one with `{writer}`)")
    article = "an" if what[:1] in "aeiou" else "a"
    try:
        d = json.loads(p.read_text())
        if not isinstance(d, dict) or d.get("format") != fmt:
            raise ValueError(f"format {d.get('format') if isinstance(d, dict) else None!r}, expected {fmt!r}")
        return parse(d)
    except (ValueError, KeyError, TypeError, IndexError, AttributeError, UnicodeDecodeError) as e:
        raise FormatError(f"{p}: not {article} {what} ({e})") from None
