"""``lfdkit hyperspace fit|imitate`` (paper 001; the HRC tasks are ``lfdkit hrc run``)."""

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
    scale_arg,
    stretch_frames,
    write_replay,
)
from lfdkit.errors import DataError, InvalidArgument
from lfdkit.progress import log

# lfdkit.systems.hyperspace.DECODERS, spelt out so that building the parser does not import the GP and robot
# stack (tests/test_hyperspace.py checks that they agree)
DECODER_CHOICES = ("paper", "shared", "direct", "task")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("hyperspace", help="paper 001: latent hyperspace between a human arm and a robot arm")
    s = p.add_subparsers(dest="hyperspace_command", metavar="ACTION")
    s.required = True
    q = s.add_parser("fit", help="learn both latent spaces, the RANSAC map and INV-Tr from arm demonstrations")
    q.add_argument("--builtin-actions", type=int, default=6, help="procedural demonstrations per action kind")
    q.add_argument("--demos", nargs="*", default=[], help="extra demonstration files (any motion format)")
    q.add_argument("--robot", required=True, help="jaco or nao (or a model with --mapping)")
    q.add_argument("--mapping")
    q.add_argument("--side", choices=("right", "left"), default="right")
    q.add_argument(
        "--hyper",
        choices=("learned", "paper"),
        default="paper",
        help="paper: RBF alpha=1, gamma=2 fixed (generalises better to new demonstrators, see docs/hyperspace.md)",
    )
    q.add_argument("--map", dest="map_kind", choices=("homography", "affine", "warp"), default="homography",
                   help="actor -> robot latent map: the paper's RANSAC homography, affine, or the homography plus a "
                   "thin-plate-spline warp of its residuals (lower ERROR_Traj, docs/hyperspace.md)")
    q.add_argument("--back-constraint", type=float, metavar="L",
                   help="back-constrained GPLVMs (latent = smooth function of the observations, RBF lengthscale L, "
                   "e.g. 2): new demonstrations project consistently, ERROR_Latent about halves (docs/hyperspace.md)")
    q.add_argument("--smooth", type=float, default=1.0, metavar="SIGMA",
                   help="Gaussian smoothing (frames) of the mapped latent path and the joints at reproduction "
                   "(default 1; 3 with --back-constraint shortens the jittery end-effector path, docs/hyperspace.md)")
    q.add_argument("--decoder", choices=DECODER_CHOICES, default="paper",
                   help="paper: human latent -> RANSAC map -> robot latent -> INV-Tr; shared: one latent space of both "
                   "agents (the GPCCA core), human arm -> shared latent -> robot joints; direct: GP regression human arm -> "
                   "robot joints, no latent space; task: GP regression human arm -> robot hand position, then the "
                   "pairing's IK (docs/hyperspace.md)")
    q.add_argument("--shared-dim", type=int, default=3, metavar="Q", help="latent dimension of --decoder shared")
    q.add_argument("--ransac-threshold", type=float)
    q.add_argument("--ransac-trials", type=int, default=1000)
    q.add_argument("--grid-steps", type=int, default=6, help="INV-Tr values per joint")
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--out", required=True)
    add_report_args(q)
    q.set_defaults(func=_fit)
    q = s.add_parser("imitate", help="reproduce a (novel) human arm motion on the robot")
    q.add_argument("--model", required=True)
    q.add_argument("--motion", required=True)
    q.add_argument("--asf")
    q.add_argument("--scale")
    q.add_argument("--robot", help="checked against the model's robot (default: the model's)")
    q.add_argument("--mapping")
    q.add_argument("--out", required=True)
    q.add_argument("--video", help="human skeleton | robot, side by side (.mp4/.gif)")
    q.add_argument("--plot", help="both latent spaces with the repertoire and this action (PNG, paper Fig. 5/6)")
    q.add_argument("--max-off-manifold", type=float, metavar="FRACTION",
                   help="refuse (exit 2, nothing written) when more than this share of the frames lie off the "
                   "training manifold; the report always flags them (off_manifold_*, docs/hyperspace.md)")
    add_report_args(q)
    add_rerun_arg(q)
    add_feasibility_arg(q)
    add_rosbag_arg(q)
    q.set_defaults(func=_imitate)


