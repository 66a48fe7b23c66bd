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
    "MissingDependency",
    "ConnectionFailed",
    "require",
    "EXTRAS",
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


class ConnectionFailed(LfdError):
    """A network peer (the live responder server) could not be reached, refused, or closed the session."""


class MissingDependency(LfdError):
    """An optional package is not installed; the message names the extra that installs it."""


#: top-level module -> (the ``pip install 'lfdkit[EXTRA]'`` extra, what needs it)
EXTRAS: dict[str, tuple[str, str]] = {
    "dm_control": ("robots", "the JACO arm and the CMU humanoid (dm_control's models)"),
    "imageio": ("video", "reading and writing videos"),
    "imageio_ffmpeg": ("video", "reading and writing videos"),
    "ezc3d": ("c3d", "reading and writing C3D files"),
    "ray": ("ray", "batch retargeting on Ray"),
    "rerun": ("viz", "3-D replays (.rrd)"),
    "websockets": ("live", "the live responder server and stream client"),
    "rosbags": ("ros", "ROS 2 bags"),
    "GPy": ("bench", "the GPy comparison benchmark"),
}


def missing_dependency(module: str, purpose: str | None = None) -> MissingDependency:
    """The error for a missing optional module: what needs it and the install command."""
    top = module.split(".")[0]
    extra, what = EXTRAS.get(top, (None, purpose or "this feature"))
    what = purpose or what
    hint = f"pip install 'lfdkit[{extra}]'" if extra else f"pip install {top}"
    return MissingDependency(f"{what} needs the optional package {top!r}, which is not installed: {hint}")


def require(module: str, purpose: str | None = None):
    """Import and return ``module``, or raise :class:`MissingDependency` naming the extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise missing_dependency(module, purpose) from None
