"""``lfdkit report``: one HTML page, with the figures and videos it shows, from run reports (``--report``).

A run report (:func:`lfdkit.report.write_report`) names the files its command wrote (``outputs``); the page
shows, per run: the headline metrics beside the paper's figure and our goal (met / not met), every metric,
the plots (``<img>``), the videos (``<video>``), the inputs and the library versions. The folder is
self-contained: files outside the page's folder are copied into ``NAME_files/`` beside it, nothing is
loaded from the network.

Every metric cell carries its report key and JSON value (``data-key``, ``data-value``) so that a test can
check the page against the JSON it came from (``tests/test_html_report.py`` does, in a real browser).
"""

from __future__ import annotations

import hashlib
import html
import json
import shutil
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lfdkit.errors import InvalidArgument, ParseError

__all__ = ["Headline", "HEADLINES", "goal_status", "RunReport", "load_runs", "format_value", "metric_cell", "write_html"]

IMAGE = (".png", ".jpg", ".jpeg", ".svg", ".gif")
VIDEO = (".mp4", ".webm")


@dataclass(frozen=True)
class Headline:
    """A headline metric of a system: its report ``key``, the paper's figure (text, "-" when the paper gives
    none comparable), our goal (text) and ``ok(value) -> bool`` (None: no goal)."""

    key: str
    label: str
    paper: str = "-"
    goal: str = "-"
    ok: Callable[[Any], bool] | None = None


def _le(x: float) -> Callable[[Any], bool]:
    return lambda v: v is not None and v <= x


def _ge(x: float) -> Callable[[Any], bool]:
    return lambda v: v is not None and v >= x


def _is(x: Any) -> Callable[[Any], bool]:
    return lambda v: v == x


#: per system, the metrics a reader looks at first (goals: the benchmarks' targets, docs/*.md)
HEADLINES: dict[str, list[Headline]] = {
    "retarget": [
        Headline("key_position_error_m", "key point error (m)"),
        Headline("joint_limit_violations", "joint-limit violations", goal="0", ok=_is(0)),
        Headline("velocity_limit_violations", "velocity-limit violations", goal="0", ok=_is(0)),
        Headline("penetration_max_m", "floor penetration (m)", goal="<= 0.01", ok=_le(0.01)),
        Headline("stance_foot_height_median_m", "lowest sole, median (m)"),
        Headline("foot_sliding_share", "standing sole-frames sliding > 0.1 m/s"),
        Headline("self_contact_frames", "frames with self-contact > 1 cm", goal="0", ok=_is(0)),
    ],
    "gpcca": [
        Headline("joint_rmse_deg", "joint RMSE (deg)", goal="<= 4", ok=_le(4.0)),
        Headline("error_certainty_spearman", "error vs certainty (Spearman)"),
        Headline("latency_ms_p99", "latency p99 (ms/frame)"),
        Headline("joint_limit_violations", "joint-limit violations", goal="0", ok=_is(0)),
    ],
    "hyperspace": [
        Headline("error_traj_m", "ERROR_Traj (m)", goal="<= 0.03", ok=_le(0.03)),
        Headline("error_latent", "ERROR_Latent"),
        Headline("ransac_inlier_ratio", "RANSAC inlier ratio"),
    ],
    "hrc": [Headline("success", "task done", goal="yes", ok=_is(True))],
    "interaction": [
        Headline("selection_accuracy", "frames given the true interaction"),
        Headline("hold_answer_gap_m", "answer to the observed hand over the hold (m)"),
        Headline("hold_partner_gap_m", "real partner to the observed hand over the hold (m)"),
        Headline("hold_hand_error_m", "answer to the real partner's hand over the hold (m)"),
        Headline("hand_error_m", "partner hand error (m)"),
        Headline("contact_hand_error_m", "hand error at contact (m)"),
        Headline("latency_ms_p99", "step latency p99 (ms)", paper="33 (mean)", goal="<= 3", ok=_le(3.0)),
        Headline("joint_limit_violations", "joint-limit violations", goal="0", ok=_is(0)),
    ],
    "balance": [
        Headline("naive_fell", "falls open loop"),
        Headline("fell", "falls after", paper="no", goal="no", ok=_is(False)),
        Headline("tracking_rmse_deg", "tracking RMSE (deg)", goal="<= 8", ok=_le(8.0)),
        Headline("trials", "physics trials"),
    ],
    "monocular": [
        Headline("fps", "frames/s end to end", paper="17", goal=">= 60", ok=_ge(60.0)),
        Headline("mpjpe_m", "MPJPE (m)", goal="<= 0.05", ok=_le(0.05)),
        Headline("joint_limit_violations", "joint-limit violations", goal="0", ok=_is(0)),
    ],
}


