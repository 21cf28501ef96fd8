"""Benchmark: the vectorized sweep against the one-triangle chain, in the same run.

    python benchmarks/bench_sweep.py [--scheme 7t-le] [--resolution 1000] [--stride 500]

Times ``sweep_chains`` on every grid centre in H at ``--resolution``, and the
one-triangle ``chain`` on every ``--stride``-th of the same apexes, then prints
the apexes per second of both and the ratio. It also checks that both give the
same counts on the sampled apexes. Target (issue 3): 7T-LE at resolution 1000
(about 7e5 apexes) in under 10 s, and at least 200x faster per apex.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tripart.shapes import chain, half_diagram_grid, sweep_chains


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scheme", default="7t-le", choices=("4t-le", "7t-le"))
    parser.add_argument("--resolution", type=int, default=1000)
    parser.add_argument("--stride", type=int, default=500, help="sample for the chain loop")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many sweeps")
    args = parser.parse_args(argv)

    grid = half_diagram_grid(args.resolution)
    pts = grid.points
    times = []
    for _ in range(args.repeat):
        t = time.perf_counter()
        sw = sweep_chains(pts, args.scheme, max_steps=100_000)
        times.append(time.perf_counter() - t)
    t_sweep = min(times)

    sample = pts[:: args.stride]
    t = time.perf_counter()
    chains = [chain(p, args.scheme, max_steps=100_000) for p in sample]
    t_chain = time.perf_counter() - t

    same = np.array_equal([c.distinct for c in chains], sw.distinct[:: args.stride])
    rate_sweep = len(pts) / t_sweep
    rate_chain = len(sample) / t_chain
    print(f"scheme {args.scheme}, resolution {args.resolution}: {len(pts)} apexes in H")
    print(
        f"vectorized sweep : {t_sweep:8.3f} s  {rate_sweep:12,.0f} apexes/s (best of {args.repeat})"
    )
    print(
        f"one-triangle loop: {t_chain:8.3f} s  {rate_chain:12,.0f} apexes/s ({len(sample)} apexes)"
    )
    print(f"speed-up per apex: {rate_sweep / rate_chain:8.1f}x")
    print(f"same counts on the sample: {same}")
    print(
        f"target: sweep < 10 s: {t_sweep < 10}; speed-up >= 200x: {rate_sweep / rate_chain >= 200}"
    )


if __name__ == "__main__":
    main()
