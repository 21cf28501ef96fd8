"""The benchmark scripts still run: each on a tiny input, peers included, in seconds.

They are not timed here (tests never assert on wall time); this only keeps the
scripts the README quotes from breaking when the code they call changes.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
SRC = Path(__file__).resolve().parent.parent / "src"


def run_script(name: str, *args: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(SRC), "MPLBACKEND": "Agg"}
    proc = subprocess.run([sys.executable, str(BENCH / name), *args], capture_output=True,
                          text=True, env=env, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


@pytest.mark.parametrize("prefault", ["0", "0.01"])
def test_bench_refine_runs(prefault):
    out = run_script("bench_refine.py", "--sizes", "2e3", "--kinds", "delaunay", "--schemes",
                     "7t-le", "4t-le", "--repeat", "2", "--prefault", prefault)  # fmt: skip
    for method in ("scikit-fem refined()", "matplotlib UniformTriRefiner", "tripart 7t-le",
                   "tripart 4t-le", "scikit-fem refined(2)", "tripart 7t-le levels=2",
                   "tripart 7t-le level 1 alone", "tripart 7t-le level 2 alone"):  # fmt: skip
        assert method in out
    # every ratio against scikit-fem is printed with its range over the runs
    assert len(re.findall(r"\d+\.\d\dx \[\d+\.\d-\d+\.\d\]", out)) == 4
    # the second level alone makes as many triangles as the two levels together
    counts = {name: int(n) for name, n in
              re.findall(r"^(tripart 7t-le level[^\d]*\d[^\d]*?|tripart 7t-le levels=2)\s+"
                         r"\S+ \[\S+\]\s+(\d+)", out, re.M)}  # fmt: skip
    assert counts["tripart 7t-le levels=2"] == counts["tripart 7t-le level 2 alone"]
    assert re.search(r"level 2 / level 1: \d+\.\d\d", out)


def test_bench_local_runs():
    out = run_script("bench_local.py", "--size", "3000", "--repeat", "1", "--rounds", "2")
    for method in ("refine_local bisect", "AdaptiveMesh.refine trisect", "scikit-fem refined",
                   "AdaptiveMesh.coarsen bisect"):
        assert method in out
    assert "over 2 rounds: median (range) of each ratio" in out
