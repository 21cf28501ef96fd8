"""Global refinement of tetrahedra: tripart ``8t-le`` and ``8t-red`` against scikit-fem.

Input: the Delaunay tetrahedralization (``scipy.spatial.Delaunay``) of uniform
random points of the unit cube, about 1e5 and 1e6 tetrahedra by default
(``--sizes``), positively oriented. The peer is scikit-fem's
``MeshTet(p.T, t.T).refined()`` / ``refined(2)`` (red refinement, 8 children a
level, as tripart's two schemes: the output counts are checked equal).

In memory, one and two levels (``--levels``): ``--repeat`` rounds, the methods in
turn within each round (tripart, scikit-fem, tripart, ...), so that the ratio of
run ``i`` against run ``i`` compares runs that saw about the same load on a shared
machine. Every run starts from a fresh mesh object built from the arrays
(``tripart.TetMesh(p, t)``, ``skfem.MeshTet(p.T, t.T)``; not timed), so no
topology cached by an earlier run is reused. Printed: seconds (median
[min-max]), output tetrahedra per second, the ratio of tripart's rate to
scikit-fem's (median of the per-round ratios [min-max]), and the peak traced
memory (``tracemalloc``, one extra untimed run before the rounds) over the bytes
of the output arrays (points + tets).

File to file (``--files``, one level): ``python -m tripart refine in.vtu -o
out.vtu --scheme S`` (quality summaries included, as the command prints them;
``--extra=--no-summary`` to leave them out) against
``MeshTet.load(in.vtu).refined().save(out.vtu)``, each a fresh process timed from
start to exit, in turn, with bytecode cached (:func:`timed`); the input written once
by meshio.

    python benchmarks/bench_refine3d.py                      # 1e5 and 1e6 (minutes)
    python benchmarks/bench_refine3d.py --sizes 1e5 --repeat 3

Targets (issue 22): ``8t-le`` and ``8t-red`` one level >= 10x scikit-fem's output
rate, two levels >= 15x; peak memory <= 2.5x the output arrays (one level); file to
file >= 3x.
"""

from __future__ import annotations

import argparse
import gc
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from scipy.spatial import Delaunay

import tripart

SRC = Path(__file__).resolve().parents[1] / "src"
SKFEM = "import sys, skfem; skfem.MeshTet.load(sys.argv[1]).refined().save(sys.argv[2])"
#: issue 22's targets: ratio of output rates, by number of levels; memory; file to file
TARGET = {1: 10.0, 2: 15.0}
MEMORY_TARGET = 2.5
FILE_TARGET = 3.0
#: file to file: let the processes cache bytecode (``--compile-each-run``: as the
#: environment says)
CACHE_BYTECODE = True


