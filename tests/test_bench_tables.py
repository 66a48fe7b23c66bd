"""The tables of measured figures in README.md and docs/*.md are the benchmark JSON's (docs/bench)."""

from __future__ import annotations

import importlib.util

from tests.conftest import ROOT


def _tables():
    spec = importlib.util.spec_from_file_location("bench_tables", ROOT / "scripts" / "bench_tables.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_documents_hold_the_generated_tables():
    """Every bench block equals what scripts/bench_tables.py makes from the JSON (run it after a benchmark)."""
    mod = _tables()
    stale = [d.name for d in mod.DOCS if mod.render(d.read_text()) != d.read_text()]
    assert not stale, f"out of date: {stale}; run python scripts/bench_tables.py"


def test_every_table_is_used_and_every_block_known():
    mod = _tables()
    used = {m.group(2) for d in mod.DOCS for m in mod._BLOCK.finditer(d.read_text())}
    assert used == set(mod.TABLES), f"tables not placed in a document: {set(mod.TABLES) - used}"
