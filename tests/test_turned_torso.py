"""A torso turned from the image plane (issue 27): which side is nearer (Detector.near_side), how far it is
turned (the hip line's foreshortening), and the lift that puts the hips and shoulders out of the plane."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.errors import InvalidArgument
from lfdkit.motion.ops import resample
from lfdkit.motion.synth import synth
from lfdkit.systems.monocular import TrackerConfig, lift_sequence, mpjpe, truth_in_camera
from lfdkit.vision import SuitRenderer, calibrate
from lfdkit.vision.detect import Detector
from lfdkit.vision.lift import BodyProportions, lift, turn_torso
from lfdkit.vision.render import TRACKED, Camera, focal_px

NAMES = TRACKED + ["pelvis"]
TORSO = ("l_hip", "r_hip", "l_shoulder", "r_shoulder")


def _filmed(azimuth: float, seconds: float = 2.0):
    """Procedural performer 3's walk filmed from ``azimuth`` degrees (> 0: from its left)."""
    m = resample(synth("walk", 3, duration=seconds), 30.0)
    return SuitRenderer(m, camera=Camera(azimuth=azimuth), size=(320, 240), seed=0)


def _relative(P: np.ndarray) -> np.ndarray:
    return P - P[..., -1:, :]


@pytest.mark.parametrize("azimuth", [60.0, -60.0])
def test_near_side_names_the_side_toward_the_camera(azimuth):
    """Filmed from its left the left limbs show more (the torso hides the right ones), and the reverse."""
    r = _filmed(azimuth)
    frames, labels = r.render(labels=True)
    suit = calibrate(frames[:3], labels[:3])
    det = Detector(suit)
    side = np.array([det.near_side(det.part_maps(f)) for f in frames])
    assert np.all(np.abs(side) <= 1.0)
    assert np.sign(np.median(side)) == np.sign(azimuth)
    assert np.mean(np.sign(side) == np.sign(azimuth)) > 0.8


def test_near_side_is_nan_without_limbs():
    r = _filmed(0.0, 0.5)
    frames, labels = r.render(labels=True)
    det = Detector(calibrate(frames[:1], labels[:1]))
    empty = np.zeros_like(frames[0])
    assert np.isnan(det.near_side(det.part_maps(empty)))


def test_turn_torso_puts_a_turned_torso_where_it_is():
    """From the true projections of a body filmed 50 degrees from its left: with the true turn the hips and
    shoulders land near their true places (relative to the pelvis); the image plane puts them a few
    centimetres out in depth, the mirrored turn further still."""
    r = _filmed(50.0, 1.0)
    tr = r.truth()
    T = truth_in_camera(tr)
    body = BodyProportions.from_points(T, NAMES)
    f = focal_px(r.camera.fovy, 240)
    j = [NAMES.index(n) for n in TORSO]
    h = T[:, NAMES.index("l_hip")] - T[:, NAMES.index("r_hip")]
    sine = h[:, 2] / np.linalg.norm(h, axis=1)  # > 0: the left hip nearer (z toward the camera)
    assert np.all(sine > 0.5)
    err = {"true": [], "plane": [], "mirrored": []}
    for t in range(len(T)):
        for key, turn in (("true", sine[t]), ("plane", 0.0), ("mirrored", -sine[t])):
            P = lift(tr["joints2d"][t], TRACKED, body, f, (160, 120), turn=turn)[0]
            err[key].append(np.linalg.norm(_relative(P)[j] - _relative(T[t])[j], axis=1).mean())
    e = {k: float(np.mean(v)) for k, v in err.items()}
    assert e["true"] < 0.3 * e["plane"], e
    assert e["plane"] < e["mirrored"], e
    assert e["true"] < 0.02, e


def test_turn_torso_moves_only_the_hips_and_shoulders():
    r = _filmed(50.0, 0.5)
    tr = r.truth()
    body = BodyProportions.from_points(truth_in_camera(tr), NAMES)
    from lfdkit.vision.lift import _torso_plane

    rays, P, j = _torso_plane(tr["joints2d"][0], TRACKED, body, focal_px(r.camera.fovy, 240), (160, 120))
    Q = P.copy()
    turn_torso(rays, Q, j, body, 0.6)
    moved = [n for n in NAMES if not np.allclose(Q[j[n]], P[j[n]])]
    assert sorted(moved) == sorted(TORSO)
    for n in TORSO:  # still on their pixels' rays
        assert np.allclose(np.cross(Q[j[n]], rays[j[n]]), 0.0, atol=1e-9)
    assert Q[j["l_hip"], 2] > P[j["l_hip"], 2] and Q[j["r_hip"], 2] < P[j["r_hip"], 2]  # the left nearer


def _turning_sequence():
    """A body square on to the camera for a second, then filmed from 60 degrees to its left (true 2-D
    joints, camera-frame truth, body, focal length)."""
    parts = [_filmed(a, 1.0) for a in (0.0, 60.0)]
    truths = [r.truth() for r in parts]
    T = np.concatenate([truth_in_camera(t) for t in truths])
    s = [j[None].astype(float) for t in truths for j in t["joints2d"]]
    return T, s, BodyProportions.from_points(T, NAMES), focal_px(parts[0].camera.fovy, 240), len(truths[0]["joints2d"])


