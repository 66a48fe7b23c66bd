"""How many BLAS threads lfdkit's numerical code uses.

numpy and scipy each bundle an OpenBLAS whose threads spin while they wait for work. On a machine with
another CPU-bound process, two spinning pools per core turn a GP fit that takes a minute into ten
(``bench/threads.py`` measures it; docs/latent.md gives the table). lfdkit therefore runs its GP, vision
and balance code with :func:`get_threads` BLAS threads, 1 by default: the same speed on an idle machine,
no collapse on a busy one. ``"auto"`` leaves the libraries' own setting (one thread per core).

Set it with ``lfdkit --threads N`` (CLI), ``LFDKIT_THREADS=N`` (environment) or :func:`set_threads`.
Results can differ in the last digits between thread counts (a different summation order), so every
report records the setting (:func:`lfdkit.report.environment`).
"""

from __future__ import annotations

import os
from contextlib import AbstractContextManager, nullcontext

from lfdkit.errors import InvalidArgument

__all__ = ["DEFAULT_THREADS", "get_threads", "set_threads", "parse_threads", "blas_limits"]

#: the default BLAS thread count (``bench/threads.py``: 1 is as fast as 2 idle and 5-12x faster loaded)
DEFAULT_THREADS = 1

_threads: int | None = None  # None = "auto"
_configured = False


def parse_threads(value: str | int | None) -> int | None:
    """``"auto"`` -> None, ``"2"`` / 2 -> 2; anything else raises :class:`InvalidArgument`."""
    if value is None or (isinstance(value, str) and value.strip().lower() == "auto"):
        return None
    try:
        n = int(value)
    except (TypeError, ValueError):
        raise InvalidArgument(f"threads must be a positive integer or 'auto', got {value!r}") from None
    if n < 1 or n > 1024:
        raise InvalidArgument(f"threads must be within 1..1024 or 'auto', got {n}")
    return n


def set_threads(value: str | int | None) -> None:
    """Set the BLAS thread count of lfdkit's numerical code (an int, or ``"auto"``/None for the libraries')."""
    global _threads, _configured
    _threads, _configured = parse_threads(value), True


def get_threads() -> int | None:
    """The configured BLAS thread count (None = the libraries' default)."""
    global _threads, _configured
    if not _configured:
        env = os.environ.get("LFDKIT_THREADS")
        _threads, _configured = (parse_threads(env) if env else DEFAULT_THREADS), True
    return _threads


def blas_limits() -> AbstractContextManager:
    """A context in which numpy's and scipy's BLAS use :func:`get_threads` threads (nothing for ``auto``)."""
    n = get_threads()
    if n is None:
        return nullcontext()
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=n, user_api="blas")
