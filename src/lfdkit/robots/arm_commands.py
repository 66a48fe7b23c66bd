"""Paper 002's robot-angle stage: 3-D pose candidates -> every closed-form arm angle set of a humanoid
(:class:`lfdkit.robots.arm_angles.ArmAngles`), pruned by the joint limits, and the smoothest path over the
remaining motor commands (one path per arm, or one over both as the paper).

The candidates are poses of the named joints ``names`` (shoulders, elbows, wrists, neck; the pelvis
last), in camera coordinates; the arms are read in the person's chest frame and put in the robot's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from lfdkit.robots.robot import Robot

__all__ = ["ROLL_DAMPING", "arm_solvers", "arm_limits", "candidate_commands", "limit_excess", "within_limits",
           "combined_candidate", "arm_paths", "refill_commands"]  # fmt: skip

#: elbow bend (rad) below which the upper-arm roll is blended toward rest (see ``ArmAngles.solve``)
ROLL_DAMPING = 0.4


def limit_excess(q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Angle sets (..., n) rad -> their largest excess over the limits (...); inf where a joint has no
    angle (out of view)."""
    excess = np.max(np.maximum(lo - q, 0) + np.maximum(q - hi, 0), axis=-1)
    return np.where(np.isfinite(excess), excess, np.inf)


