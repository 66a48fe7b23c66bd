"""Detection (paper 002, II-A/B): per-pixel part probability maps from the suit's RGB Gaussians, and joint
maps = the normalised product of the Gaussian-blurred maps of the two adjoining parts, blurred in the
frequency domain (FFT) as the paper; the lower-body joints from their colour patches directly."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lfdkit.errors import DataError
from lfdkit.vision.suit import JOINTS, PATCHES, SuitModel

#: limb joint -> (its parent joint, the bone's length / torso length, generous), parents first
REACH = {
    "l_elbow": ("l_shoulder", 0.45), "r_elbow": ("r_shoulder", 0.45),
    "l_wrist": ("l_elbow", 0.4), "r_wrist": ("r_elbow", 0.4),
    "l_knee": ("l_hip", 0.9), "r_knee": ("r_hip", 0.9),
    "l_ankle": ("l_knee", 0.9), "r_ankle": ("r_knee", 0.9),
}  # fmt: skip
#: limb joint -> the part that leads to it from its parent (a joint past the frame's edge leaves that part
#: cut by the edge, beyond the joint's estimate)
LIMB_TO = {
    "l_elbow": "l_upper_arm", "r_elbow": "r_upper_arm", "l_wrist": "l_forearm", "r_wrist": "r_forearm",
    "l_knee": "l_thigh", "r_knee": "r_thigh", "l_ankle": "l_shin", "r_ankle": "r_shin",
}  # fmt: skip
#: degrees over which :meth:`Detector.bent_elbows` blends from the map peak to the axes' crossing
BLEND_DEG = 15.0
#: elbow -> (upper arm, forearm): a bent elbow sits where the two limbs' axes cross
ELBOW_LIMBS = {"l_elbow": ("l_upper_arm", "l_forearm"), "r_elbow": ("r_upper_arm", "r_forearm")}
#: the limbs a joint patch sits between (its map is multiplied by their joint map: a hidden patch or a
#: look-alike colour elsewhere, such as the magenta hand next to the magenta ankle patch, no longer decides)
PATCH_NEIGHBOURS = {
    "l_knee": ("l_thigh", "l_shin"),
    "r_knee": ("r_thigh", "r_shin"),
    "l_ankle": ("l_shin", "l_foot"),
    "r_ankle": ("r_shin", "r_foot"),
}

#: the joints that can be hidden behind the body and bridged over time (:func:`lfdkit.systems.monocular.bridge_hidden`):
#: the arm joints (the torso's own, neck and hips, define the frame; the lower-body joints are patches)
HIDEABLE = ("l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist")

#: the limbs whose visible area tells which side of the body is nearer the camera (:meth:`Detector.near_side`)
SIDE_LIMBS = ("upper_arm", "forearm", "thigh", "shin")

__all__ = ["Detector", "JointMaps", "ELBOW_LIMBS", "HIDEABLE", "map_peak", "joint_positions", "body_axes", "apply_offsets", "fit_joint_offsets",
           "ClipOffsets", "offsets_from_peaks"]


@dataclass(frozen=True)
class JointMaps:
    """One frame's joint maps (:meth:`Detector.joint_maps`); ``maps[joint]`` reads a joint's map.

    maps : joint -> (H/k, W/k) probability map summing to 1 (all zeros where the joint is not visible)
    scale : k, the maps' downsampling from the frame (map pixel (x, y) is frame pixel ((x + .5) k - .5, ...))
    out_of_view : the joints judged past the frame's edge (their maps are not to be trusted)
    evidence : upper-body joint (:data:`lfdkit.vision.suit.JOINTS`) -> the largest value of the product of
        its two parts' blurred maps before normalising (0..1): mostly 0.05-0.2 where two parts are seen to
        meet (the shared CMU clips at 320 x 240), below 0.01 where one is hidden (the far arm of a body turned
        side on) and the map's peak is noise
    """

    maps: dict[str, np.ndarray]
    scale: int = 1
    out_of_view: tuple[str, ...] = ()
    evidence: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, joint: str) -> np.ndarray:
        return self.maps[joint]

    def __contains__(self, joint: object) -> bool:
        return joint in self.maps


class Detector:
    """Part and joint maps for frames of the calibrated size.

    ``sigma`` : blur of the part maps before their product (full-resolution pixels); ``prior`` : pixel
    prior of each part against the background; ``downsample`` : the maps are computed on the frame
    averaged over ``downsample`` x ``downsample`` pixel blocks (2: four times fewer pixels for the
    posteriors and the FFTs; :func:`joint_positions` maps peaks back to full-resolution pixels);
    ``elbow_axes``: the bend (degrees) from which :meth:`bent_elbows` places an elbow at its limbs' axes'
    crossing (None: never); ``elbow_max_move``: how far (full-resolution pixels) from its map peak the
    crossing is trusted fully (not at all beyond twice that).
    """

    def __init__(
        self,
        suit: SuitModel,
        *,
        sigma: float = 3.0,
        prior: float = 0.05,
        downsample: int = 2,
        gate_patches: bool = True,
        shoulder_prior: float = 0.35,
        reach: float = 1.5,
        elbow_axes: float | None = 60.0,
        elbow_max_move: float = 6.0,
    ) -> None:
        self.suit, self.sigma, self.k, self.gate_patches = suit, sigma, max(1, int(downsample)), gate_patches
        self.shoulder_prior, self.reach = shoulder_prior, reach
        self.elbow_axes, self.elbow_max_move = elbow_axes, elbow_max_move
        self.index = {n: i + 1 for i, n in enumerate(suit.labels)}
        inv = np.linalg.inv(suit.covs)
        logc = -0.5 * np.log(np.linalg.det(suit.covs))
        logprior = np.log(np.r_[1.0 - prior * len(suit.labels), np.full(len(suit.labels), prior)].clip(1e-6))
        # -1/2 (x-mu)' S^-1 (x-mu) + const as one matrix product over the monomials of x:
        # [x0^2, x1^2, x2^2, x0x1, x0x2, x1x2, x0, x1, x2, 1] @ W  (10, L+1)
        W = np.empty((10, len(inv)))
        for k, (A, mu) in enumerate(zip(inv, suit.means, strict=True)):
            b = A @ mu
            W[:, k] = [-0.5 * A[0, 0], -0.5 * A[1, 1], -0.5 * A[2, 2], -A[0, 1], -A[0, 2], -A[1, 2], *b,
                       -0.5 * mu @ b + logc[k] + logprior[k]]  # fmt: skip
        self._W32 = W.astype(np.float32)
        w, h = suit.size
        hs, ws = h // self.k, w // self.k
        fy, fx = np.fft.fftfreq(hs)[:, None], np.fft.rfftfreq(ws)[None]
        sd = sigma / self.k
        # a Gaussian in the frequency domain
        self._kernel32 = np.exp(-2 * (np.pi * sd) ** 2 * (fx**2 + fy**2)).astype(np.float32)

    def _check(self, frame: np.ndarray) -> np.ndarray:
        """The frame as float32 RGB in 0..1, averaged over k x k blocks (sums of the k^2 strided views:
        3x faster than a reshape-mean in float64, the largest cost of a frame before)."""
        frame = np.asarray(frame)
        w, h = self.suit.size
        if frame.shape[:2] != (h, w):
            raise DataError(f"frame size {frame.shape[1]}x{frame.shape[0]} does not match the calibration {w}x{h}")
        scale = np.float32(1.0 / (255.0 if frame.dtype == np.uint8 else 1.0))
        k = self.k
        if k == 1:
            return frame[..., :3].astype(np.float32) * scale
        hs, ws = h // k, w // k
        x = np.zeros((hs, ws, 3), np.float32)
        for dy in range(k):
            for dx in range(k):
                x += frame[dy : hs * k : k, dx : ws * k : k, :3]
        return x * (scale / (k * k))

    def part_maps(self, frame: np.ndarray) -> np.ndarray:
        """Posterior probability of each label per (downsampled) pixel, (L+1, H/k, W/k) float32; index 0 =
        background."""
        x = self._check(frame)
        h, w = x.shape[:2]
        r, g, b = x[..., 0].ravel(), x[..., 1].ravel(), x[..., 2].ravel()
        F = np.stack([r * r, g * g, b * b, r * g, r * b, g * b, r, g, b, np.ones_like(r)], axis=1)
        ll = F @ self._W32  # (HW, L+1)
        ll -= ll.max(1, keepdims=True)
        p = np.exp(ll)
        p /= p.sum(1, keepdims=True)
        return p.T.reshape(-1, h, w)

    def blur(self, maps: np.ndarray) -> np.ndarray:
        """Gaussian blur of (..., H, W) maps by multiplication in the frequency domain (float32 FFTs)."""
        from scipy import fft

        h, w = maps.shape[-2:]
        spec = fft.rfft2(np.asarray(maps, np.float32), workers=-1)
        return fft.irfft2(spec * self._kernel32, s=(h, w), workers=-1)

    def _near_neck(self, out: dict[str, np.ndarray], torso: tuple[np.ndarray, float]) -> None:
        """Weight the shoulder maps by closeness to the neck (a Gaussian of ``shoulder_prior`` torso
        lengths): where the upper arm hangs along the torso the two parts meet along the whole arm and
        the product alone peaks halfway down it (measured: 5-23 px low on the CMU walk)."""
        neck, s = torso
        h, w = out["neck"].shape
        two_var = 2 * (self.shoulder_prior * s) ** 2
        wy = np.exp(-((np.arange(h, dtype=np.float32) - neck[1]) ** 2) / two_var)
        wx = np.exp(-((np.arange(w, dtype=np.float32) - neck[0]) ** 2) / two_var)
        wgt = wy[:, None] * wx[None]  # separable Gaussian: two 1-D exps instead of one per pixel
        for j in ("l_shoulder", "r_shoulder"):
            out[j] = _normalised(out[j] * wgt, out[j])

    def joint_maps(self, parts: np.ndarray) -> JointMaps:
        """The joint maps of one frame's part maps (:meth:`part_maps`): see :class:`JointMaps`."""
        B = np.empty_like(parts)
        B[1:] = self.blur(parts[1:])  # the background map is not needed: one FFT pair fewer
        out, evidence = {}, {}
        for j, (a, b) in JOINTS.items():
            m = np.maximum(B[self.index[a]], 0) * np.maximum(B[self.index[b]], 0)
            evidence[j] = float(m.max())
            out[j] = _normalised(m)
        torso = _torso(out)  # neck and hips: read by the priors below, which do not change them
        if self.shoulder_prior > 0 and torso is not None:
            self._near_neck(out, torso)
        for j in PATCHES:
            m = _normalised(np.maximum(B[self.index[j]], 0))
            if self.gate_patches:  # times the joint map of the two limbs it joins (as the upper-body joints)
                a, b = PATCH_NEIGHBOURS[j]
                q = np.maximum(B[self.index[a]], 0) * np.maximum(B[self.index[b]], 0)
                t = q.sum()
                if t > 1e-9:
                    eps = 1e-4 / m.size  # either map alone still decides where the other is empty
                    m = _normalised((m + eps) * (q / t + eps))
            out[j] = m
        out["head"] = _normalised(np.maximum(B[self.index["head"]], 0))
        if self.reach > 0 and torso is not None:
            self._within_reach(out, torso[1])
        gone = self._out_of_view(B, out, torso[1]) if torso is not None else []
        return JointMaps(out, self.k, tuple(gone), evidence)

    def near_side(self, parts: np.ndarray) -> float:
        """Which side of the body is nearer the camera, from one frame's part maps (:meth:`part_maps`): the
        left limbs' visible area (pixels more likely theirs than not) minus the right limbs'
        (:data:`SIDE_LIMBS`), over their sum, in [-1, 1]; > 0 the left side nearer, NaN with no limb in view.
        A body turned from the camera hides its far side's limbs behind the torso and the near side's limbs
        (and shows the near side larger); a single frame of a walk can say the opposite while the legs
        cross, so :func:`lfdkit.systems.monocular.lift_sequence` smooths it over time. It gives the turn's
        sign, which one camera's joints cannot (:func:`lfdkit.vision.lift.turn_torso`)."""
        area = {s: sum(int((parts[self.index[f"{s}_{limb}"]] > 0.5).sum()) for limb in SIDE_LIMBS) for s in "lr"}
        total = area["l"] + area["r"]
        return (area["l"] - area["r"]) / total if total > 0 else float("nan")

    def bent_elbows(self, parts: np.ndarray, maps: JointMaps) -> dict[str, np.ndarray]:
        """Elbow -> its position (2,) in full-resolution pixels, for each arm bent in the image: where the
        principal axes of the upper arm's and the forearm's pixels cross (``parts`` from :meth:`part_maps`,
        ``maps`` its :meth:`joint_maps`), fully from a bend of ``elbow_axes`` degrees, blended with the map
        peak over the :data:`BLEND_DEG` below it (so the elbow does not jump between the two), and
        fading back to the peak as the crossing lies ``elbow_max_move`` to twice that pixels from it.
        Arms bent less keep their peak: there the crossing is ill-conditioned.

        The elbow's joint map is the product of the two limbs' blurred maps, which peaks in the inner
        corner of a bend, not at the joint (measured on the CMU wave's raised right arm, bent 60-180
        degrees: the peak 4.3 px from the true elbow, the axes' crossing 2.8 px (median))."""
        if self.elbow_axes is None:
            return {}
        torso = _torso(maps)
        if torso is None:
            return {}
        s, k = torso[1], self.k
        out = {}
        for elbow, (upper, fore) in ELBOW_LIMBS.items():
            if elbow in maps.out_of_view or _peak(maps[elbow]) is None:
                continue
            sh, el = _peak(maps[elbow.replace("elbow", "shoulder")]), np.array(map_peak(maps[elbow]))
            if sh is None:
                continue
            a = _limb_axis(parts[self.index[upper]], sh, self.reach * REACH[elbow][1] * s)
            b = _limb_axis(parts[self.index[fore]], el, self.reach * REACH[elbow.replace("elbow", "wrist")][1] * s)
            if a is None or b is None:
                continue
            (p, u), (q, v) = a, b
            bend = float(np.degrees(np.arccos(min(1.0, abs(float(u @ v))))))
            w = min(max((bend - self.elbow_axes + BLEND_DEG) / BLEND_DEG, 0.0), 1.0)
            if w == 0.0:
                continue
            st = np.linalg.solve(np.column_stack([u, -v]), q - p)  # p + st[0] u = q + st[1] v
            x = p + st[0] * u
            w *= min(max(2.0 - np.linalg.norm(x - el) * k / self.elbow_max_move, 0.0), 1.0)
            if w > 0.0:
                out[elbow] = (el + w * (x - el) + 0.5) * k - 0.5
        return out

    def _out_of_view(self, blurred: np.ndarray, out: dict[str, np.ndarray], s: float) -> list[str]:
        """Limb joints past the frame's edge: the part leading to the joint (:data:`LIMB_TO`) ends at the
        edge (its pixel farthest from the parent joint lies on the border), so the limb goes on out of the
        picture and whatever the joint map peaks on is not the joint. (Measured on the CMU walk filmed
        from 4 m: the right ankle left the frame for 6 frames and was put 41-62 px up the shin.)"""
        h, w = blurred.shape[1:]
        gone: list[str] = []
        for j, part in LIMB_TO.items():
            parent, ratio = REACH[j]
            if parent in gone:  # beyond a joint that is out of view
                gone.append(j)
                continue
            b = blurred[self.index[part]]
            if max(b[:2].max(), b[-2:].max(), b[:, :2].max(), b[:, -2:].max()) <= 0.3:
                continue  # the limb does not touch the border (nearly always): nothing to look at
            p_par = _peak(out[parent])
            if p_par is None:
                continue
            ys, xs = np.nonzero(b > 0.3)  # blurred: stray pixels do not count
            d = np.hypot(xs - p_par[0], ys - p_par[1])
            near = d <= 1.5 * ratio * s  # the limb itself, not the same colour elsewhere
            if near.sum() < 3:
                continue
            k = np.flatnonzero(near)[int(np.argmax(d[near]))]
            if min(xs[k], ys[k], w - 1 - xs[k], h - 1 - ys[k]) <= 1:
                gone.append(j)
        return gone

    def _within_reach(self, out: dict[str, np.ndarray], s: float) -> None:
        """Keep each limb joint's map within ``reach`` x its bone's longest image length of its parent's
        peak, parents first (:data:`REACH`: bone length / torso length, generous; a bone seen at an angle
        only looks shorter). A look-alike colour elsewhere (the magenta hand next to the magenta ankle
        patch) no longer moves the joint across the body (measured: 40-100 px jumps on the CMU walk)."""
        h, w = out["neck"].shape
        for j, (parent, ratio) in REACH.items():
            p = _peak(out[parent])
            if p is None:
                continue
            R = self.reach * ratio * s
            y0, y1 = max(int(p[1] - R), 0), min(int(p[1] + R) + 2, h)
            x0, x1 = max(int(p[0] - R), 0), min(int(p[0] + R) + 2, w)
            if y0 >= y1 or x0 >= x1:
                continue
            yy = np.arange(y0, y1, dtype=np.float32)[:, None] - p[1]
            xx = np.arange(x0, x1, dtype=np.float32)[None] - p[0]
            m = np.zeros_like(out[j])  # only the disc's bounding box is looked at
            m[y0:y1, x0:x1] = out[j][y0:y1, x0:x1] * (xx * xx + yy * yy <= R * R)
            out[j] = _normalised(m, out[j])


