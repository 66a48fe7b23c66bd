"""``lfdkit motion info|convert|plot|synth``."""

from __future__ import annotations

import argparse

from lfdkit.cli.common import add_motion_args, load_motion_args, print_json
from lfdkit.errors import InvalidArgument
from lfdkit.progress import log


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("motion", help="inspect, convert, plot and generate human motions")
    s = p.add_subparsers(dest="motion_command", metavar="ACTION")
    s.required = True

    q = s.add_parser("info", help="summary of a motion file (JSON with --json)")
    add_motion_args(q, "file")
    q.add_argument("--json", action="store_true", help="print JSON")
    q.set_defaults(func=_info)

    q = s.add_parser("convert", help="convert to .npz, .csv, .bvh or .c3d")
    add_motion_args(q, "file")
    q.add_argument("out", help="output file (.npz, .csv, .bvh, .c3d)")
    q.add_argument("--fps", type=float, help="resample to this rate first")
    q.set_defaults(func=_convert)

    q = s.add_parser("plot", help="skeleton key frames and landmark trajectories as a PNG")
    add_motion_args(q, "file")
    q.add_argument("--out", required=True, help="PNG file")
    q.add_argument("--keyframes", type=int, default=5)
    q.set_defaults(func=_plot)

    from lfdkit.motion.synth import PAIR_KINDS, SINGLE_KINDS

    q = s.add_parser("synth", help="generate a procedural demonstration")
    q.add_argument("kind", choices=SINGLE_KINDS + PAIR_KINDS)
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--height", type=float, help="standing height, metres (default: drawn by seed)")
    q.add_argument("--speed", type=float, help="time scale, 1 = natural (default: drawn by seed)")
    q.add_argument("--side", choices=("right", "left"), default="right", help="arm / lifted leg")
    q.add_argument("--duration", type=float, default=4.0, help="seconds (walk)")
    q.add_argument("--out", required=True, help="output file (.npz, .bvh, .csv, .c3d); the observed person for pairs")
    q.add_argument("--partner-out", help="output file for the partner (two-person kinds)")
    q.set_defaults(func=_synth)


def _info(args: argparse.Namespace) -> int:
    m = load_motion_args(args, "file")
    info = m.info()
    if args.json:
        print_json(info)
    else:
        for k, v in info.items():
            if k == "joints":
                v = f"{len(v)}: " + ", ".join(v)
            print(f"{k:>14}: {v}")
    return 0


def _convert(args: argparse.Namespace) -> int:
    from lfdkit.motion.io import save_motion
    from lfdkit.motion.ops import resample

    m = load_motion_args(args, "file")
    if args.fps:
        m = resample(m, args.fps)
    save_motion(m, args.out)
    log.info(f"wrote {args.out} ({m.n_frames} frames, {m.fps:g} Hz)")
    return 0


def _plot(args: argparse.Namespace) -> int:
    from lfdkit.viz.motion_plot import plot_motion

    m = load_motion_args(args, "file")
    plot_motion(m, args.out, n_keyframes=args.keyframes)
    log.info(f"wrote {args.out}")
    return 0


def _synth(args: argparse.Namespace) -> int:
    from lfdkit.motion.io import save_motion
    from lfdkit.motion.synth import PAIR_KINDS, synth

    out = synth(args.kind, args.seed, height=args.height, speed=args.speed, side=args.side, duration=args.duration)
    if args.kind in PAIR_KINDS:
        if not args.partner_out:
            raise InvalidArgument(f"{args.kind} is a two-person demonstration: give --partner-out FILE for the partner")
        a, b = out
        save_motion(a, args.out)
        save_motion(b, args.partner_out)
        log.info(f"wrote {args.out} (observed) and {args.partner_out} (partner), {a.n_frames} frames at {a.fps:g} Hz")
    else:
        if args.partner_out:
            raise InvalidArgument(f"{args.kind} is a one-person demonstration; --partner-out does not apply")
        save_motion(out, args.out)
        log.info(f"wrote {args.out} ({out.n_frames} frames at {out.fps:g} Hz)")
    return 0