@dataclass
class RunReport:
    """One run report: ``data`` as written by :func:`lfdkit.report.write_report`, ``path`` its JSON file
    (None: not written), ``outputs`` the files it names that exist."""

    data: dict
    path: Path | None = None
    outputs: list[Path] = field(default_factory=list)

    @property
    def system(self) -> str:
        return str(self.data.get("system", "?"))

    @classmethod
    def of(cls, data: dict, path: Path | None = None) -> RunReport:
        base = path.parent if path is not None else Path.cwd()
        outs = []
        for f in data.get("outputs") or []:
            p = Path(f) if Path(f).is_absolute() else base / f
            if p.is_file():
                outs.append(p)
        return cls(data, path, outs)


def _read(path: Path) -> dict | None:
    try:
        d = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ParseError(str(path), f"not a JSON report ({e})") from None
    return d if isinstance(d, dict) and "system" in d and "metrics" in d else None


def load_runs(paths: Sequence[str | Path]) -> list[RunReport]:
    """Run reports from JSON files and folders (searched recursively; JSON files that are not reports are
    skipped in folders and refused when named)."""
    runs: list[RunReport] = []
    for given in paths:
        p = Path(given)
        if p.is_dir():
            for f in sorted(p.rglob("*.json")):
                try:
                    d = _read(f)
                except ParseError:
                    continue
                if d is not None and d["system"] != "demo":
                    runs.append(RunReport.of(d, f))
        elif p.is_file():
            d = _read(p)
            if d is None:
                raise ParseError(str(p), "a JSON file without 'system' and 'metrics' is not a run report")
            runs.append(RunReport.of(d, p))
        else:
            raise InvalidArgument(f"{p}: no such file or folder")
    if not runs:
        raise InvalidArgument(f"no run reports in {', '.join(map(str, paths))} (write them with --report)")
    return runs


