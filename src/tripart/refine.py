"""Global refinement of a mesh by one scheme of the registry (SPEC section 4).

One level is: label every triangle canonically (longest edge by the length of
the *edge*, ties by its global vertex ids, so neighbours agree), give each
edge its points once (halves or thirds, at the same place whichever way the
edge is walked), then gather every child with one ``np.take`` through the
scheme's table. Point data is interpolated linearly, cell data inherited,
boundary lines split at the new points and keep their tags. Big meshes are
cut into contiguous blocks of triangles, labelled and gathered on threads;
the numbering is fixed before, so the result does not depend on the blocks.
"""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np

from ._checks import check_count
from ._robust import check_refined
from ._threads import blocks, check_workers, run
from .geometry import canonical_from_comparisons, pairwise_longer
from .mesh import TriMesh
from .partitions import Scheme, Table, get_scheme


@dataclass(frozen=True, eq=False)
class RefineResult:
    """A refined mesh and, for every output triangle, the input triangle it came from."""

    mesh: TriMesh
    parent: np.ndarray
    scheme: str
    levels: int


@dataclass(frozen=True, eq=False)
class Labelling:
    """Canonical labelling of every triangle of a mesh.

    ``abc (m, 3)``: global vertex ids of ``A, B, C``; ``edges (m, 3)``: global
    edge ids of ``AB, BC, CA``; ``sq (m, 3)``: their squared lengths;
    ``flipped (m,)``: ``A B C`` reverses the triangle's orientation.
    """

    abc: np.ndarray
    edges: np.ndarray
    sq: np.ndarray
    flipped: np.ndarray


def _cases(keep_order: tuple[int, int, int], flip_order: tuple[int, int, int]) -> np.ndarray:
    """Local indices for each case ``2 * L + keep`` (L the longest local edge)."""
    rows = []
    for longest in range(3):
        for keep in (False, True):
            order = keep_order if keep else flip_order
            rows.append([(longest + o) % 3 for o in order])
    return np.array(rows, dtype=np.int64)


_VERTEX_CASES = _cases((0, 1, 2), (1, 0, 2))  # local vertices of A, B, C
_EDGE_CASES = _cases((0, 1, 2), (0, 2, 1))  # local edges AB, BC, CA


def label(mesh: TriMesh, rows: slice = slice(None), workers: int = 1) -> Labelling:
    """Canonical labelling from edge lengths, ties broken by the edges' vertex ids.

    The squared length of each *edge* is computed once and shared by the
    triangles on it, and equal lengths are ordered by the key ``lo * n + hi``
    of the edge's vertex ids: the rule depends only on the edge, so two
    neighbours always agree which of their edges is longest. ``rows`` labels
    a slice of the triangles only; ``workers > 1`` labels blocks of it on threads.
    """
    if workers > 1:
        _ = mesh.triangle_edges, mesh.edge_squared_lengths  # computed once, before the threads
        start, stop, _ = rows.indices(mesh.n_triangles)
        m = stop - start
        out = Labelling(
            np.empty((m, 3), np.int64), np.empty((m, 3), np.int64), np.empty((m, 3)),
            np.empty(m, bool),
        )  # fmt: skip

        def part(b: slice) -> None:
            lab = label(mesh, slice(start + b.start, start + b.stop))
            for name in ("abc", "edges", "sq", "flipped"):
                getattr(out, name)[b] = getattr(lab, name)

        run(part, blocks(m, workers), workers)
        return out
    tri, tri_edges = mesh.triangles[rows], mesh.triangle_edges[rows]
    sq = np.take(mesh.edge_squared_lengths, tri_edges)
    edges = mesh.edges

    def edge_keys(rows: np.ndarray) -> np.ndarray:
        e = edges[tri_edges[rows]]
        return e[..., 0] * np.int64(mesh.n_points) + e[..., 1]

    longest, keep = canonical_from_comparisons(pairwise_longer(sq, edge_keys))
    # (A, B, C) = (v[L], v[L+1], v[L+2]) when keep, else (v[L+1], v[L], v[L+2]);
    # canonical edges AB, BC, CA are local edges L, L+1, L+2 (keep) or L, L+2, L+1.
    # Six cases, so two small tables give the flat indices into the (m, 3) arrays.
    case = 2 * longest + keep
    base = 3 * np.arange(len(tri))[:, None]
    abc = np.take(tri, base + np.take(_VERTEX_CASES, case, axis=0))
    eflat = base + np.take(_EDGE_CASES, case, axis=0)
    cedges = np.take(tri_edges, eflat)
    csq = np.take(sq, eflat)
    return Labelling(abc, cedges, csq, ~keep)


