"""``lfdkit report``: one HTML page from run reports (``--report`` files, or folders holding them)."""

from __future__ import annotations

import argparse

from lfdkit.progress import log


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="one HTML page (with its figures and videos) from run reports and folders")
    p.add_argument("paths", nargs="+", metavar="DIR_OR_REPORT", help="run reports (.json, from --report) or folders "
                   "searched for them (an lfdkit demo folder, a folder of runs)")  # fmt: skip
    p.add_argument("--out", default="report.html", help="the page (.html); files from outside its folder are copied "
                   "into NAME_files/ beside it (default: report.html)")  # fmt: skip
    p.add_argument("--title", default="lfdkit report")
    p.set_defaults(func=_report)


def _report(args: argparse.Namespace) -> int:
    from lfdkit.html_report import load_runs, write_html

    runs = load_runs(args.paths)
    out = write_html(runs, args.out, title=args.title)
    log.info(f"wrote {out} ({len(runs)} runs)")
    return 0
