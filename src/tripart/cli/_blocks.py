"""``tripart refine --blocks B [--scheduler ADDRESS]``: refinement streamed to pieces.

Called early by ``tripart refine`` when ``--blocks`` is given; everything the
block path needs (arguments, checks, the Dask connection) lives here.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import shutil
from pathlib import Path

from ..refinement.blocks.plan import plan_blocks
from .memory import check_fits, predict_blocks
from ..refinement.blocks.distributed import (
    ClusterError, limit_heap_growth, predicted_disk_bytes, refine_blocks,
)  # fmt: skip
from ..refinement.uniform import predicted_triangles
from ..partitions import TRI_SCHEMES
from ..analysis.quality import summary
from . import DataError
from . import UsageError
from ._common import check_output_file, positive_int
from ._progress import Phases, Pieces, human_bytes

#: seconds to wait for a Dask scheduler before giving up
CONNECT_TIMEOUT = 3


def add_block_arguments(parser: argparse.ArgumentParser) -> None:
    """``--blocks``, ``--scheduler``, ``--block-workers`` for ``tripart refine``."""
    g = parser.add_argument_group(
        "refinement in blocks (output past one machine's memory)",
        "OUT is a .pvtu index: one .vtu piece per block is written to the folder OUT "
        "without its extension, with point data global_id and cell data parent; or an "
        ".xdmf file with one HDF5 file beside it (one merged mesh, one machine)",
    )  # fmt: skip
    g.add_argument(
        "--blocks", type=positive_int, default=None, metavar="B",
        help="refine in B blocks of input triangles along a Morton curve, each on its own, "
        "and stream one piece per block",
    )  # fmt: skip
    g.add_argument(
        "--scheduler", default=None, metavar="ADDRESS",
        help="run the blocks on this dask.distributed scheduler (e.g. tcp://host:8786); "
        "OUT must be on a file system every worker sees",
    )  # fmt: skip
    g.add_argument(
        "--block-workers", type=positive_int, default=None, metavar="N",
        help="local threads running blocks at once without --scheduler (default: up to 2)",
    )  # fmt: skip


def wants_blocks(args: argparse.Namespace) -> bool:
    return args.blocks is not None or args.scheduler is not None


def _check_args(args: argparse.Namespace) -> Path:
    if args.blocks is None:
        raise UsageError("--scheduler needs --blocks")
    if args.local or args.soup:
        raise UsageError("--blocks refines globally and conformingly: --local and --soup "
                         "do not apply")  # fmt: skip
    if args.mark_box or args.mark_file or args.mark_cells or args.tag_key or args.rounds != 1:
        raise UsageError("marking options need --local, which --blocks does not apply to")
    if args.format is not None:
        raise UsageError("--format does not apply to --blocks: the output is a .pvtu index")
    check_output_file(args)
    out = Path(args.output)
    if out.suffix not in (".pvtu", ".xdmf"):
        raise UsageError(
            f"with --blocks the output is a .pvtu index or an .xdmf file, got {args.output!r}"
        )
    if out.suffix == ".xdmf" and args.scheduler:
        raise UsageError("--scheduler writes .pvtu pieces; .xdmf output is for one machine")
    scheme = TRI_SCHEMES[args.scheme]
    if not scheme.conforming:
        raise UsageError(f"scheme {scheme.name!r} cannot refine conformingly: {scheme.refusal}")
    parent = out.absolute().parent
    if not parent.is_dir():
        raise DataError(f"output folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise DataError(f"output folder {str(parent)!r} is not writable")
    return parent


def connect(address: str, timeout: float | None = None):
    """A ``dask.distributed.Client`` on ``address``; ``DataError`` in one line if it
    cannot be reached within ``timeout`` seconds (or dask is not installed)."""
    try:
        from distributed import Client
        from distributed.comm import resolve_address
    except ImportError:
        raise DataError("--scheduler needs dask.distributed: pip install 'tripart[dask]'") from None
    try:  # a bad address is refused here: a Client made on it fails, then its __del__
        resolve_address(address)  # waits and prints a traceback at exit
    except (ValueError, OSError) as exc:
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise DataError(f"cannot reach the Dask scheduler {address!r}: {why}") from None
    quiet = [logging.getLogger(n) for n in ("distributed", "distributed.client", "tornado")]
    levels = [q.level for q in quiet]
    try:
        for q in quiet:
            q.setLevel(logging.CRITICAL)
        return Client(address, timeout=timeout or CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 -- distributed raises OSError, TimeoutError, ValueError
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise DataError(f"cannot reach the Dask scheduler {address!r}: {why}") from None
    finally:
        for q, lv in zip(quiet, levels):
            q.setLevel(lv)


def run_blocks(args: argparse.Namespace) -> int:
    """The ``--blocks`` path of ``tripart refine``: phase lines (read, plan), then the
    pieces as they are written (a bar on a terminal), then the report (``--json``:
    one JSON object; ``--quiet``: nothing)."""
    from .refine import big, read_phase

    folder = _check_args(args)
    scheme = TRI_SCHEMES[args.scheme]
    phases = Phases("refine", total=3, quiet=args.quiet)
    pieces = None
    try:
        mesh, name = read_phase(args, phases,
                                lambda m: predicted_triangles(m, scheme, args.levels))  # fmt: skip
        with phases.phase("plan") as info:
            plan, memory = _plan(args, mesh, scheme, folder)
            info.append(f"{plan.n_blocks} blocks, {plan.n_output_triangles} triangles, "
                        f"{plan.n_output_points} points")  # fmt: skip
        client = connect(args.scheduler) if args.scheduler else None
        before = None if args.no_summary else summary(mesh)
        limit_heap_growth()
        lines = not args.quiet and big(mesh.n_triangles, plan.n_output_triangles)
        pieces = Pieces("refine", plan.n_blocks, lines=lines, quiet=args.quiet)
        with phases.phase("refine and write in blocks") as info, (
            client if client is not None else contextlib.nullcontext()
        ):
            try:
                s = refine_blocks(mesh, scheme, args.levels, args.blocks, args.output,
                                  client=client, workers=args.block_workers,
                                  progress=pieces)  # fmt: skip
            except ClusterError as exc:  # no worker left, a worker killed too often
                raise DataError(str(exc)) from None
            info.append(f"{s.pieces} pieces, {s.triangles} triangles, {human_bytes(s.bytes)}")
    finally:
        if pieces is not None:
            pieces.close()
        phases.close()
    at_once = 1 if args.scheduler else min(args.block_workers or 2, plan.n_blocks)
    where = f"scheduler {args.scheduler}" if args.scheduler else f"{at_once} local thread(s)"
    if args.json:
        print(json.dumps({
            "input": name, "scheme": scheme.name, "levels": args.levels, "mode": "conforming",
            "blocks": s.pieces, "on": where, "before": before.as_dict() if before else None,
            "output": str(s.path), "triangles": s.triangles, "points": s.points,
            "lines": s.lines, "bytes": s.bytes, "memory": memory, "seconds": phases.times,
        }))  # fmt: skip
        return 0
    if args.quiet:
        return 0
    print(f"input:   {name}")
    print(f"refine:  {scheme.name}, {args.levels} level(s), conforming, "
          f"{s.pieces} blocks on {where}")  # fmt: skip
    if before:
        print(f"before:  {before.format()}")
    where = (f"{Path(args.output).with_suffix('.h5').name} beside it" if s.path.suffix == ".xdmf"
             else f"{s.pieces} pieces in {Path(args.output).with_suffix('')}/")  # fmt: skip
    print(
        f"wrote:   {args.output} ({s.path.suffix[1:]}; {where}, {s.triangles} triangles, "
        f"{s.points} points, {s.lines} lines, {s.bytes / 2**20:.1f} MiB, {s.seconds:.1f} s)"
    )
    return 0


def _plan(args: argparse.Namespace, mesh, scheme, folder: Path):
    """The plan of the blocks, after the size, memory and disk guards."""
    try:
        plan = plan_blocks(mesh, scheme, args.levels, args.blocks)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.max_triangles is not None and plan.n_output_triangles > args.max_triangles:
        raise DataError(
            f"the output would have {plan.n_output_triangles:,} triangles, over the limit of "
            f"--max-triangles {args.max_triangles:,}"
        )
    at_once = 1 if args.scheduler else min(args.block_workers or 2, plan.n_blocks)
    peak = predict_blocks(mesh, plan, at_once, args.output)
    memory = check_fits(peak, f"the largest block ({peak.output.triangles:,} triangles), "
                        f"{at_once} at a time,", "use more --blocks, or run anyway with --force",
                        args.force)  # fmt: skip
    disk, free = predicted_disk_bytes(mesh, plan), shutil.disk_usage(folder).free
    if disk > free:
        raise DataError(
            f"the pieces would take about {disk / 2**30:.2f} GiB, over the "
            f"{free / 2**30:.2f} GiB free in {str(folder)!r}"
        )
    return plan, memory
