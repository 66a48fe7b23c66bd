"""``lfdkit data cmu``: download CMU mocap trials."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("data", help="download public datasets")
    s = p.add_subparsers(dest="data_command", metavar="DATASET")
    s.required = True
    q = s.add_parser("cmu", help="fetch ASF/AMC files from the CMU Motion Capture Database (needs internet)")
    q.add_argument("trials", nargs="+", help="trials like 35_01 (or a subject like 35 for its ASF)")
    q.add_argument("--dest", required=True, help="folder to write into")
    q.add_argument("--base-url", default=None, help="mirror of the CMU 'subjects' folder")
    q.add_argument("--overwrite", action="store_true")
    q.set_defaults(func=_cmu)


def _cmu(args: argparse.Namespace) -> int:
    from lfdkit.datasets.cmu import CMU_BASE_URL, download_cmu

    files = download_cmu(
        args.trials,
        args.dest,
        base_url=args.base_url or CMU_BASE_URL,
        progress=not args.quiet,
        overwrite=args.overwrite,
    )
    for f in files:
        print(f)
    print("Data from mocap.cs.cmu.edu (created with funding from NSF EIA-0196217).")
    return 0
