"""``lfdkit demo``: the main job on the embedded procedural demonstrations."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run every system on lfdkit's built-in procedural demonstrations")
    p.add_argument("--out", default="lfdkit-demo", help="output folder (default: ./lfdkit-demo)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_demo)


def _demo(args: argparse.Namespace) -> int:
    from lfdkit.demo import run_demo

    summary = run_demo(args.out, seed=args.seed)
    for part, info in summary["parts"].items():
        print(f"{part:>14}: {info['summary']}")
    print(f"wrote {summary['report']} and {summary['index']} (open it in a browser)")
    return 0
