"""``lfdkit robots list|show``, ``lfdkit retarget``, ``lfdkit replay``."""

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
    print_json,
    save_trajectory,
    scale_arg,
    size_arg,
    stretch_frames,
    write_replay,
)
from lfdkit.progress import log


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="built-in robots and their joints")
    s = p.add_subparsers(dest="robots_command", metavar="ACTION")
    s.required = True
    q = s.add_parser("list", help="name, dof, kind and source of each built-in robot")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_list)
    q = s.add_parser("fetch", help="download a robot model lfdkit does not ship (g1: the Unitree G1, BSD-3, 19 MB)")
    q.add_argument("name", choices=["g1"])
    q.add_argument("--dest", help="folder (default: the cache, ~/.cache/lfdkit/robots/unitree_g1)")
    q.add_argument("--url", help="where to download from (default: GMR's assets at a fixed commit)")
    q.set_defaults(func=_fetch)
    q = s.add_parser("show", help="joints and limits of a robot (JSON with --json)")
    q.add_argument("name", help="built-in name or a .xml/.urdf model (with --mapping)")
    q.add_argument("--mapping", help="mapping JSON for a user model")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_show)

    p = sub.add_parser("retarget", help="human motion -> robot joint trajectory (one file, or a folder/glob batch)")
    p.add_argument("motion", help="motion file, folder or glob pattern")
    p.add_argument("--robot", required=True, help="built-in name (jaco, nao, hoap2, humanoid_cmu) or a model file")
    p.add_argument("--mapping", help="mapping JSON for a user model (or to override a built-in one)")
    p.add_argument("--mode", choices=("full", "arm"), help="default: full for humanoids, arm for arms")
    p.add_argument("--side", choices=("right", "left"), default="right")
    p.add_argument("--fps", type=float, default=30.0, help="output rate (default 30)")
    p.add_argument("--asf", help="ASF skeleton for an AMC file")
    p.add_argument("--scale", help="metres per file unit (BVH/ASF)")
    p.add_argument("--out", help="output trajectory (.npz, .csv, .json, .yaml) for one motion")
    p.add_argument("--out-dir", help="output folder for a batch")
    p.add_argument("--workers", type=int, default=2, help="processes for a batch (default 2)")
    p.add_argument("--engine", choices=("process", "ray"), default="process")
    p.add_argument("--ray-address", help="Ray cluster address (default: a local Ray instance)")
    p.add_argument("--video", help="MP4 of the retargeted motion (one motion), the human skeleton beside the robot")
    add_report_args(p)
    add_rerun_arg(p)
    add_feasibility_arg(p)
    add_rosbag_arg(p)
    p.set_defaults(func=_retarget)

    p = sub.add_parser("replay", help="play a trajectory on its robot (kinematic or physics) into a video")
    p.add_argument("trajectory")
    p.add_argument("--robot", required=True)
    p.add_argument("--mapping")
    p.add_argument("--out", required=True, help="video file (.mp4 or .gif)")
    p.add_argument("--physics", action="store_true", help="simulate with the position servos")
    p.add_argument("--motion", help="human motion to show beside the robot (side-by-side video)")
    p.add_argument("--size", default="320x240", help="WxH (default 320x240)")
    add_report_args(p)
    p.set_defaults(func=_replay)


def _list(args: argparse.Namespace) -> int:
    from lfdkit.robots import list_robots

    rows = list_robots()
    if args.json:
        print_json(rows)
    else:
        print(f"{'name':<14}{'dof':>4}  {'kind':<9}{'source':<11}description")
        for r in rows:
            dof = "-" if r["dof"] is None else r["dof"]
            print(f"{r['name']:<14}{dof:>4}  {r['kind']:<9}{r['source']:<11}{r['description']}")
    return 0


def _fetch(args: argparse.Namespace) -> int:
    from lfdkit.progress import progress_enabled
    from lfdkit.robots.g1 import G1_BASE_URL, fetch_g1

    d = fetch_g1(args.dest, base_url=args.url or G1_BASE_URL, progress=progress_enabled())
    log.info(f"the Unitree G1 is in {d}: use --robot g1")
    print(d)
    return 0


def _show(args: argparse.Namespace) -> int:
    from lfdkit.robots import load_robot

    info = load_robot(args.name, args.mapping).info()
    if args.json:
        print_json(info)
    else:
        print(f"{info['name']} ({info['kind']}, {info['dof']} dof, {info['mass_kg']} kg, source {info['source']})")
        for j in info["joints"]:
            print(
                f"  {j['name']:<16} [{j['lower']:+.4f}, {j['upper']:+.4f}] rad  v_max {j['velocity_limit']:.3f} rad/s"
            )
    return 0


