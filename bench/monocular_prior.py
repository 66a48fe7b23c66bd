"""Issue 27: the learned 3-D pose prior (``lfdkit.vision.pose_prior``) judged leave-one-subject-out on every
shared CMU clip (the ASF/AMC subjects' walks, the BVH wave 141_16 and walk 16_11).

Per clip, as ``bench/monocular_clips.py`` films it (320 x 240, the camera distance that keeps the body in
view, the suit calibrated on the performer's own frames: the paper's protocol): the 2-D candidates are
detected once, then lifted (HOAP-2 arm commands, the path over them) with
- **current**: no prior, no 3-D smoothing (the tracker before this bench); also no prior with the fold's
  3-D smoothing (what the smoothing alone gives),
- **held out**: a prior fitted on every subject but the clip's, with the settings (prior on / off and its
  arm weight, the 3-D smoothing) chosen by an inner leave-one-subject-out over the training subjects only
  (each inner prior fitted without the inner subject either): the held-out subject tunes nothing. The
  settings also choose whether the torso turns from the image plane (``TrackerConfig.turn_torso``: off or
  the cosine below which it turns, with ``turn_side``, the near side's strength it needs), and the held-out
  figure is also given with the torso kept in the plane. Then, with those settings, the same inner folds
  choose (a second stage, jointly) how little evidence marks an arm joint hidden behind the body
  (``TrackerConfig.hidden_evidence``: off or one of :data:`HIDDEN`; bridged over time,
  ``lfdkit.vision.lift.bridge_hidden``) and how strongly the suit's joint offsets, measured on the
  performer's calibration frames, are shrunk toward the offsets of the other subjects (``video calibrate
  --offset-prior``, with :data:`SCALES`; the prior is every frame of the training subjects' clips,
  ``lfdkit.vision.offset_prior.clip_offsets``, never the tested subject's); the held-out figure is also
  given with the hidden joints left at their map peaks and with the performer's own offsets only.
MPJPE (m) with the body from the truth (as ``--truth``) and with the body a user calibrates (ratios from
the clicked joints, scale from the height: span / 0.9, as ``bench/monocular_clips.py``), end-to-end fps
(detection, the fastest of ``TIMING_REPEATS`` passes, + lift, one process), joint-limit violations of the commands, the settings chosen per fold.
Also: the lift alone on the true 2-D joints (no detection error), without and with the fold's prior: what
the 2-D detection costs. And the procedural prior (``lfdkit.vision.pose_prior.procedural_prior``) on the same clips with the
chosen settings of each fold, to show how far a prior of procedural performers carries to real people.

Usage: ``python bench/monocular_prior.py [--out FILE] [--clips N] [--calib-frames N]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, HEAD_ANKLE_PER_STATURE, emit, head_ankle_span, machine, need, shared_clips  # noqa: E402

WEIGHTS = (None, 0.0, 0.1, 0.3, 1.0, 3.0)  # None: no prior; else the prior with that arm weight
# None: the torso in the image plane; else (TrackerConfig.turn_torso, turn_side)
TURNS = (None, *((c, s) for c in (0.7, 0.8, 0.9) for s in (0.0, 0.1, 0.15)))
SIGMAS = (0.0, 1.0, 2.0, 3.0, 4.0)
#: None: every joint at its map peak; else the evidence below which an arm joint is hidden and bridged (the
#: second stage of the inner selection, with the first stage's settings)
HIDDEN = (None, 0.005, 0.01, 0.02, 0.04)
#: the offset prior's scale (``lfdkit.vision.offset_prior.shrink_offsets``; 0: the performer's own offsets only)
SCALES = (0.0, 0.25, 0.5, 1.0, 2.0)
TIMING_REPEATS = 3  # detection passes per clip; its fps is the fastest
NAMES: list[str] = []


def _prepare(label: str, motion: Path, asf: Path | None, calib_frames: int) -> dict:
    """Render, calibrate and detect one clip once; its truth, bodies and 30 Hz joints for the priors."""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import at_rate
    from lfdkit.systems.monocular import detect_frames, truth_in_camera
    from lfdkit.vision import calibrate
    from lfdkit.vision.lift import BodyProportions, torso_from_stature
    from lfdkit.vision.offset_prior import clip_offsets
    from lfdkit.vision.pose_prior import motion_joints
    from lfdkit.vision.render import TRACKED, framing_renderer

    names = TRACKED + ["pelvis"]
    m = at_rate(load_motion(motion, asf=asf), 30.0, rel_tol=1e-6)
    r = framing_renderer(m, size=(320, 240), seed=0)  # as `video render --distance auto`
    truth, dist = r.truth(), r.camera.distance
    frames, _ = r.render()
    idx, f0, lab = r.calibration_frames(calib_frames)  # among CALIB_CANDIDATES, as `video render --calib-out`
    suit = calibrate(f0, lab, joints2d=truth["joints2d"][idx], joint_names=TRACKED)
    detect_s = np.inf
    for _ in range(TIMING_REPEATS):  # the best of a few passes: the machines are noisy (identical results)
        t0 = time.perf_counter()
        det = detect_frames(frames, suit)
        samples = det.placed(suit.offsets)  # as detect_sequence
        detect_s = min(detect_s, time.perf_counter() - t0)
    cam = truth_in_camera(truth)
    height = head_ankle_span(truth["joints3d"], TRACKED) / HEAD_ANKLE_PER_STATURE
    user = BodyProportions(torso_from_stature(height), suit.body_ratios)
    true2d = [truth["joints2d"][t][None].astype(float) for t in range(len(frames))]
    return {"label": label, "samples": samples, "true2d": true2d, "lost": det.lost, "near_side": det.near_side,
            "evidence": det.evidence, "detections": det, "own_offsets": suit.offsets, "offset_frames": suit.offset_frames,
            "clip_offsets": clip_offsets(det.peaks, truth["joints2d"], TRACKED), "detect_s": detect_s, "frames": len(frames),
            "cam": cam, "fovy": float(truth["fovy"]), "truth_body": BodyProportions.from_points(cam, names),
            "user_body": user, "joints": motion_joints(m, names), "distance": dist}  # fmt: skip


def _lift(
    clip: dict, prior, weight: float | None, body_key: str = "truth_body", samples: str | list = "samples",
    turn: tuple[float, float] | None = None, hidden: float | None = None,
) -> tuple[dict, float]:
    from lfdkit.robots import load_robot
    from lfdkit.systems.monocular import lift_sequence
    from lfdkit.vision.render import focal_px

    t0 = time.perf_counter()
    cands = clip[samples] if isinstance(samples, str) else samples
    res = lift_sequence([None if c is None else c.copy() for c in cands], clip[body_key],
                        focal_px(clip["fovy"], 240), (160.0, 120.0), robot=load_robot("hoap2"),
                        prior=prior if weight is not None else None, prior_weight=weight or 0.0, smooth3d=0.0,
                        near_side=clip["near_side"],  # the image's cue, also beside the true 2-D joints
                        evidence=clip["evidence"], hidden_evidence=None if samples == "true2d" else hidden,  # fmt: skip
                        turn_torso=None if turn is None else turn[0], turn_side=0.0 if turn is None else turn[1])  # fmt: skip
    return res, time.perf_counter() - t0


def _smoothed(res: dict, sigma: float) -> tuple[np.ndarray, np.ndarray | None]:
    from lfdkit.systems.monocular import smooth_chosen

    P = res["poses3d"].copy()
    q = None if res.get("arm_commands") is None else res["arm_commands"].copy()
    ok = [t for t in range(len(P)) if np.isfinite(P[t]).all()]
    if sigma > 0:
        smooth_chosen([P], [q], ok, sigma)
    return P, q


def _grid(clip: dict, prior) -> np.ndarray:
    """MPJPE (len(WEIGHTS), len(TURNS), len(SIGMAS)) of one clip, body from the truth."""
    from lfdkit.metrics import mpjpe

    out = np.zeros((len(WEIGHTS), len(TURNS), len(SIGMAS)))
    for a, w in enumerate(WEIGHTS):
        for c, turn in enumerate(TURNS):
            res, _ = _lift(clip, prior, w, turn=turn)
            for b, s in enumerate(SIGMAS):
                out[a, c, b] = mpjpe(_smoothed(res, s)[0], clip["cam"])
    return out


def _fit(clips: dict, exclude: set[str]):
    from lfdkit.vision.pose_prior import PosePrior

    return PosePrior.fit([c["joints"] for c in clips.values() if c["subject"] not in exclude], NAMES,
                         sources=sorted({c["subject"] for c in clips.values() if c["subject"] not in exclude}))  # fmt: skip


def _inner_job(args: tuple) -> tuple[str, str, np.ndarray]:
    clips, outer, inner = args
    prior = _fit(clips, {outer, inner})
    g = sum(_grid(c, prior) for c in clips.values() if c["subject"] == inner)
    n = sum(c["subject"] == inner for c in clips.values())
    return outer, inner, g / n


def _offset_prior(clips: dict, exclude: set[str]):
    """The offset prior of every clip of the subjects not in ``exclude`` (as ``video offsets`` on them)."""
    from lfdkit.vision.offset_prior import mean_offsets

    return mean_offsets([c["clip_offsets"] for c in clips.values() if c["subject"] not in exclude])


def _placed(clip: dict, offset_prior, scale: float) -> list:
    """A clip's 2-D candidates with its own joint offsets shrunk (``scale``) toward ``offset_prior``'s (as
    ``video calibrate --offset-prior``)."""
    from lfdkit.vision.offset_prior import shrink_offsets

    return clip["detections"].placed(shrink_offsets(clip["own_offsets"], clip["offset_frames"], offset_prior, scale))


def _stage2_job(args: tuple) -> tuple[str, str, np.ndarray]:
    """The second stage of an inner fold: MPJPE (len(SCALES), len(HIDDEN)) of the inner subject with the
    first stage's settings (prior weight, turn, smoothing), each offset scale and hidden-joint threshold."""
    from lfdkit.metrics import mpjpe

    clips, outer, inner, (w, turn, sigma) = args
    prior, offsets = _fit(clips, {outer, inner}), _offset_prior(clips, {outer, inner})
    mine = [c for c in clips.values() if c["subject"] == inner]
    g = np.zeros((len(SCALES), len(HIDDEN)))
    for c in mine:
        for a, k in enumerate(SCALES):
            cands = _placed(c, offsets, k)
            for b, h in enumerate(HIDDEN):
                g[a, b] += mpjpe(_smoothed(_lift(c, prior, w, samples=cands, turn=turn, hidden=h)[0], sigma)[0], c["cam"])
    return outer, inner, g / len(mine)


