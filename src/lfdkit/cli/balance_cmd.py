"""``lfdkit balance`` (paper 002, III): make a humanoid joint trajectory dynamically stable."""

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
    write_replay,
)
from lfdkit.progress import log


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "balance", help="paper 002: stabilise a humanoid trajectory (PCA actions, GP model, exploration)"
    )
    p.add_argument("trajectory", help="a JointTrajectory file (.npz/.csv/.json) for the robot")
    p.add_argument("--robot", required=True, help="hoap2 or nao (a humanoid with feet)")
    p.add_argument("--mapping")
    p.add_argument("--bootstrap", type=int, default=5, help="bootstrap trials")
    p.add_argument("--trials", type=int, default=20, help="constrained exploration trials")
    p.add_argument("--extra-trials", type=int, default=25,
                   help="when nothing stayed up after the trials, up to this many more until one does (0: the paper's fixed schedule)")  # fmt: skip
    p.add_argument("--dims", type=int, default=4, help="latent action dimensions d")
    p.add_argument("--sigma-h", type=float, default=0.1, help="demonstration noise (rad per action coordinate)")
    p.add_argument("--margin", type=float, default=0.005, help="CoP margin inside the support polygon the exploration asks for (m; a probabilistic constraint: "
                   "the report gives the executed minimum and the fraction of frames below it)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True)
    p.add_argument("--video", help="naive replay | stabilised replay, side by side (.mp4/.gif)")
    add_report_args(p)
    add_rerun_arg(p)
    add_feasibility_arg(p)
    add_rosbag_arg(p)
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from lfdkit.robots import JointTrajectory, load_robot
    from lfdkit.systems.balance import stabilize

    robot = load_robot(args.robot, args.mapping)
    traj = JointTrajectory.load(args.trajectory)
    res = stabilize(
        robot,
        traj,
        d=args.dims,
        bootstrap=args.bootstrap,
        trials=args.trials,
        sigma_h=args.sigma_h,
        margin=args.margin,
        seed=args.seed,
        extra_trials=args.extra_trials,
    )
    traj_out, feas = feasible(res.trajectory, robot, args)  # within the limits by construction: a check
    save_trajectory(traj_out, args)
    if args.video:
        from lfdkit.robots.sim import render_trajectory, write_video
        from lfdkit.viz.frames import captioned_side_by_side

        frames = captioned_side_by_side(
            [render_trajectory(robot, qpos=res.naive_qpos), render_trajectory(robot, qpos=res.stable_qpos)],
            ["naive replay (physics)", "stabilised (physics)"],
        )
        write_video(frames, args.video, traj.fps)
    # the stabilised motion as simulated with its floor contacts, and the naive replay (it falls) 1 m to its left
    if args.rerun:
        from lfdkit.robots.sim import floor_contacts

        write_replay(args, robot, traj_out, qpos=res.stable_qpos, robots={"naive/robot": res.naive_qpos},
                     points={"contacts": floor_contacts(robot, res.stable_qpos)},
                     frames={"naive": ((0.0, 1.0, 0.0), None)})  # fmt: skip
    inputs = {"trajectory": args.trajectory, "robot": robot.name, "bootstrap": args.bootstrap, "trials": args.trials}
    finish_report(args, "balance", inputs, {**res.metrics, **feas, "trial_log": res.trials}, [args.out, args.video, args.rerun])
    m = res.metrics
    state = "FELL" if m["fell"] else "stable"
    log.info(
        f"{robot.name}: naive replay {'fell' if m['naive_fell'] else 'stood'}; result {state} after {m['trials']} trials, "
        f"tracking {m['tracking_rmse_deg']:.2f} deg, {m['wall_s']:.1f} s; wrote {args.out}"
    )
    return 1 if m["fell"] else 0
