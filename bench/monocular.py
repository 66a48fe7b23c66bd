"""Paper 002, II: suit videos rendered from real CMU clips at 320x240 -> tracked 3-D poses -> robot.

Clips: the 141_16 wave (BVH) and the subject-35 walk 35_01 (ASF/AMC), 30 Hz. The suit is calibrated
once, as a user would before filming: colours and joint offsets from 12 labelled frames of another
recording (the procedural ``exercise``, every joint moved in turn, same camera). The camera stands 4 m
from the subject's mean position, further (5-7 m) when the body would leave the frame (the walk comes
toward the camera). Reports end-to-end fps
(video frames to HOAP-2 commands), MPJPE after pelvis alignment (path search and each frame's best
candidate alone) and its ablation (no joint offsets, no smoothing, no leg depth, no forearm prior,
8 sampled 2-D candidates, no ankle levelling, elbows at the map peaks, one path over both arms, both of these), PCK 2-D (within 5 % of the image height), and per robot (HOAP-2, NAO) the
path over the closed-form arm angle sets within the joint limits: angle sets per frame after pruning,
joint-limit violations, smoothness (mean joint step) of the path and of each frame's best candidate
alone (and of the true poses' arm angles), the arm angles' error against the true poses' angles; plus the 3-D pose path retargeted by IK (the pipeline before robot angles) for comparison, and
for the walk the MPJPE when the suit is calibrated on another recording of the same subject (35_02), and for
both the MPJPE when it is calibrated on 3 labelled frames of the clip itself (the paper's protocol);
and the MPJPE with the floor cue (the camera's height and tilt known); the detected joints' mean 2-D error
(px) and the MPJPE of the true 2-D joints plus white noise of 0.5-2 px, lifted the same way (how exact the
2-D joints must be for the paper's foreshortening lift to reach the goal); MPJPE, 2-D error and tracking fps
with the maps at full resolution (``downsample=1``; the default is half); and MPJPE at both resolutions with
the clip and the calibration frames through the H.264 codec of ``video render`` (``through_codec``). Two more clips (16_11 walk,
veering left; 35_05 walk) with the headline figures only, to see how far these generalise. Usage: ``python bench/monocular.py [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402


def _step(q: np.ndarray) -> float:
    """Mean absolute joint step, rad per frame (NaN rows of lost frames left out)."""
    q = q[np.isfinite(q).all(axis=1)]
    return round(float(np.abs(np.diff(q, axis=0)).mean()), 5)


def _true_arm_commands(cam: np.ndarray, robot) -> np.ndarray:
    """The robot's arm angles (T, 8) for the true 3-D poses: the same closed form and joint limits, the
    smoothest path over their angle sets (the reference for ``arm_angle_error_rad``)."""
    from lfdkit.robots.arm_commands import arm_limits as _arm_limits
    from lfdkit.robots.arm_commands import arm_solvers as _arms
    from lfdkit.robots.arm_commands import candidate_commands
    from lfdkit.vision.lift import smoothest_path
    from lfdkit.vision.render import TRACKED

    arms = _arms(robot)
    lo, hi = _arm_limits(arms)
    cmd, valid, _ = candidate_commands(cam, arms, robot, names=TRACKED + ["pelvis"])
    nodes = [np.clip(c[v] if v.any() else c, lo, hi) for c, v in zip(cmd, valid, strict=True)]
    choice, _ = smoothest_path(nodes, 10)
    return np.array([n[i] for n, i in zip(nodes, choice, strict=True)])


def _angle_error(q: np.ndarray, ref: np.ndarray) -> float:
    """Mean absolute difference (rad) of tracked arm commands from the reference (frames with both)."""
    ok = np.isfinite(q).all(axis=1) & np.isfinite(ref).all(axis=1)
    return round(float(np.abs(q[ok] - ref[ok]).mean()), 4)


def _film(path: Path, max_frames: int):
    """A clip at 30 Hz (at most ``max_frames``) filmed in the suit at 320x240 by the nearest camera (4-7 m)
    that keeps the whole body in view -> (distance, renderer, frames, truth, camera-frame joints, body)."""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import resample, trim
    from lfdkit.systems.monocular import truth_in_camera
    from lfdkit.vision.lift import BodyProportions
    from lfdkit.vision.render import TRACKED, framing_renderer

    m = resample(load_motion(path), 30.0)
    m = trim(m, 0, min(max_frames, m.n_frames))
    r = framing_renderer(m, size=(320, 240), seed=0)
    dist = r.camera.distance
    frames, _ = r.render()
    truth = r.truth()
    cam = truth_in_camera(truth)
    return dist, r, frames, truth, cam, BodyProportions.from_points(cam, TRACKED + ["pelvis"])


def _lifted_mpjpe(J: np.ndarray, truth: dict, cam: np.ndarray, body, smooth: float) -> float:
    """MPJPE (m) of 2-D joints J (T, J, 2) px lifted alone (3-D pose path, ``smooth`` frames), unrounded."""
    from lfdkit.systems.monocular import lift_sequence, mpjpe
    from lfdkit.vision.render import focal_px

    w, h = (int(x) for x in truth["size"])
    res = lift_sequence([j[None] for j in J], body, focal_px(float(truth["fovy"]), h), (w / 2, h / 2), smooth=smooth)
    return mpjpe(res["poses3d"], cam)


def _true_2d_mpjpe(truth: dict, cam: np.ndarray, body) -> float:
    """MPJPE (m) of the lifting alone: the true 2-D joints lifted (3-D pose path, no smoothing)."""
    return round(_lifted_mpjpe(truth["joints2d"], truth, cam, body, 0.0), 4)


def _err2d(res: dict, truth: dict) -> np.ndarray:
    """Per frame and joint the tracked 2-D joints' distance (px) from the true ones, (T, J) (NaN: not seen)."""
    return np.linalg.norm(res["poses2d"] - truth["joints2d"], axis=2)


