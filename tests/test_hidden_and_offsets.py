"""Issue 27: arm joints hidden behind the body bridged over time, and the suit's joint offsets shrunk toward
other performers' (:mod:`lfdkit.vision.offset_prior`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfdkit.errors import DataError, FormatError, InvalidArgument
from lfdkit.motion.ops import resample
from lfdkit.motion.synth import synth
from lfdkit.vision import Detector, SuitModel, calibrate
from lfdkit.vision.render import TRACKED
from tests import test_vision

rendered = test_vision.rendered  # the vision tests' fixture: a procedural wave filmed in the suit

BASE = {"head": (160, 40), "neck": (160, 60), "l_shoulder": (175, 62), "r_shoulder": (145, 62),
        "l_elbow": (180, 80), "r_elbow": (140, 80), "l_wrist": (182, 98), "r_wrist": (138, 98),
        "l_hip": (168, 110), "r_hip": (152, 110), "l_knee": (169, 140), "r_knee": (151, 140),
        "l_ankle": (170, 170), "r_ankle": (150, 170)}  # fmt: skip


def _walking_body(T: int = 20) -> np.ndarray:
    """2-D poses (T, J, 2) px: the body walking right 2 px per frame, its left wrist swinging linearly
    relative to the hips."""
    P = np.array([[BASE[n] for n in TRACKED]], float).repeat(T, 0)
    P[..., 0] += 2.0 * np.arange(T)[:, None]
    P[:, TRACKED.index("l_wrist"), 1] += 0.5 * np.arange(T)
    return P


def test_bridge_hidden_interpolates_relative_to_the_hips():
    """Hidden frames (noise where the joint is) go back onto the line between the seen frames, relative to the
    moving hips; every candidate of a frame moves with its peak; the ends hold; out of view stays NaN."""
    from lfdkit.vision.lift import bridge_hidden

    P = _walking_body()
    w = TRACKED.index("l_wrist")
    noisy = P.copy()
    rng = np.random.default_rng(1)
    noisy[5:9, w] += rng.normal(0, 30, (4, 2))  # the map's peak on noise behind the torso
    noisy[17:, w] += 25.0  # hidden to the end: held at the last seen relative position
    hidden = np.zeros(P.shape[:2], bool)
    hidden[5:9, w] = hidden[17:, w] = True
    samples = [np.stack([p, p + 1.0]) for p in noisy]  # two candidates per frame, one pixel apart
    samples[2] = None  # a lost frame in between is skipped
    done = bridge_hidden(samples, hidden)
    assert done[:, w].tolist() == hidden[:, w].tolist() and done.sum() == hidden.sum()
    for t in range(5, 9):  # linear in the hips' frame: exactly the true line (constant torso length)
        np.testing.assert_allclose(samples[t][0, w], P[t, w], atol=1e-9)
        np.testing.assert_allclose(samples[t][1, w] - samples[t][0, w], [1.0, 1.0], atol=1e-9)
    rel16 = P[16, w] - 0.5 * (P[16, TRACKED.index("l_hip")] + P[16, TRACKED.index("r_hip")])
    for t in range(17, 20):
        hips = 0.5 * (P[t, TRACKED.index("l_hip")] + P[t, TRACKED.index("r_hip")])
        np.testing.assert_allclose(samples[t][0, w], hips + rel16, atol=1e-9)
    np.testing.assert_array_equal(samples[4][0], noisy[4])  # seen frames and joints untouched
    # never seen: its peaks stay; out of view (NaN): stays NaN and is not counted
    s2 = [p[None].copy() for p in noisy]
    s2[3][0, w] = np.nan
    every = np.zeros_like(hidden)
    every[:, w] = True
    every[:, TRACKED.index("r_wrist")] = np.arange(len(P)) == 3
    out = bridge_hidden(s2, every)
    assert not out[:, w].any() and np.isnan(s2[3][0, w]).all()
    np.testing.assert_array_equal(s2[10][0], noisy[10])
    with pytest.raises(InvalidArgument, match="hidden must be"):
        bridge_hidden(s2, every[:5])


def test_evidence_is_low_where_a_part_is_missing(rendered):
    """The evidence of a joint is the peak of its two parts' product before normalising: well above the default
    threshold (0.02) where both are seen, 0 when one part is gone (its map then peaks on nothing)."""
    r, frames, labels, truth = rendered
    det = Detector(calibrate(frames[0], labels[0]))
    parts = det.part_maps(frames[1])
    ev = det.joint_maps(parts).evidence
    assert set(ev) == {"neck", "l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist", "l_hip", "r_hip"}
    assert min(ev.values()) > 0.03 and max(ev.values()) <= 1.0
    gone = parts.copy()
    gone[det.index["l_forearm"]] = 0.0
    ev2 = det.joint_maps(gone).evidence
    assert ev2["l_elbow"] < 1e-6 and ev2["l_wrist"] < 1e-6 and ev2["r_elbow"] == pytest.approx(ev["r_elbow"])


def test_lift_sequence_bridges_hidden_arm_joints_only():
    from lfdkit.systems.monocular import TrackerConfig, lift_sequence
    from lfdkit.vision.lift import BodyProportions

    P = _walking_body()
    w, h = TRACKED.index("l_wrist"), TRACKED.index("l_hip")
    noisy = P.copy()
    noisy[6:9, w] += 30.0
    noisy[6:9, h] += 0.0
    ev = np.full(P.shape[:2], 0.2)
    ev[6:9, w] = 0.001
    ev[6:9, h] = 0.001  # a hip is never bridged: the torso's joints define the frame
    kw = dict(smooth=0.0, smooth3d=0.0)
    out = lift_sequence([p[None] for p in noisy], BodyProportions(), 290.0, (160.0, 120.0), evidence=ev, **kw)
    assert out["hidden"][:, w].tolist() == [False] * 6 + [True] * 3 + [False] * 11 and out["hidden"].sum() == 3
    np.testing.assert_allclose(out["poses2d"][6:9, w], P[6:9, w], atol=1e-9)
    off = lift_sequence([p[None] for p in noisy], BodyProportions(), 290.0, (160.0, 120.0), evidence=ev,
                        hidden_evidence=None, **kw)  # fmt: skip
    assert not off["hidden"].any()
    np.testing.assert_allclose(off["poses2d"][6:9, w], noisy[6:9, w])
    assert TrackerConfig.paper().hidden_evidence is None
    with pytest.raises(InvalidArgument, match="evidence"):
        lift_sequence([p[None] for p in noisy], BodyProportions(), 290.0, (160.0, 120.0), evidence=ev[:5])
    with pytest.raises(InvalidArgument, match="hidden_evidence"):
        TrackerConfig(hidden_evidence=1.5)


def test_detections_placed_are_detect_sequence(rendered):
    """detect_sequence = detect_frames placed with the suit's offsets; bent elbows keep their crossing."""
    from lfdkit.systems.monocular import Detections, detect_frames, detect_sequence

    r, frames, labels, truth = rendered
    suit = calibrate(frames[[0, 2]], labels[[0, 2]], joints2d=truth["joints2d"][[0, 40]])
    d = detect_frames(frames, suit)
    samples, lost, side, ev = detect_sequence(frames, suit)
    assert lost == d.lost and np.array_equal(side, d.near_side, equal_nan=True) and ev.shape == (3, len(TRACKED))
    for a, b in zip(samples, d.placed(suit.offsets), strict=True):
        np.testing.assert_array_equal(a, b)
    # by hand: the offsets along the body's axes, the elbow at its crossing whatever its offset
    P = _walking_body(2)
    e = TRACKED.index("l_elbow")
    dd = Detections([P[:1].copy(), None], [{"l_elbow": np.array([1.0, 2.0])}, {}], [1], np.array([0.1, np.nan]),
                    np.zeros((2, len(TRACKED))))  # fmt: skip
    placed = dd.placed({"neck": (-0.5, 0.0), "l_elbow": (9.0, 9.0)})
    assert placed[1] is None
    n = TRACKED.index("neck")
    torso = np.linalg.norm(P[0, n] - 0.5 * (P[0, TRACKED.index("l_hip")] + P[0, TRACKED.index("r_hip")]))
    np.testing.assert_allclose(placed[0][0, n], P[0, n] + [0.0, 0.5 * torso], atol=1e-9)  # down the torso (y down)
    np.testing.assert_allclose(placed[0][0, e], [1.0, 2.0])