def _fit(args: argparse.Namespace) -> int:
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.synth import ARM_ACTIONS, synth
    from lfdkit.robots import load_robot
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions

    robot = load_robot(args.robot, args.mapping)
    builtin = [(k, s) for k in ARM_ACTIONS for s in range(args.builtin_actions)]
    motions = [synth(k, args.seed * 1000 + s, side=args.side) for k, s in builtin]
    motions += [load_motion(f) for f in args.demos]
    if not motions:
        raise InvalidArgument("no demonstrations: use --builtin-actions N and/or --demos FILE ...")
    # kinesthetic pairing of every demonstration; a file's demonstration is named after it (the repertoire's key)
    names = [k for k, _ in builtin] + [Path(f).stem for f in args.demos]
    acts = paired_actions(motions, robot, side=args.side, names=names)
    hs = Hyperspace(
        hyper=args.hyper,
        map_kind=args.map_kind,
        back_constraint=args.back_constraint,
        smooth=args.smooth,
        ransac_threshold=args.ransac_threshold,
        ransac_trials=args.ransac_trials,
        grid_steps=args.grid_steps,
        seed=args.seed,
        decoder=args.decoder,
        shared_dim=args.shared_dim,
    ).fit(acts, robot, args.side)
    hs.save(args.out)
    metrics = {
        "decoder": args.decoder,
        "actions": len(acts),
        "frames": int(hs.action_frames_.sum()),
        "ransac_inlier_ratio": hs.map_.inlier_ratio,
        "intrinsic_dimension": hs.intrinsic_dim_,
        "inv_tr_pairs": len(hs.grid_q_),
        "inv_tr_grid": hs.grid_size_,
        "inv_tr_grid_kept": len(hs.grid_q_) - len(hs.robot_model_.X_),
        "map_residual_latent": hs.map_residual(),
    }
    finish_report(
        args,
        "hyperspace",
        {"robot": robot.name, "builtin_actions": args.builtin_actions, "demos": args.demos, "side": args.side},
        metrics,
        [args.out],
    )
    log.info(
        f"fitted a hyperspace on {len(acts)} actions for {robot.name}: RANSAC inliers "
        f"{hs.map_.inlier_ratio:.2f}; wrote {args.out}"
    )
    return 0


def _imitate(args: argparse.Namespace) -> int:
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import JointTrajectory, load_robot
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions

    if args.max_off_manifold is not None and not 0.0 <= args.max_off_manifold <= 1.0:
        raise InvalidArgument(f"--max-off-manifold is a share of the frames, 0..1, got {args.max_off_manifold}")
    hs = Hyperspace.load(args.model)
    robot = load_robot(args.robot or hs.robot_, args.mapping)
    hs.check_robot(robot)
    motion = load_motion(args.motion, asf=args.asf, scale=scale_arg(args.scale))
    act = paired_actions([motion], robot, side=hs.side_)[0]
    out = hs.reproduce(act.human, robot)
    dist = hs.manifold_distance(act.human, out["human_latent"])
    if args.max_off_manifold is not None and dist.fraction > args.max_off_manifold:
        first = ", ".join(map(str, dist.metrics()["off_manifold_first_frames"]))
        raise DataError(
            f"{args.motion}: {100 * dist.fraction:.0f} % of the {len(dist.off_manifold)} frames lie off the model's "
            f"training manifold (more than --max-off-manifold {args.max_off_manifold}; first frames at 30 Hz: "
            f"{first}): this arm motion is unlike the demonstrations; add demonstrations like it (--demos)"
        )
    err = hs.errors(out, robot, act.ee_target, act.robot)
    q = hs.full_joints(out["joints"], robot)
    traj = JointTrajectory(q, robot.joints, 30.0, robot.name, meta={"system": "hyperspace", "source": args.motion})
    traj, feas = feasible(traj, robot, args)
    save_trajectory(traj, args)
    if args.plot:
        from lfdkit.viz.hyperspace_plots import plot_latent_spaces

        plot_latent_spaces(hs, args.plot, out)
    if args.video:
        from lfdkit.robots.sim import render_trajectory, write_video
        from lfdkit.viz.frames import captioned_side_by_side
        from lfdkit.viz.motion_plot import render_skeleton_frames

        robot_frames = render_trajectory(robot, traj)
        panels = [stretch_frames(render_skeleton_frames(motion, fps=30.0), len(robot_frames)), robot_frames]
        write_video(captioned_side_by_side(panels, [None, f"{robot.name} (hyperspace)"]), args.video, 30.0)
    metrics = {
        "frames": traj.n_frames,
        **err,
        **dist.metrics(),
        "ransac_inlier_ratio": hs.map_.inlier_ratio,
        "decoder": hs.decoder,
        **feas,
    }
    write_replay(args, robot, traj, human=motion, points={"ee_target": act.ee_target},
                 latent={"latent/human": out["human_latent"], "latent/robot": out["robot_latent"]})  # fmt: skip
    finish_report(args, "hyperspace", {"model": args.model, "motion": args.motion, "robot": robot.name}, metrics,
                  [args.out, args.plot, args.video, args.rerun])
    log.info(
        f"reproduced {traj.n_frames} frames on {robot.name}: ERROR_Traj {err['error_traj_m']:.3f} m, "
        f"ERROR_Latent {err['error_latent']:.3f}; wrote {args.out}"
    )
    if dist.fraction > 0:
        log.warning(f"{100 * dist.fraction:.0f} % of the frames lie off the training manifold (off_manifold_* in the report)")
    return 0
