"""``lfdkit interact fit|run`` (and ``serve|stream``, :mod:`lfdkit.cli.live_cmd`; paper 003): interaction models from two-person demonstrations."""

from __future__ import annotations

import argparse
from pathlib import Path

from lfdkit.cli.common import (
    add_feasibility_arg,
    add_report_args,
    add_rerun_arg,
    add_rosbag_arg,
    feasible,
    finish_report,
    save_trajectory,
    stretch_frames,
    write_replay,
)
from lfdkit.progress import log

PROCEDURAL = ("handover", "handshake", "high_five")
#: lfdkit.systems.interaction.PREDICTIONS, without importing the model at parse time (a test checks they agree)
PREDICTION_CHOICES = ("moments", "demo")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("interact", help="paper 003: learn interactions from human-human demonstrations")
    s = p.add_subparsers(dest="interact_command", metavar="ACTION")
    s.required = True
    q = s.add_parser("fit", help="learn an interaction model from pairs of simultaneous recordings")
    q.add_argument("--pair", nargs=2, action="append", default=[], metavar=("OBSERVED", "CONTROLLED"),
                   help="one demonstration: the observed agent's file and the controlled agent's (any format)")  # fmt: skip
    q.add_argument(
        "--label",
        action="append",
        default=[],
        help="interaction name per --pair (default: the folder name); pairs may share one",
    )
    q.add_argument("--both-ways", action="store_true",
                   help="each --pair also teaches the other direction (the controlled agent observed)")  # fmt: skip
    q.add_argument("--builtin", type=int, metavar="SEED", help="add the procedural hand-over, hand-shake and high-five")
    q.add_argument("--topology", choices=("correlation", "delaunay", "full"), default="correlation")
    q.add_argument("--window", type=int, default=30, help="pose history H (frames at --fps)")
    q.add_argument("--g-dim", type=float, default=0.95, help="global posture space: dims (int) or variance fraction")
    q.add_argument("--l-dim", type=int, default=4)
    q.add_argument("--k", type=int, help="key poses (default: chosen by BIC)")
    q.add_argument(
        "--selector",
        choices=("moments", "phase", "paper"),
        default="moments",
        help="what picks the interaction: the nearest demonstrated moments (default: best on people it has not "
        "seen), our phase HMM (ordered phases) or the paper's HMM (one state per interaction)",
    )
    q.add_argument("--phase-len", type=int, default=15, help="phase HMM: frames per phase")
    q.add_argument("--phase-floor", type=float, default=0.05, help="phase HMM: variance floor (x global variance)")
    q.add_argument("--moments-k", type=int, default=1, help="nearest moments: neighbours per demonstration")
    q.add_argument("--moments-lags", default="5,15,30",
                   help="nearest moments: frames over which the features' change is taken, comma-separated")  # fmt: skip
    q.add_argument("--moments-stay", type=float, default=0.995,
                   help="nearest moments: the filter's probability of keeping its belief per frame, in [0, 1)")  # fmt: skip
    q.add_argument("--moments-floor", type=float, default=0.5,
                   help="nearest moments: the share of the evidence every interaction gets per frame (> 0; larger: "
                   "steadier, slower to change its mind)")  # fmt: skip
    q.add_argument("--prediction", choices=PREDICTION_CHOICES, default="moments",
                   help="the partner's pose the mesh adapts: the average over the chosen interaction's demonstrations "
                   "at their nearest moments (default) or the paper's followed demonstration (DTW-matched frame)")  # fmt: skip
    q.add_argument("--mesh-reach", type=float, default=0.4,
                   help="with --prediction moments: how far (m) the demonstrated hands may be apart for the mesh to "
                   "carry the live pose over in full")  # fmt: skip
    q.add_argument("--features", help="observed markers the posture spaces use, comma-separated "
                   "(default r_elbow,r_hand; 'all': the eight markers)")  # fmt: skip
    q.add_argument("--fps", type=float, default=30.0)
    q.add_argument("--asf")
    q.add_argument("--out", required=True)
    add_report_args(q)
    q.set_defaults(func=_fit)
    q = s.add_parser("run", help="respond to an observed agent online (batch replay) with a robot")
    q.add_argument("--model", required=True)
    q.add_argument("--observed", required=True)
    q.add_argument("--partner", help="the real controlled agent of the same recording (for hand_error_m)")
    q.add_argument("--truth-label", help="the interaction the recording shows (for selection_accuracy)")
    q.add_argument("--segment", help="START:END frames (at the model rate) to score; default all")
    q.add_argument("--robot", required=True, help="jaco or nao (or a model with --mapping)")
    q.add_argument("--mapping")
    q.add_argument("--side", choices=("right", "left"), default="right")
    q.add_argument("--topology", choices=("correlation", "delaunay", "full"), help="override the model's")
    q.add_argument("--prediction", choices=PREDICTION_CHOICES, help="override the model's partner prediction")
    q.add_argument("--offset", help="DX,DY,DZ metres added to the observed agent in the pair frame")
    q.add_argument("--speed", type=float, default=1.0, help="play the observed agent this many times faster")
    q.add_argument("--asf")
    q.add_argument("--out", required=True)
    q.add_argument("--video", help="markers (observed, adapted controlled) | robot, side by side")
    q.add_argument("--plot", help="hand heights: observed, partner, demonstration, adapted, robot (Fig. 8)")
    add_report_args(q)
    add_rerun_arg(q)
    add_feasibility_arg(q)
    add_rosbag_arg(q)
    q.set_defaults(func=_run)
    from lfdkit.cli import live_cmd

    live_cmd.register(s)


