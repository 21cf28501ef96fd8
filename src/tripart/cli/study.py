"""``tripart study``: quality level after level under every conforming scheme."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .. import io
from .memory import study_budget
from ..examples import EXAMPLES, example
from ..core.mesh import TriMesh
from ..partitions import CONFORMING, TRI_SCHEMES
from ..study.run import run_study
from . import DataError
from . import UsageError
from ._common import (
    DEFAULT_MAX_TRIANGLES, available_memory, positive_int, whole_number,
)  # fmt: skip

DESCRIPTION = f"""\
The refinement study: apply each global scheme to a mesh level after level and
report, for every level 0..L, the number of triangles, mean and minimum eta,
minimum angle and the share of the area in the quality classes A (eta > 0.6),
B (0.3 < eta <= 0.6) and C (eta <= 0.3). The same numbers as 'tripart quality'
on the refined meshes.

A level that could exceed --max-triangles (or the available memory) is not
computed: that scheme stops there with a note. With -o DIR, also writes
DIR/NAME-study.csv, DIR/NAME-study.json and the figures NAME-mean-eta.png,
NAME-classes.png, NAME-eta-histograms.png and NAME-meshes.png.

Conforming schemes: {", ".join(CONFORMING)}.

--tets runs the tetrahedral study instead: two meshes made with the gmsh
package (the unit cube, and a thin slab whose tetrahedra are flat), refined by
8t-le and 8t-red for --levels levels and locally by longest-edge bisection
(tetrahedra near a corner, 3 x --levels rounds); per step the number of
tetrahedra, mean and minimum eta, minimum and maximum dihedral angle. With
-o DIR, also writes DIR/tets-study.csv, DIR/tets-study.json and the figure
DIR/tets-quality.png. It takes no FILE, --example or --schemes; --max-triangles
bounds the tetrahedra too, and never more than 2,000,000 are made.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "study", help="quality per refinement level for every conforming scheme",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    p.add_argument(
        "input", nargs="?", metavar="FILE", help="a mesh file, any format meshio reads"
    )
    src = p.add_mutually_exclusive_group()
    src.add_argument("--mesh", metavar="FILE", help="the same as FILE (an older spelling)")
    src.add_argument(
        "--example", metavar="NAME", choices=list(EXAMPLES),
        help=f"a built-in mesh: {', '.join(EXAMPLES)} (the study meshes: delaunay, pentagon)",
    )  # fmt: skip
    p.add_argument(
        "--schemes", metavar="LIST", default=",".join(CONFORMING),
        help="comma-separated conforming schemes (default: all of them)",
    )  # fmt: skip
    p.add_argument(
        "-l", "--levels", type=whole_number, default=3,
        help="refinement levels after level 0 (default: %(default)s)",
    )  # fmt: skip
    p.add_argument("-o", "--output", metavar="DIR", help="also write CSV, JSON and figures here")
    p.add_argument(
        "--tets", action="store_true",
        help="the tetrahedral study (gmsh meshes; 8t-le, 8t-red, local bisection) instead",
    )  # fmt: skip
    p.add_argument(
        "--json", action="store_true",
        help="print JSON (keys: mesh, schemes -> {scheme: [{level, triangles, mean_eta, "
        "min_eta, min_angle, max_angle, class_area}]}, notes) instead of the table",
    )  # fmt: skip
    p.add_argument(
        "--max-triangles", type=positive_int, default=DEFAULT_MAX_TRIANGLES, metavar="N",
        help="size budget: no level with more than N triangles (default: %(default)s; and "
        "never more than fit in the available memory)",
    )  # fmt: skip
    p.set_defaults(func=run)