def test_offsets_from_peaks_recovers_known_offsets():
    from lfdkit.vision.detect import body_axes, offsets_from_peaks

    rng = np.random.default_rng(0)
    peaks = np.array([[BASE[n] for n in TRACKED]], float).repeat(5, 0) + rng.normal(0, 2, (5, len(TRACKED), 2))
    u, v, s = body_axes(peaks, TRACKED)
    ab = rng.normal(0, 0.1, (len(TRACKED), 2))
    J = peaks + s[:, None, None] * (ab[None, :, :1] * u[:, None] + ab[None, :, 1:] * v[:, None])
    J[1:3, TRACKED.index("r_knee")] = np.nan  # not clicked in two frames
    got = offsets_from_peaks(peaks, J, TRACKED)
    off, counts = got.mean, got.frames
    for k, name in enumerate(TRACKED):
        np.testing.assert_allclose(off[name], ab[k], atol=1e-9)
    assert counts["r_knee"] == 3 and counts["neck"] == 5
    with pytest.raises(DataError, match="do not match"):
        offsets_from_peaks(peaks, J[:2], TRACKED)


def test_shrink_offsets_by_hand():
    """w own + (1 - w) prior, w = tau^2 / (tau^2 + scale sigma^2 / n), per joint and axis."""
    from lfdkit.vision.offset_prior import OffsetPrior, shrink_offsets

    prior = OffsetPrior({"neck": (0.3, 0.0), "l_hip": (0.0, 0.1), "head": (0.2, 0.2)},
                        between={"neck": (0.01, 0.0), "l_hip": (0.02, 0.02), "head": (0.0, 0.0)},
                        within={"neck": (0.04, 0.01), "l_hip": (0.0, 0.04), "head": (0.0, 0.0)}, clips=3)  # fmt: skip
    own = {"neck": (0.1, 0.2), "l_hip": (0.0, 0.3), "r_hip": (0.5, 0.5)}
    out = shrink_offsets(own, {"neck": 4, "l_hip": 2, "r_hip": 4}, prior, 1.0)
    w = 0.01 / (0.01 + 0.04 / 4)  # neck a: half own; neck b: no spread between people -> the prior's
    np.testing.assert_allclose(out["neck"], (w * 0.1 + (1 - w) * 0.3, 0.0))
    wb = 0.02 / (0.02 + 0.04 / 2)  # l_hip a: frames never scatter -> the performer's own
    np.testing.assert_allclose(out["l_hip"], (0.0, wb * 0.3 + (1 - wb) * 0.1))
    assert out["r_hip"] == (0.5, 0.5) and out["head"] == (0.2, 0.2)  # the prior lacks it / the performer did not click it
    w2 = 0.01 / (0.01 + 2 * 0.04 / 4)  # a larger scale trusts the frames less
    assert shrink_offsets(own, {"neck": 4}, prior, 2.0)["neck"][0] == pytest.approx(w2 * 0.1 + (1 - w2) * 0.3)
    assert shrink_offsets(own, {}, prior, 0.0) == own and shrink_offsets(own, {}, None) == own
    with pytest.raises(InvalidArgument, match="scale"):
        shrink_offsets(own, {}, prior, -1.0)


