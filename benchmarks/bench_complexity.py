"""Time per output triangle of 7T-LE and 7T-D, level by level: the paper's cost claim.

    python benchmarks/bench_complexity.py [--mesh stretched] [--levels 4] [--rounds 5]
                                          [--clock process] [--min-total 0.02]

The measurement and the rule of the report's cost section (``tripart paper``,
:mod:`tripart.paper.complexity`), at sizes the report does not reach: one level of
each scheme on the same inputs (the mesh refined 0, 1, ... times by 7T-LE), each
timing the least of repeated calls adding up to ``--min-total`` seconds, ``--rounds`` rounds with
the schemes' order alternating; and the Lawson flip pass of 7T-D alone, on the
process's clock and on the calling thread's. Prints, per level, the median and
range over the rounds of the time per output triangle, the 7T-D / 7T-LE ratio and
the flips per input triangle; then the slope of log(time per triangle) against
log N over the largest three sizes, its class by the report's rule, and the
verdict on the claim. ``--levels 4`` on the stretched mesh reaches 2.9 million
output triangles. Timings vary from run to run and with the machine's
load: run it on an idle machine, and quote the spread.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

from tripart.examples import example
from tripart.paper import complexity as pc

CLOCKS = {"process": time.process_time, "wall": time.perf_counter, "thread": time.thread_time}


def mesh(name: str):
    if name != "stretched":
        return example(name)
    from tripart.paper.report import stretched_delaunay  # the whole report's imports

    return stretched_delaunay()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mesh", default="stretched",
                    help="stretched (the report's), or an example: delaunay, pentagon, ...")
    ap.add_argument("--levels", type=int, default=4)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="process",
                    help="process: CPU time of the process (the report's); wall; thread")
    ap.add_argument("--min-total", type=float, default=pc.MIN_TOTAL,
                    help="repeat each call until the calls add up to this many seconds")
    args = ap.parse_args(argv)
    if args.levels < 2 or args.rounds < 1:
        ap.error("--levels must be at least 2 (a slope needs two sizes), --rounds at least 1")
    clock = CLOCKS[args.clock]
    m = pc.measure(mesh(args.mesh), args.levels, args.rounds, clock=clock,
                   min_total=args.min_total)
    s = pc.summary(m)
    print(f"{args.mesh}: {args.rounds} rounds, {args.clock} clock, {platform.machine()}, "
          f"{os.cpu_count()} cores, {platform.system()}")
    print("time per output triangle in microseconds: median [min-max] over the rounds")
    head = ["N", *pc.SERIES, "7t-d / 7t-le", "flips / input triangle"]
    print("  ".join(f"{h:>26}" if i else f"{h:>10}" for i, h in enumerate(head)))
    for k, n in enumerate(m["triangles"]):
        flips = sum(m["flips"][k]) / m["inputs"][k]
        cells = [pc.micro_range(s[x], k) for x in pc.SERIES] + [pc.plain_range(s["ratio"], k), f"{flips:.3f}"]
        print(f"{n:>10,}  " + "  ".join(f"{c:>26}" for c in cells))
    r = s["7t-le"]["trend"]["log_n_slope"]
    print(f"slope of log(time per triangle) against log N over the largest {pc.FIT_LEVELS} "
          f"sizes; N log N would give {r:.3f}")
    for x in pc.SERIES:
        t = s[x]["trend"]
        print(f"  {x}: slope {t['slope']:+.3f} (rounds {min(t['round_slopes']):+.3f} to "
              f"{max(t['round_slopes']):+.3f}), {t['agree']:.0%} of the rounds agree: "
              f"{pc.CLASSES[t['class']]}; {pc.MEANING[t['class']]}")
    verdict, why = pc.verdict(s)
    print(f"verdict on '7T-LE costs O(N), 7T-D O(N log N)': {verdict} ({why})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
