"""Local refinement of 10% of random Delaunay tetrahedra: tripart against scikit-fem.

    python benchmarks/bench_local3d.py                       # 1e5 and 1e6 tets (minutes)
    python benchmarks/bench_local3d.py --sizes 1e5 --repeat 3

Input: the Delaunay tetrahedralization of uniform random points of the unit cube
(``bench_refine3d.delaunay``, positively oriented), ``--fraction`` of its tetrahedra
marked (seeded). Methods, each on a fresh mesh object built from the arrays (not
timed), ``--repeat`` rounds with the methods in turn within a round:

* ``AdaptiveMesh(mesh).refine(marked)``, the leaf mesh assembled (``.mesh``), the
  building of the hierarchy included;
* ``tripart.refine_local(mesh, marked)`` (one shot, no hierarchy);
* scikit-fem's ``MeshTet(p.T, t.T).refined(marked)``: longest-edge bisection of the
  marked tets with conforming propagation (its ``_adaptive``: the tets sorted so that
  the first edge is the longest, bisected until no edge hangs), so the same kind of
  refinement; its output counts need not equal tripart's (ties and the order of
  bisections differ), so the rates are compared: output tets per second.

Printed: seconds (median [min-max]), output tets of each method, output tets per
second, the ratio of tripart's rate to scikit-fem's (median of the per-round ratios
[min-max]) and issue 23's target: at least 5 times scikit-fem's output rate.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import time
from pathlib import Path

import numpy as np

import tripart

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_refine3d import delaunay, spread, verdict

#: issue 23's target: tripart's output tets per second over scikit-fem's
TARGET = 5.0


def cases(p: np.ndarray, t: np.ndarray, marked: np.ndarray, peers: bool) -> list:
    """``(name, setup, run)``: ``run(setup())`` refines and returns the output tets."""

    def adaptive(mesh) -> int:
        h = tripart.AdaptiveMesh(mesh)
        h.refine(marked)
        return h.mesh.n_tets

    def local(mesh) -> int:
        return tripart.refine_local(mesh, marked).mesh.n_tets

    fresh = lambda: tripart.TetMesh(p, t, validate=False)
    out = [("AdaptiveMesh.refine", fresh, adaptive), ("refine_local", fresh, local)]
    if peers:
        import skfem

        pt, tt = np.ascontiguousarray(p.T), np.ascontiguousarray(t.T)
        out.append(("scikit-fem refined(marked)", lambda: skfem.MeshTet(pt, tt),
                    lambda mesh: mesh.refined(marked).t.shape[1]))  # fmt: skip
    return out


def measure(runs: list, repeat: int) -> list[dict]:
    """Seconds and output counts of every case, ``repeat`` rounds, the cases in turn."""
    res: list[dict] = [{"times": [], "n_out": 0} for _ in runs]
    for _ in range(repeat):
        for (_, setup, run), out in zip(runs, res, strict=True):
            obj = setup()
            gc.collect()
            t0 = time.perf_counter()
            out["n_out"] = run(obj)
            out["times"].append(time.perf_counter() - t0)
            del obj
    for out in res:
        out["times"] = np.array(out["times"])
    return res


HEADER = (f"| {'case':<28} | {'method':<26} | {'seconds [min-max]':<22} | {'out tets':>9} "
          f"| {'tets/s':>8} | {'vs skfem [min-max]':<20} | {'target':<12} |")  # fmt: skip


def one_size(size: int, fraction: float, repeat: int, seed: int, peers: bool) -> None:
    p, t = delaunay(size, seed)
    m = len(t)
    marked = np.sort(np.random.default_rng(seed + 1).choice(m, int(fraction * m), replace=False))
    runs = cases(p, t, marked, peers)
    results = measure(runs, repeat)
    case = f"{m:.2e} tets, {len(marked)} marked"
    ref = results[-1] if peers else None
    for (name, _, _), res in zip(runs, results, strict=True):
        ts, ratio, target = res["times"], "", ""
        if ref is not None and res is not ref:
            ratios = (res["n_out"] / ts) / (ref["n_out"] / ref["times"])  # round by round
            ratio, target = spread(ratios), verdict(float(np.median(ratios)), TARGET)
        print(f"| {case:<28} | {name:<26} | {spread(ts, '.3f'):<22} | {res['n_out']:>9} "
              f"| {res['n_out'] / np.median(ts):>8.3g} | {ratio:<20} | {target:<12} |")  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e5, 1e6], help="input tets")
    ap.add_argument("--fraction", type=float, default=0.1, help="share of tets marked")
    ap.add_argument("--repeat", type=int, default=5, help="rounds (default 5)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-peers", action="store_true", help="skip scikit-fem")
    args = ap.parse_args(argv)
    print(f"bench_local3d: {args.repeat} rounds; load average "
          f"{' '.join(f'{x:.1f}' for x in os.getloadavg())}")  # fmt: skip
    print(HEADER)
    print("|" + "|".join("-" * len(c) for c in HEADER.split("|")[1:-1]) + "|")
    for size in args.sizes:
        one_size(int(size), args.fraction, args.repeat, args.seed, not args.no_peers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