def test_offset_prior_from_clips_and_files(tmp_path):
    from lfdkit.vision.detect import body_axes
    from lfdkit.vision.offset_prior import OffsetPrior, clip_offsets, mean_offsets

    # one clip's offsets by hand: the peaks moved by known amounts along the body's axes
    peaks = np.array([[BASE[n] for n in TRACKED]], float).repeat(4, 0)
    u, v, s = body_axes(peaks, TRACKED)
    a = np.array([0.1, 0.2, 0.3, 0.4])  # the neck's offset along the torso per frame
    J = peaks.copy()
    n = TRACKED.index("neck")
    J[:, n] += s[:, None] * a[:, None] * u
    c1 = clip_offsets([p[None] for p in peaks], J, TRACKED)
    assert c1.mean["neck"] == pytest.approx((0.25, 0.0)) and c1.var["neck"] == pytest.approx((np.var(a), 0.0), abs=1e-12)
    assert c1.frames["neck"] == 4 and c1.mean["head"] == pytest.approx((0.0, 0.0))
    c2 = clip_offsets([p[None] for p in peaks], peaks, TRACKED)  # a second performer: no offsets at all
    p = mean_offsets([c1, c2], ["a.amc", "b.amc"])
    assert p.clips == 2 and p.offsets["neck"] == pytest.approx((0.125, 0.0))
    assert p.between["neck"] == pytest.approx((np.var([0.25, 0.0], ddof=1), 0.0))
    assert p.within["neck"] == pytest.approx((np.var(a) / 2, 0.0))
    p.save(tmp_path / "o.json")
    back = OffsetPrior.load(tmp_path / "o.json")
    assert back.clips == 2 and back.sources == ["a.amc", "b.amc"] and back.between["neck"] == pytest.approx(p.between["neck"])
    assert back.offsets["neck"] == pytest.approx((0.125, 0.0)) and set(back.within) == set(TRACKED)
    with pytest.raises(InvalidArgument, match="no such offset prior"):
        OffsetPrior.load(tmp_path / "none.json")
    d = json.loads((tmp_path / "o.json").read_text())
    for broken, what in (({"format": "lfdkit-suit"}, "not an offset prior"),
                         ({**d, "joint_offsets": {"neck": [1]}}, "not an offset prior"),
                         ({**d, "between": {}}, "every joint"),
                         ({**d, "within": {**d["within"], "neck": [-1, 0]}}, ">= 0")):  # fmt: skip
        (tmp_path / "bad.json").write_text(json.dumps(broken))
        with pytest.raises(FormatError, match=what):
            OffsetPrior.load(tmp_path / "bad.json")
    (tmp_path / "bad.json").write_text(json.dumps(d).replace('"neck": [0.125', '"neck": [NaN'))
    with pytest.raises(FormatError, match="finite"):
        OffsetPrior.load(tmp_path / "bad.json")
    with pytest.raises(InvalidArgument, match="at least 2"):
        mean_offsets([c1])
    with pytest.raises(InvalidArgument, match="frames of true joints"):
        clip_offsets([p_[None] for p_ in peaks], J[:2], TRACKED)


