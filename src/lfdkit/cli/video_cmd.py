"""``lfdkit video render|calibrate|imitate`` (paper 002, II)."""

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
    write_replay,
)
from lfdkit.progress import log


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("video", help="paper 002: colour-suit video -> robot motion")
    s = p.add_subparsers(dest="video_command", metavar="ACTION")
    s.required = True
    q = s.add_parser("render", help="film a motion wearing the colour suit, with ground truth")
    q.add_argument("--motion", required=True)
    q.add_argument("--asf")
    q.add_argument("--out", required=True, help="video (.mp4)")
    q.add_argument("--truth", required=True, help="ground truth .npz (3-D joints, 2-D projections, camera)")
    q.add_argument("--size", default="320x240")
    q.add_argument("--distance", default="auto", help="camera distance (m), or auto: the nearest of 4, 5, 6, 7 m that "
                   "keeps every joint in the frame (default)")  # fmt: skip
    q.add_argument("--azimuth", type=float, default=0.0, help="camera azimuth around the subject (deg, 0 = front)")
    q.add_argument("--noise", type=float, default=0.01)
    q.add_argument("--blur", type=float, default=0.0)
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--calib-out", metavar="DIR", help="also write calibration frames that together show every part of "
                   "the suit, their label images, joints.json and calib.json (the input of `video calibrate --from DIR`)")  # fmt: skip
    q.add_argument("--calib-frames", type=int, metavar="N",
                   help="at least N calibration frames (default: lfdkit.vision.calibrate.CALIB_FRAMES, a few frames of "
                   "the performer, the paper's protocol; more when fewer do not show every part well; "
                   "one frame: frame.png, labels.png; more: frame_00.png, labels_00.png, ...)")  # fmt: skip
    q.set_defaults(func=_render)
    q = s.add_parser("calibrate", help="fit the suit's colours (and joint offsets) from labelled frames")
    q.add_argument("--from", dest="calib_dir", metavar="DIR", help="the frames, label images and joints listed in "
                   "DIR/calib.json (as `video render --calib-out DIR` writes them)")  # fmt: skip
    q.add_argument("--frame", action="append", default=[], help="image (.png); repeat for several frames")
    q.add_argument("--labels", action="append", default=[],
                   help="label image (.png, value k = part k, 0 = background), one per --frame")  # fmt: skip
    q.add_argument("--joints", help="joints.json: the joints clicked in those frames (calibrates the joint offsets)")
    q.add_argument("--offset-prior", metavar="FILE", help="other performers' joint offsets (`video offsets`): the "
                   "offsets measured on the clicked joints are shrunk toward them (a few frames measure them noisily)")  # fmt: skip
    q.add_argument("--offset-scale", type=float, default=None, metavar="S",
                   help="how much the clicked frames' scatter is trusted against the spread between people "
                        "(0: the performer's own offsets; default: lfdkit.vision.offset_prior.OFFSET_SCALE)")  # fmt: skip
    q.add_argument("--out", required=True, help="suit.json")
    q.set_defaults(func=_calibrate)
    q = s.add_parser("offsets", help="measure the suit's joint offsets on mocap of other people (for `video calibrate "
                     "--offset-prior`)")  # fmt: skip
    q.add_argument("motions", nargs="+", help="mocap files (BVH, AMC with its ASF beside it, C3D), each filmed in the suit")
    q.add_argument("--asf", help="the skeleton of every AMC given (default: the ASF beside each)")
    q.add_argument("--size", default="320x240", help="the frame size the performer's video will have (default 320x240)")
    q.add_argument("--calib-frames", type=int, metavar="N", help="frames each clip's colours are calibrated on "
                   "(default: lfdkit.vision.calibrate.CALIB_FRAMES)")  # fmt: skip
    q.add_argument("--out", required=True, help="offsets.json")
    q.set_defaults(func=_offsets)
    q = s.add_parser("prior", help="fit a 3-D body pose prior on mocap files (for `video imitate --prior`)")
    q.add_argument("motions", nargs="+", help="mocap files with the tracked joints (BVH, AMC with its ASF beside it, C3D)")
    q.add_argument("--asf", help="the skeleton of every AMC given (default: the ASF beside each)")
    q.add_argument("--components", type=int, default=12, help="principal components of the prior (default 12)")
    q.add_argument("--out", required=True, help="prior.json")
    q.set_defaults(func=_prior)
    q = s.add_parser("imitate", help="track a suit video and turn it into a humanoid's joint commands")
    q.add_argument("video")
    q.add_argument("--suit", required=True)
    q.add_argument("--robot", required=True, help="a humanoid with two arms: hoap2, nao, or g1 (its model "
                   "from --model-dir, $LFDKIT_G1_DIR or `lfdkit robots fetch g1`)")  # fmt: skip
    q.add_argument("--mapping")
    q.add_argument("--out", required=True)
    q.add_argument("--truth", help="ground truth .npz from `video render` (for mpjpe_m, pck_2d; sets the camera)")
    q.add_argument("--fovy", type=float, default=45.0, help="camera vertical field of view (deg) without --truth")
    q.add_argument("--height", type=float, metavar="M", help="the performer's height (m): the body's scale, which one "
                   "camera cannot measure; its proportions come from the suit's clicked joints (`video calibrate "
                   "--joints`). Without it: measured from --truth, else average proportions")  # fmt: skip
    q.add_argument(
        "--candidates",
        type=int,
        default=1,
        help="2-D poses per frame: the map peaks + N-1 samples (measured: sampling raised MPJPE on the CMU clips)",
    )
    q.add_argument("--smooth", type=float, default=1.0, help="temporal smoothing of the 2-D joints (frames, 0 = off)")
    q.add_argument("--paths", type=int, default=10, help="partial paths kept by the smoothest-path search")
    q.add_argument(
        "--limit-tolerance",
        type=float,
        default=0.1,
        help="rad by which a robot angle set may exceed a joint limit before it is pruned (then clipped)",
    )
    q.add_argument(
        "--camera-height",
        type=float,
        help="camera height above the floor (m): lets a standing leg be behind the hip (the floor cue)",
    )
    q.add_argument("--camera-pitch", type=float, default=0.0, help="camera tilt down (deg), with --camera-height")
    q.add_argument("--ankle-height", type=float, default=0.08, help="a standing ankle joint above the floor (m)")
    q.add_argument("--level-ankles", type=float, default=0.02, metavar="M",
                   help="without --camera-height: a leg goes behind the hip when that levels the ankles by > M metres")  # fmt: skip
    q.add_argument(
        "--no-level-ankles", action="store_true", help="keep every thigh forward of the hip (the prior alone)"
    )
    q.add_argument(
        "--elbow-peaks", action="store_true", help="elbows at their joint-map peaks, also where the arm is bent"
    )
    q.add_argument("--joint-arm-path", action="store_true", help="one smoothest path over both arms (the paper's)")
    q.add_argument("--paper", action="store_true",
                   help="the paper's tracker: --elbow-peaks --joint-arm-path --no-level-ankles (TrackerConfig.paper())")  # fmt: skip
    q.add_argument("--prior", metavar="FILE", help="a 3-D pose prior (`video prior`) that chooses each leg's and "
                   "weighs each arm's front/back solutions; fit it on people other than the performer")  # fmt: skip
    q.add_argument("--turn-torso", type=float, default=None, metavar="COS",
                   help="turn the torso from the image plane when its hip line's foreshortening says cos < COS "
                        "(default: TrackerConfig's)")  # fmt: skip
    q.add_argument("--turn-side", type=float, default=None, metavar="S",
                   help="... and the near side's cue at least S strong (0-1; default: TrackerConfig's)")  # fmt: skip
    q.add_argument("--no-turn-torso", action="store_true", help="keep the torso parallel to the image plane (the paper's)")
    q.add_argument("--hidden-evidence", type=float, default=None, metavar="E",
                   help="an arm joint whose joint map has less evidence than E (0-1) is hidden behind the body and "
                        "bridged over time (default: TrackerConfig's)")  # fmt: skip
    q.add_argument("--no-hidden", action="store_true", help="every joint at its map's peak, hidden or not (the paper's)")
    q.add_argument("--prior-weight", type=float, default=3.0, help="weight of an arm's prior cost in its path (default 3)")
    q.add_argument("--smooth3d", type=float, default=None, metavar="FRAMES",
                   help="temporal smoothing of the chosen 3-D poses and arm commands (frames; default: TrackerConfig's)")  # fmt: skip
    q.add_argument("--downsample", type=int, default=2, metavar="K",
                   help="part and joint maps at 1/K of the video's resolution (1: full: more exact on lossless frames, ~5x slower)")  # fmt: skip
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--overlay", help="the video with the tracked 2-D skeleton drawn on it, the robot beside it (.mp4)")
    add_report_args(q)
    add_rerun_arg(q)
    add_feasibility_arg(q)
    add_rosbag_arg(q)
    q.set_defaults(func=_imitate)


