"""Global refinement: tripart (every conforming scheme) against its peers, in one run.

Peers on the same input: scikit-fem ``MeshTri.refined()`` (red refinement, 4
children) and matplotlib ``UniformTriRefiner.refine_triangulation(subdiv=1)``
(4 children). For each mesh (structured and random Delaunay, 1e5 and 1e6
triangles by default) it prints seconds (best of ``--repeat``), output
triangles per second, peak traced memory over the size of the output arrays,
and the throughput ratio against scikit-fem.

    python benchmarks/bench_refine.py                 # full run (a few minutes)
    python benchmarks/bench_refine.py --sizes 1e5     # quick

Target (issue 2): 7T-LE throughput >= 10x scikit-fem's on the random 1e6
Delaunay mesh, and peak memory < 3x the output arrays.
"""

from __future__ import annotations

import argparse
import gc
import time
import tracemalloc

import numpy as np
from scipy.spatial import Delaunay

import tripart


def structured(n_tri: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit square, k x k cells each cut into two right isosceles triangles."""
    k = max(int(np.sqrt(n_tri / 2)), 1)
    x = np.linspace(0, 1, k + 1)
    pts = np.stack(np.meshgrid(x, x, indexing="ij"), -1).reshape(-1, 2)
    i, j = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    v0 = (i * (k + 1) + j).ravel()
    v1, v2, v3 = v0 + (k + 1), v0 + (k + 2), v0 + 1
    tri = np.concatenate([np.stack([v0, v1, v2], 1), np.stack([v0, v2, v3], 1)])
    return pts, tri


def delaunay(n_tri: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Delaunay triangulation of uniform random points (about 2 triangles per point)."""
    pts = np.random.default_rng(seed).random((n_tri // 2 + 2, 2))
    return pts, Delaunay(pts).simplices.astype(np.int64)


def measure(setup, run, repeat: int) -> tuple[float, int, int, int]:
    """Best wall time of ``run(setup())`` over ``repeat`` runs, each on a fresh input
    object (so no method reuses topology cached by an earlier run; building the
    input is not timed). Also output triangles, peak traced bytes of the first
    run, and the bytes of the output arrays."""
    best, n_out, peak, out_bytes = np.inf, 0, 0, 1
    for r in range(repeat):
        obj = setup()
        gc.collect()
        if r == 0:
            tracemalloc.start()
        t0 = time.perf_counter()
        n_out, out_bytes = run(obj)
        dt = time.perf_counter() - t0
        if r == 0:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
        best = min(best, dt)
    return best, n_out, peak, out_bytes


def tripart_case(pts, tri, scheme):
    def run(mesh):
        r = tripart.refine(mesh, scheme)
        m = r.mesh
        return m.n_triangles, m.triangles.nbytes + m.points.nbytes + r.parent.nbytes

    return (lambda: tripart.TriMesh(pts, tri)), run


def skfem_case(pts, tri):
    import skfem

    def run(mesh):
        r = mesh.refined()
        return r.t.shape[1], r.t.nbytes + r.p.nbytes

    return (lambda: skfem.MeshTri(np.ascontiguousarray(pts.T), np.ascontiguousarray(tri.T))), run


def matplotlib_case(pts, tri):
    from matplotlib.tri import Triangulation, UniformTriRefiner

    def run(triangulation):
        r = UniformTriRefiner(triangulation).refine_triangulation(subdiv=1)
        return len(r.triangles), r.triangles.nbytes + r.x.nbytes + r.y.nbytes

    return (lambda: Triangulation(pts[:, 0], pts[:, 1], tri)), run


def warm_up(nbytes: float = 4e9) -> None:
    """Touch a few GB once: on a fresh virtual machine the first touch of memory is
    slow, and whichever method ran first would pay for it."""
    a = np.ones(int(nbytes) // 8)
    del a


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", nargs="+", type=float, default=[1e5, 1e6])
    ap.add_argument("--kinds", nargs="+", default=["structured", "delaunay"])
    ap.add_argument("--schemes", nargs="+", default=list(tripart.CONFORMING))
    ap.add_argument("--repeat", type=int, default=5, help="runs per case; best time kept")
    ap.add_argument("--no-peers", action="store_true", help="skip scikit-fem and matplotlib")
    args = ap.parse_args(argv)
    warm_up()

    for kind in args.kinds:
        for size in args.sizes:
            pts, tri = (structured if kind == "structured" else delaunay)(int(size))
            print(f"\n== {kind} mesh, {len(tri)} triangles, {len(pts)} points")
            print(f"{'method':<26}{'seconds':>9}{'out tri':>11}{'tri/s':>11}"
                  f"{'peak/out':>10}{'vs skfem':>10}")  # fmt: skip
            cases = [(f"tripart {s}", tripart_case(pts, tri, s)) for s in args.schemes]
            if not args.no_peers:
                cases.insert(0, ("matplotlib UniformTriRefiner", matplotlib_case(pts, tri)))
                try:
                    cases.insert(0, ("scikit-fem refined()", skfem_case(pts, tri)))
                except ImportError:
                    print("(scikit-fem not installed: pip install scikit-fem)")
            ref = None
            for name, (setup, run) in cases:
                dt, n_out, peak, out_bytes = measure(setup, run, args.repeat)
                rate = n_out / dt
                if name.startswith("scikit-fem"):
                    ref = rate
                ratio = f"{rate / ref:9.2f}x" if ref else f"{'-':>10}"
                print(f"{name:<26}{dt:9.3f}{n_out:11d}{rate:11.3g}{peak / out_bytes:10.2f}{ratio}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
