"""``tripart refine`` on a tetrahedral mesh: ``--scheme 8t-le`` or ``8t-red``, globally.

The same job as for triangles (:mod:`tripart.cli.refine`): phases with progress, the
memory guard priced from the exact output counts
(:func:`tripart.cli.memory.predict_tet_refine`), tet quality before and after (mean
ratio eta, dihedral angles), ``--json``, the atomic write of :func:`tripart.io.write_files`
(tetrahedra and their tagged faces); ``--geometry`` moves each level's new points on
the faces onto the model (:mod:`tripart.refinement.onto_tets`). ``--local``
(:func:`run_local`) refines by rounds of :class:`tripart.AdaptiveMesh` bisection;
``--blocks`` and ``--soup`` are not available for tetrahedra yet.
"""

from __future__ import annotations

import argparse
import dataclasses
import os

import numpy as np

from .. import io
from ..analysis.tet_quality import TetSummary, tet_summary
from ..core.mesh import TriMesh
from ..core.tetmesh import TetMesh
from ..core.threads import check_workers
from ..partitions import TRI_SCHEMES
from ..partitions.tets import TET_SCHEMES
from ..refinement.onto_tets import onto_faces, prepare_tets
from ..refinement.tets import _check_children, refine_tets_once
from ..refinement.uniform import MAX_PREDICTED
from . import DataError, UsageError
from ._common import load_input
from ._progress import Phases, human_bytes
from .memory import check_fits, predict_tet_counts, predict_tet_refine

#: schemes of tetrahedra only: ``--scheme`` with one of them refines a tetrahedral mesh
SCHEMES_3D = [name for name in TET_SCHEMES if name not in TRI_SCHEMES]
#: the way out of a refusal (``--blocks`` does not take tetrahedra)
REFUSAL = "nothing written; run anyway with --force"


def unavailable(args: argparse.Namespace) -> str | None:
    """The option given that tetrahedra cannot have yet, as a one-line message."""
    if args.local:
        return f"--local on tetrahedra bisects: give no --scheme (not -s {args.scheme})"
    for flag, given in (("--soup", args.soup),
                        ("--blocks", args.blocks is not None),
                        ("--scheduler", args.scheduler is not None)):  # fmt: skip
        if given:
            return f"{flag} is not available for tetrahedra yet (refine them globally without it)"
    if args.mark_box or args.mark_file or args.mark_cells or args.rounds != 1 or args.tag_key:
        return "marking (--mark-*, --tag-key, --rounds) needs --local (without --scheme)"
    return None


def wrong_scheme(args: argparse.Namespace, name: str) -> str:
    """The message for a tetrahedral input given a triangle scheme (or option)."""
    return unavailable(args) or (
        f"{name} holds tetrahedra: refine it with --scheme {' or '.join(SCHEMES_3D)} "
        f"({args.scheme} partitions triangles)"
    )


def summary(mesh: TetMesh) -> TetSummary:
    """:func:`tripart.quality.tet_summary` of ``mesh`` (chunk by chunk, on threads)."""
    return tet_summary(mesh)


def describe(q: TetSummary) -> str:
    """One line of tet quality, as on the ``before:`` and ``after:`` lines."""
    return (f"{q.tets} tets, eta mean {q.mean_eta:.4f} min {q.min_eta:.4f}, dihedral "
            f"min {q.min_dihedral:.2f} max {q.max_dihedral:.2f} deg")  # fmt: skip