def _render(args: argparse.Namespace) -> int:
    import numpy as np

    from lfdkit.cli.common import size_arg
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import at_rate
    from lfdkit.robots.sim import write_video
    from lfdkit.vision.render import framing_renderer

    m = load_motion(args.motion, asf=args.asf)
    m = at_rate(m, 30.0, rel_tol=1e-6)
    size = size_arg(args.size)
    r = framing_renderer(m, _distances(args.distance), azimuth=args.azimuth, size=size, noise=args.noise,
                         blur=args.blur, seed=args.seed)  # fmt: skip
    dist, truth = r.camera.distance, r.truth()
    frames, _ = r.render()
    write_video(frames, args.out, m.fps)
    np.savez_compressed(args.truth, **truth)
    if args.calib_out:
        import json

        import imageio.v2 as imageio

        from lfdkit.errors import InvalidArgument
        from lfdkit.vision.calibrate import CALIB_FRAMES
        from lfdkit.vision.render import TRACKED

        n = CALIB_FRAMES if args.calib_frames is None else args.calib_frames
        if not 1 <= n <= m.n_frames:
            raise InvalidArgument(f"--calib-frames must be within 1..{m.n_frames}, got {n}")
        # candidates over the whole clip: a part hidden in one frame (an ankle behind the other leg) is seen in another
        idx, f0, lab = r.calibration_frames(n)
        names = r.spec.labels
        d = Path(args.calib_out)
        d.mkdir(parents=True, exist_ok=True)
        entries = []
        for j, clip_frame in enumerate(idx):
            tag = "" if len(idx) == 1 else f"_{j:02d}"
            imageio.imwrite(d / f"frame{tag}.png", f0[j])
            imageio.imwrite(d / f"labels{tag}.png", lab[j].astype(np.uint8))
            entries.append({"image": f"frame{tag}.png", "labels": f"labels{tag}.png", "clip_frame": clip_frame})
        j2 = truth["joints2d"][idx]
        (d / "joints.json").write_text(json.dumps({"format": "lfdkit-joints2d", "joints": TRACKED,
                                                   "frames": np.round(j2, 2).tolist()}) + "\n")  # fmt: skip
        (d / "calib.json").write_text(json.dumps({"format": "lfdkit-calibration-frames", "frames": entries,
                                                  "joints": "joints.json", "parts": names, "camera_distance_m": dist}, indent=1) + "\n")  # fmt: skip
        if len(idx) > n:
            log.info(f"calibration: {len(idx)} frames ({', '.join(map(str, idx))}) so that every part is seen well")
    log.info(f"rendered {len(frames)} frames at {args.size} from {dist:g} m; wrote {args.out} and {args.truth}")
    return 0