def delaunay(n_tets: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Delaunay tetrahedra of uniform random points of the unit cube (about 6.5 per
    point), turned to positive orientation."""
    p = np.random.default_rng(seed).random((max(int(n_tets / 6.5), 8), 3))
    t = Delaunay(p).simplices.astype(np.int64)
    d = p[t[:, 1:]] - p[t[:, :1]]
    neg = np.einsum("mi,mi->m", d[:, 0], np.cross(d[:, 1], d[:, 2])) < 0
    t[neg] = t[neg][:, [0, 1, 3, 2]]
    return p, t


def warm_up(nbytes: float = 2e9) -> None:
    """Touch memory once, so that the first method does not pay for a fresh machine."""
    a = np.ones(int(nbytes) // 8)
    del a


def tripart_case(p, t, scheme: str, levels: int):
    def run(mesh):
        m = tripart.refine(mesh, scheme, levels=levels).mesh
        return m.n_tets, m.points.nbytes + m.tets.nbytes

    return (lambda: tripart.TetMesh(p, t)), run


def skfem_case(p, t, levels: int):
    import skfem

    def run(mesh):
        r = mesh.refined(levels)
        return r.t.shape[1], r.p.nbytes + r.t.nbytes

    pt, tt = np.ascontiguousarray(p.T), np.ascontiguousarray(t.T)
    return (lambda: skfem.MeshTet(pt, tt)), run


def measure(cases: list, repeat: int) -> list[dict]:
    """Seconds of ``run(setup())`` for every case, ``repeat`` rounds, the cases in turn
    within a round; round -1 is the untimed run under ``tracemalloc`` (its peak)."""
    res: list[dict] = [{"times": [], "n_out": 0, "bytes": 1, "peak": 0} for _ in cases]
    for r in range(-1, repeat):
        for (setup, run), out in zip(cases, res, strict=True):
            obj = setup()
            gc.collect()
            if r < 0:
                tracemalloc.start()
            t0 = time.perf_counter()
            out["n_out"], out["bytes"] = run(obj)
            dt = time.perf_counter() - t0
            if r < 0:
                out["peak"] = tracemalloc.get_traced_memory()[1]
                tracemalloc.stop()
            else:
                out["times"].append(dt)
            del obj
            gc.collect()
    for out in res:
        out["times"] = np.array(out["times"])
    return res


def spread(x: np.ndarray, fmt: str = ".2f") -> str:
    return f"{np.median(x):{fmt}} [{x.min():{fmt}}-{x.max():{fmt}}]"


def verdict(value: float, target: float) -> str:
    return f">= {target:g}: {'met' if value >= target else 'NOT met'}"


HEADER = (f"| {'case':<22} | {'method':<24} | {'seconds [min-max]':<22} | {'out tets':>9} "
          f"| {'tets/s':>8} | {'vs skfem [min-max]':<20} | {'target':<14} "
          f"| {'peak/out (<= 2.5)':>17} |")  # fmt: skip


def row(case: str, method: str, res: dict, ratio: str = "", target: str = "",
        peak: bool = True, memory_target: bool = False) -> str:  # fmt: skip
    """One line of the table; the memory verdict (one level) after the peak."""
    t = res["times"]
    mem = f"{res['peak'] / res['bytes']:.2f}" if peak else "-"
    if memory_target:
        mem += " met" if res["peak"] <= MEMORY_TARGET * res["bytes"] else " NOT met"
    return (f"| {case:<22} | {method:<24} | {spread(t, '.3f'):<22} | {res['n_out']:>9} "
            f"| {res['n_out'] / np.median(t):>8.3g} | {ratio:<20} | {target:<14} "
            f"| {mem:>17} |")  # fmt: skip


def in_memory(p, t, schemes: list[str], levels: int, repeat: int, peers: bool) -> None:
    case = f"{len(t):.2e} tets, L={levels}"
    cases = [tripart_case(p, t, s, levels) for s in schemes]
    if peers:
        cases.append(skfem_case(p, t, levels))
    results = measure(cases, repeat)
    ref = results[-1] if peers else None
    for s, res in zip(schemes, results, strict=False):
        ratio = target = ""
        if ref is not None:
            if res["n_out"] != ref["n_out"]:
                raise RuntimeError(f"{s}: {res['n_out']} tets, scikit-fem {ref['n_out']}")
            ratios = ref["times"] / res["times"]  # same counts: the ratio of rates
            ratio = spread(ratios)
            target = verdict(float(np.median(ratios)), TARGET.get(levels, TARGET[2]))
        print(row(case, f"tripart {s}", res, ratio, target, memory_target=levels == 1))
    if ref is not None:
        print(row(case, "scikit-fem refined" + (f"({levels})" if levels > 1 else "()"), ref))


def timed(argv: list[str]) -> float:
    """Wall seconds of one process, with this checkout's ``src`` first on the path and
    bytecode cached (``PYTHONDONTWRITEBYTECODE`` dropped): the untimed first run writes
    tripart's ``__pycache__``, as an install does and as scikit-fem's and meshio's are,
    so no run compiles tripart's modules again."""
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    if CACHE_BYTECODE:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def file_to_file(p, t, schemes: list[str], repeat: int, extra: str = "") -> None:
    import meshio

    with tempfile.TemporaryDirectory(prefix="bench-refine3d-") as tmp:
        src, out = Path(tmp) / "in.vtu", Path(tmp) / "out.vtu"
        meshio.write(src, meshio.Mesh(p, [("tetra", t)]))
        py = sys.executable
        argvs = [[py, "-m", "tripart", "refine", str(src), "-o", str(out), "--scheme", s,
                  *extra.split()] for s in schemes] + [[py, "-c", SKFEM, str(src), str(out)]]  # fmt: skip
        counts = []
        for argv in argvs:  # once, untimed: the output counts
            timed(argv)
            counts.append(sum(len(c.data) for c in meshio.read(out).cells if c.type == "tetra"))
        if len(set(counts)) != 1:
            raise RuntimeError(f"output tets differ: {counts}")
        times = np.zeros((len(argvs), repeat))
        for r in range(repeat):
            for i, argv in enumerate(argvs):
                times[i, r] = timed(argv)
        case = f"{len(t):.2e} tets, file" + (" " + extra if extra else "")
        for s, ts in zip(schemes, times[:-1], strict=True):
            ratios = times[-1] / ts
            res = {"times": ts, "n_out": counts[0], "peak": 0, "bytes": 1}
            print(row(case, f"tripart refine {s}", res, spread(ratios),
                      verdict(float(np.median(ratios)), FILE_TARGET), peak=False))  # fmt: skip
        res = {"times": times[-1], "n_out": counts[0], "peak": 0, "bytes": 1}
        print(row(case, "skfem load/refined/save", res, peak=False))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e5, 1e6], help="input tets")
    ap.add_argument("--schemes", nargs="+", default=["8t-le", "8t-red"])
    ap.add_argument("--levels", nargs="+", type=int, default=[1, 2])
    ap.add_argument("--repeat", type=int, default=5, help="rounds (default 5)")
    ap.add_argument("--no-peers", action="store_true", help="skip scikit-fem in memory")
    ap.add_argument("--files", nargs="+", type=float, default=None, metavar="SIZE",
                    help="input sizes of the file-to-file runs (default: the first size)")  # fmt: skip
    ap.add_argument("--no-files", action="store_true", help="skip file to file")
    ap.add_argument("--extra", default="", help="extra tripart options, e.g. --extra=--no-summary")
    ap.add_argument("--compile-each-run", action="store_true",
                    help="file to file: keep PYTHONDONTWRITEBYTECODE as set (tripart's "
                    "modules compiled in every process when it is)")  # fmt: skip
    args = ap.parse_args(argv)
    global CACHE_BYTECODE
    CACHE_BYTECODE = not args.compile_each_run
    warm_up()
    print(f"bench_refine3d: {args.repeat} rounds; load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")  # fmt: skip
    print(HEADER)
    print("|" + "|".join("-" * len(c) for c in HEADER.split("|")[1:-1]) + "|")
    for size in args.sizes:
        p, t = delaunay(int(size))
        for levels in args.levels:
            in_memory(p, t, args.schemes, levels, args.repeat, not args.no_peers)
    if not args.no_files:
        for size in args.files or args.sizes[:1]:
            file_to_file(*delaunay(int(size)), args.schemes, args.repeat, args.extra)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