def test_calibrate_shrinks_toward_the_prior_and_records_the_frames(rendered, tmp_path):
    from lfdkit.vision.offset_prior import OffsetPrior

    r, frames, labels, truth = rendered
    kw = dict(joints2d=truth["joints2d"][[0, 40]])
    own = calibrate(frames[[0, 2]], labels[[0, 2]], **kw)
    assert own.offset_frames == {n: 2 for n in TRACKED}
    zero = {n: (0.0, 0.0) for n in TRACKED}
    prior = OffsetPrior(zero, between={n: (0.01, 0.01) for n in TRACKED}, within={n: (0.02, 0.02) for n in TRACKED},
                        clips=5)  # fmt: skip
    half = calibrate(frames[[0, 2]], labels[[0, 2]], offset_prior=prior, offset_scale=1.0, **kw)
    for n in TRACKED:  # tau^2 = sigma^2 / n: halfway to zero
        np.testing.assert_allclose(half.offsets[n], np.array(own.offsets[n]) / 2, atol=1e-12)
    same = calibrate(frames[[0, 2]], labels[[0, 2]], offset_prior=prior, offset_scale=0.0, **kw)
    assert same.offsets == own.offsets
    half.save(tmp_path / "s.json")
    assert SuitModel.load(tmp_path / "s.json").offset_frames == half.offset_frames
    d = json.loads((tmp_path / "s.json").read_text())
    del d["offset_frames"]  # a suit written before: no counts, still read
    (tmp_path / "old.json").write_text(json.dumps(d))
    assert SuitModel.load(tmp_path / "old.json").offset_frames == {}
    d["offset_frames"] = {"neck": "many"}
    (tmp_path / "old.json").write_text(json.dumps(d))
    with pytest.raises(FormatError, match="offset_frames"):
        SuitModel.load(tmp_path / "old.json")


