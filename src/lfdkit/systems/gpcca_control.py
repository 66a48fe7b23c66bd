"""Paper 000, Fig. 5: the imitation control loop over a fitted :class:`~lfdkit.systems.gpcca.GPCCA`
(:class:`ImitationController`) and the scoring of an imitation against reference retargeting
(:func:`evaluate`, the ``lfdkit gpcca imitate`` metrics)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from lfdkit.errors import DataError, InvalidArgument
from lfdkit.motion.motion import Motion
from lfdkit.motion.ops import at_rate
from lfdkit.robots.retarget import retarget
from lfdkit.robots.robot import Robot
from lfdkit.robots.trajectory import JointTrajectory

if TYPE_CHECKING:
    from lfdkit.systems.gpcca import GPCCA

__all__ = ["ImitationController", "evaluate"]


class ImitationController:
    """Fig. 5: combine segment targets, integrate the command, hold uncertain segments, enforce limits.

    A component's target is *gated* (its joints keep the last confident target) when its certainty
    falls below ``gate`` x the prior certainty (the certainty far from all data) or when the inverse
    GP's variance exceeds ``inverse_gate`` x its prior variance (the human pose is unlike any training
    pose). The command moves towards the target by ``gain`` per frame, then is clipped to the joint
    position limits and to ``velocity_limit / fps`` per frame.
    """

    def __init__(self, model: GPCCA, *, gain: float = 0.8, gate: float = 2.0, inverse_gate: float = 0.5) -> None:
        if not 0 < gain <= 1:
            raise InvalidArgument(f"gain must be in (0, 1], got {gain}")
        self.model, self.gain, self.gate, self.inverse_gate = model, gain, gate, inverse_gate
        self.reset()

    def reset(self, command: np.ndarray | None = None) -> None:
        self.command = None if command is None else np.asarray(command, float).copy()
        self.target = None
        self.gated_frames = 0
        self.clamped = 0

    def step(self, h: np.ndarray) -> tuple[np.ndarray, dict[str, Any]]:
        m = self.model
        target, cert, iv = m.step(np.asarray(h, float))
        prior = np.array([c.prior_certainty for c in m.components_])
        bad = (cert < self.gate * prior) | (iv > self.inverse_gate)
        if self.target is None:
            self.target = target.copy()
            bad[:] = False
        for c in np.flatnonzero(~bad):
            cols = m.components_[c].rcols
            self.target[cols] = target[cols]
        if bad.any():
            self.gated_frames += 1
        if self.command is None:
            self.command = self.target.copy()
        new = self.command + self.gain * (self.target - self.command)
        step_max = m.velocity_limits_ / m.fps_
        new = np.clip(new, self.command - step_max, self.command + step_max)
        clipped = np.clip(new, m.lower_, m.upper_)
        self.clamped += int(np.sum(clipped != new))
        self.command = clipped
        return self.command.copy(), {"certainty": cert, "gated": bad}

    def run(self, H: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Commands (T, n), certainty (T, C) and gated flags (T, C) for human frames H (T, Dh)."""
        H = self.model._check_human(H)
        out, cs, gs = [], [], []
        for h in H:
            q, info = self.step(h)
            out.append(q)
            cs.append(info["certainty"])
            gs.append(info["gated"])
        return np.array(out), np.array(cs), np.array(gs)


def evaluate(
    model: GPCCA, motion: Motion, robot: Robot, *, controller: ImitationController | None = None
) -> tuple[JointTrajectory, dict[str, Any], dict[str, Any]]:
    """Imitate a human motion and score it against reference retargeting of the same frames.

    Returns the commanded trajectory, the metrics of ``lfdkit gpcca imitate`` and the raw inference.
    """
    from scipy.stats import spearmanr

    from lfdkit.metrics import joint_rmse_deg, latency_ms
    from lfdkit.systems.gpcca import human_observation

    if robot.name != model.robot_:
        raise DataError(f"the model was trained for robot {model.robot_!r}, not {robot.name!r}")
    m = at_rate(motion, model.fps_)
    H, _ = human_observation(m, model.human_names_)
    ref = retarget(m, robot, fps=model.fps_).trajectory
    out = model.infer(H)
    ctl = controller or ImitationController(model)
    ctl.reset()
    Q, cert, gated = ctl.run(H)
    per_frame_err = np.sqrt(np.mean((out.robot - ref.positions) ** 2, axis=1))
    total_cert = 1.0 / np.sum(1.0 / out.certainty, axis=1)
    rho = spearmanr(per_frame_err, 1.0 / total_cert).statistic if len(H) > 2 else float("nan")
    lat = latency_ms(lambda h: model.step(h), H, passes=3)
    metrics = {
        "frames": int(len(H)),
        "model": model.kind,
        "joint_rmse_deg": joint_rmse_deg(Q, ref.positions),
        "joint_rmse_deg_raw": joint_rmse_deg(out.robot, ref.positions),
        "human_wsse_mean": float(model.weighted_sse(out.human, H, "human").mean()),
        "robot_wsse_mean": float(model.weighted_sse(out.robot, ref.positions, "robot").mean()),
        "certainty_mean": float(total_cert.mean()),
        "gated_frames": int(ctl.gated_frames),
        "error_certainty_spearman": float(rho),
        "latency_ms_p50": lat["p50"],
        "latency_ms_p99": lat["p99"],
        "joint_limit_violations": robot.limit_violations(Q),
        "clamped_commands": int(ctl.clamped),
    }
    traj = JointTrajectory(
        Q,
        model.robot_joints_,
        model.fps_,
        robot.name,
        ref.base_pos,
        ref.base_quat,
        {"system": "gpcca", "model": model.kind, "source": motion.source.get("path")},
    )
    return traj, metrics, {"inference": out, "reference": ref, "human": H}
