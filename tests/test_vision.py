"""Paper 002, II (work in progress): the suit renderer's ground truth, calibration, part and joint maps."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lfdkit.errors import DataError, FormatError
from lfdkit.motion.ops import resample
from lfdkit.motion.synth import synth
from lfdkit.vision import PARTS, Detector, SuitModel, SuitRenderer, calibrate, joint_positions
from lfdkit.vision.render import TRACKED


@pytest.fixture(scope="module")
def rendered():
    m = resample(synth("wave", 1), 30.0)
    r = SuitRenderer(m, size=(160, 120), seed=0)
    try:
        frames, labels = r.render([0, 20, 40], labels=True)
    except Exception as e:  # noqa: BLE001
        pytest.skip(f"no offscreen rendering here: {e}")
    return r, frames, labels, r.truth()


def test_truth_projects_onto_the_rendered_body(rendered):
    r, frames, labels, truth = rendered
    assert frames.shape == (3, 120, 160, 3) and labels.shape == (3, 120, 160)
    assert set(np.unique(labels[0])) == set(range(len(r.spec.labels) + 1))  # every part is in view
    J = truth["joints2d"][0]
    assert np.all((J >= 0) & (J < [160, 120]))
    # the projected knee lands on the knee patch's pixels, the head on the head
    for name in ("l_knee", "r_knee", "head"):
        x, y = np.round(J[TRACKED.index(name)]).astype(int)
        win = labels[0, max(y - 1, 0) : y + 2, max(x - 1, 0) : x + 2]
        assert (r.spec.labels.index(name if name != "head" else "head") + 1) in win
    assert truth["joints3d"].shape == (r.motion.n_frames, len(TRACKED), 3)


def test_calibration_and_detection(rendered, tmp_path):
    r, frames, labels, truth = rendered
    suit = calibrate(frames[0], labels[0])
    np.testing.assert_allclose(suit.means[1 + r.spec.labels.index("torso")], r.spec.colours["torso"], atol=0.12)
    suit.save(tmp_path / "suit.json")
    suit = SuitModel.load(tmp_path / "suit.json")
    det = Detector(suit)
    parts = det.part_maps(frames[1])
    np.testing.assert_allclose(parts.sum(0), 1.0, atol=1e-9)
    # the most probable label agrees with the segmentation on most body pixels
    body = labels[1] > 0
    assert np.mean(parts.argmax(0)[body] == labels[1][body]) > 0.9
    J = joint_positions(det.joint_maps(parts), TRACKED)
    err = np.linalg.norm(J - truth["joints2d"][20], axis=1)
    assert np.nanmedian(err) < 3.0 and np.nanmax(err) < 12.0  # pixels at 160 x 120
    # a blurred kernel: the FFT blur keeps mass and spreads a point
    pt = np.zeros((120, 160))
    pt[60, 80] = 1.0
    b = det.blur(pt)
    assert b.sum() == pytest.approx(1.0) and b.max() < 0.1


def test_bad_input(rendered, tmp_path):
    r, frames, labels, _ = rendered
    with pytest.raises(DataError, match="does not match the frame"):
        calibrate(frames[0], labels[0][:, :50])
    lab = labels[0].copy()
    lab[lab == 1] = 0  # no head pixels
    with pytest.raises(DataError, match="part 'head'"):
        calibrate(frames[0], lab)
    suit = calibrate(frames[0], labels[0])
    with pytest.raises(DataError, match="does not match the calibration"):
        Detector(suit).part_maps(np.zeros((240, 320, 3), np.uint8))
    p = tmp_path / "s.json"
    suit.save(p)
    d = json.loads(p.read_text())
    d["labels"] = [x for x in d["labels"] if x != "l_shin"]
    p.write_text(json.dumps(d))
    with pytest.raises(DataError, match="lacks part"):
        SuitModel.load(p)
    p.write_text("{not json")
    with pytest.raises(FormatError):
        SuitModel.load(p)
    with pytest.raises(DataError, match="lacks the landmark"):
        from lfdkit.motion.motion import Motion

        SuitRenderer(Motion(positions=np.zeros((3, 2, 3)), joints=["a", "b"], fps=30.0))
    assert len(PARTS) == 14
