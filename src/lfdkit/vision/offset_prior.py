"""The joint offsets of other performers (ours): a prior the few calibration frames of a new performer are
shrunk toward.

A joint map peaks where its two parts meet in the image, not at the joint; :func:`lfdkit.vision.calibrate`
measures the move from peak to joint on the joints clicked in the calibration frames (the suit's joint
offsets). From four frames that estimate is noisy: a leg crossing the other or a turned torso in one of them
moves a joint's mean by a tenth of a torso length, and a whole clip is lifted with it. The offsets depend on
the suit and the detector more than on the person, so many frames of other people wearing the suit pin them
down, and the performer's own frames then correct them, per joint and axis, as a normal model of the two:

    offset = w * own + (1 - w) * prior,    w = tau^2 / (tau^2 + scale * sigma^2 / n)

tau^2 the variance of the offset between people (the prior's clips), sigma^2 its variance between the frames
of one clip, n the frames the joint was clicked in, ``scale`` (:data:`OFFSET_SCALE`) how much the frames'
scatter is trusted (0: the performer's own offsets). A joint that people place alike and frames scatter
(a knee) takes mostly the prior's; one the performer shows consistently apart from the others (the
neck of a skeleton whose neck landmark sits elsewhere) keeps its own. :func:`fit_offset_prior` builds the
prior by filming mocap of other people in the suit (:class:`lfdkit.vision.render.SuitRenderer`, colours
calibrated on their own frames as a user does) and comparing every frame's map peaks with the true joints;
``lfdkit video offsets`` is its command line.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lfdkit.errors import FormatError, InvalidArgument
from lfdkit.vision.detect import ClipOffsets, offsets_from_peaks

__all__ = ["OFFSET_SCALE", "ClipOffsets", "OffsetPrior", "fit_offset_prior", "clip_offsets", "mean_offsets",
           "shrink_offsets"]

FORMAT = "lfdkit-offset-prior"
#: How much the frames' scatter is trusted against the spread between people (``scale`` above; ``video
#: calibrate --offset-scale``): 1 is the normal model as it stands; 0.5, what the inner leave-one-subject-out
#: of ``bench/monocular_prior.py`` chose in most folds (14 of 19; the rest 0.25), trusts the performer's own
#: frames twice as much as the model does.
OFFSET_SCALE = 0.5

Pair = tuple[float, float]


@dataclass(frozen=True)
class OffsetPrior:
    """Joint offsets of other performers (:func:`mean_offsets`): ``offsets`` joint -> (a, b) in torso lengths
    along the body's image axes (as :attr:`lfdkit.vision.suit.SuitModel.offsets`), the mean over ``clips``
    clips (each clip one vote); ``between`` joint -> the variance (a, b) of the clips' means (tau^2 above);
    ``within`` joint -> the mean over the clips of the variance between a clip's frames (sigma^2); what they
    were measured on (``sources``)."""

    offsets: dict[str, Pair]
    between: dict[str, Pair]
    within: dict[str, Pair]
    clips: int
    sources: list[str] = field(default_factory=list)

    def save(self, path: str | Path) -> None:
        def pairs(d: dict[str, Pair]) -> dict[str, list[float]]:
            return {k: list(v) for k, v in d.items()}

        Path(path).write_text(json.dumps({"format": FORMAT, "version": 1, "clips": self.clips, "sources": self.sources,
                                          "joint_offsets": pairs(self.offsets), "between": pairs(self.between),
                                          "within": pairs(self.within)}, indent=1) + "\n")  # fmt: skip

    @classmethod
    def load(cls, path: str | Path) -> OffsetPrior:
        from lfdkit.vision.tagged_json import load_tagged

        def parse(d: dict) -> OffsetPrior:
            def pairs(key: str) -> dict[str, Pair]:
                return {str(k): (float(v[0]), float(v[1])) for k, v in d[key].items()}

            return cls(pairs("joint_offsets"), pairs("between"), pairs("within"), int(d["clips"]),
                       [str(s) for s in d.get("sources", [])])

        p = Path(path)
        out = load_tagged(p, FORMAT, "offset prior", "lfdkit video offsets", parse)
        values = [*out.offsets.values(), *out.between.values(), *out.within.values()]
        if not all(np.isfinite(v).all() for v in values) or any(min(v) < 0 for v in [*out.between.values(), *out.within.values()]):
            raise FormatError(f"{p}: joint offsets must be finite numbers and their variances >= 0")
        if set(out.between) != set(out.offsets) or set(out.within) != set(out.offsets):
            raise FormatError(f"{p}: every joint needs its offset, its variance between clips and within them")
        return out


def shrink_offsets(
    own: dict[str, Pair], frames: dict[str, int], prior: OffsetPrior | None, scale: float = OFFSET_SCALE
) -> dict[str, Pair]:
    """The performer's offsets ``own`` (each the mean of ``frames[joint]`` clicked frames) shrunk toward
    ``prior``'s, per joint and axis w own + (1 - w) prior with w = tau^2 / (tau^2 + scale sigma^2 / n) (the
    module's docstring); a joint the performer never clicked takes the prior's, one the prior lacks keeps
    its own. No prior or ``scale`` 0: ``own``."""
    if not scale >= 0:
        raise InvalidArgument(f"the offset prior's scale is a number >= 0, got {scale}")
    if prior is None or scale == 0:
        return dict(own)
    out = {}
    for j in sorted(set(own) | set(prior.offsets), key=lambda n: (n not in own, n)):
        if j not in prior.offsets:
            out[j] = own[j]
            continue
        if j not in own:
            out[j] = prior.offsets[j]
            continue
        tau2, sig2 = np.asarray(prior.between[j], float), np.asarray(prior.within[j], float)
        n = max(int(frames.get(j, 1)), 1)
        den = tau2 + scale * sig2 / n
        w = np.divide(tau2, den, out=np.ones(2), where=den > 0)  # no spread anywhere: the performer's own
        m = w * np.asarray(own[j], float) + (1 - w) * np.asarray(prior.offsets[j], float)
        out[j] = (float(m[0]), float(m[1]))
    return out


def clip_offsets(peaks: list[np.ndarray | None], joints2d: np.ndarray, names: list[str]) -> ClipOffsets:
    """The joint offsets over every tracked frame of a clip: map peaks per frame ((N, J, 2) candidates, the
    peaks first, or None = lost; :attr:`lfdkit.systems.monocular.Detections.peaks`) against its true joints
    (T, J, 2) px of ``names``: their mean, their variance between the frames and the frames counted."""
    J = np.asarray(joints2d, float)
    if len(J) != len(peaks):
        raise InvalidArgument(f"{len(J)} frames of true joints for {len(peaks)} frames of peaks")
    ok = [t for t, c in enumerate(peaks) if c is not None]
    if not ok:
        return ClipOffsets({}, {}, {})
    return offsets_from_peaks(np.array([peaks[t][0] for t in ok]), J[ok], names)


def mean_offsets(per_clip: list[ClipOffsets], sources: list[str] | None = None) -> OffsetPrior:
    """The prior of several clips' offsets (:func:`clip_offsets`; at least two: the spread between people is
    part of it): per joint the mean over the clips that have it, the variance of their means (over the
    clips, n - 1) and the mean of their variances between frames. A joint seen in one clip only is left out."""
    if len(per_clip) < 2:
        raise InvalidArgument(f"an offset prior needs at least 2 clips (of different people), got {len(per_clip)}")
    offsets, between, within = {}, {}, {}
    for j in sorted({j for c in per_clip for j in c.mean}):
        have = [c for c in per_clip if j in c.mean]
        if len(have) < 2:
            continue
        m = np.array([c.mean[j] for c in have])
        offsets[j] = (float(m[:, 0].mean()), float(m[:, 1].mean()))
        between[j] = tuple(float(x) for x in m.var(axis=0, ddof=1))
        within[j] = tuple(float(x) for x in np.mean([c.var[j] for c in have], axis=0))
    return OffsetPrior(offsets, between, within, len(per_clip), list(sources or []))  # type: ignore[arg-type]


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
    map peaks compared with the true joints (:func:`clip_offsets`); :func:`mean_offsets` over the files
    (at least two)."""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import at_rate
    from lfdkit.progress import bar
    from lfdkit.systems.monocular import detect_frames
    from lfdkit.vision.calibrate import calibrate
    from lfdkit.vision.render import TRACKED, framing_renderer

    if len(paths) < 2:
        raise InvalidArgument(f"an offset prior needs at least 2 clips (of different people), got {len(paths)}")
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
