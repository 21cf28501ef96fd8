"""``tripart closure``: every similarity class among all descendants of one triangle."""

from __future__ import annotations

import argparse
import json
import warnings

from ..partitions import TRI_SCHEMES
from ..analysis.shapes import ATOL, closure
from ._common import positive_int, scheme_name
from ._numbers import finite_float
from ._triangle import add_triangle_arguments, triangle_apex


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "closure",
        help="the class closure of one triangle under a partition",
        description=(
            "Partition the triangle again and again (all children) and collect the "
            "similarity classes of all descendants, until no new class appears or --cap "
            "classes are known."
        ),
    )
    add_triangle_arguments(p)
    p.add_argument(
        "--scheme", required=True, type=scheme_name, choices=tuple(TRI_SCHEMES),
        help="the partition"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--cap", type=positive_int, default=10_000, help="stop after this many classes")
    p.add_argument(
        "--atol", type=finite_float, default=ATOL, help=f"class tolerance (default {ATOL:g})"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cl = closure(triangle_apex(args), args.scheme, atol=args.atol, cap=args.cap)
    if not cl.complete:
        warnings.warn(
            f"{args.scheme}: stopped at the cap of {cl.cap} classes; the closure may be infinite",
            stacklevel=1,
        )
    if args.json:
        print(json.dumps(cl.as_dict(), indent=2))
        return 0
    print(f"class closure of {cl.scheme}")
    print(f"{'class':>6}  {'level':>5}  {'gamma':>8}  {'beta':>8}  {'alpha':>8}")
    for k, (g, (ga, be, al)) in enumerate(zip(cl.generation, cl.angles_deg, strict=True)):
        print(f"{k:>6}  {g:>5}  {ga:8.3f}  {be:8.3f}  {al:8.3f}")
    more = "" if cl.complete else " (incomplete: cap reached)"
    print(f"classes: {cl.size}{more}")
    print(f"smallest angle over the closure: {cl.angles_deg[:, 2].min():.3f}")
    return 0
