"""Paper 000's experiments on the real CMU subject-35 walks (JSON + figures in docs/img).

Train on one 37-frame cycle of 35_01 at 30 Hz (``--start``), test on 140 frames of the other walks
(35_02 then 35_05: 102 + 38 frames at 30 Hz), robots NAO and HOAP-2. Joint RMSE against reference
retargeting of the test frames, for the decomposed and comprehensive GPCCA models (raw inference and
through the Fig. 5 control loop) and for two baselines trained on the same frames: ridge regression
and 1-nearest neighbour (scikit-learn), and an ablation of our two changes to the paper's decomposed
model (spine chain in the arm segments, Gauss-Newton refinement of the inverse GP's latent point).
Decomposed vs comprehensive weighted SSE per frame (Eq. 14) on the human and robot skeletons, on
the held-out frames and, as in the paper's Fig. 3, as training error on the walk cycle and on a
procedural "exercise" set (every DOF moved in turn), after 10 iterations and converged; the
per-frame latency of imitation.
Usage: ``python bench/gpcca_paper.py [--start 30] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, ROOT, emit, machine, need  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--start", type=int, default=30)
    ap.add_argument("--robots", nargs="+", default=["nao", "hoap2"])
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    from sklearn.linear_model import Ridge
    from sklearn.neighbors import KNeighborsRegressor

    from lfdkit.metrics import joint_rmse_deg, latency_ms
    from lfdkit.motion.io import load_motion
    from lfdkit.motion.ops import resample
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.retarget import retarget
    from lfdkit.systems.gpcca import GPCCA, ImitationController, human_observation, paired_data
    from lfdkit.viz.gpcca_plots import plot_certainty_maps, plot_wsse

    train_motion = load_motion(CMU / "asfamc/35/35_01.amc")
    tests = [resample(load_motion(CMU / f"asfamc/35/{t}.amc"), 30.0) for t in ("35_02", "35_05")]
    result = {
        "benchmark": "gpcca_paper",
        "machine": machine(),
        "train": f"35_01 frames {a.start}..{a.start + 36} at 30 Hz",
        "test": "35_02 + 35_05, first 140 frames at 30 Hz",
        "robots": {},
    }
    for name in a.robots:
        robot = load_robot(name)
        tr = paired_data(train_motion, robot, fps=30.0, start=a.start, frames=37)
        H = np.concatenate([human_observation(m, tr.human_names)[0] for m in tests])[:140]
        ref = np.concatenate([retarget(m, robot).trajectory.positions for m in tests])[:140]
        row = {}
        models = {}
        for kind in ("decomposed", "comprehensive"):
            g = GPCCA(kind).fit(tr, robot)
            models[kind] = g
            out = g.infer(H)
            Q, _, _ = ImitationController(g).run(H)  # default gain 0.8, gating on
            lat = latency_ms(lambda h, g=g: g.step(h), H, passes=10)  # 1400 calls: a stable p99
            row[kind] = {
                "joint_rmse_deg_raw": joint_rmse_deg(out.robot, ref),
                "joint_rmse_deg_control_loop": joint_rmse_deg(Q, ref),
                "human_wsse": g.weighted_sse(out.human, H, "human"),
                "robot_wsse": g.weighted_sse(out.robot, ref, "robot"),
                "latency_ms_p50": lat["p50"],
                "latency_ms_p99": lat["p99"],
                "joint_limit_violations": robot.limit_violations(Q),
                "latent": out.latent,
            }
        row["ridge"] = {"joint_rmse_deg": joint_rmse_deg(Ridge(alpha=1.0).fit(tr.human, tr.robot).predict(H), ref)}
        row["nearest_neighbour"] = {
            "joint_rmse_deg": joint_rmse_deg(KNeighborsRegressor(1).fit(tr.human, tr.robot).predict(H), ref)
        }
        # what each of our two changes to the paper's decomposed model contributes
        ablation = {}
        for label, kw in (
            ("paper_inverse_gp_only", dict(chain=False, refine_iter=0)),
            ("with_spine_chain", dict(chain=True, refine_iter=0)),
            ("with_refinement", dict(chain=False, refine_iter=2)),
        ):
            ablation[label] = round(joint_rmse_deg(GPCCA("decomposed", **kw).fit(tr, robot).infer(H)["robot"], ref), 3)
        d, c = row["decomposed"], row["comprehensive"]
        img = ROOT / "docs" / "img"
        plot_certainty_maps(models["decomposed"], img / f"gpcca_latent_{name}.png", d["latent"])
        plot_wsse(
            {
                "human": {"decomposed": d["human_wsse"], "comprehensive": c["human_wsse"]},
                "robot": {"decomposed": d["robot_wsse"], "comprehensive": c["robot_wsse"]},
            },
            img / f"gpcca_wsse_{name}.png",
        )
        summary = {
            "decomposed_rmse_deg": round(d["joint_rmse_deg_raw"], 3),
            "decomposed_control_loop_rmse_deg": round(d["joint_rmse_deg_control_loop"], 3),
            "comprehensive_rmse_deg": round(c["joint_rmse_deg_raw"], 3),
            "ridge_rmse_deg": round(row["ridge"]["joint_rmse_deg"], 3),
            "nearest_neighbour_rmse_deg": round(row["nearest_neighbour"]["joint_rmse_deg"], 3),
            "decomposed_lower_human_wsse_fraction": float(np.mean(d["human_wsse"] < c["human_wsse"])),
            "decomposed_lower_robot_wsse_fraction": float(np.mean(d["robot_wsse"] < c["robot_wsse"])),
            "latency_ms_p50_decomposed": round(d["latency_ms_p50"], 4),
            "latency_ms_p99_decomposed": round(d["latency_ms_p99"], 4),
            "latency_ms_p99_comprehensive": round(c["latency_ms_p99"], 4),
            "joint_limit_violations": d["joint_limit_violations"] + c["joint_limit_violations"],
        }
        summary["decomposed_ablation_rmse_deg"] = ablation
        # Fig. 3 of the paper compares the training error (poses reconstructed at the learned latent
        # points) of models trained for 10 gradient iterations, on an "exercise" set in which every DOF
        # is moved in turn: both here, on the walk cycle and on our procedural exercise set
        exercise = paired_data(synth("exercise", seed=0), robot, fps=10.0)
        for data_label, data in (("walk", tr), ("exercise", exercise)):
            for label, kw in (
                ("converged", dict(max_iter=1000)),
                ("paper_10_iterations", dict(max_iter=10, schedule="direct")),
            ):
                dm, cm = GPCCA("decomposed", **kw).fit(data, robot), GPCCA("comprehensive", **kw).fit(data, robot)
                (dh, dr), (ch, cr) = dm.training_fit(), cm.training_fit()
                hw = dm.weighted_sse(dh, data.human, "human"), cm.weighted_sse(ch, data.human, "human")
                rw = dm.weighted_sse(dr, data.robot, "robot"), cm.weighted_sse(cr, data.robot, "robot")
                key = f"train_{data_label}_{label}"
                summary[f"{key}_frames"] = int(len(data.human))
                summary[f"{key}_decomposed_lower_human_wsse_fraction"] = float(np.mean(hw[0] < hw[1]))
                summary[f"{key}_decomposed_lower_robot_wsse_fraction"] = float(np.mean(rw[0] < rw[1]))
                summary[f"{key}_median_log_human_wsse"] = [round(float(np.median(np.log(w))), 2) for w in hw]
                if data_label == "exercise" and label == "paper_10_iterations":
                    plot_wsse(
                        {
                            "human": {"decomposed": hw[0], "comprehensive": hw[1]},
                            "robot": {"decomposed": rw[0], "comprehensive": rw[1]},
                        },
                        img / f"gpcca_wsse_exercise_{name}.png",
                    )
        summary["goal_rmse_le_4_deg"] = summary["decomposed_rmse_deg"] <= 4.0
        summary["beats_baselines"] = summary["decomposed_rmse_deg"] < min(
            summary["ridge_rmse_deg"], summary["nearest_neighbour_rmse_deg"]
        )
        result["robots"][name] = summary
        print(name, summary, file=sys.stderr, flush=True)
    emit(result, a.out)


if __name__ == "__main__":
    main()
