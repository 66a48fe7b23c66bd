"""BLAS threads on an idle and on a busy machine: which default lfdkit should use (``lfdkit.threads``).

Runs the README's long commands (``gpcca fit``, ``hyperspace fit``, ``video imitate``, ``balance``) as
subprocesses with ``--threads 1``, ``2`` and ``auto`` (the libraries' own: one thread per core), first on
an idle machine, then with another CPU-bound process running (one busy Python loop). Prints JSON with the
wall time of every run, the ratio busy / idle, and each run's headline result (so identical results can
be checked). Usage: ``python bench/threads.py [--jobs gpcca hyperspace video balance] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import CMU, emit, machine, need  # noqa: E402

SETTINGS = ("1", "2", "auto")


def _lfdkit(*args: str, cwd: Path, timeout: float | None = None) -> float:
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "lfdkit", *args, "--quiet"], cwd=cwd, check=True, timeout=timeout)
    return time.perf_counter() - t


def _prepare(d: Path) -> None:
    """Inputs of the jobs: a suit video of the CMU wave, a one-leg balance retargeted to HOAP-2."""
    _lfdkit("video", "render", "--motion", str(CMU / "bvh/141_16.bvh"), "--out", "suit.mp4", "--truth", "truth.npz",
            "--calib-out", "calib", "--calib-frames", "3", cwd=d)  # fmt: skip
    frames = [f"calib/frame_{k:02d}.png" for k in range(3)]
    labels = [f"calib/labels_{k:02d}.png" for k in range(3)]
    _lfdkit("video", "calibrate", *[x for f in frames for x in ("--frame", f)],
            *[x for f in labels for x in ("--labels", f)], "--joints", "calib/joints.json", "--out", "suit.json", cwd=d)  # fmt: skip
    _lfdkit("motion", "synth", "one_leg_balance", "--seed", "1", "--out", "lift.npz", cwd=d)
    _lfdkit("retarget", "lift.npz", "--robot", "hoap2", "--out", "lift_hoap2.npz", cwd=d)


JOBS = {
    "gpcca": lambda: ["gpcca", "fit", "--motion", str(CMU / "asfamc/35/35_01.amc"), "--robot", "nao", "--model",
                      "decomposed", "--start", "30", "--out", "g.npz", "--report", "r.json"],  # fmt: skip
    "hyperspace": lambda: ["hyperspace", "fit", "--robot", "jaco", "--builtin-actions", "6", "--out", "h.npz",
                           "--report", "r.json"],  # fmt: skip
    "video": lambda: ["video", "imitate", "suit.mp4", "--suit", "suit.json", "--robot", "hoap2", "--truth",
                      "truth.npz", "--out", "v.npz", "--report", "r.json"],  # fmt: skip
    "balance": lambda: ["balance", "lift_hoap2.npz", "--robot", "hoap2", "--out", "b.npz", "--report", "r.json"],
    "demo": lambda: ["demo", "--out", "demo"],
}
#: thread settings per job (the demo: the default and the libraries' own)
JOB_SETTINGS = {"demo": ("1", "auto")}
#: the figure of each job's report that should not depend on the thread count
HEADLINE = {"gpcca": "log_likelihood", "hyperspace": "map_residual_latent", "video": "mpjpe_m",
            "balance": "tracking_rmse_deg", "demo": "wall_s"}  # fmt: skip


def _burner() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def run(jobs: list[str], timeout: float) -> dict:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        if {"video", "balance"} & set(jobs):
            _prepare(d)
        for load in ("idle", "busy"):
            burner = _burner() if load == "busy" else None
            time.sleep(0.5 if burner else 0.0)
            try:
                for job in jobs:
                    for th in JOB_SETTINGS.get(job, SETTINGS):
                        row = {"job": job, "load": load, "threads": th}
                        try:
                            row["wall_s"] = round(_lfdkit(*JOBS[job](), "--threads", th, cwd=d, timeout=timeout), 2)
                            rep = json.loads((d / ("demo/demo.json" if job == "demo" else "r.json")).read_text())
                            row["result"] = rep["metrics"].get(HEADLINE[job])
                            row["environment_threads"] = rep.get("environment", {}).get("threads")
                        except subprocess.TimeoutExpired:
                            row["wall_s"], row["timeout"] = None, True
                        rows.append(row)
                        print(json.dumps(row), file=sys.stderr)
            finally:
                if burner is not None:
                    burner.kill()
    return {"rows": rows, "summary": _summary(rows)}


def _summary(rows: list[dict]) -> dict:
    out = {}
    for job in dict.fromkeys(r["job"] for r in rows):
        w = {(r["load"], r["threads"]): r["wall_s"] for r in rows if r["job"] == job}
        out[job] = {
            th: {"idle_s": w.get(("idle", th)), "busy_s": w.get(("busy", th)),
                 "busy_over_idle": None if not (w.get(("idle", th)) and w.get(("busy", th)))
                 else round(w[("busy", th)] / w[("idle", th)], 2)}
            for th in JOB_SETTINGS.get(job, SETTINGS)
        }  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", nargs="+", default=list(JOBS), choices=list(JOBS))
    ap.add_argument("--merge", help="a JSON of an earlier run whose rows for other jobs are kept")
    ap.add_argument("--timeout", type=float, default=1200.0, help="seconds per run (longer runs are reported)")
    ap.add_argument("--out")
    a = ap.parse_args()
    need(CMU)
    res = run(a.jobs, a.timeout)
    if a.merge and Path(a.merge).exists():
        old = [r for r in json.loads(Path(a.merge).read_text())["rows"] if r["job"] not in a.jobs]
        res["rows"] = old + res["rows"]
        res["summary"] = _summary(res["rows"])
    emit({"benchmark": "threads", "machine": machine(), **res}, a.out)


if __name__ == "__main__":
    main()