def _gather_children(
    nodes: np.ndarray, children: np.ndarray, flipped: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """Children ``(r * c, 3)`` as global node ids, reversed where ``flipped``.

    One ``np.take`` gathers every child of every triangle (much faster than
    fancy indexing); then, in flipped rows, the second and third vertex of each
    child swap places, so every child keeps its parent's orientation.
    """
    # mode="clip": the indices are valid, and "raise" would buffer the output
    out = np.take(nodes, children.ravel(), axis=1, out=out, mode="clip")
    kids = out.reshape(len(nodes), len(children), 3)
    f = flipped[:, None]
    second = np.take(nodes, children[:, 1], axis=1)
    np.copyto(kids[:, :, 1], kids[:, :, 2], where=f)
    np.copyto(kids[:, :, 2], second, where=f)
    return out.reshape(-1, 3)


class _Interpolation:
    """New point values as fixed linear combinations of old ones (exact for P1 fields).

    Applied to coordinates and to every floating point data array alike, so
    points and data can never disagree. Two kinds of block: the points at
    ``k / n`` of every edge of a list (``add_edges``), and reserved points
    that are a weighted sum of a few old points each (``reserve``, ``add_at``).
    """

    def __init__(self, n_old: int):
        self.n_old = n_old
        self.n_new = 0
        self._edge_blocks: list[tuple[int, np.ndarray, int]] = []  # (start, edges (E, 2), n)
        self._sum_blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # where, ids, w

    def reserve(self, n: int) -> int:
        """Append ``n`` points to be defined by :meth:`add_at`; returns the first index."""
        first = self.n_old + self.n_new
        self.n_new += int(n)
        return first

    def add_at(self, where: np.ndarray, ids: np.ndarray, weights: np.ndarray) -> None:
        """Define reserved points ``where (r,)``, each ``sum_j weights[:, j] * v[ids[:, j]]``
        (``weights`` of shape ``(r, k)`` or ``(1, k)``)."""
        self._sum_blocks.append((where, ids, weights))

    def add_edges(self, edges: np.ndarray, n_div: int) -> int:
        """Append the points at ``k / n_div`` (``k = 1 .. n_div - 1``) from ``edges[:, 0]``
        to ``edges[:, 1]``, edge by edge. Returns the index of the first."""
        first = self.n_old + self.n_new
        self._edge_blocks.append((first, edges, n_div))
        self.n_new += len(edges) * (n_div - 1)
        return first

    def __call__(self, values: np.ndarray) -> np.ndarray:
        values = np.asarray(values)
        out = np.empty((self.n_old + self.n_new,) + values.shape[1:], np.result_type(values, 0.0))
        out[: self.n_old] = values
        for start, edges, n_div in self._edge_blocks:
            lo = np.take(values, edges[:, 0], axis=0)
            d = np.take(values, edges[:, 1], axis=0) - lo
            block = out[start : start + len(edges) * (n_div - 1)]
            block = block.reshape((len(edges), n_div - 1) + values.shape[1:])
            for k in range(1, n_div):
                np.multiply(d, k / n_div, out=block[:, k - 1])
                block[:, k - 1] += lo
        for where, ids, w in self._sum_blocks:
            w = w.reshape(w.shape + (1,) * (values.ndim - 1))
            acc = w[:, 0] * np.take(values, ids[:, 0], axis=0)  # column by column: no
            for j in range(1, ids.shape[1]):  # (r, k, ...) temporary
                acc += w[:, j] * np.take(values, ids[:, j], axis=0)
            out[where] = acc
        return out


def _layout(table: Table, soup: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """Node columns in the order corners, shared edge points, new points of each triangle.

    Returns the children renumbered to that order; for the shared edge points
    their canonical edges and their parameters (fractions of the edge from its
    first corner); and the nodes that each triangle gets on its own (interior
    points; in soup mode every node but the corners).
    """
    edge = [] if soup else sorted(table.edge_nodes)
    new = list(range(3, len(table.names))) if soup else list(table.interior_nodes)
    order = [0, 1, 2] + edge + new
    renumber = np.empty(len(order), dtype=np.int64)
    renumber[order] = np.arange(len(order))
    e_idx = np.array([table.edge_nodes[k][0] for k in edge], dtype=np.int64)
    w = np.array([table.edge_nodes[k][2] for k in edge])
    return renumber[table.children], e_idx, w, new


def edge_point_ids(
    abc: np.ndarray,
    blocks: np.ndarray,
    e_idx: np.ndarray,
    w: np.ndarray,
    first: int,
    n_div: int,
    out: np.ndarray,
) -> np.ndarray:
    """Global ids of the edge points of a table, for triangles with corners ``abc (r, 3)``.

    Edge points live in blocks of ``n_div - 1``, one block per split edge: the
    point at ``k / n_div`` from the edge's lower vertex id is
    ``first + (n_div - 1) * block + (k - 1)``; ``blocks (r, 3)`` gives the block
    of each canonical edge ``AB, BC, CA``. Node ``j`` of the table lies on
    canonical edge ``e_idx[j]`` at fraction ``w[j]`` from that edge's first
    corner; both triangles on an edge name its points alike. Written to
    ``out (r, len(e_idx))`` and returned.
    """
    # canonical edge e runs from corner e to corner e+1: backward if that is downwards in ids
    backward = np.take(abc, [1, 2, 0], axis=1) < abc
    k_fwd = np.rint(w * n_div).astype(np.int64)  # from the lower id it is k, or n - k
    out[:] = np.take(blocks, e_idx, axis=1)
    out *= n_div - 1
    out += first + k_fwd - 1
    out += np.take(backward, e_idx, axis=1) * (n_div - 2 * k_fwd)
    return out


@dataclass(eq=False)
class _Chunk:
    """A contiguous block of triangles, refined on its own thread."""

    rows: slice  # input triangles of the block
    lab: Labelling
    choice: np.ndarray
    out: slice = field(default_factory=lambda: slice(0))  # output triangles of the block
    groups: list = field(default_factory=list)  # (table, rows in block, layout, own points)


def _plan(chunk: _Chunk, scheme: Scheme, soup: bool, interp: _Interpolation, at: int) -> int:
    """Number the block's output triangles from ``at`` and its own new points; returns the end.

    Serial and cheap: it only reserves index ranges with ``interp``, in block
    order. A triangle's own new points (interior points; in soup mode all but
    the corners) are numbered triangle by triangle, so neither the numbering of
    points nor that of children depends on how the triangles were blocked.
    """
    tables = np.unique(chunk.choice) if len(scheme.tables) > 1 else np.array([0])
    layouts = {int(k): _layout(scheme.tables[k], soup) for k in tables}
    n_new = np.zeros(len(scheme.tables), dtype=np.int64)
    n_kids = np.array([t.n_children for t in scheme.tables])
    for k, layout in layouts.items():
        n_new[k] = len(layout[3])
    per = n_new[chunk.choice]  # own points of each triangle
    own = np.cumsum(per) - per  # the first of them, counted from the block's first
    first = interp.reserve(int(per.sum()))
    n_out = int(n_kids[chunk.choice].sum())
    for k, layout in layouts.items():  # loop over tables, not triangles
        table = scheme.tables[k]
        rows = np.flatnonzero(chunk.choice == k) if len(tables) > 1 else slice(None)
        abc = chunk.lab.abc[rows]
        where = []
        for j, node in enumerate(layout[3]):
            pos = first + own[rows] + j
            interp.add_at(pos, abc, table.weights[node][None, :])
            where.append(pos)
        chunk.groups.append((table, rows, layout, where))
    chunk.out = slice(at, at + n_out)
    return at + n_out


#: one output triangle (three int64) as a single item, for fast row scatters
_ROW = np.dtype((np.void, 3 * np.dtype(np.int64).itemsize))


def _build(
    chunk: _Chunk, scheme: Scheme, first: int, triangles: np.ndarray, parent: np.ndarray
) -> None:
    """Write the block's children and parents into their rows of the output arrays.

    Every edge is split: edge ``e``'s points are block ``e`` (see
    :func:`edge_point_ids`).
    """
    lab, n_div = chunk.lab, scheme.edge_division
    out, par = triangles[chunk.out], parent[chunk.out]
    m = len(chunk.choice)
    single = len(chunk.groups) == 1
    if not single:
        counts = np.array([t.n_children for t in scheme.tables])[chunk.choice]
        start = np.cumsum(counts) - counts
    for table, rows, (children, e_idx, w, new), where in chunk.groups:
        abc = lab.abc[rows]
        nodes = np.empty((len(abc), 3 + len(e_idx) + len(new)), dtype=np.int64)
        nodes[:, :3] = abc
        if len(e_idx):
            edge_point_ids(
                abc, lab.edges[rows], e_idx, w, first, n_div, nodes[:, 3 : 3 + len(e_idx)]
            )
        for j, pos in enumerate(where):
            nodes[:, 3 + len(e_idx) + j] = pos
        c = table.n_children
        if single:
            _gather_children(nodes, children, lab.flipped, out.reshape(m, 3 * c))
            par.reshape(m, c)[:] = np.arange(chunk.rows.start, chunk.rows.stop)[:, None]
        else:  # scatter whole rows, each as one 24-byte item: much faster than (k, 3) ints
            at = (start[rows, None] + np.arange(c)).ravel()
            kids = _gather_children(nodes, children, lab.flipped[rows])
            out.view(_ROW).ravel()[at] = kids.view(_ROW).ravel()
            par[at] = np.repeat(chunk.rows.start + rows, c)


def split_lines(
    mesh: TriMesh, split: np.ndarray, pos: np.ndarray, first: int, n_div: int
) -> tuple[np.ndarray, np.ndarray]:
    """Cut every line that lies on a split edge at that edge's points, in place in the order.

    ``split (E,)`` flags the split edges of ``mesh``; split edge ``e`` has its
    ``n_div - 1`` points at ``first + pos[e] * (n_div - 1) + (k - 1)``, ``k``
    counted from its lower vertex id. Returns the new lines and, for each, the
    index of the line it came from. Lines that are not edges of the triangles
    are kept as they are, with a warning.
    """
    lines = mesh.lines
    if len(lines) == 0:
        return lines, np.arange(0)
    n = np.int64(mesh.n_points)
    ekey = mesh.edges[:, 0] * n + mesh.edges[:, 1]
    lo, hi = lines.min(axis=1), lines.max(axis=1)
    eid = np.searchsorted(ekey, lo * n + hi).clip(max=max(len(ekey) - 1, 0))
    found = ekey[eid] == lo * n + hi if len(ekey) else np.zeros(len(lines), bool)
    if not found.all():
        warnings.warn(
            f"{int((~found).sum())} line cells are not edges of the triangles "
            f"(first: line {int(np.flatnonzero(~found)[0])}); they are kept unsplit",
            stacklevel=3,
        )
    cut = np.flatnonzero(found & split[eid])
    counts = np.ones(len(lines), dtype=np.int64)
    counts[cut] = n_div
    src = np.repeat(np.arange(len(lines)), counts)
    start = np.cumsum(counts) - counts
    out = np.empty((len(src), 2), dtype=np.int64)
    out[start] = lines
    chain = np.empty((len(cut), n_div + 1), dtype=np.int64)
    chain[:, 0], chain[:, -1] = lines[cut, 0], lines[cut, 1]
    forward = lines[cut, 0] == lo[cut]
    for k in range(1, n_div):  # the edge's points, in the line's own direction
        chain[:, k] = first + pos[eid[cut]] * (n_div - 1) + np.where(forward, k, n_div - k) - 1
    at = start[cut, None] + np.arange(n_div)
    out[at.ravel()] = np.stack([chain[:, :-1], chain[:, 1:]], axis=2).reshape(-1, 2)
    return out, src


def assemble(
    mesh: TriMesh,
    interp: _Interpolation,
    triangles: np.ndarray,
    parent: np.ndarray,
    lines: np.ndarray,
    line_parent: np.ndarray,
    points: np.ndarray | None = None,
) -> TriMesh:
    """The refined mesh with the data carried over: point data interpolated by ``interp``
    (floating point arrays; others dropped with a warning), cell data inherited through
    ``parent``, line data through ``line_parent``."""
    point_data = {}
    for key, val in mesh.point_data.items():
        if np.issubdtype(val.dtype, np.inexact):
            point_data[key] = interp(val)
        else:
            warnings.warn(
                f"point data {key!r} is not floating point ({val.dtype}), so it cannot be "
                "interpolated to the new points; it is dropped",
                stacklevel=4,
            )
    cell_data = {key: np.take(val, parent, axis=0) for key, val in mesh.cell_data.items()}
    line_data = {key: np.take(val, line_parent, axis=0) for key, val in mesh.line_data.items()}
    return TriMesh(
        interp(mesh.points) if points is None else points, triangles, point_data, cell_data, lines, line_data,
        mesh.field_data, validate=False,
    )  # fmt: skip


def refine_once(
    mesh: TriMesh, scheme: str | Scheme, soup: bool = False, workers: int | None = None
) -> RefineResult:
    """One level of global refinement; see :func:`refine`."""
    s = get_scheme(scheme)
    if not soup and not s.conforming:
        raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    m = mesh.n_triangles
    n_workers = check_workers(workers, m)
    _ = mesh.triangle_edges, mesh.edge_squared_lengths  # computed once, before the threads
    parts = blocks(m, n_workers)
    interp = _Interpolation(mesh.n_points)
    first = interp.add_edges(mesh.edges, s.edge_division) if not soup else mesh.n_points
    with ThreadPoolExecutor(n_workers) if n_workers > 1 else nullcontext() as pool:
        pmap = pool.map if pool is not None else map

        def labelled(rows: slice) -> _Chunk:
            lab = label(mesh, rows)
            return _Chunk(rows, lab, s.select(lab.sq))

        chunks = list(pmap(labelled, parts))
        n_out = 0
        for chunk in chunks:  # serial: numbers the output rows and the new points in order
            n_out = _plan(chunk, s, soup, interp, n_out)
        triangles = np.empty((n_out, 3), dtype=np.int64)
        parent = np.empty(n_out, dtype=np.int64)
        points = pool.submit(interp, mesh.points) if pool is not None else None
        list(pmap(lambda c: _build(c, s, first, triangles, parent), chunks))
        points = interp(mesh.points) if points is None else points.result()
    del chunks
    if soup:
        if len(mesh.lines):
            warnings.warn(
                "soup mode does not share edge points: line cells are dropped", stacklevel=3
            )
        lines, src = np.empty((0, 2), dtype=np.int64), np.arange(0)
    else:
        n_edges = len(mesh.edges)
        lines, src = split_lines(
            mesh, np.ones(n_edges, dtype=bool), np.arange(n_edges), mesh.n_points,
            s.edge_division,
        )  # fmt: skip
    out = assemble(mesh, interp, triangles, parent, lines, src, points)
    return RefineResult(out, parent, s.name, 1)


def refine(
    mesh: TriMesh,
    scheme: str | Scheme = "7t-le",
    levels: int = 1,
    soup: bool = False,
    workers: int | None = None,
) -> RefineResult:
    """Refine every triangle of ``mesh`` by ``scheme``, ``levels`` times.

    In the default conforming mode the scheme must split every edge the same
    way (``4t-le``, ``4t-similar``, ``7t-le``, ``7t-d``, ``9t-similar``,
    ``hybrid-bisect``, ``hybrid-trisect``); a conforming input then gives a
    conforming output. ``soup=True`` partitions every triangle on its own, with
    its own new points, and accepts every scheme, ``hybrid-paper`` included.

    Returns a :class:`RefineResult` whose ``parent[i]`` is the input triangle
    that output triangle ``i`` lies in. The children of each triangle are
    contiguous, in the order of the scheme's table, with the parent's
    orientation.

    The triangles are processed in ``workers`` contiguous blocks, one thread
    each (numpy releases the GIL); the default is one block below 100,000
    triangles, else one per core up to 4. The result does not depend on it.

    >>> import tripart
    >>> r = tripart.refine(tripart.TriMesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]]), "7t-le")
    >>> r.mesh.n_triangles, r.parent.tolist()
    (7, [0, 0, 0, 0, 0, 0, 0])
    """
    s = get_scheme(scheme)
    levels = check_count(levels, "levels", 0)
    if not soup and not s.conforming:
        raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    parent, source = np.arange(mesh.n_triangles), mesh
    for level in range(int(levels)):
        step = refine_once(mesh, s, soup=soup, workers=workers)
        check_refined(mesh, step.mesh, step.parent, root=parent, level=level + 1, source=source)
        mesh, parent = step.mesh, step.parent if level == 0 else np.take(parent, step.parent)
    return RefineResult(mesh, parent, s.name, int(levels))


def predicted_triangles(mesh: TriMesh, scheme: str | Scheme, levels: int) -> int:
    """Upper bound on the output size: triangles times the largest child count per level."""
    return mesh.n_triangles * get_scheme(scheme).max_children ** int(levels)
