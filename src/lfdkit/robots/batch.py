"""Retarget many clips: a process pool on one machine, or Ray tasks for a cluster (optional extra)."""

from __future__ import annotations

import time
import traceback
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from tqdm import tqdm

from lfdkit.errors import InvalidArgument, LfdError, require

__all__ = ["retarget_clip", "retarget_batch", "expand_inputs"]

MOTION_EXTS = (".amc", ".bvh", ".c3d", ".npz", ".txt")


def expand_inputs(spec: str) -> list[Path]:
    """A folder (its motion files), a glob pattern, or one file."""
    p = Path(spec)
    if p.is_dir():
        files = sorted(f for f in p.rglob("*") if f.suffix.lower() in MOTION_EXTS)
    elif any(c in spec for c in "*?["):
        root = Path(spec.split("*")[0].split("?")[0].split("[")[0] or ".")
        base = root if root.is_dir() else root.parent
        pattern = str(Path(spec).relative_to(base)) if Path(spec).is_absolute() or str(base) != "." else spec
        files = sorted(f for f in base.glob(pattern) if f.suffix.lower() in MOTION_EXTS)
    else:
        files = [p]
    if not files:
        raise InvalidArgument(f"no motion files match {spec!r}")
    return files


def retarget_clip(
    path: str,
    robot: str,
    out_dir: str,
    mode: str | None = None,
    side: str = "right",
    fps: float = 30.0,
    mapping: str | None = None,
    on_infeasible: str = "scale",
) -> dict[str, Any]:
    """Retarget one file and write ``<out_dir>/<stem>.npz`` (made feasible with the ``on_infeasible`` policy,
    :mod:`lfdkit.robots.feasibility`); never raises (errors are returned)."""
    from lfdkit.motion.io import load_motion
    from lfdkit.robots.catalog import load_robot
    from lfdkit.robots.feasibility import make_feasible
    from lfdkit.robots.retarget import retarget

    t = time.perf_counter()
    try:
        r = load_robot(robot, mapping)
        res = retarget(load_motion(path), r, mode=mode, side=side, fps=fps)
        traj, feas = make_feasible(res.trajectory, r, on_infeasible)
        out = Path(out_dir) / (Path(path).stem + ".npz")
        traj.save(out)
        return {"clip": str(path), "ok": True, "out": str(out), **res.metrics, **feas.metrics()}
    except LfdError as e:
        return {"clip": str(path), "ok": False, "error": " ".join(str(e).split()), "wall_s": time.perf_counter() - t}
    except Exception as e:  # one broken clip must not stop the batch
        return {
            "clip": str(path),
            "ok": False,
            "error": f"{type(e).__name__}: {e}",
            "traceback": traceback.format_exc(limit=3),
            "wall_s": time.perf_counter() - t,
        }


def retarget_batch(
    files: Iterable[Path],
    robot: str,
    out_dir: str | Path,
    *,
    workers: int = 2,
    engine: str = "process",
    ray_address: str | None = None,
    progress: bool = True,
    **kw: Any,
) -> list[dict[str, Any]]:
    """Retarget every file; returns one result dict per clip (``ok`` False with ``error`` on failure)."""
    files = [str(f) for f in files]
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    results: list[dict[str, Any]] = []
    if engine == "ray":
        ray = require("ray", "--engine ray")
        ray.init(
            address=ray_address,
            ignore_reinit_error=True,
            include_dashboard=False,
            log_to_driver=False,
            **({} if ray_address else {"num_cpus": workers}),
        )
        task = ray.remote(retarget_clip)
        refs = [task.remote(f, robot, str(out_dir), **kw) for f in files]
        with tqdm(total=len(refs), desc=f"retarget -> {robot}", disable=not progress) as bar:
            pending = list(refs)
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                results.extend(ray.get(done))
                bar.update(len(done))
        return sorted(results, key=lambda r: files.index(r["clip"]))
    if engine != "process":
        raise InvalidArgument(f"engine must be 'process' or 'ray', got {engine!r}")
    if workers <= 1:
        for f in tqdm(files, desc=f"retarget -> {robot}", disable=not progress):
            results.append(retarget_clip(f, robot, str(out_dir), **kw))
        return results
    with ProcessPoolExecutor(max_workers=workers) as ex:
        futs = {ex.submit(retarget_clip, f, robot, str(out_dir), **kw): f for f in files}
        for fut in tqdm(as_completed(futs), total=len(futs), desc=f"retarget -> {robot}", disable=not progress):
            results.append(fut.result())
    return sorted(results, key=lambda r: files.index(r["clip"]))
