"""``Robot``: a MuJoCo model with named joints, limits, kinematics and its human mapping."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from lfdkit.errors import DataError, InvalidArgument
from lfdkit.robots.mapping import Mapping, validate_mapping

__all__ = ["Robot"]

_HINGE, _SLIDE, _FREE = (
    int(mujoco.mjtJoint.mjJNT_HINGE),
    int(mujoco.mjtJoint.mjJNT_SLIDE),
    int(mujoco.mjtJoint.mjJNT_FREE),
)


class Robot:
    """A robot model.

    Attributes
    ----------
    name : str
    model : mujoco.MjModel
    mapping : :class:`~lfdkit.robots.mapping.Mapping`, the validated mapping
    joints : list of str, the actuatable (hinge/slide) joints in model order
    lower, upper : arrays, shape (n,), position limits (radians/metres; +-inf when unlimited)
    velocity_limits : array, shape (n,), rad/s
    floating : bool, whether the model has a free-joint base
    """

    def __init__(self, model: mujoco.MjModel, mapping: dict[str, Any] | Mapping, source: str) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.source = source
        self.joints: list[str] = []
        self._qadr: list[int] = []
        self._dadr: list[int] = []
        lo, hi = [], []
        self.floating = False
        for j in range(model.njnt):
            t = int(model.jnt_type[j])
            if t == _FREE:
                self.floating = True
                self._free_qadr = int(model.jnt_qposadr[j])
                continue
            if t not in (_HINGE, _SLIDE):
                continue
            self.joints.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j))
            self._qadr.append(int(model.jnt_qposadr[j]))
            self._dadr.append(int(model.jnt_dofadr[j]))
            if model.jnt_limited[j]:
                lo.append(model.jnt_range[j, 0])
                hi.append(model.jnt_range[j, 1])
            else:
                lo.append(-np.inf)
                hi.append(np.inf)
        self.lower, self.upper = np.array(lo), np.array(hi)
        self._qadr_arr = np.array(self._qadr, dtype=int)
        frames = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(model.nsite)}
        frames |= {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(model.nbody)}
        frames.discard(None)
        self.mapping = validate_mapping(mapping, frames, set(self.joints))
        self.name = self.mapping["name"]
        self.kind = self.mapping["kind"]
        vl = self.mapping.get("velocity_limits", {})
        self.velocity_limits = np.array([float(vl.get(j, vl.get("default", 5.0))) for j in self.joints])
        q0 = self.model.qpos0.copy()
        self.neutral = q0[self._qadr_arr].copy()
        for j, v in self.mapping.get("posture", {}).items():
            self.neutral[self.joints.index(j)] = v
        self.neutral = np.clip(self.neutral, self.lower, self.upper)

    # ------------------------------------------------------------------ names
    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def joint_index(self, names: list[str]) -> list[int]:
        out = []
        for n in names:
            if n not in self.joints:
                raise InvalidArgument(f"robot {self.name!r} has no joint {n!r}; joints: {', '.join(self.joints)}")
            out.append(self.joints.index(n))
        return out

    def frame_id(self, name: str) -> tuple[str, int]:
        """('site' | 'body', id) of a frame name; sites take precedence."""
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if i >= 0:
            return "site", i
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if i >= 0:
            return "body", i
        raise InvalidArgument(f"robot {self.name!r} has no site or body {name!r}")

    def human_frame(self, landmark: str) -> str:
        fr = self.mapping["frames"]
        if landmark not in fr:
            raise InvalidArgument(
                f"robot {self.name!r} mapping has no frame for human landmark {landmark!r}; mapped: {', '.join(fr)}"
            )
        return fr[landmark]

    # ------------------------------------------------------------------ kinematics
    def qpos(
        self, q: np.ndarray, base_pos: np.ndarray | None = None, base_quat: np.ndarray | None = None
    ) -> np.ndarray:
        """Full MuJoCo qpos from joint positions (n,) and an optional floating-base pose."""
        qpos = self.model.qpos0.copy()
        qpos[self._qadr_arr] = q
        if self.floating:
            a = self._free_qadr
            if base_pos is not None:
                qpos[a : a + 3] = base_pos
            if base_quat is not None:
                qpos[a + 3 : a + 7] = base_quat
        return qpos

    def joints_of(self, qpos: np.ndarray) -> np.ndarray:
        """The joint positions (..., n) in a MuJoCo qpos (..., nq)."""
        return np.asarray(qpos)[..., self._qadr_arr].copy()

    def base_of(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray] | tuple[None, None]:
        """The floating base's position (..., 3) m and quaternion (..., 4) (w, x, y, z) in a qpos (..., nq);
        (None, None) for a fixed base."""
        if not self.floating:
            return None, None
        a = self._free_qadr
        q = np.asarray(qpos)
        return q[..., a : a + 3].copy(), q[..., a + 3 : a + 7].copy()

    def base_height(self, qpos: np.ndarray) -> np.ndarray:
        """The floating base's height (...,) m in a qpos (..., nq) (0 for a fixed base)."""
        q = np.asarray(qpos)
        return q[..., self._free_qadr + 2].copy() if self.floating else np.zeros(q.shape[:-1])

    def forward(self, q: np.ndarray | None = None, base_pos=None, base_quat=None) -> mujoco.MjData:
        """Run forward kinematics (positions, orientations, CoM) at ``q`` (default: neutral)."""
        self.data.qpos[:] = self.qpos(self.neutral if q is None else q, base_pos, base_quat)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        return self.data

    def frame_pos(self, name: str, data: mujoco.MjData | None = None) -> np.ndarray:
        """World position (3,) of a site/body after :meth:`forward`."""
        d = self.data if data is None else data
        kind, i = self.frame_id(name)
        return (d.site_xpos[i] if kind == "site" else d.xpos[i]).copy()

    def frame_rot(self, name: str, data: mujoco.MjData | None = None) -> np.ndarray:
        d = self.data if data is None else data
        kind, i = self.frame_id(name)
        return (d.site_xmat[i] if kind == "site" else d.xmat[i]).reshape(3, 3).copy()

    def fk(self, q: np.ndarray, frames: list[str], base_pos=None, base_quat=None) -> np.ndarray:
        """World positions of ``frames`` for joint positions ``q`` (n,) or (T, n): shape (len(frames), 3) or (T, k, 3)."""
        q = np.asarray(q, dtype=float)
        single = q.ndim == 1
        Q = q[None] if single else q
        ids = [self.frame_id(f) for f in frames]
        out = np.empty((Q.shape[0], len(frames), 3))
        for t in range(Q.shape[0]):
            bp = None if base_pos is None else (base_pos if single else base_pos[t])
            bq = None if base_quat is None else (base_quat if single else base_quat[t])
            self.forward(Q[t], bp, bq)
            for k, (kind, i) in enumerate(ids):
                out[t, k] = self.data.site_xpos[i] if kind == "site" else self.data.xpos[i]
        return out[0] if single else out

    def jacobian(self, frame: str, q: np.ndarray | None = None) -> np.ndarray:
        """Translational Jacobian (3, n) of a frame with respect to the joints (base excluded)."""
        self.forward(q)
        kind, i = self.frame_id(frame)
        jacp = np.zeros((3, self.model.nv))
        if kind == "site":
            mujoco.mj_jacSite(self.model, self.data, jacp, None, i)
        else:
            mujoco.mj_jacBody(self.model, self.data, jacp, None, i)
        return jacp[:, self._dadr]

    @property
    def mass(self) -> float:
        return float(np.sum(self.model.body_mass))

    def com(self, q: np.ndarray | None = None, base_pos=None, base_quat=None) -> np.ndarray:
        """Whole-body centre of mass (3,), metres."""
        self.forward(q, base_pos, base_quat)
        return self.data.subtree_com[0].copy()

    def clamp(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.lower, self.upper)

    def limit_violations(self, Q: np.ndarray, tol: float = 1e-9) -> int:
        """Number of (frame, joint) entries outside the position limits."""
        Q = np.atleast_2d(Q)
        return int(np.sum((Q < self.lower - tol) | (Q > self.upper + tol)))

    def check_trajectory(self, traj) -> None:
        """Refuse a trajectory made for another robot or with other joints."""
        if traj.robot is not None and traj.robot != self.name:
            raise DataError(f"trajectory is for robot {traj.robot!r}, not {self.name!r}")
        missing = [j for j in traj.joints if j not in self.joints]
        if missing:
            raise DataError(f"trajectory joints {', '.join(missing[:5])} are not joints of {self.name!r}")

    def info(self) -> dict[str, Any]:
        n_eq = sum(1 for i in range(self.model.neq) if self.model.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT)
        return {
            "name": self.name,
            "kind": self.kind,
            "dof": self.n_joints - n_eq,
            "source": self.source,
            "mass_kg": round(self.mass, 4),
            "floating_base": self.floating,
            "joints": [
                {"name": j, "lower": float(lo), "upper": float(hi), "velocity_limit": float(v)}
                for j, lo, hi, v in zip(self.joints, self.lower, self.upper, self.velocity_limits, strict=True)
            ],
        }
