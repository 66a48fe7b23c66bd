"""Rotation helpers, vectorised over frames.

Convention: matrices rotate column vectors (``v' = R @ v``), active rotations, right-handed.
An axis-order string ``"XYZ"`` applied to angles ``(a, b, c)`` means: rotate about X by ``a`` first,
then about Y by ``b``, then about Z by ``c``; the matrix is ``Rz(c) @ Ry(b) @ Rx(a)``
(this is the ASF convention for ``axis`` and ``dof`` lists). BVH lists channels in the opposite
sense: ``Zrotation Yrotation Xrotation`` means ``Rz @ Ry @ Rx``; callers reverse the list.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axis_rotation", "euler_to_matrix", "Y_UP_TO_Z_UP"]

#: Rotation taking y-up coordinates (x right, y up, z towards the viewer) to lfdkit's z-up world:
#: ``(x, y, z) -> (x, -z, y)`` (a +90 degree rotation about x).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

_AXES = {"x": 0, "y": 1, "z": 2}


def axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices about one principal axis.

    Parameters
    ----------
    axis : {"x", "y", "z"} (case-insensitive)
    angle : array, shape (T,), radians

    Returns
    -------
    array, shape (T, 3, 3)
    """
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    i = _AXES[axis.lower()]
    j, k = (i + 1) % 3, (i + 2) % 3
    out[..., i, i] = 1.0
    out[..., j, j] = c
    out[..., k, k] = c
    out[..., j, k] = -s
    out[..., k, j] = s
    return out


def euler_to_matrix(order: str, angles: np.ndarray) -> np.ndarray:
    """Compose rotations applied in ``order`` (first letter first).

    Parameters
    ----------
    order : str, e.g. ``"xyz"``; any length 0-3
    angles : array, shape (T, len(order)), radians

    Returns
    -------
    array, shape (T, 3, 3): ``R_last @ ... @ R_first``
    """
    angles = np.asarray(angles, dtype=float)
    if not order:
        return np.broadcast_to(np.eye(3), (angles.shape[0], 3, 3)).copy()
    R = axis_rotation(order[0], angles[:, 0])  # the first rotation alone: the product with I is I's exactly
    for n in range(1, len(order)):
        R = axis_rotation(order[n], angles[:, n]) @ R
    return R
