"""3-D replays of a run as a Rerun recording (``--rerun out.rrd``; extra ``viz``: ``rerun-sdk``).

One recording holds, on the timelines ``frame`` (sequence) and ``time`` (seconds) at the run's rate: the
robot's bodies (its MuJoCo model's visual geoms -- meshes, capsules, boxes, spheres, cylinders, ellipsoids --
logged once in each body's frame, and each body's world pose per frame), people as skeletons (points and
bones), any point sets (IK targets, contact points) and a latent trajectory (``latent/path``: the path so
far, ``latent/now``: the current point). Open it with ``rerun out.rrd`` (the viewer comes with the
``rerun-sdk`` package).

Entity paths: ``robot/<body>`` (transform) and ``robot/<body>/geom_<k>`` (static geometry), ``<name>/joints``
and ``<name>/bones`` for a skeleton, ``<name>`` for points, ``latent/path`` and ``latent/now``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from lfdkit.errors import DataError, InvalidArgument, require

__all__ = ["Replay3D", "stretch"]


def stretch(a: np.ndarray, n: int) -> np.ndarray:
    """Frames of ``a`` (T, ...) shown over ``n`` frames (nearest; another rate or a re-timed robot)."""
    a = np.asarray(a)
    if len(a) == n or len(a) == 0:
        return a
    return a[np.clip(np.round(np.linspace(0, len(a) - 1, n)).astype(int), 0, len(a) - 1)]


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


class Replay3D:
    """A Rerun recording written to ``path`` (.rrd) with ``frames`` frames at ``fps``; log into it, then
    :meth:`save` (or use it as a context manager)."""

    def __init__(self, path: str | Path, frames: int, fps: float, *, name: str = "lfdkit") -> None:
        rr = require("rerun", "3-D replays (--rerun)")
        if Path(path).suffix.lower() != ".rrd":
            raise InvalidArgument(f"a Rerun recording must end in .rrd, got {path}")
        if frames < 1 or not fps > 0:
            raise InvalidArgument(f"a replay needs frames >= 1 and fps > 0, got {frames} frames at {fps}")
        self.rr, self.path, self.frames, self.fps = rr, Path(path), int(frames), float(fps)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream(name)
        self.rec.save(str(self.path))
        self.rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        idx = np.arange(self.frames)
        self._index = [rr.TimeColumn("frame", sequence=idx), rr.TimeColumn("time", duration=idx / self.fps)]

    def _frames(self, a: np.ndarray, what: str) -> np.ndarray:
        a = np.asarray(a, float)
        if len(a) != self.frames:
            raise DataError(f"{what}: {len(a)} frames for a replay of {self.frames} (stretch() it first)")
        return a

    def frame(self, entity: str, translation=(0.0, 0.0, 0.0), rotation: np.ndarray | None = None) -> None:
        """Place ``entity`` and everything under it: a fixed ``translation`` (3,) m and ``rotation`` (3, 3)."""
        rr = self.rr
        R = np.eye(3) if rotation is None else np.asarray(rotation, float)
        self.rec.log(entity, rr.Transform3D(translation=np.asarray(translation, float), mat3x3=R), static=True)

    # ------------------------------------------------------------------ robot
    def robot(self, robot, qpos: np.ndarray, entity: str = "robot") -> None:
        """The robot's visual geoms posed by ``qpos`` (T, nq) MuJoCo positions (``robot.qpos(q)`` of joint
        angles)."""
        import mujoco

        rr = self.rr
        m = robot.model
        qpos = self._frames(qpos, "robot qpos")
        if qpos.shape[1] != m.nq:
            raise DataError(f"robot qpos has {qpos.shape[1]} columns, the model {m.nq}")
        d = mujoco.MjData(m)
        xpos = np.empty((self.frames, m.nbody, 3))
        xquat = np.empty((self.frames, m.nbody, 4))
        for t in range(self.frames):
            d.qpos[:] = qpos[t]
            mujoco.mj_kinematics(m, d)
            xpos[t], xquat[t] = d.xpos, d.xquat
        bodies = sorted({int(m.geom_bodyid[g]) for g in range(m.ngeom) if self._visible(m, g)})
        for b in bodies:
            path = f"{entity}/{self._body_name(m, b)}"
            for g in np.flatnonzero(m.geom_bodyid == b):
                if self._visible(m, int(g)):
                    self._geom(m, int(g), f"{path}/geom_{int(g)}")
            self.rec.send_columns(path, indexes=self._index,
                                  columns=rr.Transform3D.columns(translation=xpos[:, b], quaternion=_xyzw(xquat[:, b])))  # fmt: skip

    @staticmethod
    def _body_name(m, b: int) -> str:
        import mujoco

        return mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body_{b}"

    @staticmethod
    def _visible(m, g: int) -> bool:
        import mujoco

        rgba = m.mat_rgba[m.geom_matid[g]] if m.geom_matid[g] >= 0 else m.geom_rgba[g]
        return m.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE and m.geom_group[g] <= 2 and rgba[3] > 0 and m.geom_bodyid[g] > 0

    def _geom(self, m, g: int, path: str) -> None:
        import mujoco

        rr, T = self.rr, mujoco.mjtGeom
        rgba = m.mat_rgba[m.geom_matid[g]] if m.geom_matid[g] >= 0 else m.geom_rgba[g]
        color = (np.clip(rgba, 0, 1) * 255).astype(np.uint8)
        pos, quat, size, kind = m.geom_pos[g], _xyzw(m.geom_quat[g]), m.geom_size[g], m.geom_type[g]
        self.rec.log(path, rr.Transform3D(translation=pos, quaternion=quat), static=True)
        if kind == T.mjGEOM_CAPSULE:  # Rerun's capsule starts at its origin and runs along +z
            arch = rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=[color])
        elif kind == T.mjGEOM_CYLINDER:
            arch = rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=[color])
        elif kind == T.mjGEOM_BOX:
            arch = rr.Boxes3D(half_sizes=[size], colors=[color], fill_mode="solid")
        elif kind == T.mjGEOM_SPHERE:
            arch = rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=[color], fill_mode="solid")
        elif kind == T.mjGEOM_ELLIPSOID:
            arch = rr.Ellipsoids3D(half_sizes=[size], colors=[color], fill_mode="solid")
        elif kind == T.mjGEOM_MESH:
            k = m.geom_dataid[g]
            v0, nv = m.mesh_vertadr[k], m.mesh_vertnum[k]
            f0, nf = m.mesh_faceadr[k], m.mesh_facenum[k]
            arch = rr.Mesh3D(vertex_positions=m.mesh_vert[v0 : v0 + nv], triangle_indices=m.mesh_face[f0 : f0 + nf],
                             albedo_factor=color)  # fmt: skip
        else:  # height fields, SDFs: not drawn
            return
        self.rec.log(path, arch, static=True)

    # ------------------------------------------------------------------ people and points
    def skeleton(self, entity: str, positions: np.ndarray, bones: Sequence[tuple[int, int]],
                 color=(230, 120, 40)) -> None:  # fmt: skip
        """A person: joint ``positions`` (T, J, 3) m and ``bones`` (pairs of joint indices)."""
        rr = self.rr
        P = self._frames(positions, entity)
        if P.ndim != 3 or P.shape[2] != 3:
            raise DataError(f"{entity}: joint positions must be (T, J, 3), got {P.shape}")
        self.points(f"{entity}/joints", P, color=color, radius=0.015)
        B = np.asarray(bones, int).reshape(-1, 2)
        self.rec.log(f"{entity}/bones", rr.LineStrips3D([], colors=[color], radii=[0.008]), static=True)
        for t in range(self.frames):
            self.rec.set_time("frame", sequence=t)
            self.rec.set_time("time", duration=t / self.fps)
            self.rec.log(f"{entity}/bones", rr.LineStrips3D(P[t][B]))
        self.rec.reset_time()

    def points(self, entity: str, points: np.ndarray, *, color=(40, 160, 230), radius: float = 0.02) -> None:
        """Points per frame: (T, 3) or (T, K, 3) m (targets, contact points); NaN rows are not drawn."""
        rr = self.rr
        P = self._frames(points, entity)
        P = P[:, None] if P.ndim == 2 else P
        ok = np.isfinite(P).all(axis=2)
        flat = P[ok]
        self.rec.log(entity, rr.Points3D([], colors=[color], radii=[radius]), static=True)
        self.rec.send_columns(entity, indexes=self._index,
                              columns=rr.Points3D.columns(positions=flat).partition(ok.sum(axis=1)))  # fmt: skip

    def latent(self, Z: np.ndarray, entity: str = "latent") -> None:
        """A latent trajectory (T, Q): its first three coordinates as a growing path and the current point
        (Q < 3 padded with zeros)."""
        rr = self.rr
        Z = self._frames(Z, entity)
        Z = Z.reshape(len(Z), -1)[:, :3]
        Z = np.pad(Z, ((0, 0), (0, 3 - Z.shape[1])))
        self.points(f"{entity}/now", Z, color=(200, 40, 160), radius=0.03)
        for t in range(self.frames):
            self.rec.set_time("frame", sequence=t)
            self.rec.set_time("time", duration=t / self.fps)
            self.rec.log(f"{entity}/path", rr.LineStrips3D([Z[: t + 1]], colors=[(200, 40, 160)]))
        self.rec.reset_time()

    def save(self) -> Path:
        """Finish writing the file."""
        self.rec.flush()
        self.rec.disconnect()
        return self.path

    def __enter__(self) -> Replay3D:
        return self

    def __exit__(self, *exc) -> None:
        self.save()
