"""`lfdkit demo`: the main job on embedded data writes every part's files and a summary report."""

from __future__ import annotations

import json

from lfdkit.cli import main


def test_demo_runs_end_to_end(tmp_path, capsys):
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--quiet"]) == 0
    rep = json.loads((out / "demo.json").read_text())
    assert rep["system"] == "demo" and "motions" in rep["parts"]
    info = json.loads((out / "motions/info.json").read_text())
    assert {"walk", "wave", "handshake", "handshake_partner", "one_leg_balance"} <= set(info)
    assert all(1.5 < v["height_m"] < 2.0 for v in info.values())
    assert (out / "motions/walk.png").read_bytes()[:4] == b"\x89PNG"
    walk = json.loads((out / "robots/walk_nao.json").read_text())["metrics"]
    assert walk["joint_limit_violations"] == 0 and walk["foot_penetration_m"] < 0.01
    assert (out / "robots/push_forward_jaco.npz").exists()
    g = json.loads((out / "gpcca/report.json").read_text())["metrics"]
    assert g["joint_limit_violations"] == 0 and g["joint_rmse_deg"] < 6
    assert (out / "gpcca/latent.png").exists()
    h = json.loads((out / "hyperspace/report.json").read_text())["metrics"]
    assert h["error_traj_m"] < 0.15 and all(t["success"] for t in h["hrc"].values())
    assert (out / "hyperspace/latent.png").exists() and (out / "hyperspace/model.npz").exists()
    i = json.loads((out / "interaction/report.json").read_text())["metrics"]
    assert i["hand_error_m"] < 0.2 and i["joint_limit_violations"] == 0
    # at the hand-over itself the answer is closer than on average: the rest of the mean is where the
    # (unobserved) partner stands, which the responder cannot know
    assert i["contact_hand_error_m"] < 0.12 and i["partner_placement_error_m"] > 0.1
    assert (out / "interaction/meshes.png").exists() and (out / "interaction/hand_heights.png").exists()
    b = json.loads((out / "balance/report.json").read_text())["metrics"]
    assert b["naive_fell"] and not b["fell"] and b["tracking_rmse_deg"] < 8
    v = json.loads((out / "monocular/report.json").read_text())["metrics"]
    assert v["frames"] == 90 and v["joint_limit_violations"] == 0 and v["mpjpe_m"] < 0.2  # default proportions: 0.14
