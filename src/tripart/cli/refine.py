"""``tripart refine``: global refinement of a mesh file or a built-in mesh."""

from __future__ import annotations

import argparse
import contextlib
import io as io_
import json
import os
import sys
from collections.abc import Callable

from .. import io
from ..io.adapters import COMPRESSIBLE
from ..io.atomic import temp_bytes
from ..io.vtu import parse_compression
from .memory import REFUSAL, check_fits, predict_refine
from ..refinement.local import FAMILY_TABLES
from ..core.mesh import TriMesh
from ..partitions import TRI_SCHEMES
from ..analysis.quality import summary
from ..refinement.uniform import predicted_triangles, refine_levels
from . import UsageError
from ._blocks import add_block_arguments, run_blocks, wants_blocks
from ._common import (
    DEFAULT_MAX_TRIANGLES, add_input_arguments, check_output_file, check_size, load_input,
    positive_int, scheme_name, whole_number,
)  # fmt: skip
from ._progress import Phases, human_bytes
from . import _tets
from ..core.tetmesh import TetMesh

#: phase lines on stderr for jobs with at least this many input or output triangles
PHASE_LINES_FROM = 100_000
from ._numbers import finite_float

DESCRIPTION = """\
Refine every triangle of a mesh by one partition scheme, LEVELS times, and
write the result. Points on a shared edge are created once, so a conforming
mesh stays conforming; point data is interpolated linearly, cell data is
inherited by the children, and boundary lines (Gmsh physical groups, tagged
edges) are split at the new points and keep their tags. --soup partitions
every triangle on its own instead (any scheme, no shared points, no lines).

A tetrahedral mesh (a file with tetra cells; its triangles are boundary or
tagged inner faces) is refined with --scheme 8t-le or 8t-red: the faces are
split with the tetrahedra and keep their tags (Gmsh physical surfaces), the
volumes' tags are inherited, and the summary gives tet quality (mean ratio
eta, dihedral angles); with --geometry the new points on the faces go onto
the geometry. --local, --blocks and --soup are not available for tetrahedra yet.

With --local, only marked triangles are refined (all three edges split),
plus the fewest others needed to keep the mesh conforming (longest-edge
closure); each triangle is cut by the pattern of its split edges: the
trisection family (7T-LE, 5T, 3T trisection) or the bisection family (4T-LE,
3T, LE). Mark by centroid in a box (--mark-box), by index (--mark-file, one
triangle index a line; later rounds refine their descendants), or by cell tag
(--mark-cells TAG: the Gmsh physical tag or name, or the value of the cell
data array --tag-key). --rounds repeats marking and refinement.

Before refining, the output size and the peak memory are predicted, and the
job refused past --max-triangles or the available memory (--force runs it
anyway; see the memory page of the docs). The quality
summary (eta, angles, class area shares) is printed before and after
(--no-summary skips it), then a line naming every file written and what it
holds (data a format cannot store is named in a warning before it).

Output is binary wherever the format has it (.vtu raw appended data unless
--compression, .msh Gmsh 4.1 binary, .stl, .vtk, .ply), written under a
temporary name and renamed when complete (.xdmf: both the .xdmf and its .h5).
On jobs of 100,000 triangles or more (or on a terminal) one line per phase
(read, refine level k, write) goes to stderr with sizes and seconds as it ends;
on a terminal also a bar that shows the seconds of the running phase and, while
writing, the bytes on disk so far; --quiet silences all but errors. Ctrl-C, SIGTERM
and the other termination signals leave no file behind (exit 128 + signal).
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
        "--in-place", action="store_true",
        help="allow OUT to be the input file IN (replaced, atomically, only when complete)",
    )  # fmt: skip
    p.add_argument(
        "-s", "--scheme", default="7t-le", choices=list(TRI_SCHEMES) + _tets.SCHEMES_3D,
        metavar="SCHEME", type=scheme_name,
        help="partition scheme (see 'tripart schemes'); conforming ones: "
        + ", ".join(n for n, s in TRI_SCHEMES.items() if s.conforming) + "; for tetrahedra: "
        + ", ".join(_tets.SCHEMES_3D) + " (default: %(default)s)",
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
        "--geometry", metavar="MODEL", default=None,
        help="move the new points on tagged lines (on a 3-D surface mesh: all new points; "
        "on a tetrahedral mesh: those on its faces) onto the true geometry: a CAD model "
        "read by gmsh (.geo, .step, .brep, .iges), circle:CX,CY,R or sphere:CX,CY,CZ,R "
        "(optionally @TAG,... for the tags that move); see the geometry page of the docs",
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
        "--mark-box", nargs="+", type=finite_float, metavar="BOUND",
        help="mark the cells whose centroid lies in this box: XMIN YMIN XMAX YMAX (on "
             "tetrahedra: any z), or on tetrahedra XMIN YMIN ZMIN XMAX YMAX ZMAX",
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
        help=f"refuse if the output could exceed N triangles (default: {DEFAULT_MAX_TRIANGLES}"
        "; and never more than fit in the available memory; with --blocks no count unless "
        "given: the disk and each block's memory are the limits)",
    )  # fmt: skip
    p.add_argument(
        "-f", "--format", default=None, choices=io.writer_names(), metavar="FORMAT",
        help="meshio output format, e.g. gmsh22 for Gmsh 2.2 (default: from OUT's extension)",
    )  # fmt: skip
    p.add_argument(
        "--force", action="store_true",
        help="run even if the predicted peak memory exceeds the available memory",
    )  # fmt: skip
    add_block_arguments(p)
    p.add_argument(
        "--compression", metavar="C", default=None,
        help="for .vtu and .xdmf: none (default, fastest: raw binary), zlib[:LEVEL] or, "
        "for .vtu, lzma[:LEVEL] (level 1 unless given; zlib:1 makes files about half "
        "the size and is more than ten times slower to write)",
    )  # fmt: skip
    out = p.add_argument_group("output on the terminal")
    out.add_argument(
        "--no-summary", action="store_true",
        help="skip the quality summaries before and after (saves a pass over the mesh)",
    )  # fmt: skip
    out.add_argument(
        "--json", action="store_true",
        help="print one JSON object on stdout (keys: input, scheme, levels, mode, before, "
        "after, files {files, format, encoding, triangles, points, lines, point_data, "
        "cell_data}, memory {predicted_peak_bytes, available_bytes}, seconds) instead of the text lines",
    )  # fmt: skip
    out.add_argument(
        "-q", "--quiet", action="store_true",
        help="print nothing but errors (no phase lines, progress bar, warnings or report)",
    )  # fmt: skip
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.max_triangles is None and not wants_blocks(args):
        args.max_triangles = DEFAULT_MAX_TRIANGLES
    geometry = geometry_option(args)
    if args.scheme in _tets.SCHEMES_3D:  # a tetrahedral mesh (cli/_tets.py)
        return _tets.run(args, geometry)
    if wants_blocks(args):  # --blocks / --scheduler: streamed pieces (cli/_blocks.py)
        return run_blocks(args)
    marking = args.mark_box or args.mark_file or args.mark_cells
    if args.local:
        return run_local(args)
    if marking or args.rounds != 1 or args.tag_key:
        raise UsageError(
            "--mark-box, --mark-file, --mark-cells, --tag-key and --rounds need --local"
        )
    scheme = TRI_SCHEMES[args.scheme]
    if not args.soup and not scheme.conforming:
        raise UsageError(f"scheme {scheme.name!r} needs --soup: {scheme.refusal}")
    check_output(args)
    phases = Phases("refine", total=args.levels + 2, quiet=args.quiet)
    try:
        mesh, name = read_phase(args, phases, lambda m: predicted_triangles(m, scheme, args.levels))
        predicted = predicted_triangles(mesh, scheme, args.levels)
        check_size(predicted, args.max_triangles, mesh.dim)
        fmt = io.output_format(args.output, args.format)
        memory = check_fits(predict_refine(mesh, scheme, args.levels, fmt, args.soup),
                            "this refinement", REFUSAL, args.force)  # fmt: skip
        before = quality(args, mesh, phases)
        out = mesh
        steps = refine_levels(mesh, scheme, args.levels, soup=args.soup, geometry=geometry)
        for level in range(1, args.levels + 1):
            with phases.phase(f"refine level {level}/{args.levels}") as info:
                out = next(steps).mesh  # each level hands its topology to the next
                info.append(f"{scheme.name}, {out.n_triangles} triangles, {out.n_points} points")
        after = quality(args, out, phases)
        written = write_phase(args, out, phases)
    finally:
        phases.close()
    mode = "soup" if args.soup else "conforming"
    if geometry is not None:
        mode += f", new boundary points onto {args.geometry}"
    report = {
        "input": name, "scheme": scheme.name, "levels": args.levels, "mode": mode,
        "before": before.as_dict() if before else None,
        "after": after.as_dict() if after else None,
        "files": written.as_dict(), "memory": memory, "seconds": phases.times,
    }  # fmt: skip
    return print_report(args, report, written, before.format() if before else None,
                        after.format() if after else None)  # fmt: skip


def geometry_option(args: argparse.Namespace):
    """``--geometry``'s model, read before any work (``UsageError`` in one line when it
    cannot be read or does not apply); ``None`` without the option."""
    if args.geometry is None:
        return None
    if wants_blocks(args) or args.local or args.soup:
        raise UsageError("--geometry applies to global conforming refinement (of triangles "
                         "or tetrahedra), not with --local, --soup or --blocks")  # fmt: skip
    from ..geometry import from_spec

    try:
        return from_spec(args.geometry)
    except (ValueError, ImportError) as exc:
        raise UsageError(f"--geometry {exc}") from None


def print_report(args: argparse.Namespace, report: dict, written, before: str | None,
                 after: str | None) -> int:  # fmt: skip
    """The report of a global refinement: ``--json``'s object, or its text lines with
    the quality lines ``before`` and ``after``; returns the exit code, 0."""
    if args.json:
        print(json.dumps(report))
    elif not args.quiet:
        print(f"input:   {report['input']}")
        print(f"refine:  {report['scheme']}, {args.levels} level(s), {report['mode']}")
        if before and after:
            print(f"before:  {before}")
            print(f"after:   {after}")
        print(f"wrote:   {written.names()} ({written.describe()})")
    return 0


def big(n_in: int, n_out: int) -> bool:
    """Whether a job is big enough for phase lines (or stderr is a terminal)."""
    return max(n_in, n_out) >= PHASE_LINES_FROM or sys.stderr.isatty()


def check_output(args: argparse.Namespace, volume: bool = False) -> None:
    """``-o`` and ``--format`` and ``--compression`` agree, ``-o`` is no folder and not
    the input (``UsageError`` otherwise); ``volume``: for tetrahedra."""
    check_output_file(args)
    try:
        fmt = io.output_format(args.output, args.format, volume)
        if args.compression is not None:
            parse_compression(args.compression)
            if fmt not in COMPRESSIBLE:
                raise ValueError(
                    f"--compression applies to {' and '.join(COMPRESSIBLE)} output, not {fmt}"
                )
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def read_phase(
    args: argparse.Namespace, phases: Phases, output_size: Callable[[TriMesh], int],
    tets: bool = False,
) -> tuple[TriMesh, str]:
    """Read the input; phase lines from here on if the job is big (:func:`big`);
    ``tets``: a tetrahedral mesh is returned as it is (``--local``), else refused."""
    with phases.phase("read") as info:
        mesh, name = load_input(args)
        if isinstance(mesh, TetMesh):  # with a triangle scheme, or --blocks
            if tets:
                info.append(f"{name}: {mesh.n_tets} tets, {mesh.n_points} points")
                return mesh, name
            raise UsageError(_tets.wrong_scheme(args, name))
        phases.lines = not args.quiet and big(mesh.n_triangles, output_size(mesh))
        size = os.path.getsize(args.input) if args.input else 0
        info.append(
            f"{name}{f' ({human_bytes(size)})' if size else ''}: "
            f"{mesh.n_triangles} triangles, {mesh.n_points} points"
        )
    return mesh, name


def quality(args: argparse.Namespace, mesh, phases: Phases, of: Callable = summary):
    """``of(mesh)``, the quality summary (``None`` with ``--no-summary``), shown on the
    progress bar as a step of its own (no phase line: its time is not a phase's)."""
    if args.no_summary:
        return None
    with phases.phase("quality summary", line=False):
        return of(mesh)


def write_phase(args: argparse.Namespace, out: TriMesh, phases: Phases):
    """Write ``out`` to ``-o``; on a terminal the bar shows the bytes written so far (the
    size of this process's temporary files in the output folder, for every format)."""
    folder = os.path.dirname(os.path.abspath(args.output))
    with phases.phase("write", watch=lambda: temp_bytes(folder)) as info:
        written = io.write_files(out, args.output, args.format, args.compression)
        size = sum(os.path.getsize(f) for f in written.files)
        info.append(f"{written.names()} ({written.format}, {human_bytes(size)})")
    return written


def run_local(args: argparse.Namespace) -> int:
    """``--local``: rounds of marking and local refinement, with statistics per round."""
    from ._local import local_rounds, make_marker

    if not (args.mark_box or args.mark_file or args.mark_cells):
        raise UsageError("--local needs one of --mark-box, --mark-file or --mark-cells")
    if args.soup or args.levels != 1:
        raise UsageError("--local refines by marking: --soup and --levels do not apply")
    check_output(args)
    phases = Phases("refine", total=2, quiet=args.quiet)
    try:
        mesh, name = read_phase(args, phases, lambda m: m.n_triangles, tets=True)
        if isinstance(mesh, TetMesh):  # rounds of AdaptiveMesh bisection (cli/_tets.py)
            return _tets.run_local(args, mesh, name, phases)
        marker = make_marker(mesh, args)
        before = quality(args, mesh, phases)
        with contextlib.redirect_stdout(io_.StringIO()) if args.quiet or args.json else _nothing():
            if not (args.quiet or args.json):
                print(f"input:   {name}")
                print(f"refine:  local, {args.family} family, {args.rounds} round(s)")
                if before:
                    print(f"before:  {before.format()}")
            phases.start(f"{args.rounds} local round(s)", line=False)  # on the bar only
            out, memory = local_rounds(
                mesh, marker, args.rounds, args.family,
                io.output_format(args.output, args.format), args.max_triangles, args.force,
            )  # fmt: skip
        after = quality(args, out, phases)
        written = write_phase(args, out, phases)
    finally:
        phases.close()
    if args.json:
        print(json.dumps({
            "input": name, "family": args.family, "rounds": args.rounds,
            "before": before.as_dict() if before else None,
            "after": after.as_dict() if after else None,
            "files": written.as_dict(), "memory": memory, "seconds": phases.times,
        }))  # fmt: skip
    elif not args.quiet:
        if after:
            print(f"after:   {after.format()}")
        print(f"wrote:   {written.names()} ({written.describe()})")
    return 0


@contextlib.contextmanager
def _nothing():
    yield
