"""2-D pose candidates sampled from the joint maps, 3-D lifting by foreshortening with body proportions
(paper 002, II-C), and the smoothest-path search over the candidates (II-D).

The torso is taken parallel to the image plane, which fixes the depth of the body (from the torso's
real length and its image length). Each limb joint then lies on its pixel's camera ray at its bone's
real length from its parent: the ray meets that sphere twice, nearer and further (``perspective``,
default); or, as the paper's foreshortening, a bone of real length L and image length d (metres at the
torso's depth) gets a depth offset of +-sqrt(L^2 - d^2) (``perspective=False``, scaled orthography).
Each choice of the four arm bones' two solutions is one member of the front/back ambiguity set (Fig. 6). The legs take one
sign each by a knee-flexion prior (``leg_depth``): the thigh forward of the hip, the shin bending back
from it (a knee does not bend forward), or, with the camera's height and tilt known (:class:`Floor`),
the thigh back when that puts a standing ankle on the floor; the path search also weighs a soft forearm
prior (:func:`forearm_cost`: a wrist far behind its elbow is unlikely), which matters when no robot is
given: with one, the paper's pruning by the robot's joint limits does that work
(:mod:`lfdkit.systems.monocular`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.vision.detect import JointMaps, map_peak

if TYPE_CHECKING:
    from lfdkit.vision.pose_prior import PosePrior

__all__ = [
    "smooth_peaks",
    "bridge_hidden",
    "BodyProportions",
    "Floor",
    "BONES",
    "TORSO_PER_STATURE",
    "torso_from_stature",
    "sample_candidates",
    "camera_rays",
    "lift",
    "forearm_cost",
    "smoothest_path",
    "turn_torso",
]

#: (parent, child) bones of the tracked skeleton, in lifting order (the torso first)
BONES = [
    ("neck", "head"),
    ("neck", "l_shoulder"), ("neck", "r_shoulder"),
    ("l_shoulder", "l_elbow"), ("l_elbow", "l_wrist"),
    ("r_shoulder", "r_elbow"), ("r_elbow", "r_wrist"),
    ("pelvis", "l_hip"), ("pelvis", "r_hip"),
    ("l_hip", "l_knee"), ("l_knee", "l_ankle"),
    ("r_hip", "r_knee"), ("r_knee", "r_ankle"),
]  # fmt: skip
#: bones whose depth sign is ambiguous (the rest are taken in the image plane)
AMBIGUOUS = [("l_shoulder", "l_elbow"), ("l_elbow", "l_wrist"), ("r_shoulder", "r_elbow"), ("r_elbow", "r_wrist")]


@dataclass
class BodyProportions:
    """Bone lengths relative to the torso (pelvis to neck) and the torso's length in metres.

    Defaults: the paper's shoulders 0.6 (full width, so 0.3 per side), upper arm 0.4, forearm 0.35; the
    legs and head from average human proportions. ``from_motion`` measures a subject.
    """

    torso_m: float = 0.5
    ratios: dict[str, float] = field(
        default_factory=lambda: {
            "neck-head": 0.35,
            "neck-l_shoulder": 0.3,
            "neck-r_shoulder": 0.3,
            "l_shoulder-l_elbow": 0.4,
            "r_shoulder-r_elbow": 0.4,
            "l_elbow-l_wrist": 0.35,
            "r_elbow-r_wrist": 0.35,
            "pelvis-l_hip": 0.2,
            "pelvis-r_hip": 0.2,
            "l_hip-l_knee": 0.8,
            "r_hip-r_knee": 0.8,
            "l_knee-l_ankle": 0.8,
            "r_knee-r_ankle": 0.8,
        }  # fmt: skip
    )

    def length(self, a: str, b: str) -> float:
        return self.ratios[f"{a}-{b}"] * self.torso_m

    @classmethod
    def from_image_joints(cls, J: np.ndarray, names: list[str], torso_m: float = 0.5) -> BodyProportions:
        """Ratios from clicked 2-D joints (N, J, 2) px named ``names`` (hips, neck and the bones' joints; the
        pelvis is the hips' midpoint; NaN = not clicked): per bone the largest image length over the frames,
        in that frame's image torso lengths. A bone is never longer in the image than in the body, so over a
        few frames of different poses the largest is close to its true ratio (the torso stands near the
        image plane in calibration frames). Bones never seen keep the default ratio; ``torso_m`` sets the
        scale, which one camera cannot measure (:func:`torso_from_stature`)."""
        J = np.asarray(J, float)
        if J.ndim != 3 or J.shape[1:] != (len(names), 2):
            raise InvalidArgument(f"2-D joints must be (frames, {len(names)}, 2), got {J.shape}")
        i = {n: k for k, n in enumerate(names)}
        need = [n for n in ("neck", "l_hip", "r_hip") if n not in i]
        if need:
            raise InvalidArgument(f"body ratios from 2-D joints need {', '.join(need)} among the clicked joints")
        pelvis = 0.5 * (J[:, i["l_hip"]] + J[:, i["r_hip"]])

        def at(n: str) -> np.ndarray:
            return pelvis if n == "pelvis" else J[:, i[n]] if n in i else np.full((len(J), 2), np.nan)

        torso = np.linalg.norm(at("neck") - pelvis, axis=1)
        ratios = dict(cls().ratios)
        with np.errstate(invalid="ignore", divide="ignore"):
            for a, b in BONES:
                r = np.linalg.norm(at(b) - at(a), axis=1) / torso
                r = r[np.isfinite(r) & (torso > 0)]
                if len(r):
                    ratios[f"{a}-{b}"] = float(r.max())
        return cls(float(torso_m), ratios)

    @classmethod
    def from_points(cls, P: np.ndarray, names: list[str]) -> BodyProportions:
        """Measured from 3-D joints (T, J, 3) named ``names`` (median bone lengths)."""
        i = {n: k for k, n in enumerate(names)}
        torso = float(np.median(np.linalg.norm(P[:, i["neck"]] - P[:, i["pelvis"]], axis=1)))
        r = {f"{a}-{b}": float(np.median(np.linalg.norm(P[:, i[b]] - P[:, i[a]], axis=1))) / torso for a, b in BONES}
        return cls(torso, r)


#: the torso (pelvis, the hips' midpoint, to neck) per metre of stature: torso / (head joint above the ankle
#: joint) over the shared CMU clips (median about 0.35; ``bench/monocular_clips.py`` measures it per clip)
#: times that span per metre of stature, 0.9 (head joint at 0.936, ankle joint at 0.039 of stature:
#: Drillis & Contini 1966)
TORSO_PER_STATURE = 0.32


def torso_from_stature(height_m: float) -> float:
    """The torso length (m) of a person ``height_m`` tall (:data:`TORSO_PER_STATURE`)."""
    if not 0.5 <= height_m <= 2.6:
        raise InvalidArgument(f"a person's height must be within 0.5-2.6 m, got {height_m}")
    return TORSO_PER_STATURE * float(height_m)


@dataclass
class Floor:
    """The floor in camera coordinates, for the legs' front/back choice (``lift(..., floor=...)``).

    ``up``: the world's up direction in camera coordinates (3,) (x right, y up, z toward the camera);
    ``camera_height_m``: the camera above the floor; ``ankle_height_m``: a standing foot's ankle joint
    above the floor; ``tolerance_m``: how much closer to it the thigh-back solution's ankle must be
    before it replaces the thigh-forward prior. A standing person often has one leg behind the other
    (the CMU wave: the right knee 8 cm, the ankle 20 cm behind the hip); the thigh-forward prior then
    puts that ankle 20 cm too near the camera, which on its pixel's ray also means too high above the
    floor. The cue is weak (3 px per 20 cm at 4 m), so it needs the camera's height and tilt."""

    up: np.ndarray
    camera_height_m: float
    ankle_height_m: float = 0.08
    tolerance_m: float = 0.02

    def __post_init__(self) -> None:
        self.up = np.asarray(self.up, float)
        n = float(np.linalg.norm(self.up)) if self.up.shape == (3,) else 0.0
        if not (n > 0 and np.isfinite(self.camera_height_m) and self.camera_height_m > 0):
            raise InvalidArgument(
                f"a floor needs an up direction (3,) and a camera height > 0, got {self.up}, {self.camera_height_m}"
            )
        if not (self.ankle_height_m >= 0 and self.tolerance_m >= 0):
            raise InvalidArgument(
                f"need ankle_height_m >= 0 and tolerance_m >= 0, got {self.ankle_height_m}, {self.tolerance_m}"
            )
        self.up = self.up / n

    @classmethod
    def from_camera(cls, height_m: float, pitch_deg: float = 0.0, **kw) -> Floor:
        """A level-rolled camera ``height_m`` above the floor, tilted down by ``pitch_deg`` degrees."""
        t = np.deg2rad(pitch_deg)
        return cls(np.array([0.0, np.cos(t), np.sin(t)]), float(height_m), **kw)

    @classmethod
    def from_truth(cls, truth: dict, **kw) -> Floor:
        """The renderer's camera (``cam_R`` columns right/up/back in the world, ``cam_pos``; world z up)."""
        return cls(
            np.asarray(truth["cam_R"]).T @ np.array([0.0, 0.0, 1.0]), float(np.asarray(truth["cam_pos"])[2]), **kw
        )

    def height(self, P: np.ndarray) -> np.ndarray:
        """Camera-coordinate points (..., 3) -> their height above the floor (...), metres."""
        return self.camera_height_m + np.asarray(P, float) @ self.up


def sample_candidates(maps: JointMaps, names: list[str], n: int, rng: np.random.Generator) -> np.ndarray:
    """N 2-D poses (N, J, 2) full-resolution pixels: candidate 0 is every map's peak (to a fraction of a
    pixel: :func:`lfdkit.vision.detect.map_peak`), the rest sampled from the maps (with replacement, by
    inverting the cumulative sum). Joints with empty maps or out of view are NaN."""
    sc = maps.scale
    gone = set(maps.out_of_view)
    out = np.full((n, len(names), 2), np.nan)
    for k, name in enumerate(names):
        if name in gone:  # past the frame's edge: not invented
            continue
        m = maps[name]
        h, w = m.shape
        if not m.max() > 0:
            continue
        if n > 1:
            c = np.cumsum(m.ravel())
            draws = np.minimum(np.searchsorted(c, rng.random(n - 1) * c[-1]), c.size - 1)
            out[1:, k, 0], out[1:, k, 1] = (draws % w + 0.5) * sc - 0.5, (draws // w + 0.5) * sc - 0.5
        x, y = map_peak(m)
        out[0, k] = ((x + 0.5) * sc - 0.5, (y + 0.5) * sc - 0.5)
    return out


def lift(
    pose2d: np.ndarray,
    names: list[str],
    body: BodyProportions,
    focal: float,
    centre: tuple[float, float],
    *,
    leg_depth: bool = True,
    perspective: bool = True,
    floor: Floor | None = None,
    level_ankles: float | None = 0.02,
    prior: PosePrior | None = None,
    turn: float = 0.0,
) -> np.ndarray:
    """One 2-D pose (J, 2) -> its front/back ambiguity set (S, J', 3) in camera coordinates (x right, y up,
    z toward the camera, metres), J' = the names plus ``pelvis`` (mid-hips) last; S = 2^4 arm-sign choices.
    ``leg_depth``: the legs leave the torso plane by the knee-flexion prior (else they stay in it).
    ``perspective``: each limb joint is placed on its pixel's camera ray at the bone's length from its
    parent (the two intersections are the two signs; the nearest point of the ray when the bone looks
    too long) instead of by scaled-orthographic foreshortening at the torso's depth. ``floor`` (perspective
    only): a leg whose thigh-back solution puts the ankle nearer a standing ankle's height takes it
    (:class:`Floor`). Without a floor, ``level_ankles`` (metres, perspective only; None: off): a leg takes
    its thigh-back solution when that brings the two ankles nearer one height along the torso's axis by
    more than this per leg moved back (both feet of a standing person are on the floor). ``prior``
    (perspective only; :class:`lfdkit.vision.pose_prior.PosePrior`, over ``names`` + pelvis): each leg's
    four solutions (knee nearer / further, ankle nearer / further) are all tried and the pair the prior
    finds most likely is taken, in place of the knee-flexion prior and the floor or level-ankle cue.
    ``turn`` (perspective only): the sine of the torso's turn from the image plane, > 0 with the left side
    nearer the camera (:func:`turn_torso`; 0: parallel to it, the paper's)."""
    plane = _torso_plane(pose2d, names, body, focal, centre)
    if plane is None:
        return np.full((1, len(names) + 1, 3), np.nan)
    if perspective:
        if turn != 0.0:
            turn_torso(*plane, body, turn)
        return _lift_perspective(*plane, body, leg_depth, floor, level_ankles, prior)
    _, P, j = plane
    dz = {}
    for a, b in BONES:
        L = body.length(a, b)
        d = float(np.linalg.norm(P[j[b], :2] - P[j[a], :2]))
        dz[(a, b)] = np.sqrt(max(L * L - d * d, 0.0))
    if leg_depth:  # facing the camera when the left hip is on the image's right
        f = 1.0 if P[j["l_hip"], 0] >= P[j["r_hip"], 0] else -1.0
        for side in "lr":
            hip, knee, ankle = (f"{side}_{n}" for n in ("hip", "knee", "ankle"))
            thigh, shin = dz[(hip, knee)], dz[(knee, ankle)]
            forward = thigh / body.length(hip, knee)  # the thigh's forward slope, >= 0 by the prior
            sign = 1.0 if shin / body.length(knee, ankle) <= forward else -1.0
            P[j[knee], 2] += f * thigh
            P[j[ankle], 2] += f * (thigh + sign * shin)
    out = []
    for signs in itertools.product((1.0, -1.0), repeat=len(AMBIGUOUS)):
        Q = P.copy()
        sg = dict(zip(AMBIGUOUS, signs, strict=True))
        for a, b in BONES:  # parents come first: propagate depths down the chains
            s = sg.get((a, b), 0.0)
            Q[j[b], 2] = Q[j[a], 2] + s * dz[(a, b)] if (a, b) in sg else Q[j[b], 2] + (Q[j[a], 2] - P[j[a], 2])
        out.append(Q)
    return np.array(out)


def _on_ray(A: np.ndarray, r: np.ndarray, L: float) -> tuple[np.ndarray, np.ndarray]:
    """The two points of the camera ray ``lambda r`` (lambda > 0) at distance L from A: (nearer the camera,
    further); both the ray's closest point to A when it passes further than L."""
    rr, ra = float(r @ r), float(r @ A)
    disc = ra * ra - rr * (float(A @ A) - L * L)
    if disc <= 0:
        p = max(ra / rr, 1e-6) * r
        return p, p
    q = np.sqrt(disc)
    return max((ra - q) / rr, 1e-6) * r, (ra + q) / rr * r


def camera_rays(uv: np.ndarray, focal: float, centre: tuple[float, float]) -> np.ndarray:
    """Pixels (..., 2) -> their camera rays (..., 3) on the z = -1 plane (x right, y up, z toward the camera)."""
    uv = np.asarray(uv, float)
    x, y = (uv[..., 0] - centre[0]) / focal, -(uv[..., 1] - centre[1]) / focal
    return np.stack([x, y, -np.ones_like(x)], axis=-1)


def _torso_plane(
    pose2d: np.ndarray, names: list[str], body: BodyProportions, focal: float, centre: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, dict[str, int]] | None:
    """The rays (J, 3) of a 2-D pose and every joint in the torso plane (J+1, 3; the pelvis last, at the
    depth that gives the torso its real length), with the joint index; None without a torso."""
    i = {n: k for k, n in enumerate(names)}
    rays = camera_rays(pose2d, focal, centre)
    pel = 0.5 * (rays[i["l_hip"]] + rays[i["r_hip"]])
    torso_img = float(np.linalg.norm(rays[i["neck"], :2] - pel[:2]))
    if not np.isfinite(torso_img) or torso_img < 1e-6:
        return None
    Z = body.torso_m / torso_img
    P = np.concatenate([rays, pel[None]]) * Z
    return rays, P, {n: k for k, n in enumerate(names + ["pelvis"])}


def turn_torso(rays: np.ndarray, P: np.ndarray, j: dict[str, int], body: BodyProportions, turn: float) -> None:
    """Turn the torso of an image-plane lift (``P`` (J', 3) from the torso plane, in place) about its axis by
    phi, ``turn`` = sin(phi), > 0 with the left side nearer the camera: the hips on their rays at the
    pelvis's depth -+ half the hip width x sin(phi), the shoulders at the neck's depth -+ half theirs. Why:
    a walker turning round keeps the torso parallel to the image plane in the paper's lift, so a shoulder
    seen side on is half a shoulder width out in depth, and its arm with it (docs/vision.md, "Turning
    bodies")."""
    for pair, centre in ((("l_hip", "r_hip"), "pelvis"), (("l_shoulder", "r_shoulder"), "neck")):
        width = body.length(centre, pair[0]) + body.length(centre, pair[1])
        z = -float(P[j[centre], 2])
        for name, sg in zip(pair, (-1.0, 1.0), strict=True):  # the left nearer (smaller depth) for turn > 0
            P[j[name]] = rays[j[name]] * (z + sg * 0.5 * width * turn)


def _lift_perspective(
    rays: np.ndarray, P: np.ndarray, j: dict[str, int], body: BodyProportions, leg_depth: bool,
    floor: Floor | None = None, level_ankles: float | None = None, prior: PosePrior | None = None,
) -> np.ndarray:  # fmt: skip
    P = P.copy()
    if leg_depth and prior is not None:
        _legs_by_prior(rays, P, j, body, prior, (0.0, 1.0, 0.0) if floor is None else floor.up)
    elif leg_depth:
        f = 1.0 if P[j["l_hip"], 0] >= P[j["r_hip"], 0] else -1.0  # facing the camera: +z is forward
        options = {}
        for side in "lr":
            hip, knee, ankle = (f"{side}_{n}" for n in ("hip", "knee", "ankle"))
            Lt, Ls = body.length(hip, knee), body.length(knee, ankle)
            near, far = _on_ray(P[j[hip]], rays[j[knee]], Lt)
            legs = []
            for kn in (near, far) if f > 0 else (far, near):  # the thigh forward of the hip first
                slope_t = f * (kn[2] - P[j[hip], 2]) / Lt
                a_near, a_far = _on_ray(kn, rays[j[ankle]], Ls)
                fwd, back = (a_near, a_far) if f > 0 else (a_far, a_near)
                legs.append((kn, fwd if f * (fwd[2] - kn[2]) / Ls <= slope_t + 1e-9 else back))  # knee bends back
            options[side] = legs
        picks = {"l": 0, "r": 0}
        if floor is not None:  # the thigh back only when its ankle stands clearly nearer the floor
            for side, legs in options.items():
                off = [abs(float(floor.height(a)) - floor.ankle_height_m) for _, a in legs]
                picks[side] = int(off[1] + floor.tolerance_m < off[0])
        elif level_ankles is not None:  # the thigh back only when it clearly levels the two ankles
            up = P[j["neck"]] - P[j["pelvis"]]
            up /= np.linalg.norm(up)
            best = abs(float((options["l"][0][1] - options["r"][0][1]) @ up))
            for a, b in ((0, 1), (1, 0), (1, 1)):
                d = abs(float((options["l"][a][1] - options["r"][b][1]) @ up)) + level_ankles * (a + b)
                if d < best:
                    best, picks = d, {"l": a, "r": b}
        for side, legs in options.items():
            P[j[f"{side}_knee"]], P[j[f"{side}_ankle"]] = legs[picks[side]]
    arm = {}  # side -> (2 elbows, 2 x 2 wrists): sign + = nearer the camera
    for side in "lr":
        sh, el, wr = (f"{side}_{n}" for n in ("shoulder", "elbow", "wrist"))
        elbows = _on_ray(P[j[sh]], rays[j[el]], body.length(sh, el))
        arm[side] = elbows, [_on_ray(e, rays[j[wr]], body.length(el, wr)) for e in elbows]
    out = np.repeat(P[None], 2 ** len(AMBIGUOUS), axis=0)
    for k, signs in enumerate(itertools.product((0, 1), repeat=len(AMBIGUOUS))):  # AMBIGUOUS order: l, l, r, r
        for side, (se, sw) in (("l", signs[:2]), ("r", signs[2:])):
            elbows, wrists = arm[side]
            out[k, j[f"{side}_elbow"]] = elbows[se]
            out[k, j[f"{side}_wrist"]] = wrists[se][sw]
    return out


#: the joints whose marginal under the pose prior chooses the legs
LEG_JOINTS = ("l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle")
#: per side, the joints whose marginal under the pose prior weighs that arm's candidates
ARM_JOINTS = {s: (f"{s}_shoulder", f"{s}_elbow", f"{s}_wrist") for s in "lr"}


def _legs_by_prior(
    rays: np.ndarray, P: np.ndarray, j: dict[str, int], body: BodyProportions, prior: PosePrior, up
) -> None:
    """Both legs' knees and ankles of ``P`` (J', 3), in place: of each leg's four solutions on the rays the
    pair (16 combinations) with the lowest cost under the prior's marginal over the legs (``up``: the
    world's up in camera coordinates)."""
    options = {}
    for side in "lr":
        hip, knee, ankle = (f"{side}_{n}" for n in ("hip", "knee", "ankle"))
        options[side] = [(kn, an) for kn in _on_ray(P[j[hip]], rays[j[knee]], body.length(hip, knee))
                         for an in _on_ray(kn, rays[j[ankle]], body.length(knee, ankle))]  # fmt: skip
    combos = list(itertools.product(range(4), repeat=2))
    Q = np.repeat(P[None], len(combos), axis=0)
    for k, (a, b) in enumerate(combos):
        Q[k, j["l_knee"]], Q[k, j["l_ankle"]] = options["l"][a]
        Q[k, j["r_knee"]], Q[k, j["r_ankle"]] = options["r"][b]
    # a joint out of view (NaN, and the ankle below a NaN knee): the marginal over the joints the legs have
    seen = tuple(n for n in LEG_JOINTS if np.isfinite(Q[:, j[n]]).all())
    P[:] = Q[int(np.argmin(prior.cost(np.nan_to_num(Q), body.torso_m, up, joints=seen)))]


def forearm_cost(
    cands: np.ndarray, names: list[str], body: BodyProportions, weight: float = 0.2, sides: str = "lr"
) -> np.ndarray:
    """Soft anatomical prior per candidate (K, J', 3) -> (K,) metres-equivalent: ``weight`` x how far each
    wrist (of ``sides``: ``"l"``, ``"r"`` or both) lies behind its elbow (relative to the body's facing, in
    forearm lengths). Measured on the CMU wave and walk: the true wrist is never behind the elbow by more
    than 0.2 forearm lengths."""
    j = {n: k for k, n in enumerate(names)}
    f = np.where(cands[:, j["l_hip"], 0] >= cands[:, j["r_hip"], 0], 1.0, -1.0)
    cost = np.zeros(len(cands))
    for side in sides:
        e, w = j[f"{side}_elbow"], j[f"{side}_wrist"]
        ahead = f * (cands[:, w, 2] - cands[:, e, 2]) / body.length(f"{side}_elbow", f"{side}_wrist")
        cost += np.maximum(-ahead, 0.0)
    return weight * np.nan_to_num(cost)


def smoothest_path(
    cands: list[np.ndarray], m: int = 10, unary: list[np.ndarray] | None = None
) -> tuple[np.ndarray, list[int]]:
    """Forward search over per-frame candidates (list of (K_t, ...), e.g. 3-D poses or motor commands): keep
    the ``m`` partial paths with the smallest sum of Euclidean distances between consecutive candidates
    (plus, when given, each chosen candidate's ``unary`` cost, list of (K_t,)); a frame is committed once
    all kept paths agree on it. Returns the chosen index per frame (T,) and the commit frame of each frame.

    As the paper, partial paths that meet at a candidate are all kept (tried: keeping only the cheapest,
    which makes the search exact when ``m`` >= the candidates per frame — lower path cost, but MPJPE on the
    CMU wave / walk 0.073 / 0.078 m instead of 0.064 / 0.074 over 3-D poses, 0.070 / 0.076 instead of
    0.070 / 0.075 over HOAP-2 commands: the paper's beam holds on to its early sign choices)."""
    if m < 1:
        raise InvalidArgument(f"need at least one path, got {m}")
    T = len(cands)
    U = unary if unary is not None else [np.zeros(len(c)) for c in cands]
    paths = sorted(((float(U[0][k]), [k]) for k in range(len(cands[0]))), key=lambda x: x[0])[:m]
    committed = 0
    commit_at = [T - 1] * T

    def flat(c: np.ndarray) -> np.ndarray:
        return np.nan_to_num(c.reshape(len(c), -1))

    for t in range(1, T):
        prev, cur = flat(cands[t - 1])[[p[-1] for _, p in paths]], flat(cands[t])
        D = np.sqrt(((prev[:, None] - cur[None]) ** 2).sum(-1))  # (paths, K_t): from each path's last pose
        tot = np.array([c for c, _ in paths])[:, None] + D + np.asarray(U[t], float)[None]
        best = np.argsort(tot, axis=None, kind="stable")[:m]  # path-major order on ties
        paths = [(float(tot.flat[b]), paths[b // tot.shape[1]][1] + [int(b % tot.shape[1])]) for b in best]
        while committed < t and len({p[committed] for _, p in paths}) == 1:
            commit_at[committed] = t
            committed += 1
    return np.array(paths[0][1]), commit_at


def fill_missing(
    P: np.ndarray,
    missing: np.ndarray,
    ok: list[int],
    body: BodyProportions,
    peaks: np.ndarray,
    focal: float,
    centre: tuple[float, float],
) -> None:
    """Joints out of view (``missing`` (T, J)) get a stand-in for the robot, in place: their parent plus
    the nearest seen frame's parent-to-joint vector (earlier first), else the bone hanging straight down.
    They stay listed in ``missing``: a stand-in, not a measurement. A seen joint below a missing one (an
    ankle under an unseen knee) is put back on its own camera ray at its bone's length from the stand-in,
    on the side nearer the last seen direction."""
    from lfdkit.vision.render import TRACKED

    names = TRACKED + ["pelvis"]
    j = {n: k for k, n in enumerate(names)}
    for a, b in BONES:  # parents first: a missing knee is filled before its ankle
        jb, ja = j[b], j[a]
        if jb >= len(TRACKED):
            continue
        seen = [t for t in ok if not missing[t, jb] and np.isfinite(P[t, jb]).all()]
        for t in ok:
            if not missing[t, jb] and np.isfinite(P[t, jb]).all():
                continue
            src = max((u for u in seen if u < t), default=None)
            src = min((u for u in seen if u > t), default=None) if src is None else src
            v = P[src, jb] - P[src, ja] if src is not None else np.array([0.0, -body.length(a, b), 0.0])
            if missing[t, jb]:
                P[t, jb] = P[t, ja] + v
            else:  # seen in 2-D, lost in 3-D with its parent
                two = _on_ray(P[t, ja], camera_rays(peaks[t, jb], focal, centre), body.length(a, b))
                P[t, jb] = min(two, key=lambda q: float(np.linalg.norm(q - P[t, ja] - v)))


def bridge_hidden(samples: list[np.ndarray | None], hidden: np.ndarray) -> np.ndarray:
    """Joints hidden behind the body (``hidden`` (T, J) bool, from the joint maps' evidence: the far arm of a
    performer turned side on) bridged over time, in place: in each hidden frame every candidate of
    ``samples`` (each (N, J, 2) pixels or None = lost) moves so that its first (the map peaks) sits where the
    joint's position relative to the mid-hips, in torso image lengths (:func:`lfdkit.vision.detect.body_axes`),
    interpolates linearly between the nearest frames where it is seen (held beyond the first and the last).
    A hidden joint's map peaks on noise: measured on the shared CMU walks that turn round, 20-35 px from the
    joint, where a seen one is 1-3 px. A joint never seen keeps its peaks. Returns the bridged (T, J) mask."""
    from lfdkit.vision.detect import body_axes
    from lfdkit.vision.render import TRACKED

    hidden = np.asarray(hidden, bool)
    if hidden.shape != (len(samples), len(TRACKED)):
        raise InvalidArgument(f"hidden must be (frames, joints) = ({len(samples)}, {len(TRACKED)}), got {hidden.shape}")
    ok = [t for t, c in enumerate(samples) if c is not None]
    done = np.zeros_like(hidden)
    if len(ok) < 2 or not hidden[ok].any():
        return done
    P = np.array([samples[t][0] for t in ok])  # (K, J, 2)
    i = {n: k for k, n in enumerate(TRACKED)}
    pel = 0.5 * (P[:, i["l_hip"]] + P[:, i["r_hip"]])
    s = body_axes(P, TRACKED)[2][:, None]
    x = np.asarray(ok, float)
    for j in range(P.shape[1]):
        hid = hidden[ok, j]
        seen = ~hid & np.isfinite(P[:, j]).all(axis=1) & (s[:, 0] > 0)
        if not hid.any() or not seen.any():
            continue
        rel = (P[:, j] - pel) / np.maximum(s, 1e-9)
        ks = np.flatnonzero(hid & np.isfinite(P[:, j]).all(axis=1))  # out of view stays so
        new = pel[ks] + s[ks] * np.stack([np.interp(x[ks], x[seen], rel[seen, c]) for c in range(2)], axis=1)
        for k, q in zip(ks, new, strict=True):
            c = samples[ok[k]]
            c[:, j] += q - c[0, j]
            done[ok[k], j] = True
    return done


def smooth_peaks(samples: list[np.ndarray | None], n_joints: int, sigma: float) -> np.ndarray:
    """Each frame's first candidate (the map peaks, (J, 2) pixels) smoothed over time by a Gaussian of ``sigma``
    frames within unbroken runs of tracked frames (a joint out of view, NaN, is bridged linearly so it does
    not pull the rest, and stays NaN). Writes the smoothed peaks back into ``samples`` (each (N, J, 2) or
    None = lost) and returns them, (T, J, 2) (NaN where lost or out of view)."""
    from scipy.ndimage import gaussian_filter1d

    ok = [t for t, c in enumerate(samples) if c is not None]
    peaks = np.full((len(samples), n_joints, 2), np.nan)
    if not ok:
        return peaks
    peaks[ok] = np.array([samples[t][0] for t in ok])
    if sigma > 0 and len(ok) > 1:
        for r in np.split(np.array(ok), np.flatnonzero(np.diff(ok) > 1) + 1):
            seg = peaks[r]
            filled = seg.copy()
            for jj in range(seg.shape[1]):
                for c in range(2):
                    good = np.isfinite(seg[:, jj, c])
                    if good.any() and not good.all():
                        t = np.arange(len(seg))
                        filled[:, jj, c] = np.interp(t, t[good], seg[good, jj, c])
            sm = gaussian_filter1d(np.nan_to_num(filled), sigma, axis=0, mode="nearest")
            peaks[r] = np.where(np.isnan(seg), np.nan, sm)
    for t in ok:
        samples[t][0] = peaks[t]
    return peaks
