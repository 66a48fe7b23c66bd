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
    ex = _Exploration(robot, traj, limits, d, sigma_h, seed)
    naive = ex.start()
    if not naive.fell and skip_if_stable:
        bootstrap = trials = 0
    ex.pbar = bar(total=bootstrap + trials, desc="balance trials", unit="trial")  # extra trials grow it
    ex.progress = (lambda i: progress(i, bootstrap + trials)) if progress is not None else None
    # bootstrap: samples from the prior P(a | h) around the demonstration
    for _ in range(bootstrap):
        ex.execute(ex.A0 + 3 * sigma_h * _smooth_noise(rng, 1, ex.T, ex.dd, n_basis)[0], "bootstrap")
    # constrained exploration, then the extra trials only until something stays up
    for k_trial in range(trials + max(0, int(extra_trials))):
        if k_trial >= trials and ex.best is not None:
            break
        if k_trial >= trials:
            ex.pbar.total += 1
        A, executed = ex.propose(rng, naive.S[0], candidates, n_basis, bootstrap, margin, max_tilt_deg)
        ex.execute(A, "constrained", executed)
    ex.pbar.close()
    return ex.result(naive, time.perf_counter() - t_start, margin)


class _Exploration:
    """The state of one PDB exploration: the action space of the demonstration, the GP forward model fed
    by every rollout, the trial log and the best stable trial so far."""

    def __init__(self, robot: Robot, traj: JointTrajectory, limits: Limits, d: int, sigma_h: float, seed: int):
        self.robot, self.traj, self.limits, self.sigma_h = robot, traj, limits, sigma_h
        self.Q = traj.positions
        self.space = ActionSpace(d).fit(self.Q)
        self.reader = StateReader(robot, self.space)
        self.A0 = self.space.encode(self.Q)  # the demonstration in the action space
        self.resid = self.Q - self.space.decode(self.A0)  # what the d components do not hold: kept as is
        self.T, self.dd = self.A0.shape
        self.fm = ForwardModel(seed=seed)
        self.log: list[dict[str, Any]] = []
        self.best: tuple | None = None  # (score, A, run, executed trajectory)
        self.pbar = None
        self.progress = None

    def imitation(self, A: np.ndarray) -> np.ndarray:
        """log P(h | a), Eq. 3 up to a constant, per candidate (..., T, d)."""
        z = (A - self.A0) / self.sigma_h
        return -0.5 * np.sum(z * z, axis=(-1, -2)) / self.T

    def feasible(self, A: np.ndarray) -> tuple[JointTrajectory, np.ndarray]:
        """A candidate as it can be executed and its actions: every executed candidate is within the joint
        position, velocity and acceleration limits, so the result is feasible as physics verified it."""
        t = self.traj
        q = clamp_to_limits(self.space.decode(A) + self.resid, t.fps, self.limits)
        executed = JointTrajectory(q, t.joints, t.fps, t.robot, t.base_pos, t.base_quat, dict(t.meta))
        return executed, self.space.encode(executed.positions - self.resid)

    def start(self) -> Rollout:
        """The naive replay: the first data of the forward model (and the best result if it stays up)."""
        naive = rollout(self.robot, self.traj, self.reader)
        n0 = self.T if naive.fall_frame is None else min(self.T, naive.fall_frame + 5)
        self.fm.add(naive.S[:n0], self.A0[:n0])
        self.log.append({"kind": "naive", "fell": naive.fell, "imitation": 0.0,
                         "min_margin_m": round(float(naive.S[:, -2].min()), 4)})  # fmt: skip
        if not naive.fell:
            self.best = (0.0, self.A0, naive, self.traj)
        return naive

    def execute(self, A: np.ndarray, kind: str, executed: JointTrajectory | None = None) -> None:
        """Roll a candidate out in physics, add it to the forward model, keep it if it is the best stable one."""
        if executed is None:
            executed, A = self.feasible(A)
        run = rollout(self.robot, executed, self.reader)
        end = self.T if run.fall_frame is None else min(self.T, run.fall_frame + 5)
        self.fm.add(run.S[:end], A[:end])
        score = float(self.imitation(A[None])[0])
        mmin = float(run.S[:, -2].min())
        self.log.append({"kind": kind, "fell": run.fell, "imitation": round(score, 4), "min_margin_m": round(mmin, 4)})
        if not run.fell and (self.best is None or score > self.best[0]):
            self.best = (score, A, run, executed)
        self.pbar.update()
        if self.progress is not None:
            self.progress(len(self.log) - 1)

    def propose(self, rng, s0: np.ndarray, candidates: int, n_basis: int, bootstrap: int, margin: float,
                max_tilt_deg: float) -> tuple[np.ndarray, JointTrajectory]:  # fmt: skip
        """The next trial: candidates around the best stable trial (or the demonstration, further out while
        nothing has stayed up), each judged as it will be executed by the GP's probability of keeping the
        CoP margin and the tilt bound at every frame, plus its imitation score."""
        self.fm.fit()
        centre = self.best[1] if self.best is not None else self.A0
        widen = 1.0 if self.best is not None else min(1.25 ** (len(self.log) - 1 - bootstrap), 3.0)
        spread = widen * np.where(rng.random((candidates, 1, 1)) < 0.5, 1.0, 3.0)
        C = centre[None] + spread * self.sigma_h * _smooth_noise(rng, candidates, self.T, self.dd, n_basis)
        C[0] = centre
        made = [self.feasible(c) for c in C]
        C = np.array([a for _, a in made])
        S = np.tile(s0, (candidates, 1))
        logc = np.zeros(candidates)
        for t in range(1, self.T):
            S, sd = self.fm.predict(S, C[:, t])
            logc += norm.logcdf((S[:, -2] - margin) / np.maximum(sd[:, -2], 1e-4))
            logc += norm.logcdf((np.deg2rad(max_tilt_deg) - S[:, -1]) / np.maximum(sd[:, -1], 1e-4))
        k = int(np.argmax(self.imitation(C) + logc))
        return C[k], made[k][0]

    def result(self, naive: Rollout, wall: float, margin: float) -> BalanceResult:
        run, out = (naive, self.traj) if self.best is None else self.best[2:]
        out = replace(out, meta=dict(out.meta))
        out.meta.update(system="balance", stabilized=self.best is not None)
        log, T = self.log, self.T
        metrics = {
            "fell": bool(run.fell),
            "naive_fell": bool(naive.fell),
            "tracking_rmse_deg": float(np.rad2deg(np.sqrt(np.mean((out.positions - self.Q) ** 2)))),
            "min_support_margin_m": float(run.S[:, -2].min()),
            "support_margin_p05_m": float(np.percentile(run.S[:, -2], 5)),
            "frames_below_margin": float(np.mean(run.S[:, -2] < margin)),  # the constraint is probabilistic
            "required_margin_m": float(margin),
            "trials": len(log) - 1,
            "stable_trials": int(sum(not x["fell"] for x in log[1:])),
            "wall_s": wall,
            "wall_s_per_100_frames": wall * 100.0 / T,
            "variance_explained": self.space.explained_,
            "forward_model_points": int(sum(len(x) for x in self.fm.X)),
        }
        return BalanceResult(out, metrics, log, naive.qpos, run.qpos)
