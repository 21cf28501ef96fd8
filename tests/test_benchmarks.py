"""The benchmark scripts still run: each on a tiny input, peers included, in seconds.

They are not timed here (tests never assert on wall time); this only keeps the
scripts the README quotes from breaking when the code they call changes. Each
script's ``main`` runs in this process, as ``python benchmarks/<script>`` would run it,
less what only prepares the machine for timing and computes nothing: ``bench_refine``'s
``warm_up`` (4 GB touched before any measurement) and its ``gc.collect()`` around
every timed run (a tenth of a second each, in a process that has imported the stack).
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path
from types import SimpleNamespace

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


def script(name: str):
    """The benchmark script ``name`` as a module (its ``main`` not yet run)."""
    spec = importlib.util.spec_from_file_location(Path(name).stem, BENCH / name)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_script(capsys, name: str, *args: str, monkeypatch=None) -> str:
    mod = script(name)
    if monkeypatch is not None:
        monkeypatch.setattr(mod, "warm_up", lambda *a, **k: None)
        monkeypatch.setattr(mod, "gc", SimpleNamespace(collect=lambda: 0))
    assert mod.main(list(args)) == 0
    return capsys.readouterr().out


def test_bench_refine_runs(capsys, monkeypatch):
    out = run_script(capsys, "bench_refine.py", "--sizes", "2e3", "--kinds", "delaunay",
                     "--schemes", "7t-le", "4t-le", "--repeat", "2", "--prefault", "0.01",
                     monkeypatch=monkeypatch)  # fmt: skip
    for method in ("scikit-fem refined()", "matplotlib UniformTriRefiner", "tripart 7t-le",
                   "tripart 4t-le", "scikit-fem refined(2)", "tripart 7t-le levels=2",
                   "tripart 7t-le level 1 alone", "tripart 7t-le level 2 alone"):  # fmt: skip
        assert method in out
    # every ratio against scikit-fem is printed with its range over the runs
    assert len(re.findall(r"\d+\.\d\dx \[\d+\.\d-\d+\.\d\]", out)) == 4
    # the second level alone makes as many triangles as the two levels together
    counts = {name: int(n) for name, n in
              re.findall(r"^(tripart 7t-le level[^\d]*\d[^\d]*?|tripart 7t-le levels=2)\s+"
                         r"\S+ \[\S+\]\s+(\d+)", out, re.MULTILINE)}  # fmt: skip
    assert counts["tripart 7t-le levels=2"] == counts["tripart 7t-le level 2 alone"]
    assert re.search(r"level 2 / level 1: \d+\.\d\d", out)


def test_bench_local_runs(capsys):
    out = run_script(capsys, "bench_local.py", "--size", "3000", "--repeat", "1", "--rounds", "2")
    for method in ("refine_local bisect", "AdaptiveMesh.refine trisect", "scikit-fem refined",
                   "AdaptiveMesh.coarsen bisect"):
        assert method in out
    assert "over 2 rounds: median (range) of each ratio" in out


def test_bench_complexity_runs(capsys):
    out = run_script(capsys, "bench_complexity.py", "--mesh", "pentagon", "--levels", "3",
                     "--rounds", "2", "--min-total", "0")  # fmt: skip
    for n in ("84", "588", "4,116"):  # 12 pentagon triangles, times 7 per level
        assert re.search(rf"^\s+{n}\s", out, re.MULTILINE)
    rows = re.findall(r"^\s+[\d,]+\s+(.*)$", out, re.MULTILINE)
    assert len(rows) == 3 and all(len(re.findall(r"\d+\.\d+ \[\d+\.\d+-\d+\.\d+\]", r)) == 5
                                  for r in rows)  # fmt: skip
    for series in ("7t-le", "7t-d", "7t-d flip pass", "flip pass, this thread"):
        assert re.search(rf"^  {series}: slope [+-]\d\.\d{{3}} \(rounds", out, re.MULTILINE)
    assert re.search(r"verdict on .*: (holds|holds in part|does not hold|not checked) \(", out)


def test_bench_refine3d_runs(capsys, monkeypatch):
    out = run_script(capsys, "bench_refine3d.py", "--sizes", "300", "--repeat", "1",
                     "--no-files", monkeypatch=monkeypatch)  # fmt: skip
    rows = [r for r in out.splitlines() if r.startswith("| ") and "tets, L=" in r]
    methods = [r.split("|")[2].strip() for r in rows]
    names = ["tripart 8t-le", "tripart 8t-red", "scikit-fem refined"]
    assert methods == [n + ("()" if n[0] == "s" else "") for n in names] + [
        n + ("(2)" if n[0] == "s" else "") for n in names]  # fmt: skip
    counts = [int(r.split("|")[4]) for r in rows]  # 8 children a level, the same for all
    assert len(set(counts[:3])) == 1 and counts[3:] == [counts[0] * 8] * 3
    # every tripart row has its ratio with the range over the rounds, and a verdict
    assert len(re.findall(r"\d+\.\d\d \[\d+\.\d\d-\d+\.\d\d\]\s+\| >= 1[05]: (met|NOT met)",
                          out)) == 4  # fmt: skip
    assert len(re.findall(r"\d+\.\d\d (met|NOT met) \|", out)) == 2  # one level: memory


def test_bench_local3d_runs(capsys):
    out = run_script(capsys, "bench_local3d.py", "--sizes", "300", "--repeat", "2")
    rows = [r for r in out.splitlines() if r.startswith("| ") and " marked " in r]
    assert [r.split("|")[2].strip() for r in rows] == [
        "AdaptiveMesh.refine", "refine_local", "scikit-fem refined(marked)"]  # fmt: skip
    counts = [int(r.split("|")[4]) for r in rows]
    assert counts[0] == counts[1] > 300 // 7  # the same refinement, more tets than the input
    assert counts[2] > 0
    # both tripart rows: the rate ratio with its range over the rounds, and a verdict
    assert len(re.findall(r"\d+\.\d\d \[\d+\.\d\d-\d+\.\d\d\]\s+\| >= 5: (met|NOT met)",
                          out)) == 2  # fmt: skip
