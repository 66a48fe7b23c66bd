"""Paper 001's decoders on real people's arms under leave-one-person-out (issue 20).

Four decoders (``Hyperspace(decoder=...)``): ``paper`` (human latent -> RANSAC homography -> robot latent ->
INV-Tr), ``shared`` (one 3-D latent space of both agents, the GPCCA core), ``direct`` (GP regression from
the human arm to the joints, no latent space: the reference) and ``task`` (GP regression from the human arm to
the robot's hand position, then the pairing's IK). One paper fit per fold serves all four:
``Hyperspace.with_decoder`` fits the other decoders on the same training frames and shares the paper's pieces.

Protocols, per robot (right arm, 30 Hz, kinesthetic pairing by ``arm`` retargeting):

* ``procedural``: trained on the paper's 30 procedural actions (5 kinds x seeds 1-6), each kind reproduced
  from three new demonstrators (seeds 997-999): per kind the mean and the worst of the three;
* ``procedural_only``: that model on every real arm motion in ../shared (as ``bench/hyperspace_real.py``);
* ``leave_one_person_out``: the 30 procedural actions plus the real motions of every other person in
  ../shared (the CMU wave's subject, both partners of the four two-person pairs, the walks' subjects),
  judged on the held-out person's clips (``lfdkit.splits.group_folds``; ``--folds K`` for K folds of whole
  people instead of one per person). No person is ever in training and test at once, and nothing was tuned
  on the test folds: the decoders' settings are the defaults.

Per clip: ERROR_Traj (m), path-length ratio, ``error_traj_own_joints_m``, the share of frames off the
training manifold, velocity-limit violations of the reproduced joints at 30 Hz and the time scale that
removes them; per protocol and source the mean, the worst clip and the worst person. And what the decoders
learn from, the kinesthetic pairing itself: the share of the clip's frames with a moving arm joint within
0.05 rad of its limit (measured at fdba814 with idle joints counted too: NAO's hand rests at its stop) (``pairing_at_limit``) and its steps of more than 0.5 rad in one frame (``pairing_jumps``, IK
branch re-solves).

Usage: ``python bench/hyperspace_decoders.py [--robots jaco nao] [--folds K] [--jobs 2] [--out F]``.
"""

from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402
from hyperspace_real import clip_row, real_clips, summarize  # noqa: E402

DECODERS = ("paper", "shared", "direct", "task")


def _views(hs) -> dict:
    """The fitted paper model and the same model with each other decoder (the paper's pieces shared)."""
    return {dec: hs if dec == "paper" else hs.with_decoder(dec) for dec in DECODERS}


def _pairing(act, lo, hi) -> dict:
    from lfdkit.robots.retarget import BRANCH_JUMP_RAD  # the step the IK takes for a branch flip

    q = act.robot
    moving = q.std(0) > 1e-9  # an idle joint resting at a stop (NAO's hand) is not the pairing at a limit
    at = ((q < lo + 0.05) | (q > hi - 0.05))[:, moving]
    return {"pairing_at_limit": round(float(at.any(1).mean()), 3),
            "pairing_jumps": int((np.abs(np.diff(q, axis=0)) > BRANCH_JUMP_RAD).any(1).sum())}  # fmt: skip


def run_robot(name: str, n_folds: int | None) -> dict:
    os.environ.setdefault("LFDKIT_THREADS", "1")
    from lfdkit.motion.synth import ARM_ACTIONS, synth
    from lfdkit.robots import load_robot
    from lfdkit.splits import group_folds
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions

    robot = load_robot(name)
    idx = robot.joint_index(robot.mapping["arms"]["right"]["joints"])
    vmax, lo, hi = robot.velocity_limits[idx], robot.lower[idx], robot.upper[idx]
    clips = [c for c in real_clips() if c[0] != "interaction_mirrored_as_before"]
    real = paired_actions([m for *_, m in clips], robot, names=[c[1] for c in clips])
    procedural = paired_actions([synth(k, s) for k in ARM_ACTIONS for s in range(1, 7)], robot)
    new = {k: paired_actions([synth(k, s) for s in (997, 998, 999)], robot) for k in ARM_ACTIONS}
    res: dict = {dec: {"procedural": {}, "procedural_only": [], "leave_one_person_out": []} for dec in DECODERS}

    def rows(views, clip_ids) -> dict[str, list[dict]]:
        out: dict[str, list[dict]] = {dec: [] for dec in DECODERS}
        for dec, view in views.items():
            for i in clip_ids:
                source, clip, person, _ = clips[i]
                out[dec].append({"source": source, "clip": clip, "person": person, **clip_row(view, robot, real[i], vmax),
                                 **_pairing(real[i], lo, hi)})  # fmt: skip
        return out

    views = _views(Hyperspace().fit(procedural, robot))
    for dec, view in views.items():
        for kind, acts in new.items():
            e = [clip_row(view, robot, a, vmax) for a in acts]
            res[dec]["procedural"][kind] = {
                "error_traj_m_mean": round(float(np.mean([r["error_traj_m"] for r in e])), 4),
                "error_traj_m_max": max(r["error_traj_m"] for r in e),
                "path_length_ratio_mean": round(float(np.mean([r["path_length_ratio"] for r in e])), 3),
            }
    for dec, rs in rows(views, range(len(clips))).items():
        res[dec]["procedural_only"] = rs
    folds = group_folds([c[2] for c in clips], n_folds)
    for k, (held, tr, te) in enumerate(folds):
        views = _views(Hyperspace().fit(procedural + [real[i] for i in tr], robot))
        for dec, rs in rows(views, te).items():
            res[dec]["leave_one_person_out"] += rs
        print(f"{name} fold {k + 1}/{len(folds)} {held}: " + ", ".join(
            f"{dec} {np.mean([r['error_traj_m'] for r in res[dec]['leave_one_person_out'][-len(te):]]):.3f}"
            for dec in DECODERS), file=sys.stderr, flush=True)  # fmt: skip
    return {dec: {"procedural": r["procedural"],
                  "procedural_worst_kind_m": max(v["error_traj_m_max"] for v in r["procedural"].values()),
                  "procedural_only": summarize(r["procedural_only"]),
                  "leave_one_person_out": summarize(r["leave_one_person_out"]),
                  "leave_one_person_out_all": {
                      "error_traj_m_mean": round(float(np.mean([x["error_traj_m"] for x in r["leave_one_person_out"]])), 4),
                      "error_traj_m_worst": max(x["error_traj_m"] for x in r["leave_one_person_out"])},
                  "clips": r["leave_one_person_out"]}
            for dec, r in res.items()} | {"folds": len(folds), "people": len({c[2] for c in clips})}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", nargs="+", default=["jaco", "nao"])
    ap.add_argument("--folds", type=int, help="folds of whole people (default: one per person)")
    ap.add_argument("--jobs", type=int, default=2, help="robots measured in parallel processes")
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    with ProcessPoolExecutor(max_workers=max(1, min(a.jobs, len(a.robots)))) as ex:
        done = dict(zip(a.robots, ex.map(run_robot, a.robots, [a.folds] * len(a.robots)), strict=True))
    emit({"benchmark": "hyperspace_decoders", "machine": machine(),
          "protocol": "leave one person out over the real arm motions in ../shared, 30 procedural actions always in "
                      "training; decoders at their defaults",
          "goal": {"error_traj_m_mean": 0.05, "error_traj_m_worst": 0.08, "path_length_ratio": [0.9, 1.2],
                   "procedural_every_kind_m": 0.03},
          "robots": done}, a.out)  # fmt: skip


if __name__ == "__main__":
    main()