def within_limits(
    q: np.ndarray, cand: np.ndarray, excess: np.ndarray, tol: float, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """One frame's angle sets (R, B, n) of candidates ``cand`` (R,) with their excess (R, B) -> the sets
    within the limits widened by ``tol``, clipped (M, n), the candidate of each (M,), the fraction kept, and
    whether none was within them (then the least-violating ones are used, clipped)."""
    valid = excess <= tol
    kept = float(valid.mean())
    beyond = not valid.any()
    if beyond:
        valid = excess <= excess.min() + 1e-9
    return np.clip(q[valid], lo, hi), np.repeat(cand, q.shape[1])[valid.ravel()], kept, beyond


def combined_candidate(k_left: int, k_right: int) -> int:
    """The candidate with the left arm's 2-D sample and signs of ``k_left`` and the right arm's signs of
    ``k_right`` (:func:`lfdkit.vision.lift.lift` orders a sample's 16 candidates l_elbow, l_wrist, r_elbow,
    r_wrist, most significant first)."""
    return 16 * (k_left // 16) + 4 * ((k_left % 16) // 4) + k_right % 4


def arm_paths(
    cmds: list[np.ndarray], unary: list[list[np.ndarray]], arms: list, tol: float, paths: int
) -> dict[str, Any]:
    """One smoothest path per arm over its own angle sets: the two arms' front/back choices and angle sets
    are independent, so each arm's path is searched alone (16 nodes per frame instead of 256; the path
    cost is the sum of the two arms' command steps). ``cmds``: per frame (K, 16, 2n) from
    :func:`candidate_commands`; ``unary``: per side (left, right) per frame (K,) the prior cost.

    Measured on the CMU wave: with the paths searched jointly, placing the raised right arm's elbow better
    (:meth:`lfdkit.vision.detect.Detector.bent_elbows`) changed the hanging left arm's commands in every
    frame (MPJPE 0.068 vs 0.051 m searched per arm, where each arm's choice depends on its own joints only).

    The search is :func:`lfdkit.vision.lift.smoothest_path`, the paper's beam search.

    Returns ``path`` and ``alone``: per side per frame (candidate index, commands (n,)) along the path /
    each frame's lowest-prior set alone; ``commands_per_frame`` (left x right sets within the limits),
    ``pruned_fraction``, ``frames_beyond_limits`` (frames where an arm had no set within the limits)."""
    from lfdkit.vision.lift import smoothest_path

    lo, hi = arm_limits(arms)
    n = len(lo) // 2
    out: dict[str, Any] = {"path": [], "alone": []}
    counts, kept = np.ones(len(cmds)), np.ones(len(cmds))
    beyond = np.zeros(len(cmds), bool)
    for s in range(2):
        sl = slice(s * n, (s + 1) * n)
        nodes = []
        for t, cmd in enumerate(cmds):
            K = np.arange(len(cmd))
            rep = K[K % 4 == 0] if s == 0 else K[(K % 16) // 4 == 0]  # one candidate per sample x this arm's signs
            sets = np.arange(0, 16, 4) if s == 0 else np.arange(4)  # one set per this arm's angle set
            q = cmd[np.ix_(rep, sets)][..., sl]  # (R, 4, n)
            c, k_of, frac, none_in = within_limits(q, rep, limit_excess(q, lo[sl], hi[sl]), tol, lo[sl], hi[sl])
            kept[t] *= frac
            beyond[t] |= none_in
            counts[t] *= len(c)
            nodes.append((c, k_of, unary[s][t][k_of]))
        choice, _ = smoothest_path([c for c, _, _ in nodes], paths, [u for _, _, u in nodes])
        out["path"].append([(int(k[i]), c[i]) for (c, k, _), i in zip(nodes, choice, strict=True)])
        b = [int(np.argmin(u)) for _, _, u in nodes]  # the lowest prior cost, first on ties
        out["alone"].append([(int(k[i]), c[i]) for (c, k, _), i in zip(nodes, b, strict=True)])
    out.update(
        commands_per_frame=float(counts.mean()),
        pruned_fraction=float(1.0 - kept.mean()),
        frames_beyond_limits=int(beyond.sum()),
    )
    return out


def arm_solvers(robot: Robot) -> list:
    from lfdkit.errors import InvalidArgument
    from lfdkit.robots.arm_angles import ArmAngles

    if robot.kind != "humanoid" or not {"left", "right"} <= set(robot.mapping.get("arms", {})):
        raise InvalidArgument(
            f"imitating a person from video needs a humanoid with two arms; {robot.name!r} is not one"
        )
    return [ArmAngles(robot, side) for side in ("left", "right")]


def arm_limits(arms: list) -> tuple[np.ndarray, np.ndarray]:
    return np.concatenate([a.lower for a in arms]), np.concatenate([a.upper for a in arms])


def candidate_commands(
    cands: np.ndarray,
    arms: list,
    robot: Robot,
    tol: float = 0.1,
    roll_damping: float | None = None,
    *,
    names: list[str],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3-D candidates (K, J, 3) camera coordinates of the joints ``names`` -> every arm angle set
    (K, 16, 8) rad [candidate, left set x right set, left arm's 4 then right arm's 4 joints], whether
    each is within the limits widened by ``tol`` (K, 16) and its largest excess over them (K, 16) rad.

    The arms are read in the person's chest frame (lateral from the shoulders, up from the pelvis to the
    neck) and put in the robot's (its forward/left/up axes), so the angles are relative to the chest."""
    from lfdkit.robots.retarget import robot_axes

    roll_damping = ROLL_DAMPING if roll_damping is None else roll_damping
    j = {n: k for k, n in enumerate(names)}
    left = cands[:, j["l_shoulder"]] - cands[:, j["r_shoulder"]]
    left /= np.linalg.norm(left, axis=1, keepdims=True)
    up = cands[:, j["neck"]] - cands[:, j["pelvis"]]
    up -= np.sum(up * left, 1, keepdims=True) * left
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    body = np.stack([np.cross(left, up), left, up], axis=2)  # (K, 3, 3) columns forward, left, up
    to_robot = robot_axes(robot) @ body.transpose(0, 2, 1)  # camera -> robot model frame
    per_side = []
    for arm, side in zip(arms, "lr", strict=True):
        s, e, w = (cands[:, j[f"{side}_{n}"]] for n in ("shoulder", "elbow", "wrist"))
        q = arm.solve(np.einsum("kij,kj->ki", to_robot, e - s), np.einsum("kij,kj->ki", to_robot, w - e),
                      roll_damping=roll_damping)  # fmt: skip
        per_side.append(q)  # (K, 4, 4)
    ql, qr = per_side
    cmd = np.concatenate([np.repeat(ql, 4, axis=1), np.tile(qr, (1, 4, 1))], axis=2)  # (K, 16, 8)
    lo, hi = arm_limits(arms)
    excess = limit_excess(cmd, lo, hi)
    return cmd, excess <= tol, excess


def refill_commands(
    Q: np.ndarray, P: np.ndarray, missing: np.ndarray, arms: list, robot: Robot, tol: float, *, names: list[str]
) -> None:
    """Frames with arm joints out of view (``missing`` (T, J), the first J of ``names``; the poses ``P`` hold
    every joint of ``names``): the stand-in poses' angle sets, the one nearest the frame before (in place)."""
    lo, hi = arm_limits(arms)
    arm_joints = {names.index(f"{s}_{n}") for s in "lr" for n in ("shoulder", "elbow", "wrist")}
    for t in np.flatnonzero(missing[:, sorted(arm_joints)].any(axis=1)):
        if not np.isfinite(P[t]).all():
            continue
        cmd, valid, excess = candidate_commands(P[t][None], arms, robot, tol, names=names)
        ref = Q[t - 1] if t > 0 and np.isfinite(Q[t - 1]).all() else np.nan_to_num(Q[t])
        c = np.clip(cmd[0], lo, hi)
        cost = np.linalg.norm(c - ref, axis=1) + 1e3 * ~valid[0]
        Q[t] = c[int(np.argmin(cost))]
