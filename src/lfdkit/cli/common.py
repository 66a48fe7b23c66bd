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
    import numpy as np

    if len(frames) == n or len(frames) == 0:
        return frames
    return frames[np.clip(np.round(np.linspace(0, len(frames) - 1, n)).astype(int), 0, len(frames) - 1)]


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