# ---------------------------------------------------------------------------------------------- rendering
def format_value(v: Any) -> str:
    """How the page shows a metric value (4 significant digits, yes/no, - for none)."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    if v is None:
        return "-"
    return str(v)


def metric_cell(key: str, v: Any, report: str | None = None) -> str:
    """A ``<td>`` showing metric ``key``'s value ``v``, with the key and the JSON value as data attributes
    (and the report it came from, when it is not the section's)."""
    src = "" if report is None else f' data-report="{html.escape(report)}"'
    return (f'<td class="metric" data-key="{html.escape(key)}" data-value="{html.escape(json.dumps(v))}"{src}>'
            f"{html.escape(format_value(v))}</td>")  # fmt: skip


def _flat(d: Any, prefix: str = "") -> Iterable[tuple[str, Any]]:
    """Nested metrics as (dotted key, scalar); lists of scalars stay one value, longer ones are skipped."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield from _flat(v, f"{prefix}{k}.")
    elif isinstance(d, list):
        if len(d) <= 8 and all(not isinstance(x, (dict, list)) for x in d):
            yield prefix[:-1], d
    else:
        yield prefix[:-1], d


def _lookup(metrics: dict, key: str) -> tuple[bool, Any]:
    v: Any = metrics
    for part in key.split("."):
        if not isinstance(v, dict) or part not in v:
            return False, None
        v = v[part]
    return True, v


class _Assets:
    """Where each file is referenced from the page: in place when under the page's folder, else copied."""

    def __init__(self, page: Path) -> None:
        self.root = page.parent.resolve()
        self.dir = page.parent / f"{page.stem}_files"

    def href(self, f: Path) -> str:
        f = f.resolve()
        if f.is_relative_to(self.root):
            return f.relative_to(self.root).as_posix()
        self.dir.mkdir(parents=True, exist_ok=True)
        dst = self.dir / f"{hashlib.sha1(str(f.parent).encode()).hexdigest()[:8]}_{f.name}"
        if not dst.exists() or dst.stat().st_mtime < f.stat().st_mtime:
            shutil.copy2(f, dst)
        return dst.relative_to(self.root).as_posix()


def goal_status(h: Headline, v: Any) -> tuple[str, str]:
    """(status text, CSS class) of value ``v`` against headline ``h``'s goal: met / not met, or - without one."""
    if h.ok is None:
        return "-", ""
    return ("met", "met") if h.ok(v) else ("not met", "miss")


def _headlines(run: RunReport) -> str:
    m = run.data.get("metrics", {})
    rows = []
    for h in HEADLINES.get(run.system, []):
        found, v = _lookup(m, h.key)
        if not found:
            continue
        status, cls = goal_status(h, v)
        rows.append(f"<tr><th>{html.escape(h.label)}</th>{metric_cell(h.key, v)}<td>{html.escape(h.paper)}</td>"
                    f'<td>{html.escape(h.goal)}</td><td class="{cls}">{status}</td></tr>')  # fmt: skip
    if not rows:
        return ""
    return ('<table class="headline"><tr><th>metric</th><th>this run</th><th>paper</th><th>goal</th><th></th></tr>'
            + "".join(rows) + "</table>")  # fmt: skip


def _section(run: RunReport, assets: _Assets, anchor: str) -> str:
    d = run.data
    src = "" if run.path is None else assets.href(run.path)
    title = f"{run.system}" + (f" — {run.path.parent.name}/{run.path.name}" if run.path else "")
    out = [f'<section id="{anchor}" data-report="{html.escape(src)}"><h2>{html.escape(title)}</h2>']
    out.append(_headlines(run))
    for f in run.outputs:
        if f.suffix.lower() in IMAGE:
            out.append(f'<figure><img src="{html.escape(assets.href(f))}" alt="{html.escape(f.name)}">'
                       f"<figcaption>{html.escape(f.name)}</figcaption></figure>")  # fmt: skip
        elif f.suffix.lower() in VIDEO:
            out.append(f'<figure><video controls muted preload="auto" src="{html.escape(assets.href(f))}"></video>'
                       f"<figcaption>{html.escape(f.name)}</figcaption></figure>")  # fmt: skip
    metrics = "".join(f"<tr><th>{html.escape(k)}</th>{metric_cell(k, v)}</tr>" for k, v in _flat(d.get("metrics", {})))
    out.append(f'<details><summary>all metrics</summary><table class="metrics">{metrics}</table></details>')
    inputs = "".join(f"<tr><th>{html.escape(str(k))}</th><td>{html.escape(format_value(v))}</td></tr>"
                     for k, v in _flat(d.get("inputs", {})))  # fmt: skip
    files = "".join(f"<li>{html.escape(f.name)}</li>" for f in run.outputs)
    out.append(f"<details><summary>inputs and outputs</summary><table>{inputs}</table><ul>{files}</ul></details>")
    env = d.get("environment", {})
    vers = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(format_value(v))}</td></tr>"
                   for k, v in {"lfdkit": d.get("version"), **env.get("versions", {}),
                                "python": env.get("python"), "platform": env.get("platform")}.items())  # fmt: skip
    out.append(f"<details><summary>versions</summary><table>{vers}</table></details></section>")
    return "\n".join(x for x in out if x)


_CSS = """body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .5em;text-align:left}
.met{color:#15803d;font-weight:600}.miss{color:#b91c1c;font-weight:600}
figure{display:inline-block;margin:.5em}img,video{max-width:520px;max-height:400px}
img.thumb{max-width:160px;max-height:110px}section{border-top:2px solid #444;margin-top:2em}"""


def write_html(
    runs: Sequence[RunReport],
    out: str | Path,
    *,
    title: str = "lfdkit report",
    summary: str = "",
    anchors: Sequence[str | None] | None = None,
) -> Path:
    """Write the page for ``runs`` to ``out`` (.html); ``summary``: HTML put first (the demo's overview);
    ``anchors``: an extra element id before each run's section (None: none)."""
    out = Path(out)
    if out.suffix.lower() not in (".html", ".htm"):
        raise InvalidArgument(f"the report page must end in .html, got {out}")
    out.parent.mkdir(parents=True, exist_ok=True)
    assets = _Assets(out)
    sections = [_section(r, assets, f"run-{i}") for i, r in enumerate(runs)]
    for i, a in enumerate(anchors or []):
        if a is not None:
            sections[i] = f'<a id="{html.escape(a)}"></a>' + sections[i]
    toc = "".join(f'<li><a href="#run-{i}">{html.escape(r.system)}'
                  + (f" ({html.escape(r.path.name)})" if r.path else "") + "</a></li>" for i, r in enumerate(runs))  # fmt: skip
    page = (f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{_CSS}</style></head><body><h1>{html.escape(title)}</h1>{summary}"
            f"<nav><ul>{toc}</ul></nav>{''.join(sections)}</body></html>\n")  # fmt: skip
    out.write_text(page)
    return out
