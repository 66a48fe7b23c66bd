"""Self-collision avoidance for the IK: mink's collision-avoidance limit, given pairs, in the QP's units, cached.

A velocity damper (Kanoun et al.): for each geom pair within ``margin`` m, the step ``dq`` may close their
distance ``d`` by at most ``gain * (d - gap)``, one QP row ``-n^T (J_b - J_a) dq <= gain * (d - gap)`` (mink's
contact normal Jacobian). Three changes from ``mink.CollisionAvoidanceLimit``, each measured on the G1:

* The pairs are given. mink builds pairs from geom groups and drops those whose contype/conaffinity do
  not collide in simulation; the capsule models (NAO, HOAP-2) leave arm and thigh geoms out of simulated
  self-collision, yet a wrist in a thigh is what retargeting must avoid
  (:func:`lfdkit.robots.quality.self_contact_pairs`).
* The bound is in the QP's units. mink's QP variable is the step ``dq`` (its velocity limit bounds ``dq`` by
  ``v_max * dt``), but its collision bound is ``gain * (d - gap) / dt``: at a 1/60 s step a pair 1 mm apart
  may close by 5 cm, and a wrist went 3 cm into the G1's hip. Only pairs within ``margin`` become rows
  (mink passes one row per pair, mostly unbounded: 579 on the G1).
* A pair nearer than ``gap`` must move apart (mink only stops it closing further). A box on a box (NAO's
  feet crossing) closes under a bound of zero, a fraction of a millimetre per step from the rotation the
  linearisation leaves out, until the nearest direction flips and the penetration jumps; pushed back to
  ``gap`` each step they stay apart. When the QP has no solution so (the targets, the limits and the
  pairs at odds) the caller may set ``repel = False``.
* Distances are cached between calls. A pair's distance cannot shrink by more than its two geoms moved
  (each geom's centre displacement plus its bounding radius times the angle it turned); a
  pair whose last distance, less that motion, is still beyond ``margin`` is not asked again. Frame to frame
  most pairs are skipped (a third of the G1's distance queries are left; mesh distances are what cost).
"""

from __future__ import annotations

from collections.abc import Sequence

import mink
import mujoco
import numpy as np
from mink.limits.collision_avoidance_limit import compute_contact_normal_jacobian

__all__ = ["SelfCollisionLimit"]


class SelfCollisionLimit(mink.Limit):
    """Keep geom pairs apart in a mink IK.

    Parameters
    ----------
    model : the MuJoCo model
    pairs : geom id pairs (a, b)
    margin : m, pairs nearer than this are constrained
    gap : m, the distance the damper converges to (contacts deeper than the QP's linearisation stay out)
    gain : fraction of the distance to ``gap`` one step may close
    horizon : m, distances are asked up to this (beyond, the cache keeps "at least ``horizon``")
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        pairs: Sequence[tuple[int, int]],
        *,
        margin: float = 0.025,
        gap: float = 0.005,
        gain: float = 0.85,
        horizon: float = 0.08,
    ) -> None:
        ab = np.asarray(pairs, int).reshape(-1, 2)
        self.model = model
        self.margin, self.gap, self.gain, self.horizon = float(margin), float(gap), float(gain), float(horizon)
        self.geoms, inv = np.unique(ab, return_inverse=True)
        self._ia, self._ib = inv.reshape(-1, 2).T
        self._a, self._b = ab[:, 0], ab[:, 1]
        self._rb = model.geom_rbound[self.geoms]
        self._lb: np.ndarray | None = None  # per pair: a lower bound of its distance at the last call
        self._pos = self._mat = None
        self._fromto = np.empty(6)
        self._normal = np.empty(3)
        self._jac1 = np.empty((3, model.nv))
        self._jac2 = np.empty((3, model.nv))
        self.queries = 0  # distance queries so far
        self.repel = True  # a pair nearer than ``gap`` must move apart (else it may only not close further)

    def _bounds(self, data: mujoco.MjData) -> np.ndarray:
        pos = data.geom_xpos[self.geoms]
        mat = data.geom_xmat[self.geoms]
        diff = pos[self._ia] - pos[self._ib]
        lb = np.sqrt(np.einsum("ij,ij->i", diff, diff)) - self._rb[self._ia] - self._rb[self._ib]
        if self._lb is not None:
            # a rotation by theta moves a point r from the centre by 2 r sin(theta / 2) = r |dR|_F / sqrt(2)
            moved = np.linalg.norm(pos - self._pos, axis=1) + self._rb * np.linalg.norm(mat - self._mat, axis=1) / np.sqrt(2.0)
            lb = np.maximum(lb, self._lb - moved[self._ia] - moved[self._ib])
        self._pos, self._mat = pos.copy(), mat.copy()
        return lb

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> mink.Constraint:
        del dt  # the bound is a distance per step, whatever the step's duration
        model, data = self.model, configuration.data
        lb = self._bounds(data)
        rows, bounds = [], []
        for k in np.flatnonzero(lb < self.margin):
            a, b = int(self._a[k]), int(self._b[k])
            dist = mujoco.mj_geomDistance(model, data, a, b, self.horizon, self._fromto)
            self.queries += 1
            lb[k] = dist
            if dist >= self.margin:
                continue
            row = compute_contact_normal_jacobian(model, data, a, b, self._fromto, self._normal, self._jac1, self._jac2)
            rows.append((-1.0 if dist >= 0 else 1.0) * row)  # in penetration the direction flips (as in mink)
            bound = self.gain * (dist - self.gap)
            bounds.append(bound if self.repel else max(0.0, bound))
        self._lb = lb
        if not rows:
            return mink.Constraint()
        return mink.Constraint(G=np.array(rows), h=np.array(bounds))
