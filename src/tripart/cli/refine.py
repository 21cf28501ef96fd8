"""``tripart refine``: global refinement of a mesh file or a built-in mesh."""

from __future__ import annotations

import argparse

from .. import io
from .._memory import check_fits, predict_refine
from ..adaptive import FAMILY_TABLES
from ..partitions import SCHEMES
from ..quality import summary
from ..refine import predicted_triangles, refine
from . import UsageError
from ._common import add_input_arguments, check_size, load_input, positive_int, whole_number
from ._numbers import finite_float

DESCRIPTION = """\
Refine every triangle of a mesh by one partition scheme, LEVELS times, and
write the result. Points on a shared edge are created once, so a conforming
mesh stays conforming; point data is interpolated linearly, cell data is
inherited by the children, and boundary lines (Gmsh physical groups, tagged
edges) are split at the new points and keep their tags. --soup partitions
every triangle on its own instead (any scheme, no shared points, no lines).

With --local, only marked triangles are refined (all three edges split),
plus the fewest others needed to keep the mesh conforming (longest-edge
closure); each triangle is cut by the pattern of its split edges: the
trisection family (7T-LE, 5T, 3T trisection) or the bisection family (4T-LE,
3T, LE). Mark by centroid in a box (--mark-box), by index (--mark-file, one
triangle index a line; later rounds refine their descendants), or by cell tag
(--mark-cells TAG: the Gmsh physical tag or name, or the value of the cell
data array --tag-key). --rounds repeats marking and refinement.

Before refining, the output size is predicted and refused past the limit
that fits in the available memory (and --max-triangles). The quality
summary (eta, angles, class area shares) is printed before and after.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "refine", help="refine a mesh globally and write it", description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    add_input_arguments(p)
    p.add_argument(
        "-o", "--output", required=True, metavar="OUT",
        help="output mesh file; the format follows the extension (.vtu, .msh = Gmsh 4.1, "
        ".xdmf, .obj, .stl, ...); written atomically",
    )  # fmt: skip
    p.add_argument(
        "-s", "--scheme", default="7t-le", choices=list(SCHEMES), metavar="SCHEME",
        help="partition scheme (see 'tripart schemes'); conforming ones: "
        + ", ".join(n for n, s in SCHEMES.items() if s.conforming) + " (default: %(default)s)",
    )  # fmt: skip
    p.add_argument(
        "-l", "--levels", type=whole_number, default=1,
        help="how many times to refine (default: %(default)s)",
    )  # fmt: skip
    p.add_argument(
        "--soup", action="store_true",
        help="partition triangles independently (accepts every scheme; drops lines)",
    )  # fmt: skip
    local = p.add_argument_group("local refinement")
    local.add_argument(
        "--local", action="store_true",
        help="refine only marked triangles and their conformity closure",
    )  # fmt: skip
    local.add_argument(
        "--family", choices=FAMILY_TABLES, default="trisect",
        help="pattern family for --local (default: %(default)s)",
    )  # fmt: skip
    marks = local.add_mutually_exclusive_group()
    marks.add_argument(
        "--mark-box", nargs=4, type=finite_float, metavar=("XMIN", "YMIN", "XMAX", "YMAX"),
        help="mark triangles whose centroid lies in this box",
    )  # fmt: skip
    marks.add_argument(
        "--mark-file", metavar="FILE", help="mark the triangles listed in FILE, one index a line"
    )
    marks.add_argument(
        "--mark-cells", metavar="TAG",
        help="mark triangles carrying this cell tag (a number, or a Gmsh physical name)",
    )  # fmt: skip
    local.add_argument(
        "--tag-key", metavar="KEY", default=None,
        help="cell data array for --mark-cells (default: gmsh:physical, or the only "
        "integer cell data array)",
    )  # fmt: skip
    local.add_argument(
        "--rounds", type=positive_int, default=1,
        help="rounds of marking and local refinement (default: %(default)s)",
    )  # fmt: skip
    p.add_argument(
        "--max-triangles", type=positive_int, default=None, metavar="N",
        help="refuse if the output could exceed N triangles (default: only the memory limit)",
    )  # fmt: skip
    p.add_argument(
        "-f", "--format", default=None, choices=io.writer_names(), metavar="FORMAT",
        help="meshio output format, e.g. gmsh22 for Gmsh 2.2 (default: from OUT's extension)",
    )  # fmt: skip
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    marking = args.mark_box or args.mark_file or args.mark_cells
    if args.local:
        return run_local(args)
    if marking or args.rounds != 1 or args.tag_key:
        raise UsageError(
            "--mark-box, --mark-file, --mark-cells, --tag-key and --rounds need --local"
        )
    scheme = SCHEMES[args.scheme]
    if not args.soup and not scheme.conforming:
        raise UsageError(f"scheme {scheme.name!r} needs --soup: {scheme.refusal}")
    try:
        fmt = io.output_format(args.output, args.format)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    mesh, name = load_input(args)
    predicted = predicted_triangles(mesh, scheme, args.levels)
    check_size(predicted, args.max_triangles, mesh.dim)
    check_fits(predict_refine(mesh, scheme, args.levels, fmt, args.soup), "this refinement")
    before = summary(mesh)
    result = refine(mesh, scheme, levels=args.levels, soup=args.soup)
    out = result.mesh
    after = summary(out)
    io.write(args.output, out, file_format=args.format)
    mode = "soup" if args.soup else "conforming"
    print(f"input:   {name}")
    print(f"refine:  {scheme.name}, {args.levels} level(s), {mode}")
    print(f"before:  {before.format()}")
    print(f"after:   {after.format()}")
    print(
        f"wrote:   {args.output} ({fmt}; {out.n_triangles} triangles, {out.n_points} points, "
        f"{len(out.lines)} lines)"
    )
    return 0


def run_local(args: argparse.Namespace) -> int:
    """``--local``: rounds of marking and local refinement, with statistics per round."""
    from ._local import local_rounds, make_marker

    if not (args.mark_box or args.mark_file or args.mark_cells):
        raise UsageError("--local needs one of --mark-box, --mark-file or --mark-cells")
    if args.soup or args.levels != 1:
        raise UsageError("--local refines by marking: --soup and --levels do not apply")
    try:
        fmt = io.output_format(args.output, args.format)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    mesh, name = load_input(args)
    marker = make_marker(mesh, args)
    before = summary(mesh)
    print(f"input:   {name}")
    print(f"refine:  local, {args.family} family, {args.rounds} round(s)")
    print(f"before:  {before.format()}")
    out = local_rounds(mesh, marker, args.rounds, args.family, fmt, args.max_triangles)
    after = summary(out)
    io.write(args.output, out, file_format=args.format)
    print(f"after:   {after.format()}")
    print(
        f"wrote:   {args.output} ({fmt}; {out.n_triangles} triangles, {out.n_points} points, "
        f"{len(out.lines)} lines)"
    )
    return 0
