"""Marking for ``tripart refine --local``: by box, by index file, by cell tag."""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np

from .memory import REFUSAL, Counts, check_fits, predict_local
from ..refinement.local import centroids
from ..core.mesh import TriMesh
from . import DataError
from . import UsageError

def read_marked_file(path: str, n_triangles: int) -> np.ndarray:
    """Triangle indices from a text file, one per line (blank lines and ``#`` comments ok)."""
    indices = []
    try:
        with open(path, encoding="utf-8") as f:
            for lineno, line in enumerate(f, 1):
                text = line.split("#", 1)[0].strip()
                if not text:
                    continue
                try:
                    value = int(text)
                except ValueError:
                    raise DataError(
                        f"{path}, line {lineno}: not a triangle index: {text!r}"
                    ) from None
                if not 0 <= value < n_triangles:
                    raise DataError(
                        f"{path}, line {lineno}: triangle index {value} is out of range "
                        f"(the mesh has {n_triangles} triangles)"
                    )
                indices.append(value)
    except OSError as exc:
        raise DataError(f"cannot read the mark file {path!r}: {exc.strerror}") from None
    return np.array(indices, dtype=np.int64)


def tag_array(mesh: TriMesh, key: str | None) -> tuple[str, np.ndarray]:
    """The cell data array that holds tags: ``key``, or ``gmsh:physical``, or the only
    integer one."""
    if key is not None:
        if key not in mesh.cell_data:
            raise DataError(
                f"no cell data {key!r}; the mesh has: {', '.join(mesh.cell_data) or 'none'}"
            )
        return key, mesh.cell_data[key]
    if "gmsh:physical" in mesh.cell_data:
        return "gmsh:physical", mesh.cell_data["gmsh:physical"]
    ints = [k for k, v in mesh.cell_data.items() if np.issubdtype(v.dtype, np.integer)]
    if len(ints) != 1:
        raise DataError(
            "say which cell data holds the tags with --tag-key; integer cell data: "
            + (", ".join(ints) or "none")
        )
    return ints[0], mesh.cell_data[ints[0]]


def tag_value(mesh: TriMesh, tag: str) -> int:
    """A tag given as a number, or as a Gmsh physical name (looked up in field_data)."""
    try:
        return int(tag)
    except ValueError:
        pass
    if tag in mesh.field_data:
        return int(np.asarray(mesh.field_data[tag]).ravel()[0])
    names = ", ".join(mesh.field_data) or "none"
    raise DataError(f"--mark-cells {tag!r} is neither a number nor a physical name ({names})")


Marker = Callable[[TriMesh, np.ndarray], np.ndarray]


def make_marker(mesh: TriMesh, args: argparse.Namespace) -> Marker:
    """Check the marking options against ``mesh`` and return ``marker(mesh, parent) -> mask``.

    ``parent`` maps the current mesh's triangles into the input mesh, so an
    index file marks, in later rounds, the descendants of the listed triangles. On a
    :class:`~tripart.TetMesh` the cells are tetrahedra and the box is in ``x, y`` (a
    prism: any ``z``) with four numbers, in ``x, y, z`` with six.
    """
    if args.mark_file:
        n = len(centroids(mesh))  # triangles, or tetrahedra
        fixed = np.zeros(n, dtype=bool)
        fixed[read_marked_file(args.mark_file, n)] = True
        return lambda m, parent: fixed[parent]
    if args.mark_cells:
        key, tags = tag_array(mesh, args.tag_key)
        value = tag_value(mesh, args.mark_cells)
        if not np.any(tags == value):
            raise DataError(f"no triangle has {key} = {value}")
        return lambda m, parent: m.cell_data[key] == value
    box = np.asarray(args.mark_box, dtype=float)
    dim = 3 if len(box) == 6 else 2
    tets = hasattr(mesh, "tets")
    if len(box) not in ((4, 6) if tets else (4,)):
        need = "4 numbers (XMIN YMIN XMAX YMAX)"
        if tets:
            need += " or 6 (XMIN YMIN ZMIN XMAX YMAX ZMAX)"
        raise UsageError(f"--mark-box needs {need}, got {len(box)}")
    lo, hi = box[:dim], box[dim:]
    if (lo > hi).any():
        names = "XMIN <= XMAX, YMIN <= YMAX" + (" and ZMIN <= ZMAX" if dim == 3 else "")
        raise UsageError(f"--mark-box needs {names}, got {args.mark_box}")

    def in_box(m: TriMesh, parent: np.ndarray) -> np.ndarray:
        c = centroids(m)[:, :dim]
        return np.all((c >= lo) & (c <= hi), axis=1)

    return in_box