def _distances(arg: str) -> list[float]:
    """``--distance``: one distance (m), or the candidates of ``auto`` (the nearest that frames the body wins)."""
    from lfdkit.errors import InvalidArgument

    if arg == "auto":
        from lfdkit.vision.render import AUTO_DISTANCES

        return list(AUTO_DISTANCES)
    try:
        d = float(arg)
    except ValueError:
        raise InvalidArgument(f"--distance must be metres or auto, got {arg!r}") from None
    if not d > 0:
        raise InvalidArgument(f"--distance must be > 0 m, got {d}")
    return [d]


def _read_image(path: str):
    import imageio.v2 as imageio

    from lfdkit.errors import FormatError, InvalidArgument

    if not Path(path).exists():
        raise InvalidArgument(f"{path}: no such image")
    try:
        return imageio.imread(path)
    except Exception as e:  # noqa: BLE001 - any decoder error
        raise FormatError(f"{path}: unreadable image ({e})") from None


def _read_joints(path: str, n_frames: int):
    import json

    import numpy as np

    from lfdkit.errors import FormatError, InvalidArgument

    if not Path(path).exists():
        raise InvalidArgument(f"{path}: no such joints file")
    try:
        d = json.loads(Path(path).read_text())
        names, J = list(d["joints"]), np.array(d["frames"], float)
    except (ValueError, KeyError, TypeError) as e:
        raise FormatError(
            f"{path}: not a joints file ({{'joints': [...], 'frames': [[[x, y], ...], ...]}}; {e})"
        ) from None
    if J.shape != (n_frames, len(names), 2):
        raise FormatError(f"{path}: {J.shape} joints for {n_frames} frame(s) x {len(names)} joints x 2")
    return names, J