def _chosen(fold: dict) -> tuple:
    """A fold's settings as (prior_weight, turn_torso, turn_side, smooth3d, hidden_evidence, offset_scale)."""
    return (fold["prior_weight"], fold["turn_torso"], fold["turn_side"], fold["smooth3d"], fold["hidden_evidence"],
            fold["offset_scale"])  # fmt: skip


def _violations(q: np.ndarray | None, robot) -> int:
    if q is None:
        return 0
    from lfdkit.robots.arm_commands import arm_limits, arm_solvers, limit_excess

    ok = np.isfinite(q).all(axis=1)
    return int((limit_excess(q[ok], *arm_limits(arm_solvers(robot))) > 1e-9).sum())


def main() -> None:
    global NAMES
    ap = argparse.ArgumentParser()
    ap.add_argument("--out")
    ap.add_argument("--clips", type=int, help="only the first N clips (a quick look)")
    ap.add_argument("--workers", type=int, default=2, help="processes for the inner selection")
    ap.add_argument("--calib-frames", type=int, default=None, metavar="N",
                    help="frames the suit is calibrated on (default: the library's, as `video render --calib-out`)")
    a = ap.parse_args()
    need(CMU)
    from lfdkit.metrics import mpjpe
    from lfdkit.robots import load_robot
    from lfdkit.vision.calibrate import CALIB_FRAMES
    from lfdkit.vision.pose_prior import procedural_prior
    from lfdkit.vision.render import TRACKED

    NAMES = TRACKED + ["pelvis"]
    calib_frames = CALIB_FRAMES if a.calib_frames is None else a.calib_frames
    robot = load_robot("hoap2")
    listed = shared_clips()[: a.clips] if a.clips else shared_clips()
    clips = {}
    for label, motion, asf, subject in listed:
        clips[label] = {**_prepare(label, motion, asf, calib_frames), "subject": subject}
        print(label, "detected", file=sys.stderr, flush=True)
    subjects = sorted({c["subject"] for c in clips.values()})
    if len(subjects) < 3:  # an inner fold leaves two subjects out of the prior
        raise SystemExit(f"the nested leave-one-subject-out needs clips of >= 3 subjects, got {len(subjects)}")
    jobs = [(clips, s, u) for s in subjects for u in subjects if u != s]
    inner: dict[str, list[np.ndarray]] = {s: [] for s in subjects}
    with ProcessPoolExecutor(a.workers) as ex:
        for s, _u, g in ex.map(_inner_job, jobs):
            inner[s].append(g)
    first = {}
    for s in subjects:
        g = np.mean(inner[s], axis=0)  # the mean over the training subjects (each subject one vote)
        wa, tc, sb = np.unravel_index(int(np.argmin(g)), g.shape)
        first[s] = (g, (wa, tc, sb), (WEIGHTS[wa], TURNS[tc], SIGMAS[sb]))
    stage2: dict[str, list[np.ndarray]] = {s: [] for s in subjects}
    with ProcessPoolExecutor(a.workers) as ex:  # the second stage: hidden joints and offsets, the first's settings
        for s, _u, g in ex.map(_stage2_job, [(clips, s, u, first[s][2]) for s, u in ((j[1], j[2]) for j in jobs)]):
            stage2[s].append(g)
    builtin = procedural_prior()
    rows, folds = {}, {}
    for s in subjects:
        g, (wa, tc, sb), (w, turn, sigma) = first[s]
        g2 = np.mean(stage2[s], axis=0)
        ka, hb = np.unravel_index(int(np.argmin(g2)), g2.shape)
        k, hid = SCALES[ka], HIDDEN[hb]
        folds[s] = {"prior": w is not None, "prior_weight": w, "turn_torso": None if turn is None else turn[0],
                    "turn_side": None if turn is None else turn[1], "smooth3d": sigma, "hidden_evidence": hid,
                    "offset_scale": k, "inner_mpjpe_m": round(float(g2[ka, hb]), 4),
                    "inner_current_m": round(float(g[0, 0, 0]), 4), "inner_no_turn_m": round(float(g[wa, 0, sb]), 4),
                    "inner_no_hidden_m": round(float(g2[ka, 0]), 4),
                    "inner_own_offsets_m": round(float(g2[0, hb]), 4)}  # fmt: skip
        prior, offsets = _fit(clips, {s}), _offset_prior(clips, {s})
        for label, c in clips.items():
            if c["subject"] != s:
                continue
            cands = _placed(c, offsets, k)  # the offsets shrunk toward the other subjects'
            cur, _ = _lift(c, None, None)
            res, lift_s = _lift(c, prior, w, samples=cands, turn=turn, hidden=hid)
            P, q = _smoothed(res, sigma)
            nres, _ = _lift(c, prior, w, samples=cands, hidden=hid)  # the fold's settings, the torso in the image plane
            hres, _ = _lift(c, prior, w, samples=cands, turn=turn)  # ... the hidden joints at their peaks
            ores, _ = _lift(c, prior, w, turn=turn, hidden=hid)  # ... the performer's own offsets only
            ures, _ = _lift(c, prior, w, "user_body", samples=cands, turn=turn, hidden=hid)
            uP, _ = _smoothed(ures, sigma)
            cres, _ = _lift(c, None, None, "user_body")
            bres, _ = _lift(c, builtin, w if w is not None else 3.0, samples=cands, turn=turn, hidden=hid)
            t0res, _ = _lift(c, None, None, samples="true2d")
            tres, _ = _lift(c, prior, w, samples="true2d", turn=turn)
            rows[label] = {
                "subject": s, "frames": c["frames"], "camera_distance_m": c["distance"],
                "mpjpe_m_current": round(mpjpe(cur["poses3d"], c["cam"]), 4),
                "mpjpe_m_held_out_prior": round(mpjpe(P, c["cam"]), 4),
                "mpjpe_m_no_prior_fold_smoothing": round(mpjpe(_smoothed(cur, sigma)[0], c["cam"]), 4),
                "mpjpe_m_held_out_prior_no_turn": round(mpjpe(_smoothed(nres, sigma)[0], c["cam"]), 4),
                "mpjpe_m_held_out_prior_no_hidden": round(mpjpe(_smoothed(hres, sigma)[0], c["cam"]), 4),
                "mpjpe_m_held_out_prior_own_offsets": round(mpjpe(_smoothed(ores, sigma)[0], c["cam"]), 4),
                "hidden_joint_frames": int(res["hidden"].sum()),
                "mpjpe_m_current_user_body": round(mpjpe(cres["poses3d"], c["cam"]), 4),
                "mpjpe_m_held_out_prior_user_body": round(mpjpe(uP, c["cam"]), 4),
                "mpjpe_m_procedural_prior": round(mpjpe(_smoothed(bres, sigma)[0], c["cam"]), 4),
                # the lift alone: the true 2-D joints (no detection error), without / with the fold's prior
                "mpjpe_m_true_2d_current": round(mpjpe(t0res["poses3d"], c["cam"]), 4),
                "mpjpe_m_true_2d_held_out_prior": round(mpjpe(_smoothed(tres, sigma)[0], c["cam"]), 4),
                "fps": round(c["frames"] / (c["detect_s"] + lift_s), 1),
                "detect_fps": round(c["frames"] / c["detect_s"], 1),
                "lift_ms_per_frame": round(1000 * lift_s / c["frames"], 2),
                "joint_limit_violations": _violations(q, robot),
                "prior_frames": int(sum(len(x["joints"]) for x in clips.values() if x["subject"] != s)),
            }  # fmt: skip
            print(label, rows[label], file=sys.stderr, flush=True)

    def stat(key: str) -> dict:
        v = {k: r[key] for k, r in rows.items()}
        worst = max(v, key=v.get)
        return {"mean": round(float(np.mean(list(v.values()))), 4), "worst": v[worst], "worst_clip": worst}

    per_subject = {}
    for s in subjects:
        v = [r["mpjpe_m_held_out_prior"] for r in rows.values() if r["subject"] == s]
        per_subject[s] = round(float(np.mean(v)), 4)
    worst_subject = max(per_subject, key=per_subject.get)
    summary = {
        "clips": len(rows), "subjects": len(subjects),
        **{k: stat(k) for k in ("mpjpe_m_current", "mpjpe_m_held_out_prior", "mpjpe_m_no_prior_fold_smoothing",
                                "mpjpe_m_held_out_prior_no_turn", "mpjpe_m_held_out_prior_no_hidden",
                                "mpjpe_m_held_out_prior_own_offsets",
                                "mpjpe_m_current_user_body",
                                "mpjpe_m_held_out_prior_user_body", "mpjpe_m_procedural_prior",
                                "mpjpe_m_true_2d_current", "mpjpe_m_true_2d_held_out_prior")},
        "worst_subject": {"subject": worst_subject, "mpjpe_m": per_subject[worst_subject]},
        "wave_141_16": rows.get("141_16", {}).get("mpjpe_m_held_out_prior"),
        "fps_min": min(r["fps"] for r in rows.values()),
        "joint_limit_violations": sum(r["joint_limit_violations"] for r in rows.values()),
        "chosen_settings": {f"{k}": sum(1 for f in folds.values() if _chosen(f) == k)
                            for k in sorted({_chosen(f) for f in folds.values()}, key=str)},
    }  # fmt: skip
    emit({"benchmark": "monocular_prior", "machine": machine(),
          "protocol": "leave one subject out over the shared CMU clips; settings by an inner leave-one-subject-out "
                      "over the training subjects; HOAP-2 arm commands; 320 x 240",
          "calibration_frames": calib_frames, "timing_repeats": TIMING_REPEATS,
          "grid": {"prior_weight": list(WEIGHTS), "turn_torso_and_side": list(TURNS), "smooth3d": list(SIGMAS),
                   "hidden_evidence": list(HIDDEN), "offset_scale": list(SCALES)},
          "chosen_settings_key": "(prior_weight, turn_torso, turn_side, smooth3d, hidden_evidence, offset_scale)",
          "summary": summary, "per_subject_mpjpe_m": per_subject, "folds": folds,
          "goal": {"mpjpe_m_mean": 0.05, "mpjpe_m_worst_subject": 0.07, "wave_m": 0.05, "fps": 60},
          "clips": rows}, a.out)  # fmt: skip


if __name__ == "__main__":
    main()
