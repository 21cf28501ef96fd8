"""``tripart refine``: global refinement of a mesh file or a built-in mesh."""

from __future__ import annotations

import argparse

from .. import io
from ..partitions import SCHEMES
from ..quality import summary
from ..refine import predicted_triangles, refine
from . import UsageError
from ._common import add_input_arguments, check_size, load_input, positive_int, whole_number

DESCRIPTION = """\
Refine every triangle of a mesh by one partition scheme, LEVELS times, and
write the result. Points on a shared edge are created once, so a conforming
mesh stays conforming; point data is interpolated linearly, cell data is
inherited by the children, and boundary lines (Gmsh physical groups, tagged
edges) are split at the new points and keep their tags. --soup partitions
every triangle on its own instead (any scheme, no shared points, no lines).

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