def _retarget(args: argparse.Namespace) -> int:
    from lfdkit.errors import InvalidArgument

    p = Path(args.motion)
    if p.is_dir() or any(c in args.motion for c in "*?["):
        from lfdkit.robots.batch import expand_inputs, retarget_batch

        if not args.out_dir:
            raise InvalidArgument("a folder or glob of motions needs --out-dir")
        if args.rerun or args.html:
            raise InvalidArgument("--rerun and --html are for one motion; a batch writes --report only")
        files = expand_inputs(args.motion)
        res = retarget_batch(
            files,
            args.robot,
            args.out_dir,
            workers=args.workers,
            engine=args.engine,
            ray_address=args.ray_address,
            progress=not args.quiet,
            mode=args.mode,
            side=args.side,
            fps=args.fps,
            mapping=args.mapping,
            on_infeasible=args.on_infeasible,
        )
        ok = [r for r in res if r["ok"]]
        print(f"{'clip':<40}{'frames':>7}{'fps':>9}{'viol':>6}{'key_err_m':>11}  status")
        for r in res:
            name = Path(r["clip"]).name[:39]
            if r["ok"]:
                print(
                    f"{name:<40}{r['frames']:>7}{r['fps']:>9.0f}{r['joint_limit_violations']:>6}"
                    f"{r['key_position_error_m']:>11.4f}  ok"
                )
            else:
                print(f"{name:<40}{'':>33}  FAILED: {r['error']}")
        finish_report(
            args,
            "retarget",
            {"motion": args.motion, "robot": args.robot, "mode": args.mode},
            {"clips": len(res), "failed": len(res) - len(ok), "results": res},
        )
        return 0 if ok else 2
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget

    robot = load_robot(args.robot, args.mapping)
    motion = load_motion(args.motion, asf=args.asf, scale=scale_arg(args.scale))
    res = retarget(motion, robot, mode=args.mode, side=args.side, fps=args.fps)
    traj, feas = feasible(res.trajectory, robot, args)
    if args.out:
        save_trajectory(traj, args)
    if args.video:
        from lfdkit.robots.sim import render_trajectory, write_video
        from lfdkit.viz.frames import captioned_side_by_side
        from lfdkit.viz.motion_plot import render_skeleton_frames

        robot_frames = render_trajectory(robot, traj)
        human = stretch_frames(render_skeleton_frames(motion, (320, 240), fps=traj.fps), len(robot_frames))
        panels = captioned_side_by_side([human, robot_frames], [None, f"{robot.name} (retargeted)"])
        write_video(panels, args.video, res.trajectory.fps)
    import numpy as np

    targets = [res.targets[k] for k in sorted(res.targets)]  # the IK's targets, each (T, 3) m
    write_replay(args, robot, traj, human=motion, points={"targets": np.stack(targets, axis=1)} if targets else None)
    finish_report(
        args,
        "retarget",
        {
            "motion": args.motion,
            "robot": robot.name,
            "mode": res.trajectory.meta["mode"],
            "side": args.side,
            "fps": args.fps,
            "on_infeasible": args.on_infeasible,
        },
        {**res.metrics, **feas},
        [args.out, args.video, args.rerun],
    )
    m = {**res.metrics, **feas}
    log.info(
        f"retargeted {m['frames']} frames to {robot.name} at {m['fps']} frames/s: key error {m['key_position_error_m']:.4f} m, "
        f"{m['joint_limit_violations']} limit violations"
        + (f", re-timed {m['time_scale']:.2f}x slower for the velocity limits" if m["time_scale"] > 1.0001 else "")
        + (f"; wrote {args.out}" if args.out else "")
    )
    return 0


def _replay(args: argparse.Namespace) -> int:
    from lfdkit.robots import JointTrajectory, load_robot
    from lfdkit.robots.sim import render_trajectory, replay_physics, write_video

    robot = load_robot(args.robot, args.mapping)
    traj = JointTrajectory.load(args.trajectory)
    robot.check_trajectory(traj)
    size = size_arg(args.size)
    metrics = {"frames": traj.n_frames, "physics": args.physics}
    if args.physics:
        sim = replay_physics(robot, traj)
        frames = render_trajectory(robot, qpos=sim["qpos"], size=size)
        metrics["fell"] = sim["fell"]
    else:
        frames = render_trajectory(robot, traj, size=size)
    if args.motion:
        from lfdkit.motion.io import load_motion
        from lfdkit.viz.frames import captioned_side_by_side
        from lfdkit.viz.motion_plot import render_skeleton_frames

        human = render_skeleton_frames(load_motion(args.motion), (size[0], size[1]), fps=traj.fps)
        frames = captioned_side_by_side([human, frames], [None, robot.name + (" (physics)" if args.physics else "")])
    write_video(frames, args.out, traj.fps)
    finish_report(args, "replay", {"trajectory": args.trajectory, "robot": robot.name}, metrics, [args.out])
    log.info(f"wrote {args.out} ({traj.n_frames} frames)" + (f", fell: {metrics['fell']}" if args.physics else ""))
    return 0
