"""Live responder under load (issue 26): ``lfdkit interact serve`` in its own process, 8 clients at 30 Hz.

The model is fitted on pairs 2-4 of the shared real recordings (every interaction, both partners); the
clients stream pair 1's eight observed people (each recording looped, in the pair frame; half of the clients
send the binary pose), beside a garbage client (every kind of bad message, then an oversized one that closes
its connection; it reconnects) and a flaky client (drops its connection mid-stream, no close handshake,
reconnects). Measured: round-trip p50/p99 over every good client's frames, sessions lost, the server's
resident memory each second (flat = no unbounded queue), and the replies of each of pair 1's recordings
streamed in lock-step against an offline ``evaluate_run`` of the same files (the labels and the joint
commands).

The server runs on CPU 1 (``serve --cpus 1``) and the clients on CPU 0 unless ``--no-pin``.

The load runs ``--repeats`` times (default 3, one server): the run with the median p99 is reported, every
run's p50 and p99 beside it, sessions lost over all runs; memory is sampled over all of them.

Usage: ``python bench/live_load.py [--seconds 60] [--repeats 3] [--robot jaco] [--no-pin] [--out FILE]``
(about 4 minutes).
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import INTERACTION, emit, need  # noqa: E402

REAL = ("waving", "shaking", "rocket", "parachute")
REC = {1: 0, 2: 0, 3: 1, 4: 0}
GOALS = {"latency_ms_p99": 5.0, "lost_sessions": 0, "rss_growth_mib": 5.0, "identical_replies": True}


def _files(pair: int, kind: str) -> tuple[Path, Path]:
    return tuple(INTERACTION / kind / f"pair_{pair}_rec_{REC[pair]}_user_{u}.txt" for u in (1, 2))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    end = time.time() + timeout
    while time.time() < end:
        if proc.poll() is not None:
            raise RuntimeError(f"the server exited ({proc.returncode}): {proc.stderr.read().decode()[-2000:]}")
        try:
            socket.create_connection(("127.0.0.1", port), 0.2).close()
            return
        except OSError:
            time.sleep(0.2)
    raise RuntimeError("the server did not listen")


def _rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _arm_ik_ms(model, robot, markers: list[np.ndarray]) -> dict:
    """The responder's arm IK (robots.arm_ik) against mink's IKSolver posed alike, on the end-effector targets
    of the held-out recordings: ms per frame (median of 3 passes) and the mean position error (m)."""
    from lfdkit.robots.arm_ik import ArmPositionIK
    from lfdkit.robots.ik import IKSolver, IKTask
    from lfdkit.systems.interaction_runtime import Responder

    r = Responder(model, robot, fps=30.0)
    targets = []
    for M in markers:
        r.reset()
        targets += [r.step(P).ee_target for P in M]
    arm = robot.mapping.arms["right"]
    ee = arm["end_effector"]
    ours = ArmPositionIK(robot, ee, arm["joints"], iterations=2, posture_cost=1e-3)
    mink = IKSolver(robot, [IKTask(ee, 1.0, 0.0)], joints=arm["joints"], iterations=2, posture_cost=1e-3)
    out = {}
    for name, solve, err in (("mink", lambda t: mink.solve({ee: t}), lambda t: mink.max_error({ee: t})),
                             ("own_qp", ours.solve, ours.error)):  # fmt: skip
        times, errs = [], []
        for _ in range(3):
            (mink if name == "mink" else ours).reset()
            t0 = time.perf_counter()
            for t in targets:
                solve(t)
            times.append((time.perf_counter() - t0) / len(targets) * 1e3)
        (mink if name == "mink" else ours).reset()
        for t in targets:
            solve(t)
            errs.append(err(t))
        out[name] = {"ms_per_frame": float(np.median(times)), "mean_error_m": float(np.mean(errs))}
    out["frames"] = len(targets)
    out["speedup"] = out["mink"]["ms_per_frame"] / out["own_qp"]["ms_per_frame"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3, help="load runs; the one with the median p99 is reported")
    ap.add_argument("--robot", default="jaco")
    ap.add_argument("--no-pin", action="store_true", help="do not give the server and the clients a core each")
    ap.add_argument("--out")
    a = ap.parse_args()
    need(INTERACTION)
    from lfdkit.live.client import stream
    from lfdkit.live.loadtest import run_load
    from lfdkit.motion.io import load_motion
    from lfdkit.robots import load_robot
    from lfdkit.systems.interaction import InteractionModel, demo_from_pair, evaluate_run, prepare_observed

    demos = []
    for p in (2, 3, 4):
        for k in REAL:
            x, y = (load_motion(f) for f in _files(p, k))
            demos += [demo_from_pair(x, y, k), demo_from_pair(y, x, k)]
    model = InteractionModel().fit(demos)
    robot = load_robot(a.robot)
    tmp = Path(tempfile.mkdtemp())
    model.save(tmp / "model.npz")
    held = [(k, who, [load_motion(f) for f in _files(1, k)][:: 1 if who == 1 else -1]) for k in REAL for who in (1, 2)]
    markers = [prepare_observed(model, o, p)[0] for _, _, (o, p) in held]
    arm_ik = _arm_ik_ms(model, robot, markers)

    port = _free_port()
    env = {**os.environ, "LFDKIT_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "lfdkit", "interact", "serve", "--model", str(tmp / "model.npz"), "--robot", a.robot,
           "--port", str(port)]  # fmt: skip
    pinned = not a.no_pin and (os.cpu_count() or 1) >= 2
    if pinned:  # the server on CPU 1 (serve --cpus), the clients (this process) on CPU 0
        cmd += ["--cpus", "1"]
        os.sched_setaffinity(0, {0})
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_port(port, proc)
        url = f"ws://127.0.0.1:{port}"
        # the replies of a streamed recording against an offline run of the same files (lock-step: no drops)
        same = []
        for (kind, who, (o, p)) in held:
            s = stream(url, o, p, rate=0)
            off = evaluate_run(model, o, robot, partner=p)
            Q = np.array([r["q"] for r in s.replies])
            labels = [r["interaction"] for r in s.replies]
            same.append({"recording": f"{kind}/pair_1 user_{who}", "frames": len(Q),
                         "labels_identical": labels == off["trajectory"].meta["labels"],
                         "max_abs_q_diff_rad": float(np.abs(Q - off["trajectory"].positions).max())})  # fmt: skip
        # one client alone: the step's round trip without contention from other sessions
        solo = run_load(url, markers[0], clients=1, seconds=min(10.0, a.seconds), faults=False).metrics()
        rss: list[tuple[float, float]] = []
        stop = threading.Event()

        def sample() -> None:
            t0 = time.perf_counter()
            while not stop.is_set():
                rss.append((time.perf_counter() - t0, _rss_mib(proc.pid)))
                stop.wait(1.0)

        th = threading.Thread(target=sample, daemon=True)
        th.start()
        # the eight held-out recordings one after the other, looped; client k starts at the k-th eighth
        loop = np.concatenate(markers)
        reps = [run_load(url, loop, clients=a.clients, seconds=a.seconds, binary=True) for _ in range(a.repeats)]
        stop.set()
        th.join()
        alive = proc.poll() is None
    finally:
        proc.terminate()
        proc.wait(10)
    runs = [r.metrics() for r in reps]
    order = sorted(range(len(runs)), key=lambda i: runs[i]["latency_ms_p99"])
    rep = reps[order[len(order) // 2]]  # the run with the median p99 (the VM's noise moves single runs)
    m = rep.metrics()
    lost = sum(r["lost_sessions"] for r in runs)
    garbage_ok = all(r["garbage_answered_right"] for r in runs)
    R = np.array(rss)
    steady = R[R[:, 0] >= 0.2 * R[-1, 0]]  # after the first fifth: sessions are open, caches warm
    growth = float(steady[-1, 1] - steady[0, 1])
    slope = float(np.polyfit(steady[:, 0], steady[:, 1], 1)[0] * 60) if len(steady) > 2 else 0.0
    identical = all(s["labels_identical"] and s["max_abs_q_diff_rad"] < 1e-9 for s in same)
    result = {
        "benchmark": "live_load",
        "robot": robot.name,
        "model": {"trained_on": "pairs 2-4, both partners", "interactions": model.interactions_},
        "clients": a.clients,
        "pinned": pinned,
        "hz": 30.0,
        "seconds": a.seconds,
        "load": m,
        "repeats": len(runs),
        "latency_ms_p99_runs": [r["latency_ms_p99"] for r in runs],
        "latency_ms_p50_runs": [r["latency_ms_p50"] for r in runs],
        "lost_sessions_all_runs": lost,
        "per_client": rep.per_client,
        "solo": {k: solo[k] for k in ("latency_ms_p50", "latency_ms_p99", "replies")},
        "server_rss_mib": {"start": float(R[0, 1]), "end": float(R[-1, 1]), "max": float(R[:, 1].max()),
                           "growth_after_warmup": growth, "slope_mib_per_min": slope,
                           "every_10_s": [round(float(v), 2) for v in R[::10, 1]]},  # fmt: skip
        "server_alive_after": alive,
        "arm_ik_ms": arm_ik,
        "streamed_vs_offline": same,
        "goals": GOALS,
        "met": {
            "latency_ms_p99": m["latency_ms_p99"] <= GOALS["latency_ms_p99"],
            "lost_sessions": lost == 0 and garbage_ok and alive,
            "rss_growth_mib": growth <= GOALS["rss_growth_mib"],
            "identical_replies": identical,
        },
    }
    emit(result, a.out)


if __name__ == "__main__":
    main()
