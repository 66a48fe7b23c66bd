"""Argument helpers shared by subcommands."""

from __future__ import annotations

import argparse
import json
from typing import Any

from lfdkit.motion.io import load_motion
from lfdkit.motion.motion import Motion


def add_motion_args(p: argparse.ArgumentParser, name: str = "motion", positional: bool = True) -> None:
    if positional:
        p.add_argument(name, help="motion file: .amc (with --asf or its .asf beside it), .bvh, .c3d, .npz, .txt")
    else:
        p.add_argument(f"--{name}", required=True, help="motion file (.amc, .bvh, .c3d, .npz, .txt)")
    p.add_argument("--asf", help="ASF skeleton for an AMC file (default: found by subject prefix, 35_01.amc -> 35.asf)")
    p.add_argument("--scale", help="metres per file unit (ASF/BVH); BVH also: auto, m, cm, mm, inch, cmu")
    p.add_argument("--format", dest="fmt", help="force the input format (amc, bvh, c3d, npz, txt)")


def scale_arg(v: str | None) -> float | str | None:
    if v is None:
        return None
    try:
        return float(v)
    except ValueError:
        return v


def load_motion_args(args: argparse.Namespace, name: str = "motion") -> Motion:
    return load_motion(getattr(args, name), asf=args.asf, scale=scale_arg(args.scale), fmt=args.fmt)


def print_json(obj: Any) -> None:
    from lfdkit.report import to_jsonable

    print(json.dumps(to_jsonable(obj), indent=2))


def size_arg(v: str) -> tuple[int, int]:
    """``"320x240"`` -> (320, 240), with a clear error."""
    from lfdkit.errors import InvalidArgument

    try:
        w, h = (int(x) for x in v.lower().split("x"))
    except ValueError:
        raise InvalidArgument(f"size must be WIDTHxHEIGHT like 320x240, got {v!r}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise InvalidArgument(f"size {w}x{h} out of range (16..4096 per side)")
    return w, h


def add_feasibility_arg(p: argparse.ArgumentParser) -> None:
    """``--on-infeasible``: what a command does with a trajectory beyond the robot's limits."""
    p.add_argument("--on-infeasible", choices=("scale", "clamp", "error"), default="scale",
                   help="a trajectory beyond the robot's velocity/acceleration limits: re-time it just enough (scale, "
                   "default), follow it within the limits at its timing (clamp), or refuse it (error, exit 2)")  # fmt: skip


def feasible(traj, robot, args: argparse.Namespace):
    """The trajectory to write under ``args.on_infeasible`` and the report's feasibility metrics."""
    from lfdkit.robots.feasibility import make_feasible

    out, rep = make_feasible(traj, robot, getattr(args, "on_infeasible", "scale"))
    return out, rep.metrics()


def stretch_frames(frames, n: int):
    """Video frames (T, H, W, 3) shown over ``n`` frames (a re-timed robot beside the human at its pace)."""
    from lfdkit.viz.replay3d import stretch

    return stretch(frames, n)


def add_rosbag_arg(p: argparse.ArgumentParser) -> None:
    """``--rosbag DIR``: also write the robot trajectory as a ROS 2 bag (MCAP), :mod:`lfdkit.robots.rosbag`."""
    p.add_argument("--rosbag", metavar="DIR", help="also write the trajectory as a ROS 2 bag (MCAP storage) in the "
                   "new directory DIR: /joint_states, /joint_trajectory (needs lfdkit[ros])")  # fmt: skip


def save_trajectory(traj, args: argparse.Namespace) -> None:
    """Write ``traj`` to ``args.out`` (format by extension) and, with ``--rosbag``, as a ROS 2 bag."""
    traj.save(args.out)
    if getattr(args, "rosbag", None):
        from lfdkit.robots.rosbag import write_rosbag

        write_rosbag(traj, args.rosbag)


def add_report_args(p: argparse.ArgumentParser) -> None:
    """``--report FILE.json`` and ``--html PAGE.html`` (the run's page: metrics, plots, videos; ``lfdkit report``)."""
    p.add_argument("--report", metavar="FILE.json", help="JSON report of the run (metrics, inputs, outputs, versions)")
    p.add_argument("--html", metavar="PAGE.html", help="an HTML page of the run: headline metrics against the paper "
                   "and our goals, the plots and videos it wrote, inputs and versions (self-contained folder)")  # fmt: skip


def finish_report(args: argparse.Namespace, system: str, inputs: dict, metrics: dict, outputs=()) -> dict:
    """Write the run's JSON report (``--report``) and page (``--html``); ``outputs``: files the run wrote
    (None entries, options not given, are left out)."""
    from pathlib import Path

    from lfdkit.report import write_report

    outs = [o for o in outputs if o]
    rep = write_report(getattr(args, "report", None), system, inputs, metrics, outs)
    if getattr(args, "html", None):
        from lfdkit.html_report import RunReport, write_html

        path = Path(args.report) if getattr(args, "report", None) else None
        write_html([RunReport.of(rep, path)], args.html, title=f"lfdkit {system}")
    return rep


def add_rerun_arg(p: argparse.ArgumentParser) -> None:
    """``--rerun FILE.rrd``: a 3-D replay of the run (:mod:`lfdkit.viz.replay3d`)."""
    p.add_argument("--rerun", metavar="FILE.rrd", help="a 3-D replay: the person, the robot's bodies, targets and the "
                   "latent trajectory on one timeline; open it with `rerun FILE.rrd` (needs lfdkit[viz])")  # fmt: skip


def motion_bones(motion: Motion) -> list[tuple[int, int]]:
    """The bones (parent, child) of a motion's skeleton."""
    par = motion.parents
    return [(int(par[j]), j) for j in range(1, len(par)) if par[j] >= 0]


def write_replay(args: argparse.Namespace, robot, traj, *, human: Motion | None = None, beside: float = 1.0,
                 people=None, points=None, latent=None, qpos=None, frames=None, robots=None) -> None:  # fmt: skip
    """With ``--rerun``: the robot (``traj``, or recorded ``qpos`` (T, nq)), ``human`` (a Motion, shown
    ``beside`` m to the robot's left), ``people`` ({entity: (positions (T', J, 3), bones)}), ``points``
    ({entity: (T', K, 3)}), ``latent`` ((T', Q) or {name: (T', Q)}), ``robots`` (more robots: {entity: qpos
    (T', nq)}), each stretched over the trajectory's frames; ``frames`` ({entity: (translation, rotation
    (3, 3) or None)}) places an entity and what is under it."""
    if not getattr(args, "rerun", None):
        return
    import numpy as np

    from lfdkit.robots.sim import trajectory_qpos
    from lfdkit.viz.replay3d import Replay3D, stretch

    Q = trajectory_qpos(robot, traj) if qpos is None else np.asarray(qpos)
    n = len(Q)
    with Replay3D(args.rerun, n, traj.fps) as rp:
        for name, (tr, R) in (frames or {}).items():
            rp.frame(name, tr, R)
        rp.robot(robot, Q)
        for name, q in (robots or {}).items():
            rp.robot(robot, stretch(q, n), entity=name)
        if human is not None:
            rp.skeleton("human", stretch(human.positions, n) + np.array([0.0, beside, 0.0]), motion_bones(human))
        for name, (P, bones) in (people or {}).items():
            rp.skeleton(name, stretch(P, n), bones)
        for name, P in (points or {}).items():
            rp.points(name, stretch(P, n))
        for name, Z in ({} if latent is None else latent if isinstance(latent, dict) else {"latent": latent}).items():
            rp.latent(stretch(Z, n), entity=name)
