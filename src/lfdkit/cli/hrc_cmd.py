"""``lfdkit hrc run`` (paper 001, section IV-B): a collaborative task in MuJoCo physics."""

from __future__ import annotations

import argparse

from lfdkit.cli.common import add_report_args, finish_report
from lfdkit.progress import log


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hrc", help="paper 001: human-robot collaborative tasks (close a drawer, closet, cabinet)")
    s = p.add_subparsers(dest="hrc_command", metavar="ACTION")
    s.required = True
    q = s.add_parser("run", help="the human opens a compartment; the robot closes it with a learned action")
    q.add_argument("--model", required=True, help="a hyperspace model (lfdkit hyperspace fit)")
    q.add_argument("--scenario", required=True, choices=("drawer", "closet", "cabinet"))
    q.add_argument("--seed", type=int, default=0, help="placement jitter, opening, detection noise and delay")
    q.add_argument("--detection-noise", type=float, default=0.01, help="std of the compartment reading (m-equivalent)")
    q.add_argument("--detection-delay", type=float, help="seconds (default: random 0.1-0.4 s from the seed)")
    q.add_argument("--time-limit", type=float, default=12.0, help="seconds")
    q.add_argument("--robot", help="checked against the model's robot (default: the model's)")
    q.add_argument("--mapping")
    q.add_argument("--video", help="write an .mp4/.gif of the trial")
    q.add_argument("--size", default="320x240", help="video WIDTHxHEIGHT")
    add_report_args(q)
    q.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from lfdkit.cli.common import size_arg
    from lfdkit.robots import load_robot
    from lfdkit.robots.sim import write_video
    from lfdkit.systems.hrc import run_scenario
    from lfdkit.systems.hyperspace import Hyperspace

    hs = Hyperspace.load(args.model)
    robot = load_robot(args.robot or hs.robot_, args.mapping)
    res, frames = run_scenario(
        hs,
        robot,
        args.scenario,
        seed=args.seed,
        detection_noise=args.detection_noise,
        detection_delay_s=args.detection_delay,
        time_limit_s=args.time_limit,
        video_size=size_arg(args.size) if args.video else None,
    )
    if args.video and frames is not None:
        write_video(frames, args.video, 30.0)
    metrics = res.metrics()
    if res.action:  # the commanded joint path: followed within the arm's limits (hs.action_joints)
        from lfdkit.robots import JointTrajectory
        from lfdkit.robots.feasibility import make_feasible

        path = JointTrajectory(hs.action_joints(res.action, robot), robot.joints, 30.0, robot.name)
        metrics.update(make_feasible(path, robot, "error")[1].metrics())
    finish_report(
        args,
        "hrc",
        {"model": args.model, "scenario": args.scenario, "seed": args.seed, "robot": robot.name},
        metrics,
        [args.video if frames is not None else None],
    )
    state = "closed" if res.success else "NOT closed"
    when = f" after {res.time_to_close_s:.2f} s" if res.time_to_close_s is not None else ""
    log.info(
        f"{robot.name}: detected the open {res.detected}, ran {res.action or 'nothing'}: {args.scenario} {state}{when}"
    )
    return 0 if res.success else 1