def test_cli_offsets_and_calibrate_with_them(tmp_path, caplog):
    pytest.importorskip("imageio_ffmpeg")
    from lfdkit.cli import main
    from lfdkit.motion.io import save_motion
    from lfdkit.motion.ops import trim
    from lfdkit.vision.offset_prior import OffsetPrior

    for seed in (4, 5):
        save_motion(trim(resample(synth("wave", seed), 30.0), 0, 30), tmp_path / f"m{seed}.npz")
    out = tmp_path / "offsets.json"
    assert main(["video", "offsets", str(tmp_path / "m4.npz"), str(tmp_path / "m5.npz"), "--size", "160x120",
                 "--out", str(out), "-q"]) == 0  # fmt: skip
    prior = OffsetPrior.load(out)
    assert prior.clips == 2 and set(prior.offsets) == set(TRACKED) and prior.sources == ["m4.npz", "m5.npz"]
    assert prior.offsets["neck"][0] < -0.05  # the neck below its map's peak, as every suit's
    v, tr, cal = tmp_path / "v.mp4", tmp_path / "t.npz", tmp_path / "cal"
    assert main(["video", "render", "--motion", str(tmp_path / "m4.npz"), "--out", str(v), "--truth", str(tr),
                 "--size", "160x120", "--calib-out", str(cal), "-q"]) == 0  # fmt: skip
    own, shrunk = tmp_path / "own.json", tmp_path / "shrunk.json"
    assert main(["video", "calibrate", "--from", str(cal), "--out", str(own), "-q"]) == 0
    assert main(["video", "calibrate", "--from", str(cal), "--offset-prior", str(out), "--offset-scale", "1e9",
                 "--out", str(shrunk), "-q"]) == 0  # fmt: skip
    for n in TRACKED:  # the frames' scatter not trusted at all: the prior's offsets
        np.testing.assert_allclose(SuitModel.load(shrunk).offsets[n], prior.offsets[n], atol=1e-5)
    assert SuitModel.load(own).offsets != SuitModel.load(shrunk).offsets
    frame = ["--frame", str(cal / json.loads((cal / "calib.json").read_text())["frames"][0]["image"]),
             "--labels", str(cal / json.loads((cal / "calib.json").read_text())["frames"][0]["labels"])]  # fmt: skip
    bad = [
        ["video", "calibrate", *frame, "--offset-prior", str(out), "--out", str(tmp_path / "x.json")],  # no joints
        ["video", "calibrate", "--from", str(cal), "--offset-scale", "-1", "--out", str(tmp_path / "x.json")],
        ["video", "offsets", str(tmp_path / "m4.npz"), "--out", str(tmp_path / "x.json")],  # one performer: no spread
        ["video", "calibrate", "--from", str(cal), "--offset-prior", str(tmp_path / "no.json"), "--out", str(tmp_path / "x.json")],
        ["video", "offsets", str(tmp_path / "none.npz"), "--out", str(tmp_path / "x.json")],
        ["video", "offsets", str(tmp_path / "m4.npz"), "--calib-frames", "0", "--out", str(tmp_path / "x.json")],
    ]  # fmt: skip
    for args in bad:
        assert main([*args, "-q"]) == 2, args
    assert not (tmp_path / "x.json").exists()
    # imitate reports the bridged joint-frames; --no-hidden leaves every joint at its peak; a bad threshold refused
    base = ["video", "imitate", str(v), "--suit", str(shrunk), "--robot", "hoap2", "--truth", str(tr), "-q"]
    for extra, name in (([], "r1"), (["--no-hidden"], "r2"), (["--hidden-evidence", "0"], "r3")):
        assert main([*base, *extra, "--out", str(tmp_path / f"{name}.npz"), "--report", str(tmp_path / f"{name}.json")]) == 0
    hidden = [json.loads((tmp_path / f"{n}.json").read_text())["metrics"]["hidden_joints"] for n in ("r1", "r2", "r3")]
    assert hidden[0] > 0 and hidden[1] == hidden[2] == 0  # the wave hides a forearm in a few frames; 0: none below
    assert main([*base, "--hidden-evidence", "2", "--out", str(tmp_path / "x.npz")]) == 2
