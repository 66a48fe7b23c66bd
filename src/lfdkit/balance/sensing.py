"""The robot's sensor-based state: kinematic latent, torso gyro, support margin of the centre of pressure,
torso tilt (paper 002: s_t = [k_t; d_t])."""

from __future__ import annotations

import mujoco
import numpy as np

from lfdkit.errors import InvalidArgument
from lfdkit.robots.robot import Robot

__all__ = ["StateReader", "support_margin"]


def _hull(P: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points, counter-clockwise (monotone chain)."""
    P = np.unique(np.round(P, 9), axis=0)
    if len(P) < 3:
        return P

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in P:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in P[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def support_margin(cop: np.ndarray, corners: np.ndarray) -> float:
    """Signed distance (m) of the CoP (2,) inside the convex hull of ``corners`` (K, 2); negative outside.

    A support of one contact point or of collinear ones (a foot rocking on an edge) has no interior: a CoP
    on it has margin 0, off it the negative distance to it."""
    if len(corners) == 0:
        return -1.0
    H = _hull(corners)
    if len(H) < 3:
        return -_distance_to_segment(cop, H[0], H[-1])
    d = []
    for i in range(len(H)):
        a, b = H[i], H[(i + 1) % len(H)]
        e = b - a
        n = np.array([-e[1], e[0]]) / max(np.linalg.norm(e), 1e-12)  # inward normal (CCW)
        d.append(float(n @ (cop - a)))
    return min(d)


def _sole(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> np.ndarray:
    """The floor footprint (4, 2) of a touching box geom: the corners of its most downward face, projected
    (a foot rocking on an edge still stands on its sole); other shapes: none (their contact points only)."""
    if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
        return np.empty((0, 2))
    R = d.geom_xmat[g].reshape(3, 3)
    h = m.geom_size[g]
    k = int(np.argmax(np.abs(R[2])))  # the box axis closest to vertical
    s = -np.sign(R[2, k])  # the face on the floor's side
    a, b = [i for i in range(3) if i != k]
    corners = [s * h[k] * R[:, k] + u * h[a] * R[:, a] + v * h[b] * R[:, b] for u in (-1, 1) for v in (-1, 1)]
    return (d.geom_xpos[g] + np.array(corners))[:, :2]


def _distance_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    e = b - a
    s = float(np.clip((p - a) @ e / max(float(e @ e), 1e-18), 0.0, 1.0))
    d = float(np.linalg.norm(p - (a + s * e)))
    return d if d > 1e-9 else 0.0


class StateReader:
    """Reads s = [k (d), gyro (3), support margin (1), tilt (1)] from a live MuJoCo state of a humanoid.

    The centre of pressure is the normal-force-weighted mean of the foot-floor contact points, the
    support polygon their convex hull (MuJoCo contact forces; the models' small pressure-sensor sites
    do not register the foot-box corner contacts, so they are not used).
    """

    def __init__(self, robot: Robot, action_space) -> None:
        m = robot.model
        if not robot.floating or "feet" not in robot.mapping:
            raise InvalidArgument(
                f"robot {robot.name!r} is not a humanoid with feet: balance needs a floating base and feet"
            )
        self.robot, self.space = robot, action_space
        self.gyro = None
        for s in range(m.nsensor):
            if m.sensor_type[s] == mujoco.mjtSensor.mjSENS_GYRO:
                self.gyro = int(m.sensor_adr[s])
                break
        if self.gyro is None:
            raise InvalidArgument(f"robot {robot.name!r} needs a gyro sensor for balance")
        self.floor = {g for g in range(m.ngeom) if m.geom_bodyid[g] == 0}
        self.dim = action_space.C_.shape[1] + 5
        self._f = np.zeros(6)

    def read(self, d: mujoco.MjData) -> np.ndarray:
        """The state (dim,) of the current MuJoCo data."""
        m, r = self.robot.model, self.robot
        pts, fz, feet = [], [], set()
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 in self.floor) == (c.geom2 in self.floor):
                continue
            mujoco.mj_contactForce(m, d, i, self._f)
            if self._f[0] > 1e-6:
                pts.append(c.pos[:2].copy())
                fz.append(self._f[0])
                feet.add(c.geom2 if c.geom1 in self.floor else c.geom1)
        if pts:
            P, f = np.array(pts), np.array(fz)
            support = np.concatenate([P] + [_sole(m, d, g) for g in feet])
            margin = support_margin(f @ P / f.sum(), support)
        else:
            margin = -0.1  # no contact: flying or fallen
        w = r.base_of(d.qpos)[1]
        tilt = 2 * np.arccos(np.clip(np.sqrt(w[0] ** 2 + w[3] ** 2), -1, 1))
        k = self.space.encode(r.joints_of(d.qpos)[None])[0]
        return np.concatenate([k, d.sensordata[self.gyro : self.gyro + 3], [margin, tilt]])
