"""Kinematic skeleton: joints, parents, rest offsets and degrees of freedom.

Two offset conventions exist in mocap formats and both are kept exact:

* ``"bvh"``: joint ``j`` sits at ``p[parent] + G[parent] @ offset[j]`` and carries rotation ``L[j]``
  for its children (BVH, and lfdkit's procedural skeleton).
* ``"asf"``: joint ``j`` is the *end* of bone ``j``: ``p[j] = p[parent] + G[j] @ offset[j]``, where
  ``G[j] = G[parent] @ L[j]`` already includes the bone's own rotation (ASF/AMC).

World rotations are ``G[j] = G[parent] @ L[j]``; the root has ``G = L[root]`` and
``p = root_translation``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Skeleton", "forward_kinematics"]


@dataclass
class Skeleton:
    """A joint tree.

    Attributes
    ----------
    joints : list of str, length J; ``joints[0]`` is the root
    parents : array of int, shape (J,); ``parents[0] == -1``; parents precede children
    offsets : array, shape (J, 3), metres, z-up, rest offset of each joint (see module docs)
    convention : {"bvh", "asf"}
    dof : dict joint -> list of channel names (e.g. ``["rx", "ry", "rz"]``), in file order
    limits : dict joint -> array, shape (n_dof, 2), radians (ASF ``limits``), when given
    """

    joints: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    convention: str = "bvh"
    dof: dict[str, list[str]] = field(default_factory=dict)
    limits: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.parents = np.asarray(self.parents, dtype=int)
        self.offsets = np.asarray(self.offsets, dtype=float)

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def index(self, name: str) -> int:
        """Index of joint ``name``; raises ``KeyError`` when absent."""
        return self.joints.index(name)

    def children(self, j: int) -> list[int]:
        return [int(c) for c in np.flatnonzero(self.parents == j)]

    def bone_lengths(self, positions: np.ndarray) -> np.ndarray:
        """Distance of each non-root joint to its parent, shape (T, J-1), metres."""
        p = positions[:, 1:] - positions[:, self.parents[1:]]
        return np.linalg.norm(p, axis=-1)


def forward_kinematics(
    skeleton: Skeleton, local_rotations: np.ndarray, root_translation: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World positions and rotations of every joint.

    Parameters
    ----------
    skeleton : Skeleton
    local_rotations : array, shape (T, J, 3, 3)
    root_translation : array, shape (T, 3), metres

    Returns
    -------
    positions : array, shape (T, J, 3), metres
    world_rotations : array, shape (T, J, 3, 3)
    """
    T, J = local_rotations.shape[:2]
    G = np.empty((T, J, 3, 3))
    P = np.empty((T, J, 3))
    par = skeleton.parents
    off = skeleton.offsets
    asf = skeleton.convention == "asf"
    for j in range(J):
        p = par[j]
        if p < 0:
            G[:, j] = local_rotations[:, j]
            P[:, j] = root_translation + (G[:, j] @ off[j] if asf else off[j])
            continue
        G[:, j] = G[:, p] @ local_rotations[:, j]
        R = G[:, j] if asf else G[:, p]
        P[:, j] = P[:, p] + R @ off[j]
    return P, G
