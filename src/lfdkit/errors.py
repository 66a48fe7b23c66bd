"""Errors a user can cause.

Every error that bad input can trigger (a malformed file, an unknown robot name, mismatched frame
counts, NaN values) is an :class:`LfdError`. The CLI prints its message on one line and exits with
status 2; the Python API lets it propagate. Messages say what was expected, what was found, and
where (file, line, field), and list the valid choices when there are any.
"""

from __future__ import annotations

__all__ = [
    "LfdError",
    "ParseError",
    "FormatError",
    "InvalidArgument",
    "DataError",
    "ModelFileError",
    "DownloadError",
]


class LfdError(Exception):
    """Base class of every error caused by user input."""


class ParseError(LfdError):
    """A file could not be parsed; the message names the file and the line."""

    def __init__(self, path: str, message: str, line: int | None = None) -> None:
        where = f"{path}:{line}" if line is not None else str(path)
        super().__init__(f"{where}: {message}")
        self.path = str(path)
        self.line = line


class FormatError(LfdError):
    """A file's format is unknown or unsupported."""


class InvalidArgument(LfdError):
    """An argument is out of range, unknown, or inconsistent with another one."""


class DataError(LfdError):
    """Array data is unusable (NaN/inf, wrong shape, too few rows, zero variance)."""


class ModelFileError(LfdError):
    """A saved model file is truncated, tampered with, or of another format version."""


class DownloadError(LfdError):
    """A download failed or returned something that is not the expected file."""