def _through_codec(frames: np.ndarray) -> np.ndarray:
    """The frames written to an H.264 MP4 by :func:`lfdkit.robots.sim.write_video` (as ``video render`` does)
    and read back, as a user's video reaches ``video imitate``."""
    import tempfile

    from lfdkit.cli.video_cmd import _frames
    from lfdkit.robots.sim import write_video

    with tempfile.TemporaryDirectory() as d:
        return np.array(_frames(str(write_video(np.asarray(frames), Path(d) / "v.mp4", 30.0))))


def _lifting_sensitivity(truth: dict, cam: np.ndarray, body, sigmas=(0.0, 0.5, 1.0, 2.0), seeds: int = 4) -> dict:
    """MPJPE (m) of the true 2-D joints with white pixel noise of each std (px, per coordinate) lifted as the
    detected ones are (smoothed over 1 frame, 3-D pose path), mean over ``seeds`` draws: how exact the 2-D
    joints must be for the foreshortening lift to reach a given MPJPE at this resolution."""
    J, out = truth["joints2d"], {}
    for s in sigmas:
        noisy = (J + np.random.default_rng(seed).normal(0.0, s, J.shape) for seed in range(seeds if s > 0 else 1))
        out[f"{s:g}px"] = round(float(np.mean([_lifted_mpjpe(Jn, truth, cam, body, 1.0) for Jn in noisy])), 4)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    ap.add_argument("--frames", type=int, default=150)
    a = ap.parse_args()
    need(CMU)
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import resample
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget
    from lfdkit.systems.monocular import mpjpe, robot_trajectory, to_motion, track
    from lfdkit.vision import Camera, SuitRenderer, calibrate
    from lfdkit.vision.lift import Floor

    out = {"benchmark": "monocular", "machine": machine(), "size": "320x240",
           "goal": {"fps": 60, "mpjpe_m": 0.05, "joint_limit_violations": 0}, "paper_fps": 17, "clips": {}}  # fmt: skip
    clips = {"141_16_wave": CMU / "bvh/141_16.bvh", "35_01_walk": CMU / "asfamc/35/35_01.amc"}
    same_subject = {"35_01_walk": CMU / "asfamc/35/35_02.amc"}  # another recording of the same person
    robots = {n: load_robot(n) for n in ("hoap2", "nao")}
    ex = resample(synth("exercise", 0), 30.0)
    rc = SuitRenderer(ex, size=(320, 240), seed=1)
    ci = [int(i) for i in np.linspace(0, ex.n_frames - 1, 12)]
    cf, cl = rc.render(ci, labels=True)
    suit = calibrate(cf, cl, joints2d=rc.truth()["joints2d"][ci])
    suit_codec = calibrate(_through_codec(cf), cl, joints2d=rc.truth()["joints2d"][ci])  # calibration frames from video
    no_offsets = calibrate(cf, cl)
    out["calibration"] = {"recording": "synth exercise seed 0", "frames": ci,
                          "joint_offsets": {k: [round(x, 4) for x in v] for k, v in suit.offsets.items()}}  # fmt: skip
    for label, path in clips.items():
        dist, r, frames, truth, cam, body = _film(path, a.frames)
        fovy = float(truth["fovy"])
        robot = robots["hoap2"]
        track(frames[:3], suit, body=body, fovy=fovy, robot=robot)  # warm-up (FFT plans, imports)
        walls, tracking = [], []
        for _ in range(3):  # the median of 3 runs: the shared machine is noisy
            t0 = time.perf_counter()
            res = track(frames, suit, body=body, fovy=fovy, robot=robot)
            robot_trajectory(res, robot, 30.0)  # the commands: part of the end-to-end time
            walls.append(time.perf_counter() - t0)
            tracking.append(res["wall_s"])
        wall = float(np.median(walls))
        row = {"frames": len(frames), "camera_distance_m": dist, "lost_frames": len(res["lost"]), "candidates_per_frame": res["candidates_per_frame"],
               "mpjpe_m": round(mpjpe(res["poses3d"], cam), 4), "mpjpe_best_candidate_m": round(mpjpe(res["best3d"], cam), 4),
               "pck_2d": round(float(np.nanmean(_err2d(res, truth) < 12.0)), 4),
               "fps_end_to_end": round(len(frames) / wall, 1), "fps_end_to_end_range": [round(len(frames) / max(walls), 1), round(len(frames) / min(walls), 1)],
               "fps_tracking_only": round(len(frames) / float(np.median(tracking)), 1)}  # fmt: skip
        for name, rb in robots.items():
            rk = res if name == "hoap2" else track(frames, suit, body=body, fovy=fovy, robot=rb)
            q, qb = (robot_trajectory(rk, rb, 30.0, which=w).positions for w in ("path", "best"))
            row[name] = {
                "mpjpe_m": round(mpjpe(rk["poses3d"], cam), 4),
                "joint_limit_violations": rb.limit_violations(q) + rb.limit_violations(qb),
                "commands_per_frame": round(rk["commands_per_frame"], 1),
                "pruned_fraction": round(rk["pruned_fraction"], 3),
                "frames_beyond_limits": rk["frames_beyond_limits"],
                "smoothness_rad": _step(q),
                "smoothness_rad_best_candidate": _step(qb),
                "arm_smoothness_rad": _step(rk["arm_commands"]),
                "arm_smoothness_rad_best_candidate": _step(rk["best_arm_commands"]),
                "arm_smoothness_rad_truth": _step(ref := _true_arm_commands(cam, rb)),
                "arm_angle_error_rad": _angle_error(rk["arm_commands"], ref),
                "arm_angle_error_rad_best_candidate": _angle_error(rk["best_arm_commands"], ref),
            }
        # the 3-D pose path (no robot angles), retargeted by IK: the previous pipeline
        r3 = track(frames, suit, body=body, fovy=fovy)
        q3 = retarget(to_motion(r3["poses3d"], 30.0), robot, mode="full", fps=30.0).trajectory.positions
        row["pose_space_path_ik"] = {"mpjpe_m": round(mpjpe(r3["poses3d"], cam), 4), "hoap2_smoothness_rad": _step(q3)}
        ablation = {"no_joint_offsets": dict(suit=no_offsets), "no_smoothing": dict(smooth=0.0),
                    "no_3d_smoothing": dict(smooth3d=0.0), "no_turn_torso": dict(turn_torso=None),
                    "no_leg_depth": dict(leg_depth=False), "no_forearm_prior": dict(forearm_prior=0.0),
                    "sampled_candidates_8": dict(candidates=8), "scaled_orthographic": dict(perspective=False),
                    "no_level_ankles": dict(level_ankles=None),
                    "no_elbow_axes": dict(elbow_axes=None), "joint_arm_paths": dict(separate_arms=False),
                    "paper_path_peaks_only": dict(elbow_axes=None, separate_arms=False)}  # fmt: skip
        row["ablation_mpjpe_m"], row["ablation_arm_angle_error_rad"] = {}, {}
        ref = _true_arm_commands(cam, robot)
        for k, kw in ablation.items():
            kw = {"suit": suit, "body": body, "fovy": fovy, "robot": robot, **kw}
            rk = track(frames, kw.pop("suit"), **kw)
            row["ablation_mpjpe_m"][k] = round(mpjpe(rk["poses3d"], cam), 4)
            row["ablation_arm_angle_error_rad"][k] = _angle_error(rk["arm_commands"], ref)
        row["mpjpe_true_2d_m"] = _true_2d_mpjpe(truth, cam, body)  # the lifting alone
        row["joint_error_2d_px"] = round(float(np.nanmean(_err2d(res, truth))), 2)  # the detected joints (HOAP-2 run)
        row["mpjpe_m_true_2d_plus_noise"] = _lifting_sensitivity(truth, cam, body)
        rfull = track(frames, suit, body=body, fovy=fovy, robot=robot, downsample=1)  # the maps at full resolution
        row["full_resolution_maps"] = {"mpjpe_m": round(mpjpe(rfull["poses3d"], cam), 4),
                                       "fps_tracking_only": round(len(frames) / rfull["wall_s"], 1),
                                       "joint_error_2d_px": round(float(np.nanmean(_err2d(rfull, truth))), 2)}  # fmt: skip
        fc = _through_codec(frames)  # the video through H.264 (4:2:0 colour), the suit calibrated through it too
        row["through_codec"] = {
            f"mpjpe_m_downsample_{k}": round(mpjpe(track(fc, suit_codec, body=body, fovy=fovy, robot=robot, downsample=k)["poses3d"], cam), 4)
            for k in (2, 1)
        }  # fmt: skip
        f0, lab = r.render([0], labels=True)  # the previous protocol: colours from the clip's own first frame
        row["ablation_mpjpe_m"]["own_first_frame_colours_no_offsets"] = round(
            mpjpe(track(frames, calibrate(f0[0], lab[0], min_pixels=1), body=body, fovy=fovy, robot=robot)["poses3d"], cam), 4)
        # the floor cue: the camera's height and tilt known (as a user measures the tripod)
        rf = track(frames, suit, body=body, fovy=fovy, robot=robot, floor=Floor.from_truth(truth))
        row["with_floor"] = {"mpjpe_m": round(mpjpe(rf["poses3d"], cam), 4),
                             "hoap2_smoothness_rad": _step(robot_trajectory(rf, robot, 30.0).positions)}  # fmt: skip
        if label in same_subject:  # calibrated on the same person's other recording, same camera
            mc = resample(load_motion(same_subject[label]), 30.0)
            rs = SuitRenderer(mc, camera=Camera(distance=dist), size=(320, 240), seed=1)
            si = [int(i) for i in np.linspace(0, mc.n_frames - 1, 12)]
            sf, sl = rs.render(si, labels=True)
            own = calibrate(sf, sl, joints2d=rs.truth()["joints2d"][si])
            row["mpjpe_m_calibrated_on_same_subject"] = {
                "recording": same_subject[label].name,
                "mpjpe_m": round(mpjpe(track(frames, own, body=body, fovy=fovy, robot=robot)["poses3d"], cam), 4),
            }
        # the paper's protocol: the user labels frames of the performer's own video (3 frames, its start, middle
        # and end); scored over all frames and over the frames not labelled
        oi = [0, len(frames) // 2, len(frames) - 1]
        of, ol = r.render(oi, labels=True)
        po = track(frames, calibrate(of, ol, joints2d=truth["joints2d"][oi]), body=body, fovy=fovy, robot=robot)["poses3d"]
        rest = np.setdiff1d(np.arange(len(frames)), oi)
        row["mpjpe_m_calibrated_on_own_frames"] = {"frames": oi, "mpjpe_m": round(mpjpe(po, cam), 4),
                                                   "mpjpe_m_unlabelled_frames": round(mpjpe(po[rest], cam[rest]), 4)}  # fmt: skip
        out["clips"][label] = row
        print(label, row, file=sys.stderr, flush=True)
    # more clips, headline figures only: how far the two above generalise
    out["more_clips"] = {}
    for label, path in {"16_11_walk_veer_left": CMU / "bvh/16_11.bvh", "35_05_walk": CMU / "asfamc/35/35_05.amc"}.items():
        dist, _, frames, truth, cam, body = _film(path, a.frames)
        fovy, robot = float(truth["fovy"]), robots["hoap2"]
        res = track(frames, suit, body=body, fovy=fovy, robot=robot)
        rf = track(frames, suit, body=body, fovy=fovy, robot=robot, floor=Floor.from_truth(truth))
        q, qb = (robot_trajectory(res, robot, 30.0, which=w).positions for w in ("path", "best"))
        out["more_clips"][label] = {
            "frames": len(frames), "camera_distance_m": dist, "lost_frames": len(res["lost"]),
            "mpjpe_m": round(mpjpe(res["poses3d"], cam), 4), "mpjpe_m_with_floor": round(mpjpe(rf["poses3d"], cam), 4),
            "mpjpe_true_2d_m": _true_2d_mpjpe(truth, cam, body),
            "mpjpe_m_full_resolution_maps": round(mpjpe(track(frames, suit, body=body, fovy=fovy, robot=robot, downsample=1)["poses3d"], cam), 4),
            "fps_tracking_only": round(len(frames) / res["wall_s"], 1),
            "hoap2_joint_limit_violations": robot.limit_violations(q),
            "hoap2_smoothness_rad": _step(q), "hoap2_smoothness_rad_best_candidate": _step(qb),
        }  # fmt: skip
        print(label, out["more_clips"][label], file=sys.stderr, flush=True)
    emit(out, a.out)


if __name__ == "__main__":
    main()
