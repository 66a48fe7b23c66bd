"""The main job on embedded data: every system of lfdkit on procedural demonstrations.

Each part writes its files under the output folder and adds an entry to ``demo.json``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lfdkit.report import write_report

__all__ = ["run_demo", "DEMO_PARTS"]


def _part(name: str, key: str, label: str, thumbnail: str) -> dict[str, Any]:
    """The overview's entry of a part with one report (``NAME/report.json``): its key metric and thumbnail."""
    return {"key": (f"{name}/report.json", key, label), "thumbnail": thumbnail, "reports": [f"{name}/report.json"]}


def _poster(frames, path: Path) -> None:
    """The middle frame of a video (T, H, W, 3) as a PNG: the overview's thumbnail."""
    from PIL import Image

    Image.fromarray(frames[len(frames) // 2]).save(path)


def _motions(out: Path, seed: int) -> dict[str, Any]:
    from lfdkit.motion.io import save_motion
    from lfdkit.motion.synth import PAIR_KINDS, SINGLE_KINDS, synth
    from lfdkit.viz.motion_plot import plot_motion

    d = out / "motions"
    d.mkdir(parents=True, exist_ok=True)
    infos = {}
    for kind in SINGLE_KINDS + PAIR_KINDS:
        res = synth(kind, seed)
        people = res if isinstance(res, tuple) else (res,)
        for who, m in zip(("", "_partner"), people, strict=False):
            name = f"{kind}{who}"
            save_motion(m, d / f"{name}.npz")
            plot_motion(m, d / f"{name}.png", title=f"procedural {kind}{who.replace('_', ' ')} (seed {seed})")
            info = m.info()
            info.pop("joints")
            infos[name] = info
    (d / "info.json").write_text(json.dumps(infos, indent=2) + "\n")
    frames = {name: info["frames"] for name, info in infos.items()}
    write_report(d / "report.json", "motions", {"seed": seed, "kinds": sorted(infos)},
                 {"demonstrations": len(infos), "frames": frames}, [d / f"{n}.png" for n in infos])  # fmt: skip
    return {"summary": f"{len(infos)} procedural demonstrations in {d}", "files": sorted(infos),
            "key": ("motions/report.json", "demonstrations", "procedural demonstrations"),
            "thumbnail": "motions/walk.png", "reports": ["motions/report.json"]}  # fmt: skip


def _robots(out: Path, seed: int) -> dict[str, Any]:
    """Retarget the procedural walk to NAO (full body) and a push-forward to JACO (arm); videos when possible."""
    from lfdkit.errors import LfdError
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.feasibility import make_feasible
    from lfdkit.robots.retarget import retarget
    from lfdkit.robots.sim import render_trajectory, write_video
    from lfdkit.viz.frames import caption

    d = out / "robots"
    d.mkdir(parents=True, exist_ok=True)
    runs = {
        "walk_nao": (synth("walk", seed), "nao", "full"),
        "push_forward_jaco": (synth("push_forward", seed), "jaco", "arm"),
    }
    metrics: dict[str, Any] = {}
    videos = []
    thumb = None
    for name, (motion, robot_name, mode) in runs.items():
        robot = load_robot(robot_name)
        res = retarget(motion, robot, mode=mode)
        traj, feas = make_feasible(res.trajectory, robot)  # JACO is slow: the push is re-timed for it
        traj.save(d / f"{name}.npz")
        metrics[name] = {**res.metrics, **feas.metrics()}
        outputs = [d / f"{name}.npz"]
        try:
            frames = caption(render_trajectory(robot, traj, size=(320, 240)), f"{robot_name}: {name}")
            write_video(frames, d / f"{name}.mp4", traj.fps)
            _poster(frames, d / f"{name}.png")
            videos.append(f"{name}.mp4")
            outputs += [d / f"{name}.mp4"]
            thumb = thumb or f"robots/{name}.png"
        except LfdError as e:  # no offscreen GL here: trajectories and reports are still written
            metrics[name]["video"] = f"skipped: {e}"
        write_report(
            d / f"{name}.json",
            "retarget",
            {"motion": f"synth:{motion.source['synth']['kind']}", "robot": robot_name, "mode": mode},
            metrics[name],
            outputs,
        )
    w, p = metrics["walk_nao"], metrics["push_forward_jaco"]
    return {
        "summary": f"walk -> nao: {w['frames']} frames, key error {w['key_position_error_m']:.3f} m, "
        f"{w['joint_limit_violations']} limit violations; push -> jaco re-timed {p['time_scale']:.1f}x slower for "
        f"its velocity limits (uniformly it would need {p['required_time_scale']:.1f}x), "
        f"{p['velocity_limit_violations']} violations; videos: {', '.join(videos) or 'none'}",
        "metrics": metrics,
        "key": ("robots/walk_nao.json", "key_position_error_m", "walk -> NAO key point error (m)"),
        "thumbnail": thumb,
        "reports": [f"robots/{n}.json" for n in runs],
    }


def _gpcca(out: Path, seed: int) -> dict[str, Any]:
    """Paper 000 on a procedural walk: fit a decomposed GPCCA on one cycle, imitate the whole walk on NAO."""
    from lfdkit.motion.ops import trim
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.feasibility import make_feasible
    from lfdkit.systems.gpcca import GPCCA, evaluate, paired_data
    from lfdkit.viz.gpcca_plots import plot_certainty_maps

    d = out / "gpcca"
    d.mkdir(parents=True, exist_ok=True)
    robot = load_robot("nao")
    walk = synth("walk", seed, duration=5.0)
    model = GPCCA("decomposed").fit(paired_data(walk, robot, fps=30.0, start=30, frames=37), robot)
    model.save(d / "model.npz")
    traj, metrics, extra = evaluate(model, trim(walk, 96), robot)
    traj, feas = make_feasible(traj, robot)
    metrics.update(feas.metrics())
    traj.save(d / "imitation.npz")
    plot_certainty_maps(model, d / "latent.png", extra["inference"].latent)
    write_report(d / "report.json", "gpcca", {"motion": "synth:walk", "robot": "nao", "model": "decomposed"}, metrics,
                 [d / "latent.png", d / "imitation.npz", d / "model.npz"])  # fmt: skip
    return {
        "summary": f"decomposed GPCCA, 37 training frames -> {metrics['frames']} imitated: joint RMSE "
        f"{metrics['joint_rmse_deg']:.2f} deg, p99 {metrics['latency_ms_p99']:.3f} ms/frame",
        "metrics": metrics,
        **_part("gpcca", "joint_rmse_deg", "joint RMSE on NAO (deg)", "gpcca/latent.png"),
    }


def _hyperspace(out: Path, seed: int) -> dict[str, Any]:
    """Paper 001 on JACO: learn the five actions (3 demonstrations each), reproduce a novel push, close the
    drawer, the closet and the cabinet in physics."""
    from lfdkit.motion.synth import ARM_ACTIONS, synth
    from lfdkit.robots import load_robot
    from lfdkit.systems.hrc import SCENARIOS, run_scenario
    from lfdkit.systems.hyperspace import Hyperspace, paired_actions
    from lfdkit.viz.hyperspace_plots import plot_latent_spaces

    d = out / "hyperspace"
    d.mkdir(parents=True, exist_ok=True)
    robot = load_robot("jaco")
    acts = paired_actions([synth(k, seed * 1000 + s) for k in ARM_ACTIONS for s in range(1, 4)], robot)
    hs = Hyperspace(max_frames=400, seed=seed).fit(acts, robot)
    hs.save(d / "model.npz")
    novel = paired_actions([synth("push_forward", seed * 1000 + 999)], robot)[0]
    rep = hs.reproduce(novel.human)
    err = hs.errors(rep, robot, novel.ee_target, novel.robot)
    plot_latent_spaces(hs, d / "latent.png", rep)
    tasks = {scen: run_scenario(hs, robot, scen, seed=seed)[0].metrics() for scen in SCENARIOS}
    metrics = {**err, "ransac_inlier_ratio": hs.map_.inlier_ratio, "hrc": tasks}
    write_report(d / "report.json", "hyperspace", {"robot": "jaco", "actions": len(acts)}, metrics,
                 [d / "latent.png", d / "model.npz"])  # fmt: skip
    ok = sum(t["success"] for t in tasks.values())
    return {
        "summary": f"JACO hyperspace from {len(acts)} actions: novel push ERROR_Traj {err['error_traj_m']:.3f} m; "
        f"HRC tasks closed {ok}/{len(tasks)}",
        "metrics": metrics,
        **_part("hyperspace", "error_traj_m", "novel push ERROR_Traj on JACO (m)", "hyperspace/latent.png"),
    }


def _interaction(out: Path, seed: int) -> dict[str, Any]:
    """Paper 003: learn hand-over, hand-shake and high-five from procedural two-person demonstrations, then
    answer another pair's hand-over raised by 20 cm with NAO's arm."""
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.feasibility import make_feasible
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair, evaluate_run
    from lfdkit.systems.interaction_scoring import synth_segment
    from lfdkit.viz.interaction_plots import plot_hand_heights, plot_meshes, plot_posture_space

    d = out / "interaction"
    d.mkdir(parents=True, exist_ok=True)
    model = InteractionModel(seed=seed).fit(
        [demo_from_pair(*synth(k, seed), k) for k in ("handover", "handshake", "high_five")]
    )
    model.save(d / "model.npz")
    obs, par = synth("handover", seed + 5, offset=[0.0, 0.0, 0.2])
    nao = load_robot("nao")
    segment = synth_segment(obs)  # scored over the interaction, as the real recordings' annotations
    res = evaluate_run(model, obs, nao, partner=par, segment=segment, truth_label="handover")
    traj, feas = make_feasible(res["trajectory"], nao)
    res["metrics"].update(feas.metrics())
    traj.save(d / "response_nao.npz")
    plot_posture_space(model, d / "posture_space.png")
    plot_meshes(model, d / "meshes.png")
    plot_hand_heights(res, d / "hand_heights.png")
    m = res["metrics"]
    write_report(d / "report.json", "interaction", {"robot": "nao", "offset_m": [0, 0, 0.2], "segment": segment}, m,
                 [d / f"{n}.png" for n in ("hand_heights", "posture_space", "meshes")] + [d / "response_nao.npz"])  # fmt: skip
    return {
        "summary": f"interaction model of 3 two-person demonstrations; a hand-over 20 cm higher, taken for a "
        f"hand-over on {100 * m['selection_accuracy']:.0f} % of its frames, answered: over the hold the hand "
        f"{m['hold_answer_gap_m']:.3f} m from the person's (the real partner's: {m['hold_partner_gap_m']:.3f} m) and "
        f"{m['hold_hand_error_m']:.3f} m from the real partner's ({m['hand_error_m']:.3f} m over the interaction: "
        f"the partner is another body, its torso {m['partner_placement_error_m']:.3f} m from the demonstrated "
        f"one's), p99 {m['latency_ms_p99']:.2f} ms/step",
        "metrics": m,
        **_part("interaction", "hold_answer_gap_m", "hand to the person's hand over the hold (m)", "interaction/hand_heights.png"),
    }


def _balance(out: Path, seed: int) -> dict[str, Any]:
    """Paper 002, III: a procedural one-leg balance retargeted to HOAP-2 falls when replayed open loop;
    PDB constrained exploration (5 + 20 physics trials) makes it stable."""
    from lfdkit.errors import LfdError
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.feasibility import make_feasible
    from lfdkit.robots.retarget import retarget
    from lfdkit.robots.sim import render_trajectory, write_video
    from lfdkit.systems.balance import stabilize
    from lfdkit.viz.frames import captioned_side_by_side

    d = out / "balance"
    d.mkdir(parents=True, exist_ok=True)
    robot = load_robot("hoap2")
    # the clip of the same seed: it falls open loop, and 25 trials stabilise it (seed + 1 needs 43)
    traj = retarget(synth("one_leg_balance", seed), robot, mode="full", fps=30.0).trajectory
    traj.save(d / "input_hoap2.npz")
    res = stabilize(robot, traj, seed=seed)  # its candidates are within the limits by construction
    stable, feas = make_feasible(res.trajectory, robot)
    stable.save(d / "stable_hoap2.npz")
    try:
        frames = captioned_side_by_side(
            [render_trajectory(robot, qpos=res.naive_qpos), render_trajectory(robot, qpos=res.stable_qpos)],
            ["naive replay (physics)", "stabilised (physics)"],
        )
        write_video(frames, d / "naive_vs_stable.mp4", traj.fps)
        _poster(frames, d / "naive_vs_stable.png")
    except LfdError:  # no offscreen rendering here
        pass
    m = {**res.metrics, **feas.metrics()}
    write_report(d / "report.json", "balance", {"robot": "hoap2", "motion": "synth:one_leg_balance"}, m,
                 [d / "naive_vs_stable.mp4", d / "stable_hoap2.npz"])  # fmt: skip
    return {
        "summary": f"HOAP-2 one-leg balance: naive replay {'fell' if m['naive_fell'] else 'stood'}, after "
        f"{m['trials']} trials {'FELL' if m['fell'] else 'stable'} with tracking {m['tracking_rmse_deg']:.1f} deg",
        "metrics": m,
        **_part("balance", "fell", "falls after stabilising", "balance/naive_vs_stable.png"),
    }


def _monocular(out: Path, seed: int) -> dict[str, Any]:
    """Paper 002, II: film a procedural wave in the colour suit, calibrate on labelled frames that show every
    part (labels and clicked joints) and the performer's height, track it with the pose prior of other
    procedural performers and turn it into HOAP-2 commands."""
    from lfdkit.errors import LfdError
    from lfdkit.motion.ops import resample, trim
    from lfdkit.motion.synth import synth
    from lfdkit.robots import load_robot
    from lfdkit.robots.feasibility import make_feasible
    from lfdkit.robots.sim import write_video
    from lfdkit.systems.monocular import mpjpe, robot_trajectory, track, truth_in_camera
    from lfdkit.vision import SuitRenderer, calibrate
    from lfdkit.vision.lift import BodyProportions, torso_from_stature
    from lfdkit.vision.pose_prior import PROCEDURAL_SEEDS, procedural_prior
    from lfdkit.vision.render import TRACKED
    from lfdkit.viz.vision_plots import overlay_with_robot

    d = out / "monocular"
    d.mkdir(parents=True, exist_ok=True)
    m = trim(resample(synth("wave", seed + 1), 30.0), 0, 90)
    r = SuitRenderer(m, size=(320, 240), seed=seed)
    try:
        frames, _ = r.render()
        idx, _, lab = r.calibration_frames()
    except LfdError as e:  # no offscreen rendering on this machine
        return {"summary": f"skipped: {e}"}
    truth = r.truth()
    # the labelling step (the paper's protocol): part labels and clicked joints of frames that show every part
    # -> colours, joint offsets and the performer's bone ratios; the performer's height gives the scale
    robot = load_robot("hoap2")
    suit = calibrate(frames[idx], lab, joints2d=truth["joints2d"][idx])
    height = float(m.source["synth"]["height_m"])
    body = BodyProportions(torso_from_stature(height), suit.body_ratios)
    # the prior of other procedural performers (how people of this population stand and move); none when
    # the seed makes the demo's performer one of them
    prior = procedural_prior() if seed + 1 not in PROCEDURAL_SEEDS else None
    res = track(frames, suit, fovy=r.camera.fovy, robot=robot, body=body, prior=prior, seed=seed)
    cam = truth_in_camera(truth)
    traj = robot_trajectory(res, robot, 30.0)
    written, feas = make_feasible(traj, robot)
    written.save(d / "hoap2.npz")
    overlay = overlay_with_robot(frames, res["poses2d"], TRACKED, robot, traj)
    write_video(overlay, d / "overlay.mp4", 30.0)
    _poster(overlay, d / "overlay.png")
    metrics = {
        "frames": len(frames),
        "fps": len(frames) / res["wall_s"],
        "mpjpe_m": mpjpe(res["poses3d"], cam),
        "commands_per_frame": res["commands_per_frame"],
        **feas.metrics(),
    }
    metrics["calibration_frames"] = idx
    prior_from = f"procedural performers {PROCEDURAL_SEEDS.start}-{PROCEDURAL_SEEDS.stop - 1}" if prior else None
    write_report(d / "report.json", "monocular", {"motion": "synth:wave", "robot": "hoap2", "height_m": height,
                                                  "body": "height + clicked joints", "prior": prior_from}, metrics,
                 [d / "overlay.mp4", d / "hoap2.npz"])  # fmt: skip
    return {
        "summary": f"suit video of a wave tracked at {metrics['fps']:.0f} fps, MPJPE {metrics['mpjpe_m']:.3f} m "
        f"(suit and body calibrated on {len(idx)} labelled frames and the performer's height"
        f"{', the pose prior of other performers' if prior else ''}); HOAP-2 commands from "
        "the smoothest path over the arm angle sets "
        "within its joint limits",
        "metrics": metrics,
        **_part("monocular", "mpjpe_m", "MPJPE of the tracked wave (m)", "monocular/overlay.png"),
    }


#: (name, function(out_dir, seed) -> dict with a "summary" line); later systems append themselves here.
DEMO_PARTS: list[tuple[str, Callable[[Path, int], dict[str, Any]]]] = [
    ("motions", _motions),
    ("robots", _robots),
    ("gpcca", _gpcca),
    ("hyperspace", _hyperspace),
    ("interaction", _interaction),
    ("balance", _balance),
    ("monocular", _monocular),
]


def run_demo(out: str | Path, *, seed: int = 0, progress: bool | None = None) -> dict[str, Any]:
    """Run every demo part; returns the summary also written to ``out/demo.json``.

    ``progress``: a line per part and the parts' own progress bars (default: as :mod:`lfdkit.progress`
    is set; the CLI switches it on unless ``--quiet``)."""
    from lfdkit.progress import progress_enabled, set_progress, stage

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    parts: dict[str, Any] = {}
    t0 = time.perf_counter()
    was = progress_enabled()
    if progress is not None:
        set_progress(progress)
    try:
        for k, (name, fn) in enumerate(DEMO_PARTS, start=1):
            t = time.perf_counter()
            with stage(f"[{k}/{len(DEMO_PARTS)}] {name}"):
                parts[name] = fn(out, seed)
            parts[name]["wall_s"] = round(time.perf_counter() - t, 2)
    finally:
        set_progress(was)
    rep = write_report(
        out / "demo.json",
        "demo",
        {"seed": seed, "out": str(out)},
        {"wall_s": round(time.perf_counter() - t0, 2), "parts": list(parts)},
    )
    rep["parts"] = parts
    (out / "demo.json").write_text(json.dumps(rep, indent=2, default=str) + "\n")
    index = write_index(out, parts)
    return {"report": str(out / "demo.json"), "index": str(index), "parts": parts}


def _goal_cell(system: str, metric: str, value: Any) -> str:
    """The goal of ``system``'s headline ``metric`` (:data:`lfdkit.html_report.HEADLINES`) and whether the
    value meets it; "-" where the metric has no goal."""
    import html

    from lfdkit.html_report import HEADLINES, goal_status

    for h in HEADLINES.get(system, []):
        if h.key == metric and h.ok is not None:
            status, cls = goal_status(h, value)
            return f'<td class="{cls}">{status} (goal {html.escape(h.goal)})</td>'
    return "<td>-</td>"


def write_index(out: Path, parts: dict[str, Any]) -> Path:
    """``out/index.html``: first a table of the parts (key figure, thumbnail, wall time), then every run's
    section (:mod:`lfdkit.html_report`), all referencing the files in place."""
    import html

    from lfdkit.html_report import load_runs, metric_cell, write_html

    rows, reports = [], []
    for i, (name, part) in enumerate(parts.items()):
        key = part.get("key")
        cell = "<td>-</td><td>-</td><td>-</td>"
        if key is not None:
            rel, metric, label = key
            rep = json.loads((out / rel).read_text())
            value = rep["metrics"].get(metric)
            cell = f"<td>{html.escape(label)}</td>" + metric_cell(metric, value, rel) + _goal_cell(rep["system"], metric, value)
        thumb = part.get("thumbnail")
        img = f'<img class="thumb" src="{html.escape(thumb)}" alt="{name}">' if thumb and (out / thumb).exists() else "-"
        rows.append(f'<tr><td>{i + 1}</td><th><a href="#part-{name}">{html.escape(name)}</a></th>{cell}<td>{img}</td>'
                    f"<td>{part.get('wall_s', '-')}</td><td>{html.escape(str(part.get('summary', '')))}</td></tr>")  # fmt: skip
        reports += [(name, rel) for rel in part.get("reports", []) if (out / rel).exists()]
    runs, anchors = [], []
    for name, rel in reports:
        runs += load_runs([out / rel])
        anchors.append(None if f"part-{name}" in anchors else f"part-{name}")
    table = ('<table class="overview"><tr><th>#</th><th>part</th><th>key figure</th><th>value</th><th>goal</th><th>thumbnail</th>'
             "<th>wall (s)</th><th>summary</th></tr>" + "".join(rows) + "</table>")  # fmt: skip
    return write_html(runs, out / "index.html", title="lfdkit demo: did it work?", summary=table, anchors=anchors)
