"""Feasible robot trajectories: joint position, velocity and acceleration limits, one layer for every writer.

Every command that writes a joint trajectory passes it through :func:`make_feasible` with a policy:

* ``scale`` (default): re-time the trajectory just enough. The path (the sequence of poses) is kept; each
  segment between two poses gets the time its velocity limits need, and neighbouring segments' speeds
  are matched so that no joint accelerates faster than its limit (from rest and to rest when
  acceleration limits are given). This is a time-optimal parameterisation of the piecewise-linear path
  under the limits, slowing down only where it must: the result is never longer than slowing the whole
  trajectory uniformly by its ``required_time_scale``. The output is resampled at the input's rate.
* ``clamp``: keep the timing and follow the input as closely as the limits allow (a velocity- and
  acceleration-limited tracker, :class:`RateLimiter`); the report gives the tracking error.
* ``error``: refuse a trajectory that violates a limit (:class:`InfeasibleTrajectory`, CLI exit 2).

Positions are always clipped to the joint limits first. Velocities and accelerations are measured as
finite differences at the trajectory's rate (what a controller fed one pose per frame would see).

Limits (:class:`Limits`): positions from the MuJoCo model; velocities from the robot's mapping
(``velocity_limits``, rad/s, with a ``default``: the robots' published figures, docs/robots.md);
accelerations from the mapping's ``acceleration_limits`` where given (none, else).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from lfdkit.base import Result
from lfdkit.errors import InvalidArgument, LfdError
from lfdkit.robots.trajectory import JointTrajectory

__all__ = ["POLICIES", "Limits", "Feasibility", "InfeasibleTrajectory", "RateLimiter", "measure", "retime",
           "clamp_to_limits", "make_feasible"]  # fmt: skip

POLICIES = ("scale", "clamp", "error")
_TOL = 1e-6  # relative tolerance of a limit check (floating-point rounding of the finite differences)


class InfeasibleTrajectory(LfdError):
    """A trajectory violates a robot limit and the policy is ``error``."""


@dataclass(frozen=True)
class Limits:
    """Joint limits of the trajectory's joints: ``lower``/``upper`` (n,) rad (or m), ``velocity`` (n,) rad/s,
    ``acceleration`` (n,) rad/s^2 (inf where none is given)."""

    joints: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def of(cls, robot, joints: list[str] | None = None) -> Limits:
        names = list(joints) if joints is not None else list(robot.joints)
        idx = robot.joint_index(names)
        acc = robot.mapping.get("acceleration_limits", {})
        a = np.array([float(acc.get(j, acc.get("default", np.inf))) for j in names])
        return cls(tuple(names), robot.lower[idx], robot.upper[idx], robot.velocity_limits[idx], a)

    @property
    def has_acceleration(self) -> bool:
        return bool(np.isfinite(self.acceleration).any())


@dataclass(frozen=True)
class Feasibility(Result):
    """What the feasibility layer found and did (the keys every trajectory report carries, :meth:`metrics`).

    policy : ``scale``, ``clamp`` or ``error``
    joint_limit_violations, velocity_limit_violations, acceleration_limit_violations : (frame, joint) entries
        of the written trajectory beyond its limits (0 unless the policy is ``error`` and it passed)
    max_joint_velocity : rad/s; max_joint_acceleration : rad/s^2, of the written trajectory
    required_time_scale : the uniform slow-down the input needed (1 = feasible as given)
    time_scale : the written trajectory's duration over the input's (the ``scale`` policy's slow-down)
    tracking_error_rad : mean |written - input| (``clamp``; 0 otherwise)
    input_joint_limit_violations, input_velocity_limit_violations, input_acceleration_limit_violations :
        the same counts for the input, before the policy
    """

    policy: str
    joint_limit_violations: int
    velocity_limit_violations: int
    acceleration_limit_violations: int
    max_joint_velocity: float
    max_joint_acceleration: float
    required_time_scale: float
    time_scale: float
    tracking_error_rad: float
    input_joint_limit_violations: int
    input_velocity_limit_violations: int
    input_acceleration_limit_violations: int

    def metrics(self) -> dict[str, Any]:
        return self.to_dict()


@dataclass(frozen=True)
class _Measure:
    position: int
    velocity: int
    acceleration: int
    max_velocity: float
    max_acceleration: float
    required_scale: float


def _diffs(Q: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    v = np.diff(Q, axis=0) * fps
    a = np.diff(v, axis=0) * fps
    return v, a


def measure(Q: np.ndarray, fps: float, limits: Limits) -> _Measure:
    """Violations of joint positions (T, n) at ``fps``: counts, maxima and the uniform time scale needed."""
    Q = np.atleast_2d(np.asarray(Q, float))
    v, a = _diffs(Q, fps)
    pos = int(np.sum((Q < limits.lower - 1e-9) | (Q > limits.upper + 1e-9)))
    rv = np.abs(v) / limits.velocity if v.size else np.zeros((0, Q.shape[1]))
    ra = np.abs(a) / limits.acceleration if a.size else np.zeros((0, Q.shape[1]))
    scale = max(1.0, float(rv.max()) if rv.size else 1.0, float(np.sqrt(ra.max())) if ra.size else 1.0)
    return _Measure(pos, int(np.sum(rv > 1 + _TOL)), int(np.sum(ra > 1 + _TOL)),
                    float(np.abs(v).max()) if v.size else 0.0, float(np.abs(a).max()) if a.size else 0.0, scale)  # fmt: skip


# ---------------------------------------------------------------------------- scale: re-timing
def _segment_rates(dQ: np.ndarray, fps: float, limits: Limits, from_rest: bool) -> np.ndarray:
    """The largest rate p_i (segments per second, <= fps: never faster than the input) of each segment
    dQ (S, n) such that every joint's velocity dQ_i p_i stays within its limit and the velocity change
    between neighbouring segments stays within ``acceleration / fps`` (so that the finite differences of
    the path resampled at ``fps`` keep the acceleration limits: a window of three samples sees the speed
    changes of at most two neighbouring segments, weighted by at most one frame in all).

    Between two segments where a joint keeps its direction, the constraint is monotone (each rate at most
    an increasing function of the other's): forward and backward passes reach the fastest feasible rates,
    as in time-optimal path parameterisation. Where a joint reverses, or starts or stops, the velocity
    change is split evenly between the two segments (at most 2x slower than optimal there)."""
    S, n = dQ.shape
    mag = np.abs(dQ)
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.minimum(fps, np.min(np.where(mag > 0, limits.velocity / mag, np.inf), axis=1))
        if not limits.has_acceleration:
            return p
        A = np.where(np.isfinite(limits.acceleration), limits.acceleration / fps, np.inf)  # per joint
        cap = np.where(mag > 0, A / mag, np.inf)  # a segment's rate alone from rest
        if from_rest:
            p[0], p[-1] = min(p[0], cap[0].min()), min(p[-1], cap[-1].min())
        a, b = dQ[:-1], dQ[1:]
        same = a * b > 0
        half = ~same & (mag[:-1] > 0) & (mag[1:] > 0)  # reversals: each side gets half the change
        lone_a = (mag[:-1] > 0) & (mag[1:] == 0)  # the joint stops: segment i alone changes its velocity
        lone_b = (mag[:-1] == 0) & (mag[1:] > 0)
        p[:-1] = np.minimum(p[:-1], np.min(np.where(half, 0.5 * cap[:-1], np.where(lone_a, cap[:-1], np.inf)), axis=1))
        p[1:] = np.minimum(p[1:], np.min(np.where(half, 0.5 * cap[1:], np.where(lone_b, cap[1:], np.inf)), axis=1))
        fa, fb = np.where(same, mag[:-1], 0.0), np.where(same, mag[1:], 1.0)
    for _ in range(50):
        before = p.copy()
        for i in range(S - 1):  # forward: p[i+1] <= (|a| p[i] + A) / |b| on the joints keeping direction
            m = same[i]
            if m.any():
                p[i + 1] = min(p[i + 1], float(np.min((fa[i, m] * p[i] + A[m]) / fb[i, m])))
        for i in range(S - 2, -1, -1):  # backward: p[i] <= (|b| p[i+1] + A) / |a|
            m = same[i]
            if m.any():
                p[i] = min(p[i], float(np.min((mag[i + 1, m] * p[i + 1] + A[m]) / mag[i, m])))
        if np.array_equal(p, before):
            break
    return p


def retime(Q: np.ndarray, fps: float, limits: Limits, *, from_rest: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The ``scale`` policy: positions (T, n) at ``fps`` -> the same path re-timed within the limits and
    resampled at ``fps``, (T', n), and the sample times (T',) s on the input's time axis (for resampling
    other signals along: the input frame index is ``input_time * fps``). ``from_rest``: the motion starts
    and ends at rest (only matters with acceleration limits)."""
    Q = np.atleast_2d(np.asarray(Q, float))
    if len(Q) < 2:
        return Q.copy(), np.zeros(len(Q))
    dQ = np.diff(Q, axis=0)
    p = _segment_rates(dQ, fps, limits, from_rest)
    p = np.where(np.abs(dQ).max(axis=1) > 0, np.maximum(p, 1e-9), fps)  # a still segment keeps its frame time
    for attempt in range(4):
        t_new = np.concatenate([[0.0], np.cumsum(1.0 / p)])  # the new time of each input pose
        # a grid ending on the last pose with steps of at most 1/fps: what a controller sees at fps is then
        # never faster (nor accelerating faster) than the segments themselves
        s = np.linspace(0.0, t_new[-1], max(int(np.ceil(t_new[-1] * fps - 1e-9)), 1) + 1)
        out = np.stack([np.interp(s, t_new, Q[:, j]) for j in range(Q.shape[1])], axis=1)
        m = measure(out, fps, limits)
        if not (m.velocity or m.acceleration) or attempt == 3:
            break
        p = p / (m.required_scale * (1 + 1e-9))  # rounding: a uniform nudge
    return out, np.interp(s, t_new, np.arange(len(Q)) / fps)


# ---------------------------------------------------------------------------- clamp: rate limiting
class RateLimiter:
    """An online velocity- and acceleration-limited follower of joint targets, one step per frame.

    ``step(target)`` moves the command toward the target by at most ``velocity / fps`` per frame, changes
    its velocity by at most ``acceleration / fps`` per frame, and brakes in time (never faster than
    ``sqrt(2 acceleration |error|)``) so that it does not overshoot; positions stay within the limits.
    """

    def __init__(self, limits: Limits, fps: float) -> None:
        if not (np.isfinite(fps) and fps > 0):
            raise InvalidArgument(f"fps must be positive, got {fps}")
        self.limits, self.dt = limits, 1.0 / fps
        self.reset()

    def reset(self, q: np.ndarray | None = None) -> None:
        self.q = None if q is None else np.clip(np.asarray(q, float), self.limits.lower, self.limits.upper)
        self.v = np.zeros(len(self.limits.joints))

    def step(self, target: np.ndarray) -> np.ndarray:
        lim = self.limits
        target = np.clip(np.asarray(target, float), lim.lower, lim.upper)
        if self.q is None:  # the first command is the first target itself (the robot starts there)
            self.q = target.copy()
            return self.q.copy()
        dt = self.dt
        err = target - self.q
        want = err / dt
        v = np.clip(want, -lim.velocity, lim.velocity)
        acc = lim.acceleration
        finite = np.isfinite(acc)
        if finite.any():
            brake = np.sqrt(2.0 * np.where(finite, acc, 0.0) * np.abs(err))
            v = np.where(finite, np.clip(v, -brake, brake), v)
            dv = np.where(finite, acc * dt, np.inf)
            v = np.clip(v, self.v - dv, self.v + dv)
            v = np.clip(v, -lim.velocity, lim.velocity)
        # a joint no limit holds back reaches its target exactly (not q + (target - q), one rounding away)
        q = np.where(v == want, target, np.clip(self.q + v * dt, lim.lower, lim.upper))
        self.v = (q - self.q) / dt
        self.q = q
        return q.copy()


def clamp_to_limits(Q: np.ndarray, fps: float, limits: Limits) -> np.ndarray:
    """The ``clamp`` policy: (T, n) -> (T, n) followed by a :class:`RateLimiter` (same timing)."""
    r = RateLimiter(limits, fps)
    return np.array([r.step(q) for q in np.atleast_2d(np.asarray(Q, float))])


# ---------------------------------------------------------------------------- the layer
def _along(signal: np.ndarray | None, t_in: np.ndarray, fps: float, quat: bool = False) -> np.ndarray | None:
    """A per-frame signal (T, k) resampled at input times ``t_in`` (linear; quaternions renormalised)."""
    if signal is None:
        return None
    src = np.arange(len(signal)) / fps
    out = np.stack([np.interp(t_in, src, signal[:, j]) for j in range(signal.shape[1])], axis=1)
    if quat:
        out /= np.linalg.norm(out, axis=1, keepdims=True)
    return out


def make_feasible(traj: JointTrajectory, robot, policy: str = "scale") -> tuple[JointTrajectory, Feasibility]:
    """Apply ``policy`` (:data:`POLICIES`) to a trajectory for ``robot``: the trajectory to write and what
    was found and done (:class:`Feasibility`). ``error`` raises :class:`InfeasibleTrajectory` when the
    trajectory violates a position, velocity or acceleration limit."""
    if policy not in POLICIES:
        raise InvalidArgument(f"on-infeasible policy must be one of {', '.join(POLICIES)}, got {policy!r}")
    limits = Limits.of(robot, traj.joints)
    fps = traj.fps
    before = measure(traj.positions, fps, limits)
    if policy == "error" and (before.position or before.velocity or before.acceleration):
        raise InfeasibleTrajectory(
            f"the trajectory for {robot.name!r} violates its limits ({before.position} position, {before.velocity} "
            f"velocity, {before.acceleration} acceleration entries; it needs {before.required_scale:.2f}x slower): "
            "use --on-infeasible scale to re-time it or clamp to follow it within the limits"
        )
    Q = np.clip(traj.positions, limits.lower, limits.upper)
    out, tracking = traj, 0.0
    if policy == "scale" and (before.velocity or before.acceleration):
        Qn, t_in = retime(Q, fps, limits)
        meta = {**traj.meta, "retimed": True}
        out = JointTrajectory(Qn, traj.joints, fps, traj.robot, _along(traj.base_pos, t_in, fps),
                              _along(traj.base_quat, t_in, fps, quat=True), meta)  # fmt: skip
    elif policy == "clamp":
        Qc = clamp_to_limits(Q, fps, limits)
        tracking = float(np.mean(np.abs(Qc - traj.positions)))
        out = replace(traj, positions=Qc, meta=dict(traj.meta))
    elif before.position:
        out = replace(traj, positions=Q, meta=dict(traj.meta))
    after = measure(out.positions, fps, limits)
    rep = Feasibility(policy, after.position, after.velocity, after.acceleration, after.max_velocity,
                      after.max_acceleration, before.required_scale, out.duration / traj.duration if traj.n_frames > 1 else 1.0,
                      tracking, before.position, before.velocity, before.acceleration)  # fmt: skip
    out.meta["feasibility"] = rep.metrics()
    return out, rep
