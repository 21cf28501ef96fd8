"""File to file, whole processes: ``tripart refine in.X -o out.X`` against scikit-fem.

The input is a random Delaunay mesh of the unit square (1e6 triangles by default),
written once by meshio as ``.vtu`` and as ``.msh`` (what a user brings). Each run
is a fresh process, timed from start to exit, alternating between the tools:

- tripart: ``python -m tripart refine in.X -o out.X`` (7T-LE, one level: 7 children;
  quality summaries before and after included, as the command prints them);
- scikit-fem: ``MeshTri.load(in.X).refined().save(out.X)`` (red refinement: 4 children).

It prints wall and CPU (user + system) seconds per run, output triangles per
second and the ratio of tripart's throughput to scikit-fem's, by wall time and
by CPU time (steadier on a shared machine): the median over the runs, and the
smallest and largest ratio of runs paired in order.

    python benchmarks/bench_pipeline.py                  # 1e6 triangles, 3 runs each
    python benchmarks/bench_pipeline.py --size 2e5 --repeat 2

Target (issue 8): at least 3 times scikit-fem's throughput for .vtu and for .msh.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import meshio
import numpy as np
from scipy.spatial import Delaunay

SRC = Path(__file__).resolve().parents[1] / "src"
SKFEM = "import sys, skfem; skfem.MeshTri.load(sys.argv[1]).refined().save(sys.argv[2])"


def make_input(n_tri: int, folder: Path) -> dict[str, Path]:
    """The same random Delaunay mesh (counter-clockwise) as .vtu and .msh, by meshio."""
    pts = np.random.default_rng(0).random((n_tri // 2 + 2, 2))
    tri = Delaunay(pts).simplices.astype(np.int64)
    u, v = pts[tri[:, 1]] - pts[tri[:, 0]], pts[tri[:, 2]] - pts[tri[:, 0]]
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    tri = np.where((cross < 0)[:, None], tri[:, [0, 2, 1]], tri)
    mesh = meshio.Mesh(np.column_stack([pts, np.zeros(len(pts))]), [("triangle", tri)])
    paths = {"vtu": folder / "in.vtu", "msh": folder / "in.msh"}
    meshio.write(paths["vtu"], mesh)
    meshio.write(paths["msh"], mesh, file_format="gmsh", binary=True)
    return paths


def timed(argv: list[str]) -> tuple[float, float]:
    """Wall seconds and CPU seconds (user + system) of one process."""
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=float, default=1e6, help="input triangles (default 1e6)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per tool and format")
    ap.add_argument("--formats", default="vtu,msh", help="comma-separated: vtu, msh")
    ap.add_argument("--extra", default="", help="extra tripart options, e.g. --no-summary")
    args = ap.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory(prefix="bench-pipeline-") as tmp:
        folder = Path(tmp)
        inputs = make_input(int(args.size), folder)
        n_in = len(meshio.read(inputs["vtu"]).cells[0].data)
        print(f"input: random Delaunay, {n_in} triangles; {args.repeat} runs each, alternating")
        head = f"{'format':<7}{'tool':<12}{'wall seconds per run':<28}{'CPU s':<24}"
        print(head + f"{'out tri/s':>10}")
        for ext in args.formats.split(","):
            src, out = str(inputs[ext]), str(folder / f"out.{ext}")
            ours = [py, "-m", "tripart", "refine", src, "-o", out, *args.extra.split()]
            theirs = [py, "-c", SKFEM, src, out]
            runs: dict[str, list[tuple[float, float]]] = {"tripart": [], "scikit-fem": []}
            for _ in range(args.repeat):
                runs["tripart"].append(timed(ours))
                runs["scikit-fem"].append(timed(theirs))
            children = {"tripart": 7, "scikit-fem": 4}
            rate = {}
            for tool, rs in runs.items():
                rate[tool] = [(children[tool] * n_in / w, children[tool] * n_in / c) for w, c in rs]
                walls = " ".join(f"{w:.2f}" for w, _ in rs)
                cpus = " ".join(f"{c:.2f}" for _, c in rs)
                best = statistics.median(r[0] for r in rate[tool])
                print(f"{ext:<7}{tool:<12}{walls:<28}{cpus:<24}{best:>10.3g}")
            for k, what in ((0, "wall"), (1, "CPU")):
                ratios = [a[k] / b[k] for a, b in zip(rate["tripart"], rate["scikit-fem"])]
                print(
                    f"{ext:<7}ratio ({what:<4}) median {statistics.median(ratios):.2f}, range "
                    f"{min(ratios):.2f} to {max(ratios):.2f} (target >= 3)"
                )


if __name__ == "__main__":
    main()