def _calib_manifest(d: Path) -> tuple[list[str], list[str], str | None]:
    """(frames, label images, joints file or None) listed in ``d/calib.json``, as paths."""
    import json

    from lfdkit.errors import FormatError, InvalidArgument

    f = d / "calib.json"
    if not f.is_file():
        raise InvalidArgument(f"{f}: no such file (write it with `lfdkit video render ... --calib-out {d}`)")
    try:
        m = json.loads(f.read_text())
        frames = [(str(d / e["image"]), str(d / e["labels"])) for e in m["frames"]]
    except (ValueError, KeyError, TypeError) as e:
        raise FormatError(f"{f}: not a calibration manifest ({{'frames': [{{'image', 'labels'}}, ...]}}; {e})") from None
    if not frames:
        raise FormatError(f"{f}: lists no frames")
    joints = str(d / m["joints"]) if m.get("joints") else None
    return [a for a, _ in frames], [b for _, b in frames], joints


def _calibrate(args: argparse.Namespace) -> int:
    import numpy as np

    from lfdkit.errors import InvalidArgument
    from lfdkit.vision import calibrate

    if args.calib_dir:
        if args.frame or args.labels:
            raise InvalidArgument("give either --from DIR or --frame/--labels, not both")
        args.frame, args.labels, joints = _calib_manifest(Path(args.calib_dir))
        args.joints = args.joints or joints
    if not args.frame:
        raise InvalidArgument("no calibration frames: give --from DIR (from `video render --calib-out DIR`) or "
                              "--frame IMAGE --labels LABELS (repeat for several frames)")  # fmt: skip
    if len(args.frame) != len(args.labels):
        raise InvalidArgument(
            f"{len(args.frame)} --frame for {len(args.labels)} --labels: give one label image per frame"
        )
    frames, labels = [], []
    for f, lab in zip(args.frame, args.labels, strict=True):
        img, lab_img = _read_image(f)[..., :3], _read_image(lab)
        labels.append(lab_img[..., 0] if lab_img.ndim == 3 else lab_img)
        frames.append(img)
    if len({x.shape for x in frames}) != 1:
        raise InvalidArgument(f"the frames differ in size: {sorted({x.shape[:2] for x in frames})}")
    kw = {}
    if args.joints:
        names, J = _read_joints(args.joints, len(frames))
        kw = {"joints2d": J, "joint_names": names}
    if args.offset_prior or args.offset_scale is not None:
        from lfdkit.vision.offset_prior import OffsetPrior

        if not args.joints:
            raise InvalidArgument("--offset-prior/--offset-scale shrink the joint offsets: give the clicked joints "
                                  "(--joints, or a --from DIR that lists them)")  # fmt: skip
        if args.offset_scale is not None:
            if not args.offset_scale >= 0:
                raise InvalidArgument(f"--offset-scale is a number >= 0, got {args.offset_scale}")
            kw["offset_scale"] = args.offset_scale
        if args.offset_prior:
            kw["offset_prior"] = OffsetPrior.load(args.offset_prior)
    suit = calibrate(np.array(frames), np.array(labels), **kw)
    suit.save(args.out)
    extra = f" and {len(suit.offsets)} joint offsets" if suit.offsets else ""
    log.info(f"calibrated {len(suit.labels)} suit colours{extra} from {len(frames)} frame(s); wrote {args.out}")
    return 0


