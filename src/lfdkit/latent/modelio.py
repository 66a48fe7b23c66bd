"""Model files: ``.npz`` arrays plus one JSON metadata entry, never pickle.

The metadata holds ``{"format": "lfdkit.model", "version", "kind", "meta", "checksum"}``; the
checksum is a SHA-256 over every array's name, dtype, shape and bytes, so a tampered, truncated or
mismatched file is refused with a clear error instead of giving silently wrong predictions.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from lfdkit.errors import ModelFileError

__all__ = ["save_model", "load_model", "MODEL_FORMAT_VERSION", "read_model_header"]

MODEL_FORMAT_VERSION = 1


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_model(path: str | Path, kind: str, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
    from lfdkit.report import to_jsonable

    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in arrays.items():
        if v.dtype == object:
            raise ModelFileError(f"array {k!r} has dtype object; refusing to pickle")
    header = {
        "format": "lfdkit.model",
        "version": MODEL_FORMAT_VERSION,
        "kind": kind,
        "meta": to_jsonable(meta),
        "checksum": _checksum(arrays),
    }
    with open(path, "wb") as f:
        np.savez_compressed(f, __header__=np.array(json.dumps(header)), **arrays)


def read_model_header(path: str | Path) -> dict[str, Any]:
    """The JSON header of a model file (kind, version, meta) without checking arrays."""
    path = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            if "__header__" not in z.files:
                raise ModelFileError(f"{path}: not an lfdkit model file (no header)")
            return json.loads(str(z["__header__"]))
    except ModelFileError:
        raise
    except FileNotFoundError:
        raise ModelFileError(f"{path}: no such model file") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, json.JSONDecodeError) as e:
        raise ModelFileError(f"{path}: not a readable lfdkit model file ({type(e).__name__}: {e})") from None


def load_model(path: str | Path, kind: str | tuple[str, ...]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and metadata of a model file of the given kind; anything else raises ``ModelFileError``."""
    path = str(path)
    header = read_model_header(path)
    if header.get("format") != "lfdkit.model":
        raise ModelFileError(f"{path}: not an lfdkit model file")
    if header.get("version") != MODEL_FORMAT_VERSION:
        raise ModelFileError(
            f"{path}: model format version {header.get('version')}, this lfdkit reads version {MODEL_FORMAT_VERSION}"
        )
    kinds = (kind,) if isinstance(kind, str) else kind
    if header.get("kind") not in kinds:
        raise ModelFileError(f"{path}: holds a {header.get('kind')!r} model, expected {' or '.join(kinds)}")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != "__header__"}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise ModelFileError(f"{path}: corrupt model file ({type(e).__name__}: {e})") from None
    if _checksum(arrays) != header.get("checksum"):
        raise ModelFileError(f"{path}: checksum mismatch: the file was modified or is incomplete")
    return arrays, header["meta"]