def test_lift_sequence_turns_the_torso_where_the_body_turns():
    T, s, body, f, n0 = _turning_sequence()
    side = np.r_[np.zeros(n0), np.ones(len(T) - n0)]  # the left side nearer in the second half
    kw = dict(smooth3d=0.0)
    flat = lift_sequence([c.copy() for c in s], body, f, (160, 120), near_side=side, turn_torso=None, **kw)
    turned = lift_sequence([c.copy() for c in s], body, f, (160, 120), near_side=side, turn_torso=0.9, **kw)
    assert np.all(flat["turn"] == 0)
    assert np.all(turned["turn"][: n0 - 5] == 0)  # square on: left in the plane
    assert np.mean(turned["turn"][n0 + 5 :] > 0.5) > 0.9  # sin(60 deg) = 0.87
    late = slice(n0 + 5, None)
    assert mpjpe(turned["poses3d"][late], T[late]) < 0.8 * mpjpe(flat["poses3d"][late], T[late])
    unknown = lift_sequence([c.copy() for c in s], body, f, (160, 120), near_side=np.zeros(len(T)), **kw)
    assert np.all(unknown["turn"] == 0)  # no side known: no turn
    assert np.allclose(unknown["poses3d"], flat["poses3d"], equal_nan=True)
    weak = lift_sequence([c.copy() for c in s], body, f, (160, 120), near_side=0.05 * side, turn_side=0.1, **kw)
    assert np.all(weak["turn"] == 0)  # the far side's limbs barely hidden: not taken for a turn
    right = lift_sequence([c.copy() for c in s], body, f, (160, 120), near_side=-side, **kw)
    assert np.all(right["turn"] <= 0) and np.mean(right["turn"][n0 + 5 :] < -0.5) > 0.9  # the other side nearer


def test_a_few_misplaced_necks_are_not_a_turn():
    """Square on throughout, with the neck put a third of the torso lower in 3 frames (as a raised hand can
    pull its map): the hip line looks wide for those frames, and neither they nor the rest are turned."""
    r = _filmed(0.0, 2.0)
    tr = r.truth()
    T = truth_in_camera(tr)
    s = [j[None].astype(float) for j in tr["joints2d"]]
    n, lh, rh = (TRACKED.index(k) for k in ("neck", "l_hip", "r_hip"))
    for t in (20, 21, 22):
        mid = 0.5 * (s[t][0, lh] + s[t][0, rh])
        s[t][0, n] = mid + 0.67 * (s[t][0, n] - mid)
    res = lift_sequence(s, BodyProportions.from_points(T, NAMES), focal_px(r.camera.fovy, 240), (160, 120),
                        near_side=np.full(len(T), 0.3), smooth3d=0.0)  # fmt: skip
    assert np.all(res["turn"] == 0)


def test_bad_near_side_and_turn_settings_are_refused():
    T, s, body, f, _ = _turning_sequence()
    with pytest.raises(InvalidArgument, match="near_side"):
        lift_sequence(s, body, f, (160, 120), near_side=np.zeros(3))
    for bad in (0.0, 1.5, -0.2):
        with pytest.raises(InvalidArgument, match="turn_torso"):
            TrackerConfig(turn_torso=bad)
    for bad in (-0.1, 1.0):
        with pytest.raises(InvalidArgument, match="turn_side"):
            TrackerConfig(turn_side=bad)
    assert TrackerConfig.paper().turn_torso is None


def test_track_turns_a_performer_who_turns_from_the_camera():
    """Through the detector: a second square on, a second filmed from 60 degrees to the performer's left.
    The tracker turns the torso in the second half, left side nearer, and its shoulders' depths are nearer
    the truth than with the torso kept in the image plane."""
    from lfdkit.systems.monocular import track

    parts = [_filmed(a, 1.0) for a in (0.0, 60.0)]
    renders = [r.render(labels=True) for r in parts]
    frames = np.concatenate([f for f, _ in renders])
    suit = calibrate(renders[0][0][:2], renders[0][1][:2])
    T = np.concatenate([truth_in_camera(r.truth()) for r in parts])
    body = BodyProportions.from_points(T, NAMES)
    turned = track(frames, suit, body=body, fovy=parts[0].camera.fovy)
    flat = track(frames, suit, body=body, fovy=parts[0].camera.fovy, turn_torso=None)
    n0 = len(renders[0][0])
    assert np.all(flat.turn == 0)
    # the cut from square on to 60 degrees is instant: the filters spread it over a few frames either side
    assert np.mean(turned.turn[n0 + 8 :] > 0.3) > 0.8 and np.all(turned.turn[: n0 - 8] == 0)
    sh = [NAMES.index("l_shoulder"), NAMES.index("r_shoulder")]
    late = slice(n0 + 8, None)

    def depth_error(res) -> float:
        return float(np.nanmean(np.abs(_relative(res.poses3d)[late][:, sh, 2] - _relative(T)[late][:, sh, 2])))

    assert depth_error(turned) < 0.6 * depth_error(flat)