def _offsets(args: argparse.Namespace) -> int:
    from lfdkit.cli.common import size_arg
    from lfdkit.errors import InvalidArgument
    from lfdkit.vision.offset_prior import fit_offset_prior

    if args.calib_frames is not None and args.calib_frames < 1:
        raise InvalidArgument(f"--calib-frames must be >= 1, got {args.calib_frames}")
    for m in args.motions:
        if not Path(m).exists():
            raise InvalidArgument(f"{m}: no such motion file")
    prior = fit_offset_prior(args.motions, asf=args.asf, size=size_arg(args.size), calib_frames=args.calib_frames)
    prior.save(args.out)
    log.info(f"measured {len(prior.offsets)} joint offsets on {prior.clips} clip(s); wrote {args.out}")
    return 0


def _prior(args: argparse.Namespace) -> int:
    from lfdkit.errors import InvalidArgument
    from lfdkit.vision.pose_prior import fit_prior_from_files

    if args.components < 1:
        raise InvalidArgument(f"--components must be >= 1, got {args.components}")
    for m in args.motions:
        if not Path(m).exists():
            raise InvalidArgument(f"{m}: no such motion file")
    prior = fit_prior_from_files(args.motions, asf=args.asf, n_components=args.components)
    prior.save(args.out)
    log.info(f"fitted a {len(prior.components)}-component pose prior on {len(args.motions)} motion(s); wrote {args.out}")
    return 0


def _frames(path: str):
    import imageio.v2 as imageio

    from lfdkit.errors import FormatError, InvalidArgument

    if not Path(path).exists():
        raise InvalidArgument(f"{path}: no such video")
    try:
        frames = [f[..., :3] for f in imageio.get_reader(path)]
    except Exception as e:  # noqa: BLE001 - any decoder error
        raise FormatError(f"{path}: unreadable video ({e})") from None
    if not frames:
        raise FormatError(f"{path}: the video has no frames")
    return frames


def _smoothness(q) -> float:
    """Mean absolute joint step (rad per frame) of a (T, n) trajectory."""
    import numpy as np

    return float(np.abs(np.diff(q, axis=0)).mean()) if len(q) > 1 else 0.0


def _tracker_config(args: argparse.Namespace):
    from lfdkit.systems.monocular import TrackerConfig

    cfg = TrackerConfig.paper() if args.paper else TrackerConfig()
    changes = dict(candidates=args.candidates, paths=args.paths, smooth=args.smooth, seed=args.seed,
                   limit_tolerance=args.limit_tolerance, downsample=args.downsample, prior_weight=args.prior_weight)  # fmt: skip
    if args.smooth3d is not None:
        changes["smooth3d"] = args.smooth3d
    if args.no_level_ankles:
        changes["level_ankles"] = None
    elif not args.paper:
        changes["level_ankles"] = args.level_ankles
    if args.no_turn_torso:
        changes["turn_torso"] = None
    elif args.turn_torso is not None:
        changes["turn_torso"] = args.turn_torso
    if args.turn_side is not None:
        changes["turn_side"] = args.turn_side
    if args.no_hidden:
        changes["hidden_evidence"] = None
    elif args.hidden_evidence is not None:
        changes["hidden_evidence"] = args.hidden_evidence
    if args.elbow_peaks:
        changes["elbow_axes"] = None
    if args.joint_arm_path:
        changes["separate_arms"] = False
    return cfg.with_(**changes)


