"""Film any Motion wearing the colour suit from one camera: MuJoCo offscreen rendering of a posed capsule
body (one mocap body per part), with ground truth (3-D joints, 2-D projections, camera) and per-pixel
part labels (segmentation rendering) for calibration."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from lfdkit.errors import DataError, LfdError
from lfdkit.motion.motion import Motion
from lfdkit.progress import bar
from lfdkit.vision.suit import JOINTS, PARTS, PATCHES, SuitSpec

__all__ = ["Camera", "SuitRenderer", "TRACKED", "AUTO_DISTANCES", "framing_renderer"]

#: the 2-D/3-D joints the pipeline tracks (upper-body joints from part pairs, lower-body patches, head)
TRACKED = ["head", *JOINTS, *PATCHES]


def focal_px(fovy: float, height: int) -> float:
    """Focal length in pixels of a pinhole camera with vertical field of view ``fovy`` (deg), image ``height`` px."""
    return 0.5 * height / float(np.tan(np.deg2rad(fovy) / 2))


@dataclass
class Camera:
    """A pinhole camera looking at ``target`` from ``distance`` metres at ``azimuth`` degrees around z
    (0 = in front of the subject, on its forward axis) and ``height`` metres; ``fovy`` degrees."""

    distance: float = 4.0
    azimuth: float = 0.0
    height: float = 1.0
    target_height: float = 0.95
    fovy: float = 45.0

    def pose(self, centre: np.ndarray, forward: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera position (3,) and rotation (3, 3) (columns: image right, image up, backward) in the world."""
        a = np.deg2rad(self.azimuth)
        f = np.array([forward[0], forward[1], 0.0])
        f /= max(np.linalg.norm(f), 1e-9)
        left = np.cross([0.0, 0.0, 1.0], f)
        d = np.cos(a) * f + np.sin(a) * left
        pos = np.array([centre[0], centre[1], 0.0]) + self.distance * d + [0.0, 0.0, self.height]
        look = np.array([centre[0], centre[1], self.target_height]) - pos
        back = -look / np.linalg.norm(look)
        right = np.cross([0.0, 0.0, 1.0], back)
        right /= np.linalg.norm(right)
        up = np.cross(back, right)
        return pos, np.column_stack([right, up, back])

    def project(self, P: np.ndarray, pos: np.ndarray, R: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """World points (..., 3) -> pixel coordinates (..., 2) (x right, y down), image ``size`` (W, H)."""
        w, h = size
        c = (np.asarray(P, float) - pos) @ R  # camera coordinates: x right, y up, z backward
        f = focal_px(self.fovy, h)
        z = np.maximum(-c[..., 2], 1e-6)
        return np.stack([0.5 * w + f * c[..., 0] / z, 0.5 * h - f * c[..., 1] / z], axis=-1)


class SuitRenderer:
    """Render ``motion`` (positions in metres, z up) in the suit.

    Parameters: ``size`` (W, H) pixels, ``camera``, ``noise`` (sensor noise std, 0..1 RGB), ``blur`` (Gaussian
    blur sigma, pixels), ``seed``.
    """

    def __init__(
        self,
        motion: Motion,
        spec: SuitSpec | None = None,
        *,
        camera: Camera | None = None,
        size: tuple[int, int] = (320, 240),
        noise: float = 0.01,
        blur: float = 0.0,
        seed: int = 0,
    ) -> None:
        self.motion, self.spec, self.camera = motion, spec or SuitSpec(), camera or Camera()
        self.size, self.noise, self.blur, self.rng = size, noise, blur, np.random.default_rng(seed)
        names = {k for a, b, _ in PARTS.values() for k in (a, b)} | set(PATCHES)
        missing = [n for n in sorted(names) if not motion.has_landmarks(n)]
        if missing:
            raise DataError(f"the motion lacks the landmark(s) {', '.join(missing)} the suit needs")
        self._idx = {n: motion.joint_index(motion.landmark_name(n)) for n in names}
        self._build()

    def landmark(self, name: str) -> np.ndarray:
        return self.motion.positions[:, self._idx[name]]

    def _build(self) -> None:
        spec = mujoco.MjSpec()
        spec.visual.global_.offwidth = max(640, self.size[0])
        spec.visual.global_.offheight = max(480, self.size[1])
        spec.visual.headlight.ambient = [0.55, 0.55, 0.55]
        spec.visual.headlight.diffuse = [0.45, 0.45, 0.45]
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[10, 10, 0.1], rgba=[0.55, 0.55, 0.55, 1])
        self.lengths = {}
        for name, (a, b, r) in PARTS.items():
            L = float(np.median(np.linalg.norm(self.landmark(b) - self.landmark(a), axis=1)))
            self.lengths[name] = L
            body = spec.worldbody.add_body(name=name, mocap=True)
            body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[r, max(L / 2, 1e-3), 0],
                          rgba=[*self.spec.colours[name], 1.0], contype=0, conaffinity=0)  # fmt: skip
        for name, r in PATCHES.items():
            body = spec.worldbody.add_body(name=name, mocap=True)
            body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[r, 0, 0],
                          rgba=[*self.spec.colours[name], 1.0], contype=0, conaffinity=0)  # fmt: skip
        self.model = spec.compile()
        self.label_of_geom = np.zeros(self.model.ngeom, dtype=np.int32)
        for k, name in enumerate(self.spec.labels):
            self.label_of_geom[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, name)] = k + 1
        fwd = np.cross(self.landmark("l_hip")[0] - self.landmark("r_hip")[0], [0, 0, 1.0])
        centre = self.landmark("pelvis").mean(0)
        self.cam_pos, self.cam_R = self.camera.pose(centre, fwd)

    def _pose(self, d: mujoco.MjData, t: int) -> None:
        m = self.model
        for name, (a, b, _) in PARTS.items():
            pa, pb = self.landmark(a)[t], self.landmark(b)[t]
            i = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)]
            d.mocap_pos[i] = 0.5 * (pa + pb)
            q = np.zeros(4)
            v = pb - pa
            n = np.linalg.norm(v)
            mujoco.mju_quatZ2Vec(q, v / n if n > 1e-9 else np.array([0, 0, 1.0]))
            d.mocap_quat[i] = q
        for name in PATCHES:
            i = m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)]
            d.mocap_pos[i] = self.landmark(name)[t]
        mujoco.mj_forward(m, d)

    def truth(self) -> dict[str, np.ndarray]:
        """Ground truth: ``joints3d`` (T, J, 3) m, ``joints2d`` (T, J, 2) px for :data:`TRACKED`, camera."""
        J = np.stack([self.landmark(n) for n in TRACKED], axis=1)
        return {
            "joints": np.array(TRACKED),
            "joints3d": J,
            "joints2d": self.camera.project(J, self.cam_pos, self.cam_R, self.size),
            "cam_pos": self.cam_pos,
            "cam_R": self.cam_R,
            "fovy": np.array(self.camera.fovy),
            "size": np.array(self.size),
            "fps": np.array(self.motion.fps),
        }

    def calibration_frames(
        self, n: int | None = None, candidates: int | None = None
    ) -> tuple[list[int], np.ndarray, np.ndarray]:
        """At least ``n`` frames (default :data:`lfdkit.vision.calibrate.CALIB_FRAMES`) that together show every
        part of the suit, chosen among ``candidates`` (default ``CALIB_CANDIDATES``) spread over the clip
        (:func:`lfdkit.vision.calibrate.choose_calibration_frames`): (clip frame indices, their RGB frames
        (k, H, W, 3) uint8, their label images (k, H, W))."""
        from lfdkit.vision.calibrate import CALIB_CANDIDATES, CALIB_FRAMES, choose_calibration_frames, part_pixels

        n = CALIB_FRAMES if n is None else n
        candidates = CALIB_CANDIDATES if candidates is None else candidates

        T = self.motion.n_frames
        cand = np.unique(np.linspace(0, T - 1, max(n, min(T, candidates))).round().astype(int))
        rgb, lab = self.render(cand.tolist(), labels=True)
        pick = choose_calibration_frames(part_pixels(lab, len(self.spec.labels)), n, names=self.spec.labels)
        return [int(cand[k]) for k in pick], rgb[pick], lab[pick]

    def render(self, frames: list[int] | None = None, labels: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """RGB frames (N, H, W, 3) uint8 and, with ``labels``, label images (N, H, W) (0 = background)."""
        w, h = self.size
        frames = list(range(self.motion.n_frames)) if frames is None else list(frames)
        d = mujoco.MjData(self.model)
        try:
            r = mujoco.Renderer(self.model, height=h, width=w)
        except Exception as e:  # noqa: BLE001 - no GL backend
            raise LfdError(f"offscreen rendering is not available ({e}); set MUJOCO_GL=egl or osmesa") from None
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        look = -self.cam_R[:, 2]
        cam.lookat[:] = self.cam_pos + look * 3.0
        cam.distance = 3.0
        cam.azimuth = float(np.rad2deg(np.arctan2(look[1], look[0])))
        cam.elevation = float(np.rad2deg(np.arcsin(np.clip(look[2], -1, 1))))
        self.model.vis.global_.fovy = self.camera.fovy
        out = np.empty((len(frames), h, w, 3), np.uint8)
        lab = np.empty((len(frames), h, w), np.int32) if labels else None
        try:
            for k, t in enumerate(bar(frames, desc="suit video", unit="frame")):
                self._pose(d, t)
                r.update_scene(d, cam)
                img = r.render().astype(float) / 255.0
                if self.blur > 0:
                    from scipy.ndimage import gaussian_filter

                    img = gaussian_filter(img, (self.blur, self.blur, 0))
                if self.noise > 0:
                    img = img + self.rng.normal(0, self.noise, img.shape)
                out[k] = np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)
                if labels:
                    r.enable_segmentation_rendering()
                    r.update_scene(d, cam)
                    seg = r.render()[..., 0]
                    r.disable_segmentation_rendering()
                    lab[k] = np.where(seg >= 0, self.label_of_geom[np.clip(seg, 0, None)], 0)
        finally:
            r.close()
        return out, lab


