"""``lfdkit gpcca fit|imitate`` (paper 000)."""

from __future__ import annotations

import argparse

from lfdkit.cli.common import (
    add_feasibility_arg,
    add_report_args,
    add_rerun_arg,
    add_rosbag_arg,
    feasible,
    finish_report,
    save_trajectory,
    scale_arg,
    stretch_frames,
    write_replay,
)
from lfdkit.errors import InvalidArgument
from lfdkit.progress import log


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("gpcca", help="paper 000: imitation through a shared GPLVM latent space (GPCCA)")
    s = p.add_subparsers(dest="gpcca_command", metavar="ACTION")
    s.required = True
    q = s.add_parser("fit", help="learn a GPCCA model from a human motion and its reference retargeting")
    q.add_argument("--motion", required=True)
    q.add_argument("--asf")
    q.add_argument("--scale")
    q.add_argument("--robot", required=True, help="humanoid: nao, hoap2, humanoid_cmu or a model file")
    q.add_argument("--mapping")
    q.add_argument("--model", choices=("decomposed", "comprehensive"), default="decomposed")
    q.add_argument("--start", type=int, default=0, help="first training frame (at --fps)")
    q.add_argument("--frames", type=int, default=37, help="training frames (37 at 30 Hz = one walking cycle)")
    q.add_argument("--fps", type=float, default=30.0)
    q.add_argument("--seed", type=int, default=0)
    q.add_argument(
        "--refine-iter",
        type=int,
        default=2,
        help="damped Gauss-Newton steps after the inverse GP (0 = the paper's inverse GP alone)",
    )
    q.add_argument("--no-chain", action="store_true", help="arm segments read only their own DOFs, not the spine's")
    q.add_argument("--out", required=True, help="model file (.npz)")
    add_report_args(q)
    q.set_defaults(func=_fit)
    q = s.add_parser("imitate", help="human motion -> robot commands through a fitted model")
    q.add_argument("--model", required=True)
    q.add_argument("--motion", required=True)
    q.add_argument("--asf")
    q.add_argument("--scale")
    q.add_argument("--robot", help="checked against the model's robot (default: the model's)")
    q.add_argument("--mapping")
    q.add_argument("--out", required=True, help="trajectory (.npz, .csv, .json, .yaml)")
    q.add_argument("--video")
    q.add_argument("--plot", help="latent certainty maps (PNG)")
    q.add_argument("--gain", type=float, default=0.8, help="control loop: fraction of the way to the target per frame")
    q.add_argument("--gate", type=float, default=2.0, help="hold a segment below this x its prior certainty")
    add_report_args(q)
    add_rerun_arg(q)
    add_feasibility_arg(q)
    add_rosbag_arg(q)
    q.set_defaults(func=_imitate)


def _fit(args: argparse.Namespace) -> int:
    import time

    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot
    from lfdkit.systems.gpcca import GPCCA, paired_data

    robot = load_robot(args.robot, args.mapping)
    motion = load_motion(args.motion, asf=args.asf, scale=scale_arg(args.scale))
    data = paired_data(motion, robot, fps=args.fps, start=args.start, frames=args.frames)
    t = time.perf_counter()
    if args.refine_iter < 0:
        raise InvalidArgument(f"--refine-iter must be >= 0, got {args.refine_iter}")
    model = GPCCA(args.model, seed=args.seed, refine_iter=args.refine_iter, chain=not args.no_chain).fit(data, robot)
    wall = time.perf_counter() - t
    model.save(args.out)
    out = model.infer(data.human)
    fit_h, fit_r = model.training_fit()
    metrics = {
        "frames": data.human.shape[0],
        "components": [c.name for c in model.components_],
        "fit_s": round(wall, 3),
        # at the learned latent points (the paper's Fig. 3 training error), and through imitation
        "train_human_wsse_mean": float(model.weighted_sse(fit_h, data.human, "human").mean()),
        "train_robot_wsse_mean": float(model.weighted_sse(fit_r, data.robot, "robot").mean()),
        "train_imitation_human_wsse_mean": float(model.weighted_sse(out.human, data.human, "human").mean()),
        "train_imitation_robot_wsse_mean": float(model.weighted_sse(out.robot, data.robot, "robot").mean()),
        "log_likelihood": [c.model.log_likelihood_ for c in model.components_],
    }
    finish_report(
        args,
        "gpcca",
        {
            "motion": args.motion,
            "robot": robot.name,
            "model": args.model,
            "start": args.start,
            "frames": args.frames,
            "fps": args.fps,
        },
        metrics,
        [args.out],
    )
    log.info(
        f"fitted a {args.model} GPCCA model ({len(model.components_)} latent spaces) on {metrics['frames']} "
        f"frames in {wall:.1f} s; wrote {args.out}"
    )
    return 0


def _imitate(args: argparse.Namespace) -> int:
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot
    from lfdkit.systems.gpcca import GPCCA, ImitationController, evaluate

    model = GPCCA.load(args.model)
    robot = load_robot(args.robot or model.robot_, args.mapping)
    motion = load_motion(args.motion, asf=args.asf, scale=scale_arg(args.scale))
    if args.gate < 0:
        raise InvalidArgument(f"--gate must be >= 0, got {args.gate}")
    ctl = ImitationController(model, gain=args.gain, gate=args.gate)
    traj, metrics, extra = evaluate(model, motion, robot, controller=ctl)
    traj, feas = feasible(traj, robot, args)
    metrics.update(feas)
    save_trajectory(traj, args)
    if args.plot:
        from lfdkit.viz.gpcca_plots import plot_certainty_maps

        plot_certainty_maps(model, args.plot, extra["inference"].latent)
    if args.video:
        from lfdkit.robots.sim import render_trajectory, write_video
        from lfdkit.viz.frames import captioned_side_by_side
        from lfdkit.viz.motion_plot import render_skeleton_frames

        robot_frames = render_trajectory(robot, traj)
        human = stretch_frames(render_skeleton_frames(motion, (320, 240), fps=traj.fps), len(robot_frames))
        frames = captioned_side_by_side([human, robot_frames], [None, f"{robot.name} (GPCCA imitation)"])
        write_video(frames, args.video, traj.fps)
    latent = {f"latent/{c.name}": z for c, z in zip(model.components_, extra["inference"].latent, strict=True)}
    write_replay(args, robot, traj, human=motion, latent=latent)
    finish_report(args, "gpcca", {"model": args.model, "motion": args.motion, "robot": robot.name}, metrics,
                  [args.out, args.plot, args.video, args.rerun])
    log.info(
        f"imitated {metrics['frames']} frames: joint RMSE {metrics['joint_rmse_deg']:.2f} deg vs reference "
        f"retargeting, {metrics['gated_frames']} gated frames, p99 {metrics['latency_ms_p99']:.3f} ms/frame; "
        f"wrote {args.out}"
    )
    return 0
