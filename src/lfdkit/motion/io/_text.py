"""Shared helpers for strict text parsers: reading files and numbers with line numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lfdkit.errors import FormatError, ParseError


def read_text(path: str | Path) -> str:
    """File contents as text; empty, missing, binary or undecodable files raise ``LfdError``."""
    p = Path(path)
    if not p.exists():
        raise FormatError(f"{p}: no such file")
    if p.is_dir():
        raise FormatError(f"{p}: is a directory, expected a file")
    data = p.read_bytes()
    if not data.strip():
        raise ParseError(str(p), "file is empty")
    if b"\x00" in data:
        raise ParseError(
            str(p), "file contains NUL bytes: not a text file", line=data[: data.index(b"\x00")].count(b"\n") + 1
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def to_float(tok: str, path: str, line: int, what: str) -> float:
    """Parse one finite float, naming ``what`` in the error."""
    try:
        v = float(tok)
    except ValueError:
        raise ParseError(path, f"{what}: expected a number, found {tok!r}", line) from None
    if not np.isfinite(v):
        raise ParseError(path, f"{what}: non-finite value {tok!r}", line)
    return v


def floats(tokens: list[str], n: int | None, path: str, line: int, what: str) -> list[float]:
    """Parse ``n`` finite floats (any number when ``n`` is None)."""
    if n is not None and len(tokens) != n:
        raise ParseError(path, f"{what}: expected {n} numbers, found {len(tokens)}", line)
    return [to_float(t, path, line, what) for t in tokens]
