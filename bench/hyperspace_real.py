"""Paper 001 on real people's arm motions (issue 20): the hyperspace trained on the procedural actions,
judged on real arms it has never seen.

Training: the paper's 30 actions (5 procedural kinds x 6 demonstrations, seeds 1-6, as
``bench/hyperspace_tables.py``), paired by ``arm`` retargeting, the paper's model (``Hyperspace()``). No real
person is in training, so every real clip is a person the model has not seen. Novel actions (the right arm,
30 Hz):

* ``cmu_wave``: the CMU 141_16 wave (subject 141);
* ``interaction``: the gesture arm of both partners of every shared two-person recording (4 pairs, 8 people,
  4 interactions), over its annotated segment;
* ``walk_arm_swing``: the arm of every shared CMU walk (one per subject and 35's three; 16_11's walk too);
* ``interaction_mirrored_as_before``: the same two-person clips as the loader read them before it reflected
  the sensor's left-handed frame (the old output is the new one with y negated): how much of the error on
  them was the mirrored arm.

Per robot, clip and person: ERROR_Traj (m), path-length ratio, ``error_traj_own_joints_m`` (the robot's own
paired joints through its latent space: what the latent space holds, whatever the map), velocity-limit
violations of the reproduced joints (joint-steps over the robot's limits at 30 Hz) and the time scale that
removes them, the share of frames flagged off the training manifold (``Hyperspace.manifold_distance``); per source the mean and the worst clip, and the worst person.

Usage: ``python bench/hyperspace_real.py [--robots jaco nao] [--out F]``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, INTERACTION, emit, machine, need  # noqa: E402

REC = {1: 0, 2: 0, 3: 1, 4: 0}  # the shared recording of each pair
KINDS = {"w": "waving", "s": "shaking", "r": "rocket", "p": "parachute"}


def real_clips() -> list[tuple[str, str, str, object]]:
    """(source, clip, person, Motion) for every real arm motion in ../shared."""
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import trim

    out: list[tuple[str, str, str, object]] = [
        ("cmu_wave", "141_16", "cmu_141", load_motion(CMU / "bvh" / "141_16.bvh"))
    ]
    if INTERACTION.exists():
        seg = {}
        for line in (INTERACTION / "annotation.txt").read_text().splitlines():
            a, p, r, s, e, _ = line.split()
            if int(p) in REC and int(r) == REC[int(p)]:
                seg[(KINDS[a], int(p))] = (int(s), int(e))
        for kind in KINDS.values():
            for p, r in REC.items():
                for u in (1, 2):
                    m = load_motion(INTERACTION / kind / f"pair_{p}_rec_{r}_user_{u}.txt")
                    s, e = seg[(kind, p)]
                    out.append(
                        ("interaction", f"{kind}_pair{p}_user{u}", f"pair{p}_user{u}", trim(m, s, min(e, m.n_frames)))
                    )
        out += [("interaction_mirrored_as_before", clip, person, replace(m, positions=m.positions * [1.0, -1.0, 1.0]))
                for src, clip, person, m in list(out) if src == "interaction"]  # fmt: skip
    for amc in sorted((CMU / "asfamc").glob("*/*.amc")):
        out.append(("walk_arm_swing", amc.stem, f"cmu_{amc.parent.name}", load_motion(amc)))
    bvh = CMU / "bvh" / "16_11.bvh"
    if bvh.exists():
        out.append(("walk_arm_swing", "16_11", "cmu_16", load_motion(bvh)))
    return out


def clip_row(hs, robot, act, vmax: np.ndarray) -> dict:
    """One reproduced clip: ERROR_Traj and the other ``errors``, the share flagged off the manifold, the
    velocity-limit violations of the joints at 30 Hz (``vmax`` rad/s of the arm's joints) and the time scale
    that removes them."""
    out = hs.reproduce(act.human, robot)
    e = hs.errors(out, robot, act.ee_target, act.robot)
    dist = hs.manifold_distance(act.human, out["human_latent"])
    vel = np.abs(np.diff(out["joints"], axis=0)) * 30.0
    return {**{k: round(float(v), 4) for k, v in e.items()},
            "off_manifold_fraction": round(dist.fraction, 3),
            "latent_variance_mean": round(float(dist.latent_variance.mean()), 3),
            "velocity_limit_violations": int(np.sum(vel > vmax * 1.001)),
            "required_time_scale": round(float(max(1.0, (vel / vmax).max())), 2)}  # fmt: skip


def summarize(rows: list[dict]) -> dict:
    """Per source (rows of one clip each): clips, people, ERROR_Traj mean / worst clip / worst person, the other figures' means."""
    out = {}
    for source in dict.fromkeys(r["source"] for r in rows):
        rs = [r for r in rows if r["source"] == source]
        people: dict[str, list[float]] = {}
        for r in rs:
            people.setdefault(r["person"], []).append(r["error_traj_m"])
        worst = max(people, key=lambda p: np.mean(people[p]))
        out[source] = {
            "clips": len(rs), "people": len(people),
            "error_traj_m_mean": round(float(np.mean([r["error_traj_m"] for r in rs])), 4),
            "error_traj_m_worst": max(r["error_traj_m"] for r in rs),
            "worst_clip": max(rs, key=lambda r: r["error_traj_m"])["clip"],
            "worst_person": worst, "worst_person_error_traj_m": round(float(np.mean(people[worst])), 4),
            "path_length_ratio_mean": round(float(np.mean([r["path_length_ratio"] for r in rs])), 3),
            "error_traj_own_joints_m_mean": round(float(np.mean([r["error_traj_own_joints_m"] for r in rs])), 4),
            "off_manifold_fraction_mean": round(float(np.mean([r["off_manifold_fraction"] for r in rs])), 3),
            "velocity_limit_violations": sum(r["velocity_limit_violations"] for r in rs),
            "required_time_scale_max": max(r["required_time_scale"] for r in rs),
        }  # fmt: skip
        if "pairing_jumps" in rs[0]:  # bench/hyperspace_decoders.py's rows: what the kinesthetic pairing learns from
            out[source]["pairing_at_limit_mean"] = round(float(np.mean([r["pairing_at_limit"] for r in rs])), 3)
            out[source]["pairing_jumps"] = sum(r["pairing_jumps"] for r in rs)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", nargs="+", default=["jaco", "nao"])
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    from lfdkit.motion.synth import ARM_ACTIONS, synth
    from lfdkit.robots import load_robot
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions

    clips = real_clips()
    result = {"benchmark": "hyperspace_real", "machine": machine(),
              "training": f"{len(ARM_ACTIONS)} procedural kinds x 6 demonstrations (seeds 1-6), the paper's model",
              "goal": {"error_traj_m_mean": 0.05, "error_traj_m_worst": 0.08, "path_length_ratio": [0.9, 1.2]},
              "robots": {}}  # fmt: skip
    for name in a.robots:
        robot = load_robot(name)
        train = paired_actions([synth(k, s) for k in ARM_ACTIONS for s in range(1, 7)], robot)
        hs = Hyperspace().fit(train, robot)
        arm = robot.mapping["arms"]["right"]
        vmax = robot.velocity_limits[robot.joint_index(arm["joints"])]
        rows = []
        for source, clip, person, m in clips:
            act = paired_actions([m], robot)[0]
            rows.append({"source": source, "clip": clip, "person": person, "frames": len(act.human),
                         **clip_row(hs, robot, act, vmax)})  # fmt: skip
            print(name, rows[-1], file=sys.stderr, flush=True)
        summary = summarize(rows)
        result["robots"][name] = {"summary": summary, "clips": rows}
    emit(result, a.out)


if __name__ == "__main__":
    main()