def local_round_counts(mesh: TriMesh, marked: np.ndarray, family: str) -> Counts:
    """Exact output sizes of one local refinement round, from the closure alone (lines:
    a bound, every line on a split edge)."""
    from ..refinement.local import PATTERN_TABLES, longest_edge_closure, marked_mask
    from ..refinement.uniform import label

    n_div, by_code = PATTERN_TABLES[family]
    lab = label(mesh)
    split = np.zeros(len(mesh.edges), dtype=bool)
    split[lab.edges[marked_mask(mesh, marked)].ravel()] = True
    longest_edge_closure(lab.edges, split)
    s = split[lab.edges]
    code = s[:, 0] + 2 * s[:, 1].astype(np.int8) + 4 * s[:, 2].astype(np.int8)
    kids = np.ones(8, dtype=np.int64)
    for c, t in by_code.items():
        kids[c] = t.n_children
    points = mesh.n_points + int(split.sum()) * (n_div - 1)
    return Counts(points, int(kids[code].sum()), n_div * len(mesh.lines))


def local_rounds(
    mesh: TriMesh,
    marker: Marker,
    rounds: int,
    family: str,
    file_format: str | None = None,
    max_triangles: int | None = None,
    force: bool = False,
) -> tuple[TriMesh, dict[str, int | None]]:
    """Run ``rounds`` rounds of marking and local refinement, printing each round.

    The rounds refine one :class:`tripart.AdaptiveMesh` (the red-green rule: the
    minimum angle does not degrade over rounds); a round that marks nothing is
    skipped; after a round, a mesh larger than ``max_triangles`` stops the run with
    a ``DataError``. Each round's output is first estimated from the one-shot
    closure of the marks (exact on the first round; later, the red-green rule can
    add the regular refinement of closure parents): over ``max_triangles`` or the
    available memory (the hierarchy's forest, and the writing of ``file_format``
    after the round) it is refused before any work (``DataError`` /
    ``MemoryError``, see :func:`tripart.cli.memory.predict_local`); the first check
    comes before the hierarchy is made; ``force`` skips the memory refusal. Returns the
    mesh and the ``--json`` memory record of the round predicted largest.
    """
    from ..refinement.adaptive.hierarchy import AdaptiveMesh

    h, memory = None, {"predicted_peak_bytes": 0, "available_bytes": None}
    for r in range(1, rounds + 1):
        current = mesh if h is None else h.mesh
        mask = marker(current, np.arange(mesh.n_triangles) if h is None else h.root)
        if not np.any(mask):
            print(f"round {r}: nothing marked")
            continue
        out = local_round_counts(current, mask, family)
        if max_triangles is not None and out.triangles > max_triangles:
            raise DataError(
                f"round {r} would make {out.triangles:,} triangles, over the limit of "
                f"--max-triangles {max_triangles:,}; nothing written"
            )
        need = predict_local(mesh, current, out, file_format)  # a later round may mark nothing
        record = check_fits(need, f"local refinement round {r}", REFUSAL, force)
        if need.peak >= (memory["predicted_peak_bytes"] or 0):
            memory = record
        if h is None:
            h = AdaptiveMesh(mesh, family)
        print(f"round {r}: {h.refine(mask).format()}")
        if max_triangles is not None and h.n_triangles > max_triangles:
            raise DataError(
                f"round {r} made {h.n_triangles:,} triangles, over the limit of "
                f"--max-triangles {max_triangles:,}; nothing written"
            )
    if h is None:  # nothing marked: the input is written as it is
        sizes = Counts(mesh.n_points, mesh.n_triangles, len(mesh.lines))
        need = predict_local(mesh, mesh, sizes, file_format)
        memory = check_fits(need, "writing the mesh", REFUSAL, force)
    return (mesh if h is None else h.mesh), memory