def _fit(args: argparse.Namespace) -> int:
    from lfdkit.errors import InvalidArgument
    from lfdkit.motion.io import load_motion
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair

    if not args.pair and args.builtin is None:
        raise InvalidArgument("no demonstrations: give --pair OBSERVED CONTROLLED (repeatable) and/or --builtin SEED")
    if args.label and len(args.label) != len(args.pair):
        raise InvalidArgument(f"{len(args.label)} --label for {len(args.pair)} --pair: give one label per pair or none")
    demos = []
    for i, (o, c) in enumerate(args.pair):
        label = args.label[i] if args.label else Path(o).resolve().parent.name
        mo, mc = load_motion(o, asf=args.asf), load_motion(c, asf=args.asf)
        demos.append(demo_from_pair(mo, mc, label, fps=args.fps))
        if args.both_ways:
            demos.append(demo_from_pair(mc, mo, label, fps=args.fps))
    if args.builtin is not None:
        from lfdkit.motion.synth import synth

        demos += [demo_from_pair(*synth(k, args.builtin), k, fps=args.fps) for k in PROCEDURAL]
    g = int(args.g_dim) if args.g_dim >= 1 else args.g_dim
    try:
        lags = tuple(int(x) for x in args.moments_lags.split(","))
    except ValueError:
        raise InvalidArgument(f"--moments-lags must be comma-separated frame counts, got {args.moments_lags!r}") from None
    features = None if args.features == "all" else tuple(args.features.split(",")) if args.features else None
    extra = {} if features is None and args.features != "all" else {"features": features}
    model = InteractionModel(g_dim=g, l_dim=args.l_dim, k=args.k, window=args.window, topology=args.topology,
                             selector=args.selector, phase_len=args.phase_len, phase_floor=args.phase_floor,
                             moments_k=args.moments_k, moments_lags=lags, moments_stay=args.moments_stay,
                             moments_floor=args.moments_floor, prediction=args.prediction, mesh_reach=args.mesh_reach,
                             **extra)  # fmt: skip
    model.fit(demos)
    model.save(args.out)
    metrics = {
        "interactions": model.interactions_,
        "demonstrations": model.labels_,
        "features": list(model.features) if model.features else "all",
        "frames": [len(d.observed) for d in demos],
        "global_dim": model.G_.dim,
        "global_variance_explained": model.G_.explained_,
        "key_poses": model.keys_.k,
        "selector": model.selector,
        "phase_states": int(len(model.phase_hmm_.means_)),
        "segments": [len(s) for s in model.seg_starts_],
    }
    finish_report(args, "interaction", {"pairs": args.pair, "builtin": args.builtin}, metrics, [args.out])
    log.info(
        f"fitted {model.n_interactions} interactions ({', '.join(model.interactions_)}) from {len(demos)} "
        f"demonstrations: G {model.G_.dim}-D, "
        f"{model.keys_.k} key poses; wrote {args.out}"
    )
    return 0