def _imitate(args: argparse.Namespace) -> int:
    import numpy as np

    from lfdkit.robots import load_robot
    from lfdkit.systems.monocular import mpjpe, robot_trajectory, track, truth_in_camera
    from lfdkit.vision import SuitModel
    from lfdkit.vision.lift import BodyProportions, Floor, torso_from_stature
    from lfdkit.vision.pose_prior import PosePrior
    from lfdkit.vision.render import TRACKED

    prior = PosePrior.load(args.prior) if args.prior else None  # before the video: a bad file fails at once
    suit = SuitModel.load(args.suit)
    robot = load_robot(args.robot, args.mapping)
    frames = _frames(args.video)
    truth = dict(np.load(args.truth)) if args.truth else None
    body, fovy, cam, body_from = None, args.fovy, None, "average proportions"
    if truth is not None:
        fovy = float(truth["fovy"])
        cam = truth_in_camera(truth)
    if args.height is not None:  # the paper's protocol: what the labelled frames and the performer tell
        body = BodyProportions(torso_from_stature(args.height), suit.body_ratios or BodyProportions().ratios)
        body_from = "height + clicked joints" if suit.body_ratios else "height + average proportions"
    elif cam is not None:
        body = BodyProportions.from_points(cam, TRACKED + ["pelvis"])  # the subject, measured from the truth
        body_from = "ground truth"
    floor = None
    if args.camera_height is not None:
        floor = Floor.from_camera(args.camera_height, args.camera_pitch, ankle_height_m=args.ankle_height)
    res = track(frames, suit, config=_tracker_config(args), body=body, fovy=fovy, robot=robot, floor=floor, prior=prior)
    traj = robot_trajectory(res, robot, 30.0)
    traj.meta.update(system="monocular", lost_frames=res["lost"])
    written, feas = feasible(traj, robot, args)
    save_trajectory(written, args)
    if args.overlay:
        from lfdkit.robots.sim import write_video
        from lfdkit.viz.vision_plots import overlay_with_robot

        write_video(overlay_with_robot(np.array(frames), res["poses2d"], TRACKED, robot, traj), args.overlay, 30.0)
    if args.rerun:
        from lfdkit.viz.vision_plots import joint_bones

        # camera (x right, y up, z towards the camera) -> world (x forward from the camera, z up); the person
        # stands 1 m to the robot's left, feet on the floor
        R = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        P = np.asarray(res["poses3d"], float) @ R.T
        P = P - np.array([*np.nanmean(P[..., :2], axis=(0, 1)), np.nanmin(P[..., 2])]) + np.array([0.0, 1.0, 0.0])
        write_replay(args, robot, written, people={"tracked": (P, joint_bones(TRACKED))})
    q = traj.positions
    metrics = {
        "frames": len(frames),
        "lost_frames": len(res["lost"]),
        "fps": len(frames) / res["wall_s"],
        "candidates_per_frame": res["candidates_per_frame"],
        "commands_per_frame": res["commands_per_frame"],  # robot angle sets within the limits
        "pruned_fraction": res["pruned_fraction"],  # angle sets pruned by the joint limits
        "frames_beyond_limits": res["frames_beyond_limits"],  # no set within them: the nearest, clipped
        "joints_out_of_view": int(res["missing"].sum()),  # joint-frames past the frame's edge (stand-ins)
        "frames_with_joints_out_of_view": int(res["missing"].any(axis=1).sum()),
        "frames_torso_turned": int((res["turn"] != 0).sum()),  # the torso out of the image plane (turn_torso)
        "hidden_joints": int(res["hidden"].sum()),  # arm joint-frames hidden behind the body, bridged over time
        **feas,
        "smoothness": _smoothness(q),
        "smoothness_best_candidate": _smoothness(robot_trajectory(res, robot, 30.0, which="best").positions),
    }
    if truth is not None:
        n = min(len(cam), len(frames))
        metrics["mpjpe_m"] = mpjpe(res["poses3d"][:n], cam[:n])
        metrics["mpjpe_best_candidate_m"] = mpjpe(res["best3d"][:n], cam[:n])
        err2d = np.linalg.norm(res["poses2d"][:n] - truth["joints2d"][:n], axis=2)
        metrics["pck_2d"] = float(np.nanmean(err2d < 0.05 * float(truth["size"][1])))  # within 5 % of the height
    finish_report(args, "monocular", {"video": args.video, "suit": args.suit, "robot": robot.name, "body": body_from,
                                      "height_m": args.height, "prior": args.prior}, metrics,
                  [args.out, args.overlay, args.rerun])
    extra = f", MPJPE {metrics['mpjpe_m']:.3f} m" if "mpjpe_m" in metrics else ""
    log.info(f"tracked {len(frames)} frames at {metrics['fps']:.1f} fps{extra}; wrote {args.out}")
    return 0
