"""The ``lfdkit`` command. Each subcommand group lives in its own module with a ``register`` function."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from lfdkit import __version__
from lfdkit.errors import LfdError

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    from lfdkit.cli import (
        balance_cmd,
        data_cmd,
        demo_cmd,
        gpcca_cmd,
        hrc_cmd,
        hyperspace_cmd,
        interact_cmd,
        motion_cmd,
        robots_cmd,
        video_cmd,
    )

    p = argparse.ArgumentParser(
        prog="lfdkit",
        description="Teach robots motions and collaborative behaviours from human demonstrations.",
    )
    p.add_argument("--version", action="version", version=f"lfdkit {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for mod in (
        motion_cmd,
        robots_cmd,
        gpcca_cmd,
        hyperspace_cmd,
        hrc_cmd,
        interact_cmd,
        balance_cmd,
        video_cmd,
        data_cmd,
        demo_cmd,
    ):
        mod.register(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; user errors print ``lfdkit: error: ...`` on one line and return 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except LfdError as e:
        msg = " ".join(str(e).split())
        print(f"lfdkit: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("lfdkit: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # pragma: no cover
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _entry() -> None:  # pragma: no cover
    sys.exit(main())