def _triple(v: str | None):
    import numpy as np

    from lfdkit.errors import InvalidArgument

    if v is None:
        return None
    try:
        x = np.array([float(t) for t in v.split(",")])
    except ValueError:
        x = np.array([])
    if x.shape != (3,):
        raise InvalidArgument(f"--offset must be DX,DY,DZ in metres, got {v!r}")
    return x


def _replay_3d(args: argparse.Namespace, model, robot, traj, res: dict) -> None:
    """The pair (observed, adapted controlled, the real partner) in the pair frame 1.5 m to the robot's left,
    the robot hand mapped into it and the adapted gesture hand it reaches for; the robot and its IK target
    in the robot's own frame."""
    from lfdkit.viz.interaction_plots import marker_bones

    rep, bones = res["replay"], marker_bones(model.markers_)
    people = {"pair/observed": (res["observed"], bones), "pair/controlled": (rep["controlled"], bones)}
    if res.get("partner") is not None:
        people["pair/partner"] = (res["partner"], bones)
    hand = model.markers_.index(f"{args.side[0]}_hand")
    points = {"pair/gesture_hand": rep["controlled"][:, hand]}
    if rep["ee_target"] is not None:
        points["ee_target"] = rep["ee_target"]
    if rep["ee_pair"] is not None:
        points["pair/robot_hand"] = rep["ee_pair"]
    write_replay(args, robot, traj, people=people, points=points, frames={"pair": ((0.0, 1.5, 0.0), None)})


def _run(args: argparse.Namespace) -> int:
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot
    from lfdkit.systems.interaction import InteractionModel, evaluate_run

    model = InteractionModel.load(args.model)
    if args.prediction:
        model.prediction = args.prediction
    robot = load_robot(args.robot, args.mapping)
    observed = load_motion(args.observed, asf=args.asf)
    partner = load_motion(args.partner, asf=args.asf) if args.partner else None
    res = evaluate_run(
        model,
        observed,
        robot,
        partner=partner,
        truth_label=args.truth_label,
        segment=args.segment,
        offset=_triple(args.offset),
        speed=args.speed,
        side=args.side,
        topology=args.topology,
    )
    traj, feas = feasible(res["trajectory"], robot, args)
    res["metrics"].update(feas)
    save_trajectory(traj, args)
    if args.plot:
        from lfdkit.viz.interaction_plots import plot_hand_heights

        plot_hand_heights(res, args.plot)
    if args.video:
        from lfdkit.robots.sim import render_trajectory, write_video
        from lfdkit.viz.frames import captioned_side_by_side
        from lfdkit.viz.interaction_plots import render_pair_frames

        robot_frames = render_trajectory(robot, traj)
        pair = stretch_frames(render_pair_frames(res["observed"], res["replay"]["controlled"], model.markers_), len(robot_frames))
        frames = captioned_side_by_side([pair, robot_frames], [None, f"{robot.name} response"])
        write_video(frames, args.video, traj.fps)
    if args.rerun:
        _replay_3d(args, model, robot, traj, res)
    m = res["metrics"]
    inputs = {"model": args.model, "observed": args.observed, "partner": args.partner, "robot": robot.name,
              "offset": args.offset, "speed": args.speed}  # fmt: skip
    finish_report(args, "interaction", inputs, m, [args.out, args.plot, args.video, args.rerun])
    acc = (
        f", selection {m['selection_accuracy']:.2f} (phase HMM {m['phase_hmm_accuracy']:.2f}, paper's HMM "
        f"{m['paper_hmm_accuracy']:.2f}, Euclidean {m['baseline_accuracy']:.2f})"
        if "selection_accuracy" in m
        else ""
    )
    hand = (f", hand error {m['hand_error_m']:.3f} m ({m['contact_hand_error_m']:.3f} m at contact)"
            if "hand_error_m" in m else "")  # fmt: skip
    log.info(f"responded to {m['frames']} frames{acc}{hand}, p99 {m['latency_ms_p99']:.2f} ms/step; wrote {args.out}")
    return 0
