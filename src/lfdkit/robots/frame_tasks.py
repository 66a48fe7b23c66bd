"""Many mink frame tasks as one: the same QP terms as a list of ``mink.FrameTask``, computed in one pass.

A full-body retarget tracks 13 frames on the G1; mink evaluates each ``FrameTask`` on its own (a frame
transform, a Jacobian rotated into the frame, the SE(3) error and the Jacobian of its log), about 70 us of
Python per task and step, a third of a 120 Hz retarget step (measured with ``bench/retarget_speed.py``).
:class:`FrameTasks` fills the Jacobians of every frame into one array, rotates them and applies the log's
Jacobian in batched numpy, and returns mink's weighted residual for all of them, so mink's solver stacks it
as it stacks its own tasks. The error, the Jacobian and the Levenberg-Marquardt term are mink's
(``FrameTask(lm_damping=...)``, gain 1); ``tests/test_frame_tasks.py`` checks the QP objective against a
list of ``mink.FrameTask`` to rounding.

The SE(3) log and its Jacobian use mink's compiled Lie-group operations when mink has them (as mink's own
tasks do) and mink's ``SE3`` otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence

import mink
import mujoco
import numpy as np

try:  # mink's compiled SE(3) operations, which its FrameTask uses when present
    from mink.lie import _lie_ops_c as _native  # type: ignore[attr-defined]
except ImportError:  # pragma: no cover - mink built without them
    _native = None

__all__ = ["FrameTasks"]

_ENUM = {"body": mujoco.mjtObj.mjOBJ_BODY, "site": mujoco.mjtObj.mjOBJ_SITE, "geom": mujoco.mjtObj.mjOBJ_GEOM}
_JAC = {"body": mujoco.mj_jacBody, "site": mujoco.mj_jacSite, "geom": mujoco.mj_jacGeom}
_POS = {"body": "xpos", "site": "site_xpos", "geom": "geom_xpos"}
_MAT = {"body": "xmat", "site": "site_xmat", "geom": "geom_xmat"}


def _pose(xmat: np.ndarray, xpos: np.ndarray) -> np.ndarray:
    """A rotation matrix (9,) and a position (3,) -> mink's wxyz_xyz (7,)."""
    if _native is not None:
        return _native.xmat_xpos_to_wxyz_xyz(np.ascontiguousarray(xmat, float), np.ascontiguousarray(xpos, float))
    R = mink.SO3.from_matrix(np.asarray(xmat, float).reshape(3, 3))
    return mink.SE3.from_rotation_and_translation(R, np.asarray(xpos, float)).wxyz_xyz


def _error_and_jlog(target: np.ndarray, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """mink's frame-task error ``log(T_bt)`` (6,) and ``jlog(T_tb)`` (6, 6) of one target and frame pose."""
    if _native is not None:
        return _native.se3_rminus(target, frame), _native.se3_jlog(_native.se3_inverse_multiply(target, frame))
    t, f = mink.SE3(wxyz_xyz=target), mink.SE3(wxyz_xyz=frame)
    return t.minus(f), (t.inverse() @ f).jlog()


class FrameTasks(mink.Task):
    """Pose tasks on ``frames`` ((name, kind) with kind "body", "site" or "geom") of ``model``.

    ``position_cost`` and ``orientation_cost`` are (k,) arrays (one per frame), ``lm_damping`` as in
    ``mink.FrameTask``. :meth:`set_targets` takes positions (k, 3) and rotation matrices (k, 3, 3).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        frames: Sequence[tuple[str, str]],
        position_cost: Sequence[float],
        orientation_cost: Sequence[float],
        lm_damping: float = 1.0,
    ) -> None:
        k = len(frames)
        cost = np.concatenate([np.repeat(np.asarray(position_cost, float)[:, None], 3, 1),
                               np.repeat(np.asarray(orientation_cost, float)[:, None], 3, 1)], axis=1)  # fmt: skip
        super().__init__(cost=cost.ravel(), gain=1.0, lm_damping=lm_damping)
        self.kinds = [kind for _, kind in frames]
        self.ids = [mujoco.mj_name2id(model, _ENUM[kind], name) for name, kind in frames]
        self.nv = model.nv
        self._jac = np.zeros((k, 6, model.nv))
        self._targets = np.tile(np.array([1.0, 0, 0, 0, 0, 0, 0]), (k, 1))

    @property
    def k(self) -> int:
        return len(self.ids)

    def set_targets(self, positions: np.ndarray, rotations: np.ndarray | None = None) -> None:
        """Targets: positions (k, 3) m and rotation matrices (k, 3, 3) (None: identity, for position tasks)."""
        P = np.asarray(positions, float).reshape(self.k, 3)
        if rotations is None:
            self._targets[:, 0], self._targets[:, 1:4], self._targets[:, 4:] = 1.0, 0.0, P
            return
        R = np.asarray(rotations, float).reshape(self.k, 9)
        for i in range(self.k):
            self._targets[i] = _pose(R[i], P[i])

    def _poses_and_jacobians(self, configuration: mink.Configuration) -> tuple[np.ndarray, np.ndarray]:
        m, d = configuration.model, configuration.data
        poses = np.empty((self.k, 7))
        mats = np.empty((self.k, 3, 3))
        for i, (kind, fid) in enumerate(zip(self.kinds, self.ids, strict=True)):
            J = self._jac[i]
            _JAC[kind](m, d, J[:3], J[3:], fid)
            xmat = getattr(d, _MAT[kind])[fid]
            mats[i] = xmat.reshape(3, 3)
            poses[i] = _pose(xmat, getattr(d, _POS[kind])[fid])
        # MuJoCo's Jacobians are world-aligned; mink's are in the frame: rotate both halves by R^T
        Jb = np.einsum("kji,kcjv->kciv", mats, self._jac.reshape(self.k, 2, 3, self.nv)).reshape(self.k, 6, self.nv)
        return poses, Jb

    def _error_and_jacobian(self, configuration: mink.Configuration) -> tuple[np.ndarray, np.ndarray]:
        poses, Jb = self._poses_and_jacobians(configuration)
        err = np.empty((self.k, 6))
        jlog = np.empty((self.k, 6, 6))
        for i in range(self.k):
            err[i], jlog[i] = _error_and_jlog(self._targets[i], poses[i])
        return err.ravel(), -np.einsum("kab,kbv->kav", jlog, Jb).reshape(6 * self.k, self.nv)

    def compute_error(self, configuration: mink.Configuration) -> np.ndarray:
        return self._error_and_jacobian(configuration)[0]

    def compute_jacobian(self, configuration: mink.Configuration) -> np.ndarray:
        return self._error_and_jacobian(configuration)[1]

    def compute_qp_residual(self, configuration: mink.Configuration) -> tuple[np.ndarray, np.ndarray, float]:
        """mink's weighted residual (W (6k, nv), e (6k,), mu): mu sums every frame's LM term, as mink's solver
        sums those of separate tasks."""
        error, jacobian = self._error_and_jacobian(configuration)
        we = self.cost * (-self.gain * error)
        mu = self.lm_damping * float(we @ we)
        return self.cost[:, None] * jacobian, we, mu
