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
        report_cmd,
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
        report_cmd,
        demo_cmd,
    ):
        mod.register(sub)
    for leaf in _leaves(p):
        _add_common(leaf)
    return p


def _leaves(p: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    """The parsers that run a command (those without sub-commands of their own)."""
    subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [p]
    return [leaf for a in subs for q in dict.fromkeys(a.choices.values()) for leaf in _leaves(q)]


def _add_common(p: argparse.ArgumentParser) -> None:
    """Options every command takes: verbosity (progress bars, stage lines) and the BLAS thread count."""
    g = p.add_argument_group("common options")
    g.add_argument("-v", "--verbose", action="store_true", help="more detail (debug messages)")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bars or stage lines; warnings and errors only")
    g.add_argument("--threads", default=None, metavar="N",
                   help="BLAS threads for the numerical code: a number or 'auto' (default 1, or $LFDKIT_THREADS; "
                   "1 is as fast on an idle machine and does not collapse on a busy one, docs/latent.md)")  # fmt: skip
    g.add_argument("--model-dir", default=None, metavar="DIR",
                   help="the folder holding a robot model lfdkit does not ship (the Unitree G1: g1_mocap_29dof.xml and "
                   "meshes/); default $LFDKIT_G1_DIR, then the cache of `lfdkit robots fetch g1`")  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; user errors print ``lfdkit: error: ...`` on one line and return 2."""
    from lfdkit.errors import EXTRAS, missing_dependency
    from lfdkit.progress import configure_logging

    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        configure_logging(-1 if args.quiet else (1 if args.verbose else 0))
        return _run(args)
    except LfdError as e:
        return _fail(str(e))
    except ModuleNotFoundError as e:  # an optional package (or a broken install): one line, not a traceback
        top = (e.name or "").split(".")[0]
        if top in EXTRAS:
            return _fail(str(missing_dependency(top)))
        return _fail(f"lfdkit's install is incomplete: module {top!r} is missing; reinstall with: pip install lfdkit")
    except KeyboardInterrupt:  # pragma: no cover
        print("lfdkit: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # pragma: no cover
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


def _run(args: argparse.Namespace) -> int:
    from lfdkit.threads import blas_limits, set_threads

    if args.threads is not None:
        set_threads(args.threads)
    if getattr(args, "model_dir", None):
        from lfdkit.robots.g1 import G1_ENV

        os.environ[G1_ENV] = str(args.model_dir)  # load_robot("g1") looks there first
    with blas_limits():
        return int(args.func(args) or 0)


def _fail(message: str) -> int:
    print(f"lfdkit: error: {' '.join(message.split())}", file=sys.stderr)
    return 2


def _entry() -> None:  # pragma: no cover
    sys.exit(main())
