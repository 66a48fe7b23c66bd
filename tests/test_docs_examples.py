"""Every command and Python example in README.md and docs/*.md runs as written.

Each section of a document (its ``## `` heading) is one test: its ``bash`` and ``python`` blocks run in
order in one fresh folder that holds the shared CMU files they name (symlinked by their bare names:
``35_01.amc``, ``35.asf``, ``141_16.bvh``, ...), with ``../shared`` pointing at the shared data. A block
fails the test when any of its commands exits non-zero. Lines that are not run, and why, are listed in
``NOT_RUN``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import CMU, ROOT, SHARED

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

#: line prefix -> why the docs test does not run it
NOT_RUN = {
    "pip install": "the install commands are what CI runs before the tests",
    "python bench/": "benchmarks run on their own (minutes each) and write docs/bench/*.json",
    "python scripts/": "figure and table scripts run on their own",
    "lfdkit data cmu": "needs the internet; tests/test_download.py runs the downloader against a local server",
    "lfdkit demo": "tests/test_demo.py runs the demo",
    "python -m pytest": "this is the test suite",
}
#: sections whose examples take minutes and repeat a README section that the default suite runs
SLOW = {
    "balance.md::top": "the README's balance section runs the same CLI; tests/test_balance.py the API",
    "hyperspace.md::top": "the README's hyperspace section runs the same CLI; tests/test_hyperspace.py the API",
    "README.md::Latent hyperspace and HRC tasks (paper 001)": "a minute; tests/test_hyperspace.py::test_cli_fit_imitate "
    "runs hyperspace fit / imitate through the CLI and tests/test_hrc.py every HRC scenario",
    "vision.md::top": "the README's monocular section runs render / calibrate / imitate; "
    "tests/test_vision.py::test_cli_render_calibrate_imitate the imitate options shown here",
}
#: shared CMU files the examples name by their bare names
CMU_FILES = ["asfamc/35/35_01.amc", "asfamc/35/35_02.amc", "asfamc/35/35_05.amc", "asfamc/35/35.asf",
             "bvh/141_16.bvh", "bvh/16_11.bvh"]  # fmt: skip


def blocks(text: str) -> list[tuple[str, str]]:
    """(language, code) of each fenced bash/python block, in order."""
    return [(m.group(1), m.group(2)) for m in re.finditer(r"```(bash|python)\n(.*?)```", text, re.S)]


def sections(doc: Path) -> list[tuple[str, list[tuple[str, str]]]]:
    """(heading, blocks) of each ``## `` section that has examples (the text before the first: "top")."""
    parts = re.split(r"^## (.+)$", doc.read_text(), flags=re.M)
    named = [("top", parts[0])] + list(zip(parts[1::2], parts[2::2], strict=True))
    return [(h.strip(), b) for h, t in named if (b := blocks(t))]


UNITS = [(d, h, b) for d in DOCS for h, b in sections(d)]


def runnable(code: str) -> str:
    """A bash block without the lines listed in :data:`NOT_RUN` (continuation lines joined first)."""
    lines = code.replace("\\\n", " ").splitlines()
    keep = [ln for ln in lines if not any(ln.strip().startswith(p) for p in NOT_RUN)]
    return "\n".join(keep)


def _env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def _prepare(work: Path) -> None:
    for rel in CMU_FILES:
        (work / Path(rel).name).symlink_to(CMU / rel)


def _run(lang: str, code: str, work: Path, doc: str, k: int) -> None:
    code = code.replace("../shared", str(SHARED))
    if lang == "bash":
        cmd = ["bash", "-euo", "pipefail", "-c", runnable(code)]
    else:
        cmd = [sys.executable, "-c", code]
    r = subprocess.run(cmd, cwd=work, env=_env(), capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, f"{doc} block {k} ({lang}) failed:\n{code}\n--- stderr ---\n{r.stderr[-3000:]}"


def test_not_run_lines_are_only_the_listed_ones():
    """The filter drops exactly the listed commands (so a typo cannot hide an example)."""
    code = "pip install '.[all]' && lfdkit demo\nlfdkit motion info x.amc \\\n  --json\npython bench/x.py # y"
    assert runnable(code) == "lfdkit motion info x.amc    --json"


def test_every_document_with_examples_is_covered():
    """Each document's examples are found (a renamed fence or heading cannot drop them silently)."""
    assert {d.name for d, _, _ in UNITS} >= {"README.md", "gpcca.md", "hyperspace.md", "interaction.md",
                                            "balance.md", "vision.md", "robots.md", "latent.md"}  # fmt: skip
    assert sum(len(b) for d, _, b in UNITS if d.name == "README.md") >= 11


def _param(d: Path, h: str, b: list) -> object:
    key = f"{d.name}::{h}"
    return pytest.param(d, h, b, id=key, marks=[pytest.mark.slow] if key in SLOW else [])


def test_slow_sections_exist():
    assert set(SLOW) <= {f"{d.name}::{h}" for d, h, _ in UNITS}


@pytest.mark.parametrize("doc, heading, found", [_param(d, h, b) for d, h, b in UNITS])
def test_examples_run(doc: Path, heading: str, found: list[tuple[str, str]], tmp_path: Path):
    if not CMU.exists():
        pytest.skip(f"real data not present at {CMU} (the examples use the shared recordings)")
    _prepare(tmp_path)
    for k, (lang, code) in enumerate(found):
        _run(lang, code, tmp_path, f"{doc.name} ({heading})", k)