#: camera distances (m) tried, nearest first, by :func:`framing_renderer` (``video render --distance auto``)
AUTO_DISTANCES = (4.0, 5.0, 6.0, 7.0)


def framing_renderer(
    motion: Motion, distances=AUTO_DISTANCES, *, azimuth: float = 0.0, size: tuple[int, int] = (320, 240),
    margin: float = 4.0, **kw,
) -> SuitRenderer:  # fmt: skip
    """The renderer (``kw``: :class:`SuitRenderer`'s noise, blur, seed) filming ``motion`` from the nearest of
    ``distances`` (m) that keeps every tracked joint ``margin`` px inside the frame over the whole clip (a walk
    toward the camera needs more); the furthest when none does. Its distance: ``.camera.distance``."""
    for dist in distances:
        r = SuitRenderer(motion, camera=Camera(distance=dist, azimuth=azimuth), size=size, **kw)
        j2 = r.truth()["joints2d"]
        if ((j2 >= margin) & (j2 < np.array(size) - margin)).all():
            break
    return r


def truth_in_camera(truth: dict) -> np.ndarray:
    """Renderer ground truth (``SuitRenderer.truth()`` or its .npz) -> camera-coordinate joints (T, J+1, 3)
    of :data:`TRACKED` + pelvis (mid-hips), the layout :func:`track` returns."""
    cam = (np.asarray(truth["joints3d"]) - truth["cam_pos"]) @ truth["cam_R"]
    i = {n: k for k, n in enumerate(TRACKED)}
    return np.concatenate([cam, 0.5 * (cam[:, i["l_hip"]] + cam[:, i["r_hip"]])[:, None]], axis=1)
