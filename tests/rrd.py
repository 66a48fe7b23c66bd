"""Read a Rerun recording back with rerun's own reader: rows per entity on the ``frame`` timeline."""

from __future__ import annotations

from collections import Counter
from pathlib import Path


def entities(path: Path) -> tuple[Counter, set[str]]:
    """(rows per time-varying entity path, the static entity paths) of the recording at ``path``."""
    from rerun.chunk import RrdReader

    rows: Counter = Counter()
    static: set[str] = set()
    for ch in RrdReader(str(path)).stream():
        if ch.is_static:
            static.add(ch.entity_path)
        elif "frame" in ch.timeline_names:
            rows[ch.entity_path] += ch.num_rows
    return rows, static


def check_replay(path: Path, frames: int, *, robot_bodies: int, expect: tuple[str, ...] = ()) -> Counter:
    """Every robot body and every ``expect``-ed entity has one row per frame; the robot has static geometry."""
    rows, static = entities(path)
    bodies = [e for e in rows if e.startswith("/robot/") and e.count("/") == 2]
    assert len(bodies) >= robot_bodies, sorted(rows)
    assert all(rows[b] == frames for b in bodies), {b: rows[b] for b in bodies}
    assert any(s.startswith("/robot/") and "/geom_" in s for s in static)
    for e in expect:
        assert rows.get(e) == frames, (e, rows.get(e), frames, sorted(rows))
    return rows