def parse_schemes(text: str) -> list[str]:
    """The ``--schemes`` list: known, conforming, not repeated (``UsageError`` otherwise)."""
    names = [n.strip().lower() for n in text.split(",") if n.strip()]
    if not names:
        raise UsageError("--schemes: no scheme given")
    for name in names:
        if name not in TRI_SCHEMES:
            raise UsageError(f"--schemes: unknown scheme {name!r}; known: {', '.join(TRI_SCHEMES)}")
        if not TRI_SCHEMES[name].conforming:
            raise UsageError(
                f"--schemes: {name!r} cannot refine a mesh conformingly: "
                f"{TRI_SCHEMES[name].refusal}"
            )
    if len(set(names)) != len(names):
        raise UsageError(f"--schemes: a scheme is repeated in {text!r}")
    return names


def budget(max_triangles: int, dim: int) -> int:
    """``max_triangles``, lowered to what fits in the available memory
    (:func:`tripart.cli.memory.study_budget`: a measured factor per output byte of
    the largest level)."""
    return study_budget(max_triangles, dim, available_memory())


def load(args: argparse.Namespace) -> tuple[TriMesh, str]:
    """The mesh of ``FILE`` (or ``--mesh``) or ``--example`` and its name in the study."""
    given = [x for x in (args.input, args.mesh, args.example) if x is not None]
    if len(given) != 1:
        raise UsageError("give one mesh: FILE (or --mesh FILE) or --example NAME")
    if args.example is not None:
        return example(args.example), args.example
    path = args.input if args.input is not None else args.mesh
    try:
        mesh = io.read(path)
    except ValueError as exc:
        raise DataError(str(exc)) from None
    if not isinstance(mesh, TriMesh):
        raise DataError(f"{path} holds tetrahedra: a study compares triangle schemes "
                        "(refine tetrahedra with 'tripart refine --scheme 8t-le')")  # fmt: skip
    return mesh, Path(path).stem


def progress_bar(total: int, desc: str, quiet: bool):
    """A tqdm bar on stderr, disabled when ``quiet`` or stderr is not a terminal."""
    from tqdm import tqdm

    return tqdm(
        total=total, desc=desc, unit="step", file=sys.stderr, leave=False,
        disable=quiet or not sys.stderr.isatty(),
    )  # fmt: skip


def show(result, files: list, as_json: bool) -> int:
    """Print a study's JSON, or its table and the files written; returns 0."""
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return 0
    print(result.format_table())
    for f in files:
        print(f"wrote: {f}")
    return 0


def run_tets(args: argparse.Namespace) -> int:
    """``tripart study --tets``: :func:`tripart.study.tets.run_tet_study`."""
    if any(x is not None for x in (args.input, args.mesh, args.example)):
        raise UsageError("--tets makes its own meshes with gmsh: give no FILE or --example")
    if args.schemes != ",".join(CONFORMING):
        raise UsageError("--tets compares 8t-le, 8t-red and local bisection: no --schemes")
    from ..study.tets import DEFAULT_MAX_TETS, run_tet_study, write_tet_study

    with progress_bar(2 * 5 * args.levels, "study tets", args.json) as bar:
        result = run_tet_study(args.levels, max_tets=min(args.max_triangles, DEFAULT_MAX_TETS),
                               progress=lambda *_: bar.update(1))  # fmt: skip
    files = write_tet_study(result, args.output) if args.output else []
    return show(result, files, args.json)


def run(args: argparse.Namespace) -> int:
    if args.tets:
        return run_tets(args)
    names = parse_schemes(args.schemes)
    mesh, name = load(args)
    limit = budget(args.max_triangles, mesh.dim)
    with progress_bar(len(names) * args.levels, f"study {name}", args.json) as bar:

        def step(scheme: str, level: int) -> None:
            bar.set_postfix_str(f"{scheme} level {level}")
            bar.update(1)

        result = run_study(
            mesh, names, args.levels, mesh_name=name, max_triangles=limit, progress=step
        )
    files = []
    if args.output:
        with progress_bar(4, "figures", args.json) as bar:
            from ..study.report import write_study

            files = write_study(result, args.output, progress=lambda _: bar.update(1))
    return show(result, files, args.json)
