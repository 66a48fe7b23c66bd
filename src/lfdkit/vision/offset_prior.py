"""The joint offsets of other performers (ours): a prior the few calibration frames of a new performer are
shrunk toward.

A joint map peaks where its two parts meet in the image, not at the joint; :func:`lfdkit.vision.calibrate`
measures the move from peak to joint on the joints clicked in the calibration frames (the suit's joint
offsets). From four frames that estimate is noisy: a leg crossing the other or a turned torso in one of them
moves a joint's mean by a tenth of a torso length, and a whole clip is lifted with it. The offsets depend on
the suit and the detector far more than on the person, so many frames of other people wearing the suit pin
them down; the performer's own frames then correct them:

    offset = (n * own + k * prior) / (n + k)

per joint, n the frames the joint was clicked in, k the prior's strength in frames
(:data:`OFFSET_STRENGTH`). :func:`fit_offset_prior` builds the prior by filming mocap of other people in the
suit (:class:`lfdkit.vision.render.SuitRenderer`, colours calibrated on their own frames as a user does) and
comparing every frame's map peaks with the true joints; ``lfdkit video offsets`` is its command line.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lfdkit.errors import FormatError, InvalidArgument

__all__ = ["OFFSET_STRENGTH", "OffsetPrior", "fit_offset_prior", "clip_offsets", "mean_offsets", "shrink_offsets"]

FORMAT = "lfdkit-offset-prior"
#: The prior's weight in calibration frames (k above; ``video calibrate --offset-strength``): what the inner
#: leave-one-subject-out of ``bench/monocular_prior.py`` chose in most folds.
OFFSET_STRENGTH = 4.0


@dataclass(frozen=True)
class OffsetPrior:
    """Joint offsets of other performers: joint -> (a, b) in torso lengths along the body's image axes
    (as :attr:`lfdkit.vision.suit.SuitModel.offsets`), the mean over ``clips`` clips (each clip one vote),
    and what they were measured on (``sources``)."""

    offsets: dict[str, tuple[float, float]]
    clips: int = 1
    sources: list[str] = field(default_factory=list)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps({"format": FORMAT, "version": 1, "clips": self.clips, "sources": self.sources,
                                          "joint_offsets": {k: list(v) for k, v in self.offsets.items()}}, indent=1) + "\n")  # fmt: skip

    @classmethod
    def load(cls, path: str | Path) -> OffsetPrior:
        p = Path(path)
        if not p.is_file():
            raise InvalidArgument(f"{p}: no such offset prior (write one with `lfdkit video offsets`)")
        try:
            d = json.loads(p.read_text())
            if not isinstance(d, dict) or d.get("format") != FORMAT:
                raise ValueError(f"format {d.get('format') if isinstance(d, dict) else None!r}, expected {FORMAT!r}")
            offsets = {str(k): (float(v[0]), float(v[1])) for k, v in d["joint_offsets"].items()}
            out = cls(offsets, int(d.get("clips", 1)), [str(s) for s in d.get("sources", [])])
        except (ValueError, KeyError, TypeError, IndexError, AttributeError, UnicodeDecodeError) as e:
            raise FormatError(f"{p}: not an offset prior ({e})") from None
        if not all(np.isfinite(v).all() for v in out.offsets.values()):
            raise FormatError(f"{p}: joint offsets must be finite numbers")
        return out


def shrink_offsets(
    own: dict[str, tuple[float, float]],
    frames: dict[str, int],
    prior: OffsetPrior | None,
    strength: float = OFFSET_STRENGTH,
) -> dict[str, tuple[float, float]]:
    """The performer's offsets ``own`` (each the mean of ``frames[joint]`` clicked frames) shrunk toward
    ``prior``'s by ``strength`` frames: (n own + k prior) / (n + k) per joint; a joint the performer never
    clicked takes the prior's, one the prior lacks keeps its own. No prior or strength 0: ``own``."""
    if not strength >= 0:
        raise InvalidArgument(f"the offset prior's strength is a number of frames >= 0, got {strength}")
    if prior is None or strength == 0:
        return dict(own)
    out = {}
    for j in sorted(set(own) | set(prior.offsets), key=lambda n: (n not in own, n)):
        if j not in prior.offsets:
            out[j] = own[j]
            continue
        n = float(frames.get(j, 1)) if j in own else 0.0
        a = np.asarray(own.get(j, (0.0, 0.0)), float)
        m = (n * a + strength * np.asarray(prior.offsets[j], float)) / (n + strength)
        out[j] = (float(m[0]), float(m[1]))
    return out


def clip_offsets(peaks: list[np.ndarray | None], joints2d: np.ndarray, names: list[str]) -> dict[str, tuple[float, float]]:
    """The joint offsets over every tracked frame of a clip: map peaks per frame ((N, J, 2) candidates, the
    peaks first, or None = lost; :attr:`lfdkit.systems.monocular.Detections.peaks`) against its true joints
    (T, J, 2) px of ``names``."""
    from lfdkit.vision.detect import offsets_from_peaks

    J = np.asarray(joints2d, float)
    ok = [t for t, c in enumerate(peaks) if c is not None]
    if len(J) != len(peaks):
        raise InvalidArgument(f"{len(J)} frames of true joints for {len(peaks)} frames of peaks")
    if not ok:
        return {}
    return offsets_from_peaks(np.array([peaks[t][0] for t in ok]), J[ok], names)[0]


def mean_offsets(per_clip: list[dict[str, tuple[float, float]]], sources: list[str] | None = None) -> OffsetPrior:
    """The prior of several clips' offsets (:func:`clip_offsets`): per joint the mean over the clips that have it."""
    if not per_clip:
        raise InvalidArgument("no clips to fit an offset prior on")
    joints = sorted({j for c in per_clip for j in c})
    mean = {j: tuple(float(x) for x in np.mean([c[j] for c in per_clip if j in c], axis=0)) for j in joints}
    return OffsetPrior(mean, len(per_clip), list(sources or []))  # type: ignore[arg-type]


def fit_offset_prior(
    paths: list[str | Path],
    *,
    asf: str | Path | None = None,
    size: tuple[int, int] = (320, 240),
    calib_frames: int | None = None,
    seed: int = 0,
) -> OffsetPrior:
    """An offset prior from mocap files of other people (BVH, ASF/AMC, C3D; as ``lfdkit video prior``): each
    filmed in the suit at 30 fps as ``video render --distance auto`` films it, the colours calibrated on
    ``calib_frames`` of its own frames (default :data:`lfdkit.vision.calibrate.CALIB_FRAMES`), every frame's
    map peaks compared with the true joints (:func:`clip_offsets`); the mean over the files."""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import at_rate
    from lfdkit.progress import bar
    from lfdkit.systems.monocular import detect_frames
    from lfdkit.vision.calibrate import calibrate
    from lfdkit.vision.render import TRACKED, framing_renderer

    per_clip, sources = [], []
    for p in bar([Path(x) for x in paths], desc="offsets", unit="clip"):
        m = load_motion(p, asf=asf)
        missing = [n for n in TRACKED if not m.has_landmarks(n)]
        if missing:
            raise InvalidArgument(f"{p}: lacks the landmark(s) {', '.join(missing)} the suit tracks")
        r = framing_renderer(at_rate(m, 30.0, rel_tol=1e-6), size=size, seed=seed)
        frames, _ = r.render()
        _, f0, lab = r.calibration_frames(calib_frames)
        d = detect_frames(frames, calibrate(f0, lab))
        per_clip.append(clip_offsets(d.peaks, r.truth()["joints2d"], TRACKED))
        sources.append(p.name)
    return mean_offsets(per_clip, sources)