def _normalised(m: np.ndarray, empty: np.ndarray | None = None) -> np.ndarray:
    """``m / m.sum()``; when ``m`` has no mass, ``empty`` (the map before a prior emptied it) or zeros."""
    t = m.sum()
    if t > 1e-9:
        return m / t
    return np.zeros_like(m) if empty is None else empty


def _torso(out: dict[str, np.ndarray]) -> tuple[np.ndarray, float] | None:
    """The neck's map peak (x, y) and the torso's image length (map pixels), or None when not seen."""
    neck, lh, rh = (_peak(out[n]) for n in ("neck", "l_hip", "r_hip"))
    if neck is None or lh is None or rh is None:
        return None
    s = float(np.linalg.norm(neck - 0.5 * (lh + rh)))
    return (neck, s) if s >= 1.0 else None


def _limb_axis(m: np.ndarray, centre: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The principal axis of a part's pixels (posterior > 0.5) within ``radius`` of ``centre`` (map pixels):
    (a point on it (2,), its unit direction (2,)), or None with fewer than 5 pixels or no clear direction."""
    h, w_ = m.shape
    y0, x0 = max(int(centre[1] - radius), 0), max(int(centre[0] - radius), 0)
    y1, x1 = min(int(centre[1] + radius) + 2, h), min(int(centre[0] + radius) + 2, w_)
    ys, xs = np.nonzero(m[y0:y1, x0:x1] > 0.5)  # only the disc's bounding box is looked at
    ys, xs = ys + y0, xs + x0
    near = (xs - centre[0]) ** 2 + (ys - centre[1]) ** 2 <= radius * radius
    if near.sum() < 5:
        return None
    X = np.column_stack([xs[near], ys[near]]).astype(float)
    w = m[ys[near], xs[near]].astype(float)
    mu = w @ X / w.sum()
    C = ((X - mu).T * w) @ (X - mu) / w.sum()
    ev, V = np.linalg.eigh(C)
    if ev[1] < 1.5 * max(ev[0], 1e-9):  # a blob, not a limb: no axis to speak of
        return None
    return mu, V[:, 1]


def _peak(m: np.ndarray) -> np.ndarray | None:
    if not m.max() > 0:
        return None
    y, x = np.unravel_index(int(np.argmax(m)), m.shape)
    return np.array([x, y], float)


def map_peak(m: np.ndarray) -> tuple[float, float]:
    """The peak of a map (H, W) to a fraction of a map pixel, (x, y): the probability-weighted centroid of
    the 3 x 3 pixels around its largest value. The maps are computed at half resolution, so the plain
    maximum is quantised to 2 full-resolution pixels; measured on the CMU clips at 320x240, the centroid
    lowers the mean 2-D joint error by 5-11 % (wave 2.05 -> 1.95 px, walk 1.60 -> 1.45)."""
    y, x = np.unravel_index(int(np.argmax(m)), m.shape)
    h, w = m.shape
    y0, y1, x0, x1 = max(y - 1, 0), min(y + 2, h), max(x - 1, 0), min(x + 2, w)
    win = m[y0:y1, x0:x1]
    t = float(win.sum())
    if not t > 0:
        return float(x), float(y)
    return float(win.sum(0) @ np.arange(x0, x1)) / t, float(win.sum(1) @ np.arange(y0, y1)) / t


def joint_positions(maps: JointMaps, names: list[str], min_mass: float = 1e-12) -> np.ndarray:
    """The peak of each joint map (:func:`map_peak`), (J, 2) full-resolution pixels (x right, y down); NaN
    where the map is empty or the joint is out of view (``maps.out_of_view``)."""
    s = maps.scale
    gone = set(maps.out_of_view)
    out = np.full((len(names), 2), np.nan)
    for k, n in enumerate(names):
        m = maps[n]
        if n not in gone and m.max() > min_mass:
            x, y = map_peak(m)
            out[k] = ((x + 0.5) * s - 0.5, (y + 0.5) * s - 0.5)
    return out


def body_axes(P: np.ndarray, names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The body's image axes of 2-D poses (..., J, 2): ``u`` (..., 2) along the torso (mid-hips to neck),
    ``v`` (..., 2) across it toward the left hip, and the torso's image length ``s`` (...,) pixels."""
    i = {n: k for k, n in enumerate(names)}
    P = np.asarray(P, float)
    lh, rh = P[..., i["l_hip"], :], P[..., i["r_hip"], :]
    u = P[..., i["neck"], :] - 0.5 * (lh + rh)
    s = np.linalg.norm(u, axis=-1)
    u = u / np.maximum(s, 1e-9)[..., None]
    v = np.stack([u[..., 1], -u[..., 0]], axis=-1)
    side = np.sign(np.sum((lh - rh) * v, axis=-1))
    return u, v * np.where(side == 0, 1.0, side)[..., None], s


def apply_offsets(P: np.ndarray, offsets: dict[str, tuple[float, float]], names: list[str]) -> np.ndarray:
    """Move detected joints (..., J, 2) by their calibrated offsets ``(a, b)`` in torso lengths along
    :func:`body_axes` ``u`` and ``v``: ``p + s (a u + b v)``. Joints without an offset stay."""
    if not offsets:
        return np.asarray(P, float)
    u, v, s = body_axes(P, names)
    ab = np.array([offsets.get(n, (0.0, 0.0)) for n in names], float)  # (J, 2)
    d = ab[:, 0, None] * u[..., None, :] + ab[:, 1, None] * v[..., None, :]  # (..., J, 2)
    return np.asarray(P, float) + s[..., None, None] * d


@dataclass(frozen=True)
class ClipOffsets:
    """Joint offsets measured over frames (:func:`offsets_from_peaks`): joint -> the mean (a, b) in torso lengths
    along :func:`body_axes`, joint -> its variance (a, b) between the frames, joint -> the frames counted."""

    mean: dict[str, tuple[float, float]]
    var: dict[str, tuple[float, float]]
    frames: dict[str, int]


def fit_joint_offsets(
    det: Detector, frames: np.ndarray, joints2d: np.ndarray, names: list[str]
) -> dict[str, tuple[float, float]]:
    """Per joint the mean offset from its map peak to the labelled joint (frames (N, H, W, 3), joints2d
    (N, J, 2) pixels, NaN = not labelled), in torso lengths along the body axes.

    A joint map peaks where its two parts meet *in the image*, which is not the joint: the torso's
    silhouette ends above the neck and inside the shoulders (measured 8 px and 4-8 px at 320x240). The
    offsets are a property of the suit and the detector, so they are fitted once at calibration."""
    return offsets_from_peaks(np.array([joint_positions(det.joint_maps(det.part_maps(f)), names) for f in frames]),
                              joints2d, names).mean  # fmt: skip


def offsets_from_peaks(peaks: np.ndarray, joints2d: np.ndarray, names: list[str]) -> ClipOffsets:
    """The joint offsets (:func:`fit_joint_offsets`) from map peaks (N, J, 2) and the true or labelled joints
    (N, J, 2) pixels of ``names`` (NaN: not labelled / not detected): per joint the move from peak to joint in
    torso lengths along :func:`body_axes`, its mean and variance over the frames where both are known."""
    peaks, J = np.asarray(peaks, float), np.asarray(joints2d, float)
    if J.shape != peaks.shape or J.ndim != 3:
        raise DataError(f"labelled joints {J.shape} do not match the peaks {peaks.shape} (frames x joints x 2)")
    u, v, s = body_axes(peaks, names)
    d = (J - peaks) / s[:, None, None]
    ab = np.stack([np.einsum("tjk,tk->tj", d, u), np.einsum("tjk,tk->tj", d, v)], axis=-1)  # (N, J, 2)
    mean, var, frames = {}, {}, {}
    for k, name in enumerate(names):
        x = ab[:, k][np.isfinite(ab[:, k]).all(axis=1)]
        if len(x):
            mean[name] = (float(x[:, 0].mean()), float(x[:, 1].mean()))
            var[name] = (float(x[:, 0].var()), float(x[:, 1].var()))
            frames[name] = len(x)
    return ClipOffsets(mean, var, frames)