def run(args: argparse.Namespace, geometry: object = None) -> int:
    """``tripart refine IN --scheme 8t-le|8t-red``; see :mod:`tripart.cli.refine`.

    With ``geometry`` (``--geometry``'s model) each level's new points on the faces
    are moved onto it (:func:`tripart.refinement.onto_tets.onto_faces`)."""
    from .refine import big, check_output, print_report, quality, write_phase

    why = unavailable(args)
    if why:
        raise UsageError(why)
    scheme = TET_SCHEMES[args.scheme]
    check_output(args, volume=True)
    phases = Phases("refine", total=args.levels + 2, quiet=args.quiet)
    key = None
    try:
        with phases.phase("read") as info:
            mesh, name = load_input(args)
            if isinstance(mesh, TriMesh):
                raise UsageError(
                    f"scheme {scheme.name} refines tetrahedra; {name} holds triangles: "
                    "give a triangle scheme (see 'tripart schemes')"
                )
            if geometry is not None:  # a mesh without faces: refused before any work
                geometry, key = prepare_tets(mesh, geometry)
            counts = predict_tet_counts(mesh, args.levels, topology=False)
            phases.lines = not args.quiet and big(mesh.n_tets, counts.tets)
            size = human_bytes(os.path.getsize(args.input))
            info.append(f"{name} ({size}): {mesh.n_tets} tets, {len(mesh.faces)} faces, "
                        f"{mesh.n_points} points")  # fmt: skip
        if counts.tets >= MAX_PREDICTED:
            raise DataError(f"the output would have more than {MAX_PREDICTED:.1e} tets")
        if counts.tets > args.max_triangles:
            raise DataError(
                f"the output would have {counts.tets:,} tets, over the limit of "
                f"--max-triangles {args.max_triangles:,}"
            )
        fmt = io.output_format(args.output, args.format, volume=True)
        memory = check_fits(predict_tet_refine(mesh, args.levels, fmt), "this refinement",
                            REFUSAL, args.force)  # fmt: skip
        before = quality(args, mesh, phases, summary)
        out, root = mesh, np.arange(mesh.n_tets)
        for level in range(1, args.levels + 1):
            with phases.phase(f"refine level {level}/{args.levels}") as info:
                # as tripart.refine: edges and faces named by formula for the next level
                n_old = out.n_points
                w = check_workers(None, out.n_tets)
                coarse = out
                out, step = refine_tets_once(out, scheme, topology=level < args.levels, workers=w,
                                             name_faces=level < args.levels - 1)  # fmt: skip
                root = root[step]
                _check_children(out, root, scheme.name, level, workers=w, coarse=coarse)
                del coarse
                if geometry is not None:
                    out = onto_faces(n_old, out, geometry, key, root, level)
                info.append(f"{scheme.name}, {out.n_tets} tets, {out.n_points} points")
        after = quality(args, out, phases, summary)
        written = write_phase(args, out, phases)
    finally:
        phases.close()
    mode = "conforming"
    if geometry is not None:
        mode += f", new boundary points onto {args.geometry}"
    report = {
        "input": name, "scheme": scheme.name, "levels": args.levels, "mode": mode,
        "cells": "tetra",
        "before": dataclasses.asdict(before) if before else None,
        "after": dataclasses.asdict(after) if after else None,
        "files": written.as_dict(), "memory": memory, "seconds": phases.times,
    }  # fmt: skip
    return print_report(args, report, written, describe(before) if before else None,
                        describe(after) if after else None)  # fmt: skip


def run_local(args: argparse.Namespace, mesh: TetMesh, name: str, phases: Phases) -> int:
    """``tripart refine IN.msh --local --mark-...`` on tetrahedra: ``--rounds`` rounds of
    :meth:`tripart.AdaptiveMesh.refine` (longest-edge bisection, propagated until the
    mesh conforms), a line per round; ``--mark-box`` is in ``x, y`` (any ``z``) or ``x, y, z``. After a
    round, a mesh over ``--max-triangles`` tets stops the run (``DataError``; the
    rounds are not priced beforehand)."""
    import contextlib
    import io as io_
    import json

    from ..refinement.adaptive.tets import AdaptiveTetMesh
    from ._local import make_marker
    from .refine import check_output, quality, write_phase

    check_output(args, volume=True)
    marker = make_marker(mesh, args)  # type: ignore[arg-type]
    before = quality(args, mesh, phases, summary)
    quiet = args.quiet or args.json
    with contextlib.redirect_stdout(io_.StringIO()) if quiet else contextlib.nullcontext():
        print(f"input:   {name}")
        print(f"refine:  local, bisect family (tetrahedra), {args.rounds} round(s)")
        if before:
            print(f"before:  {describe(before)}")
        h = AdaptiveTetMesh(mesh)
        for r in range(1, args.rounds + 1):
            mask = marker(h.mesh, h.root)  # type: ignore[arg-type]
            if not np.any(mask):
                print(f"round {r}: nothing marked")
                continue
            s = h.refine(mask)
            print(f"round {r}: marked {s.n_marked}, bisected {s.n_regular} ({s.n_closure} for "
                  f"conformity, {s.waves} rounds), points {s.n_points_in} -> "
                  f"{s.n_points_out}, tets {s.n_triangles_in} -> {s.n_triangles_out}")  # fmt: skip
            if h.n_tets > args.max_triangles:
                raise DataError(f"round {r} made {h.n_tets:,} tets, over the limit of "
                                f"--max-triangles {args.max_triangles:,}; nothing written")  # fmt: skip
        out = h.mesh
        after = quality(args, out, phases, summary)
        written = write_phase(args, out, phases)  # type: ignore[arg-type]
        if after:
            print(f"after:   {describe(after)}")
        print(f"wrote:   {written.names()} ({written.describe()})")
    if args.json:
        print(json.dumps({
            "input": name, "family": "bisect", "rounds": args.rounds, "cells": "tetra",
            "before": dataclasses.asdict(before) if before else None,
            "after": dataclasses.asdict(after) if after else None,
            "files": written.as_dict(), "seconds": phases.times,
        }))  # fmt: skip
    return 0
