"""Progress bars and stage lines for long work, and lfdkit's logger.

Library code reports progress through :func:`bar` (a tqdm bar over an iterable or a count) and
:func:`stage` (one log line when a stage starts and one with its duration when it ends). Both are
silent unless progress is switched on (:func:`set_progress`): the CLI does that unless ``--quiet``,
so scripts and tests using the Python API see nothing they did not ask for.

Messages go through the ``lfdkit`` logger (``logging.getLogger("lfdkit")``); the CLI sends them to
stderr at INFO (``--verbose``: DEBUG, ``--quiet``: warnings only).
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any

from tqdm import tqdm

__all__ = ["log", "set_progress", "progress_enabled", "bar", "stage", "configure_logging"]

log = logging.getLogger("lfdkit")
_enabled = False


def set_progress(enabled: bool) -> None:
    """Switch progress bars and stage lines on or off for the whole process."""
    global _enabled
    _enabled = bool(enabled)


def progress_enabled() -> bool:
    return _enabled


def bar(iterable: Iterable | None = None, *, total: int | None = None, desc: str = "", unit: str = "it",
        leave: bool = False, **kw: Any) -> tqdm:  # fmt: skip
    """A tqdm bar on stderr (a silent one when progress is off): ``for x in bar(xs, desc="frames")``,
    or ``with bar(total=n) as b: ... b.update()``."""
    return tqdm(iterable, total=total, desc=desc, unit=unit, leave=leave, disable=not _enabled, file=sys.stderr,
                dynamic_ncols=True, **kw)  # fmt: skip


@contextmanager
def stage(desc: str) -> Iterator[None]:
    """Log ``desc ...`` on entry and ``desc: done in X s`` on exit (INFO, only with progress on)."""
    if not _enabled:
        yield
        return
    t = time.perf_counter()
    log.info("%s ...", desc)
    yield
    log.info("%s: done in %.1f s", desc, time.perf_counter() - t)


def configure_logging(verbosity: int) -> None:
    """CLI logging: -1 quiet (warnings), 0 normal (info), 1 verbose (debug); messages on stderr, unprefixed."""
    level = {-1: logging.WARNING, 0: logging.INFO}.get(verbosity, logging.DEBUG)
    log.setLevel(level)
    if not any(isinstance(h, _StderrHandler) for h in log.handlers):
        log.addHandler(_StderrHandler())
        log.propagate = False
    set_progress(verbosity >= 0)


class _StderrHandler(logging.Handler):
    """Writes each message to the ``sys.stderr`` of the moment (not the one at start-up), unprefixed."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            sys.stderr.write(self.format(record) + "\n")
            sys.stderr.flush()
        except Exception:  # noqa: BLE001 - logging must never raise
            self.handleError(record)
