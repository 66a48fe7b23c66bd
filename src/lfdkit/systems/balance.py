"""Paper 002, section III, Probabilistic Dynamic Balance: a GP sensorimotor model learned from physics
trials and constrained exploration for a stable, imitative action sequence (the layers: the action space,
the sensed state and the forward model in :mod:`lfdkit.balance`).

The search is a sampling approximation of Eq. 2: candidate action sequences are drawn near the
demonstration (the prior P(a | h) of Eq. 3, smooth perturbations with noise ``sigma_h`` per action
coordinate), rolled out through the GP forward model P(s_t | s_{t-1}, a_t), scored by imitation
likelihood plus the probability of the dynamics constraint (centre of pressure inside the support
polygon by ``margin``, torso tilt below ``max_tilt``); the best is executed in MuJoCo physics with
position servos, its transitions are added to the GP, and the loop repeats. The best executed sequence
that kept the robot up is returned.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.stats import norm

from lfdkit.balance.action_space import ActionSpace
from lfdkit.balance.forward_model import ForwardModel
from lfdkit.balance.sensing import StateReader
from lfdkit.base import Result
from lfdkit.errors import DataError, InvalidArgument
from lfdkit.progress import bar
from lfdkit.robots.feasibility import Limits, clamp_to_limits
from lfdkit.robots.robot import Robot
from lfdkit.robots.sim import replay_physics
from lfdkit.robots.trajectory import JointTrajectory

__all__ = ["BalanceResult", "Rollout", "stabilize", "rollout"]


@dataclass
class BalanceResult:
    trajectory: JointTrajectory
    metrics: dict[str, Any]
    trials: list[dict[str, Any]] = field(default_factory=list)
    naive_qpos: np.ndarray | None = None
    stable_qpos: np.ndarray | None = None


@dataclass(frozen=True)
class Rollout(Result):
    """One execution in physics (:func:`rollout`).

    S : (T, ds) the sensed states at the trajectory rate (:class:`~lfdkit.balance.sensing.StateReader`)
    fell : torso tilt > 45 degrees or pelvis below 60 % of its height after settling
    fall_frame : the first frame of the fall, or None
    qpos : (T, nq) the simulated MuJoCo positions
    """

    S: np.ndarray
    fell: bool
    fall_frame: int | None
    qpos: np.ndarray


def rollout(robot: Robot, traj: JointTrajectory, reader: StateReader, settle_s: float = 0.3) -> Rollout:
    """Execute a trajectory in physics with the position servos (:func:`lfdkit.robots.sim.replay_physics`)."""
    ph = replay_physics(robot, traj, settle_s=settle_s, observe=reader.read)
    S = ph["observed"]
    z = robot.base_height(ph["qpos"])
    falls = np.flatnonzero((S[:, -1] > np.deg2rad(45)) | (z < 0.6 * ph["settled_base_z"]))
    fall = int(falls[0]) if falls.size else None
    return Rollout(S, fall is not None, fall, ph["qpos"])


def _smooth_noise(rng: np.random.Generator, n: int, T: int, d: int, n_basis: int) -> np.ndarray:
    """(n, T, d) temporally smooth perturbations, about unit scale: a sustained offset (ramped in and out
    over the first and last 10 % of the motion) plus Gaussian bumps at ``n_basis`` centres."""
    t = np.linspace(0, 1, T)
    c = np.linspace(0, 1, n_basis)
    w = 1.0 / n_basis
    B = np.exp(-0.5 * ((t[:, None] - c[None]) / w) ** 2)  # (T, B)
    ramp = np.clip(np.minimum(t, 1 - t) / 0.1, 0, 1)
    bumps = np.einsum("tb,nbd->ntd", B, rng.normal(size=(n, n_basis, d)))
    return ramp[None, :, None] * rng.normal(size=(n, 1, d)) + 0.5 * bumps


def stabilize(
    robot: Robot,
    traj: JointTrajectory,
    *,
    d: int = 4,
    bootstrap: int = 5,
    trials: int = 20,
    candidates: int = 32,
    sigma_h: float = 0.1,
    margin: float = 0.005,
    max_tilt_deg: float = 20.0,
    n_basis: int = 6,
    seed: int = 0,
    skip_if_stable: bool = True,
    extra_trials: int = 25,
    progress=None,
) -> BalanceResult:
    """Stabilise a humanoid joint trajectory (the PDB constrained exploration).

    sigma_h : demonstration noise (Eq. 3), radians per action coordinate (the action axes are unit joint-space
        directions; the paper: 0.1); larger lets the search move further from the input
    margin : the CoP distance inside the support polygon (m) the exploration asks for; a probabilistic
        constraint on the GP's predictions, so the executed motion may touch the polygon's edge: the metrics
        give ``min_support_margin_m``, ``support_margin_p05_m`` and ``frames_below_margin``;
        max_tilt_deg : torso tilt bound
    extra_trials : when no trial has stayed up after ``bootstrap + trials``, up to this many more constrained
        trials until one does (0: the paper's fixed schedule; a hard motion, HOAP-2 lifting a leg, is
        stabilised in 1 of 5 seeds by 25 trials)
    skip_if_stable : when the naive replay already stays up, return the input without exploring
        (``False``: run the trials anyway, as the paper's fixed schedule)
    progress : optional callable(i, n) after each trial (besides the progress bar of :mod:`lfdkit.progress`)
    """

    t_start = time.perf_counter()
    robot.check_trajectory(traj)
    if traj.robot != robot.name:
        raise DataError(f"the trajectory is for robot {traj.robot!r}, not {robot.name!r}")
    if traj.n_frames < 10:
        raise DataError(f"balance needs at least 10 frames, got {traj.n_frames}")
    if bootstrap < 1 or trials < 0:
        raise InvalidArgument(f"need bootstrap >= 1 and trials >= 0, got {bootstrap}, {trials}")
    rng = np.random.default_rng(seed)
    limits = Limits.of(robot, traj.joints)
    traj = replace(traj, positions=clamp_to_limits(traj.positions, traj.fps, limits), meta=dict(traj.meta))
    Q = traj.positions
    space = ActionSpace(d).fit(Q)
    reader = StateReader(robot, space)
    A0 = space.encode(Q)  # the demonstration in the action space
    resid = Q - space.decode(A0)  # what the d components do not hold: kept as is
    T, dd = A0.shape

    def to_traj(A: np.ndarray) -> JointTrajectory:
        # every executed candidate within the joint position, velocity and acceleration limits: the result
        # is feasible as it was verified in physics, not made feasible afterwards
        q = clamp_to_limits(space.decode(A) + resid, traj.fps, limits)
        return JointTrajectory(q, traj.joints, traj.fps, traj.robot, traj.base_pos, traj.base_quat, dict(traj.meta))

    def imitation(A: np.ndarray) -> np.ndarray:  # log P(h | a), Eq. 3 up to a constant, per candidate
        z = (A - A0) / sigma_h
        return -0.5 * np.sum(z * z, axis=(-1, -2)) / T

    naive = rollout(robot, traj, reader)
    fm = ForwardModel(seed=seed)
    log: list[dict[str, Any]] = []
    best = None  # (score, A, run, executed trajectory)

    def feasible(A: np.ndarray) -> tuple[JointTrajectory, np.ndarray]:
        """A candidate as it can be executed (within the limits) and its actions: what physics will see."""
        executed = to_traj(A)
        return executed, space.encode(executed.positions - resid)

    def execute(A: np.ndarray, kind: str, executed: JointTrajectory | None = None) -> None:
        nonlocal best
        if executed is None:
            executed, A = feasible(A)
        run = rollout(robot, executed, reader)
        end = T if run.fall_frame is None else min(T, run.fall_frame + 5)
        fm.add(run.S[:end], A[:end])
        score = float(imitation(A[None])[0])
        mmin = float(run.S[:, -2].min())
        log.append({"kind": kind, "fell": run.fell, "imitation": round(score, 4), "min_margin_m": round(mmin, 4)})
        if not run.fell and (best is None or score > best[0]):
            best = (score, A, run, executed)
        pbar.update()
        if progress is not None:
            progress(len(log) - 1, bootstrap + trials)

    # bootstrap: the demonstration itself and samples from the prior P(a | h)
    n0 = T if naive.fall_frame is None else min(T, naive.fall_frame + 5)
    fm.add(naive.S[:n0], A0[:n0])
    log.append(
        {
            "kind": "naive",
            "fell": naive.fell,
            "imitation": 0.0,
            "min_margin_m": round(float(naive.S[:, -2].min()), 4),
        }
    )
    if not naive.fell:
        best = (0.0, A0, naive, traj)
        if skip_if_stable:
            bootstrap = trials = 0
    pbar = bar(total=bootstrap + trials, desc="balance trials", unit="trial")  # extra trials grow it
    for _ in range(bootstrap):
        execute(A0 + 3 * sigma_h * _smooth_noise(rng, 1, T, dd, n_basis)[0], "bootstrap")
    # constrained exploration
    s0 = naive.S[0]
    budget = trials + max(0, int(extra_trials))
    for k_trial in range(budget):
        if k_trial >= trials and best is not None:  # the extra trials only until something stays up
            break
        if k_trial >= trials:
            pbar.total += 1
        fm.fit()
        centre = best[1] if best is not None else A0
        widen = (
            1.0 if best is not None else min(1.25 ** (len(log) - 1 - bootstrap), 3.0)
        )  # nothing stable yet: look further
        spread = widen * np.where(rng.random((candidates, 1, 1)) < 0.5, 1.0, 3.0)
        C = centre[None] + spread * sigma_h * _smooth_noise(rng, candidates, T, dd, n_basis)
        C[0] = centre
        made = [feasible(c) for c in C]  # the GP judges each candidate as it will be executed
        C = np.array([a for _, a in made])
        S = np.tile(s0, (candidates, 1))
        logc = np.zeros(candidates)
        for t in range(1, T):
            S, sd = fm.predict(S, C[:, t])
            logc += norm.logcdf((S[:, -2] - margin) / np.maximum(sd[:, -2], 1e-4))
            logc += norm.logcdf((np.deg2rad(max_tilt_deg) - S[:, -1]) / np.maximum(sd[:, -1], 1e-4))
        k = int(np.argmax(imitation(C) + logc))
        execute(C[k], "constrained", made[k][0])
    pbar.close()
    wall = time.perf_counter() - t_start
    if best is None:
        run, out = naive, traj
    else:
        _, _, run, out = best
    out = replace(out, meta=dict(out.meta))
    out.meta.update(system="balance", stabilized=best is not None)
    metrics = {
        "fell": bool(run.fell),
        "naive_fell": bool(naive.fell),
        "tracking_rmse_deg": float(np.rad2deg(np.sqrt(np.mean((out.positions - Q) ** 2)))),
        "min_support_margin_m": float(run.S[:, -2].min()),
        "support_margin_p05_m": float(np.percentile(run.S[:, -2], 5)),
        "frames_below_margin": float(np.mean(run.S[:, -2] < margin)),  # the constraint is probabilistic
        "required_margin_m": float(margin),
        "trials": len(log) - 1,
        "stable_trials": int(sum(not x["fell"] for x in log[1:])),
        "wall_s": wall,
        "wall_s_per_100_frames": wall * 100.0 / T,
        "variance_explained": space.explained_,
        "forward_model_points": int(sum(len(x) for x in fm.X)),
    }
    return BalanceResult(out, metrics, log, naive.qpos, run.qpos)
