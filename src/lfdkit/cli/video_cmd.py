"""``lfdkit video render|calibrate|imitate`` (paper 002, II; work in progress, issue 7)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("video", help="paper 002: colour-suit video -> robot motion (work in progress)")
    s = p.add_subparsers(dest="video_command", metavar="ACTION")
    s.required = True
    q = s.add_parser("render", help="film a motion wearing the colour suit, with ground truth")
    q.add_argument("--motion", required=True)
    q.add_argument("--asf")
    q.add_argument("--out", required=True, help="video (.mp4)")
    q.add_argument("--truth", required=True, help="ground truth .npz (3-D joints, 2-D projections, camera)")
    q.add_argument("--size", default="320x240")
    q.add_argument("--distance", type=float, default=4.0, help="camera distance (m)")
    q.add_argument("--azimuth", type=float, default=0.0, help="camera azimuth around the subject (deg, 0 = front)")
    q.add_argument("--noise", type=float, default=0.01)
    q.add_argument("--blur", type=float, default=0.0)
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--calib-out", help="also write frame.png and labels.png (the input of `video calibrate`)")
    q.set_defaults(func=_render)
    q = s.add_parser("calibrate", help="fit the suit's colours from a labelled frame")
    q.add_argument("--frame", required=True, help="image (.png)")
    q.add_argument("--labels", required=True, help="label image (.png, value k = part k, 0 = background)")
    q.add_argument("--out", required=True, help="suit.json")
    q.set_defaults(func=_calibrate)
    q = s.add_parser("imitate", help="track a suit video and retarget it to a humanoid")
    q.add_argument("video")
    q.add_argument("--suit", required=True)
    q.add_argument("--robot", required=True, help="hoap2 or nao")
    q.add_argument("--mapping")
    q.add_argument("--out", required=True)
    q.add_argument("--truth", help="ground truth .npz from `video render` (for mpjpe_m, pck_2d; sets the camera)")
    q.add_argument("--fovy", type=float, default=45.0, help="camera vertical field of view (deg) without --truth")
    q.add_argument("--candidates", type=int, default=8, help="2-D poses sampled per frame")
    q.add_argument("--paths", type=int, default=10, help="partial paths kept by the smoothest-path search")
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--overlay", help="the video with the tracked 2-D skeleton drawn on it (.mp4)")
    q.add_argument("--report")
    q.set_defaults(func=_imitate)


def _render(args: argparse.Namespace) -> int:
    import numpy as np

    from lfdkit.cli.common import size_arg
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import resample
    from lfdkit.robots.sim import write_video
    from lfdkit.vision import Camera, SuitRenderer

    m = load_motion(args.motion, asf=args.asf)
    m = resample(m, 30.0) if abs(m.fps - 30.0) > 1e-6 else m
    r = SuitRenderer(m, camera=Camera(distance=args.distance, azimuth=args.azimuth), size=size_arg(args.size),
                     noise=args.noise, blur=args.blur, seed=args.seed)  # fmt: skip
    frames, _ = r.render()
    write_video(frames, args.out, m.fps)
    np.savez_compressed(args.truth, **r.truth())
    if args.calib_out:
        import imageio.v2 as imageio

        f0, lab = r.render([0], labels=True)
        d = Path(args.calib_out)
        d.mkdir(parents=True, exist_ok=True)
        imageio.imwrite(d / "frame.png", f0[0])
        imageio.imwrite(d / "labels.png", lab[0].astype(np.uint8))
    print(f"rendered {len(frames)} frames at {args.size}; wrote {args.out} and {args.truth}")
    return 0


def _read_image(path: str):
    import imageio.v2 as imageio

    from lfdkit.errors import FormatError, InvalidArgument

    if not Path(path).exists():
        raise InvalidArgument(f"{path}: no such image")
    try:
        return imageio.imread(path)
    except Exception as e:  # noqa: BLE001 - any decoder error
        raise FormatError(f"{path}: unreadable image ({e})") from None


def _calibrate(args: argparse.Namespace) -> int:
    from lfdkit.vision import calibrate

    frame, labels = _read_image(args.frame), _read_image(args.labels)
    if labels.ndim == 3:
        labels = labels[..., 0]
    suit = calibrate(frame, labels)
    suit.save(args.out)
    print(f"calibrated {len(suit.labels)} suit colours from {args.frame}; wrote {args.out}")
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


def _imitate(args: argparse.Namespace) -> int:
    import numpy as np

    from lfdkit.report import write_report
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget
    from lfdkit.systems.monocular import mpjpe, to_motion, track, truth_in_camera
    from lfdkit.vision import SuitModel
    from lfdkit.vision.lift import BodyProportions
    from lfdkit.vision.render import TRACKED

    suit = SuitModel.load(args.suit)
    robot = load_robot(args.robot, args.mapping)
    frames = _frames(args.video)
    truth = dict(np.load(args.truth)) if args.truth else None
    body, fovy, cam = None, args.fovy, None
    if truth is not None:
        fovy = float(truth["fovy"])
        cam = truth_in_camera(truth)
        body = BodyProportions.from_points(cam, TRACKED + ["pelvis"])  # the subject, measured once
    res = track(frames, suit, body=body, fovy=fovy, candidates=args.candidates, paths=args.paths, seed=args.seed)
    ok = np.isfinite(res["poses3d"]).all(axis=(1, 2))
    rr = retarget(to_motion(res["poses3d"][ok], 30.0), robot, mode="full", fps=30.0)
    rr.trajectory.meta.update(system="monocular", lost_frames=res["lost"])
    rr.trajectory.save(args.out)
    if args.overlay:
        from lfdkit.robots.sim import write_video
        from lfdkit.viz.vision_plots import overlay_frames

        write_video(overlay_frames(np.array(frames), res["poses2d"], TRACKED), args.overlay, 30.0)
    q = rr.trajectory.positions
    metrics = {
        "frames": len(frames),
        "lost_frames": len(res["lost"]),
        "fps": len(frames) / res["wall_s"],
        "candidates_per_frame": res["candidates_per_frame"],
        "joint_limit_violations": robot.limit_violations(q),
        "smoothness": float(np.abs(np.diff(q, axis=0)).mean()) if len(q) > 1 else 0.0,
    }
    if truth is not None:
        n = min(len(cam), len(frames))
        metrics["mpjpe_m"] = mpjpe(res["poses3d"][:n], cam[:n])
        metrics["mpjpe_best_candidate_m"] = mpjpe(res["best3d"][:n], cam[:n])
        err2d = np.linalg.norm(res["poses2d"][:n] - truth["joints2d"][:n], axis=2)
        metrics["pck_2d"] = float(np.nanmean(err2d < 0.05 * float(truth["size"][1])))  # within 5 % of the height
    write_report(args.report, "monocular", {"video": args.video, "suit": args.suit, "robot": robot.name}, metrics)
    extra = f", MPJPE {metrics['mpjpe_m']:.3f} m" if "mpjpe_m" in metrics else ""
    print(f"tracked {len(frames)} frames at {metrics['fps']:.1f} fps{extra}; wrote {args.out}")
    return 0
