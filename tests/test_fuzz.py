"""Parsers under random damage: only LfdError may escape, never another exception (or a hang)."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lfdkit.errors import LfdError
from lfdkit.motion.io import load_motion
from tests.conftest import CMU

SETTINGS = settings(
    max_examples=int(__import__("os").environ.get("LFDKIT_FUZZ_EXAMPLES", 60)),
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)


def _sources(synth_files) -> dict[str, tuple[bytes, bytes | None]]:
    """kind -> (file bytes, asf bytes for amc). Real CMU files when present, else project-made ones."""
    if CMU.exists():
        asf = (CMU / "asfamc/35/35.asf").read_bytes()
        amc = (CMU / "asfamc/35/35_01.amc").read_bytes()
        amc = b"\n".join(amc.splitlines()[: 3 + 30 * 40]) + b"\n"  # 40 frames keep each example fast
        bvh_lines = (CMU / "bvh/141_16.bvh").read_bytes().splitlines()
        k = bvh_lines.index(b"MOTION")
        bvh = b"\n".join(bvh_lines[: k + 1] + [b"Frames: 30"] + bvh_lines[k + 2 : k + 33]) + b"\n"
    else:
        asf = synth_files["asf"].read_bytes()
        amc = synth_files["amc"].read_bytes()
        bvh = synth_files["bvh"].read_bytes()
    return {"asf": (asf, None), "amc": (amc, asf), "bvh": (bvh, None)}


def _mutate(data: bytes, ops: list[tuple[int, int, int]]) -> bytes:
    b = bytearray(data)
    for kind, pos, val in ops:
        if not b:
            break
        p = pos % len(b)
        if kind == 0:  # truncate
            b = b[:p]
        elif kind == 1:  # flip a byte
            b[p] = val % 256
        elif kind == 2:  # delete a line
            lines = bytes(b).split(b"\n")
            del lines[p % len(lines)]
            b = bytearray(b"\n".join(lines))
        elif kind == 3:  # duplicate a line
            lines = bytes(b).split(b"\n")
            i = p % len(lines)
            lines.insert(i, lines[i])
            b = bytearray(b"\n".join(lines))
        elif kind == 4:  # replace a token on a line with junk
            lines = bytes(b).split(b"\n")
            i = p % len(lines)
            toks = lines[i].split()
            if toks:
                toks[val % len(toks)] = [b"nan", b"-", b"1e999", b"x", b"(", b"", b"9999999999"][val % 7]
                lines[i] = b" ".join(toks)
            b = bytearray(b"\n".join(lines))
    return bytes(b)


OPS = st.lists(st.tuples(st.integers(0, 4), st.integers(0, 10**9), st.integers(0, 10**6)), min_size=1, max_size=4)


@pytest.mark.parametrize("kind", ["asf", "amc", "bvh"])
def test_parser_fuzz(kind, synth_files, tmp_path_factory):
    data, asf = _sources(synth_files)[kind]
    d = tmp_path_factory.mktemp(f"fuzz_{kind}")
    if asf is not None:
        (d / "35.asf").write_bytes(asf)

    @SETTINGS
    @given(OPS)
    def run(ops):
        f = Path(d) / f"35_01.{kind}" if kind == "amc" else Path(d) / f"x.{kind}"
        f.write_bytes(_mutate(data, ops))
        try:
            load_motion(f)
        except LfdError:
            pass

    run()
