"""``tripart schemes``: the partition registry, one line per scheme, with its dimension."""

from __future__ import annotations

import argparse
import json

from ..partitions import SCHEMES

DESCRIPTION = """\
List every partition scheme of the registry: its name, the cells it
partitions (its dimension: 2 for triangles, 3 for tetrahedra; 'le' names
one scheme of each), its number of children, whether it can refine a mesh
conformingly (every edge split the same way by all its cells) or not: then
only in soup mode (refine --soup) for triangles, only cell by cell
(tripart.partition) for tetrahedra ('cells only'), and
what it does.
"""

#: the word for the cells of each dimension
CELLS = {2: "triangles", 3: "tetrahedra"}


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "schemes", help="list the partition schemes", description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    p.add_argument("--json", action="store_true",
                   help="print one JSON list instead (keys: name, dim, cells, min_children, "
                   "max_children, conforming, summary)")  # fmt: skip
    p.set_defaults(func=run)


def lines() -> list[str]:
    """One line per scheme of :data:`~tripart.SCHEMES`, in registry order: the triangle
    schemes, then the tetrahedron schemes."""
    entries = SCHEMES.entries()
    width = max(len(s.name) for s in entries)
    out = []
    for s in entries:
        kids = (
            str(s.max_children)
            if s.min_children == s.max_children
            else f"{s.min_children}-{s.max_children}"
        )
        mode = "conforming" if s.conforming else "soup only" if s.dim == 2 else "cells only"
        cells = f"{CELLS[s.dim]} (dim {s.dim})"
        out.append(f"{s.name:<{width}}  {cells:<18}  {kids:>3} children  {mode:<10}  {s.summary}")
    return out


def run(args: argparse.Namespace) -> int:
    if args.json:
        print(json.dumps([
            {"name": s.name, "dim": s.dim, "cells": CELLS[s.dim], "min_children": s.min_children,
             "max_children": s.max_children, "conforming": bool(s.conforming),
             "summary": s.summary}
            for s in SCHEMES.entries()
        ]))  # fmt: skip
        return 0
    print("\n".join(lines()))
    return 0
