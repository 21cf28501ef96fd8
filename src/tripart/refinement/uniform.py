"""Global refinement of a mesh by one scheme of the registry (:doc:`/design/refinement`).

One level is: label every triangle canonically (:mod:`tripart.refinement.labelling`),
name every new point and edge by formula from its parent entity
(:mod:`tripart.refinement.ids`), and gather the children, and their edges, through the
scheme's tables with the one kernel (:mod:`tripart.partitions.kernel`). Only the input
mesh's edges are ever numbered by a sort; each level hands its topology to the
next (the last level's when first asked for). Point data is interpolated
linearly, cell data inherited, boundary lines split from their parent edge ids
and keep their tags. Big meshes are cut into contiguous blocks of triangles
gathered on threads; every id is fixed by formula, so the result does not
depend on the blocks.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from ..core.checks import check_count, check_mesh
from ..core.robust import check_refined
from ..core.threads import blocks, check_workers, run
from .ids import assemble, edge_ids, forward, node_ids, segment_edges, split_lines
from .interpolation import Interpolation
from ..partitions.kernel import EDGE_SWAP, VERTEX_SWAP, apply_tables, groups
from .labelling import Codes, Labelling, label
from ..core.mesh import TriMesh
from ..core.tetmesh import TetMesh
from ..partitions import Scheme, get_scheme
from ..partitions.tets import TetScheme

__all__ = [
    "Labelling", "RefineResult", "label", "predicted_triangles", "refine", "refine_levels",
    "refine_once",
]  # fmt: skip


@dataclass(frozen=True, eq=False)
class RefineResult:
    """A refined mesh and, for every output triangle, the input triangle it came from.

    Returned by :func:`tripart.refine`.

    Parameters
    ----------
    mesh : TriMesh
        The refined mesh.
    parent : numpy.ndarray of int, shape ``(k,)``
        ``parent[i]`` is the input triangle that output triangle ``i`` lies in
        (``k = mesh.n_triangles``).
    scheme : str
        Name of the scheme in the registry (``"7t-le"``, ...).
    levels : int
        Number of levels of refinement applied (0 for the input itself).

    Examples
    --------
    >>> import tripart
    >>> r = tripart.refine(tripart.examples.example("pentagon"), "4t-le", levels=2)
    >>> r.mesh.n_triangles, r.parent.shape, r.scheme, r.levels
    (192, (192,), '4t-le', 2)
    """

    mesh: TriMesh
    parent: np.ndarray
    scheme: str
    levels: int


class _Plan:
    """Where each triangle's children, own points and inner edges go: formulas for a single
    table, prefix sums over the triangles for several."""

    def __init__(self, s: Scheme, soup: bool, choice: np.ndarray | None, mesh: TriMesh):
        self.s, self.soup, self.choice, self.tables = s, soup, choice, s.tables
        self.n_div = 1 if soup else s.edge_division
        n, n_edges, m = mesh.n_points, len(mesh.edges) if not soup else 0, mesh.n_triangles
        self.m = m
        self.first_own = n + (self.n_div - 1) * n_edges  # after the edge points
        self.first_inner = self.n_div * n_edges  # after the segments
        own = [len(t.names) - 3 if soup else len(t.interior_nodes) for t in self.tables]
        per = {"kids": [t.n_children for t in self.tables], "own": own,
               "inner": [t.n_inner for t in self.tables]}  # fmt: skip
        self.per = per
        self.start: dict[str, np.ndarray | None] = {}
        self.total: dict[str, int] = {}
        for key, counts in per.items():
            if choice is None:
                self.start[key] = None
                self.total[key] = m * counts[0]
            else:
                c = np.asarray(counts, dtype=np.int64)[choice]
                self.start[key] = np.cumsum(c) - c
                self.total[key] = int(c.sum())

    def first(self, key: str, rows: slice, sub: np.ndarray | slice = slice(None)) -> np.ndarray:
        """First ``key`` id (``kids``, ``own``, ``inner``) of triangles ``rows[sub]``."""
        start = self.start[key]
        if start is None:
            r = np.arange(rows.start, rows.stop, dtype=np.int64)[sub]
            return r * self.per[key][0]
        return start[rows][sub]

    def at(self, key: str, i: int) -> int:
        """First ``key`` id of triangle ``i`` (the total for ``i = m``)."""
        if i >= self.m:
            return self.total[key]
        start = self.start[key]
        return i * self.per[key][0] if start is None else int(start[i])

    def span(self, key: str, rows: slice) -> slice:
        """Output range of the ``key`` entities of a block of triangles."""
        return slice(self.at(key, rows.start), self.at(key, rows.stop))


#: triangles per piece of a block: node ids and children of a piece stay in cache
PIECE = 1 << 15
#: parts of the triangles per thread, so that the threads finish together
BALANCE = 4


def _rows(lab: Labelling | Codes, rows: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``abc``, ``edges`` and ``flipped`` of triangles ``rows``."""
    if isinstance(lab, Codes):
        return lab.rows(rows)
    return lab.abc[rows], lab.edges[rows], lab.flipped[rows]


def _block(
    rows: slice, lab: Labelling | Codes, plan: _Plan, n_points: int, out: dict[str, np.ndarray]
) -> None:
    """Write the children (or only their edges) of a block of triangles into ``out``,
    piece by piece (a loop over pieces of ``PIECE`` triangles, not over triangles)."""
    for a in range(rows.start, rows.stop, PIECE):
        _piece(slice(a, min(a + PIECE, rows.stop)), lab, plan, n_points, out)


def _piece(
    rows: slice, lab: Labelling | Codes, plan: _Plan, n_points: int, out: dict[str, np.ndarray]
) -> None:
    """Write the children (or only their edges) of a piece of triangles into ``out``."""
    abc, cedges, flipped = _rows(lab, rows)
    choice = None if plan.choice is None else plan.choice[rows]
    fwd = forward(abc)
    n_div, tables = plan.n_div, plan.tables
    cache: dict[int, np.ndarray] = {}

    def nodes(k: int, sub) -> np.ndarray:
        if k not in cache:
            own = plan.first("own", rows, sub) + plan.first_own
            cache[k] = node_ids(tables[k], abc[sub], cedges[sub], fwd[sub], n_points, n_div, own,
                                plan.soup)  # fmt: skip
        return cache[k]

    kid_span = plan.span("kids", rows)
    local = None
    kid_start = plan.start["kids"]
    if kid_start is not None:  # (when a table is chosen per triangle)
        local = kid_start[rows] - kid_span.start
    if "triangles" in out:
        apply_tables(choice, [t.children for t in tables], flipped, nodes,
                     out["triangles"][kid_span], VERTEX_SWAP, local)  # fmt: skip
        par = out["parent"][kid_span]
        if choice is None:  # contiguous, in the output's dtype (a row-by-row broadcast is slower)
            ids = np.arange(rows.start, rows.stop, dtype=par.dtype)
            par[:] = np.repeat(ids, len(par) // len(ids))
        else:
            counts = np.asarray(plan.per["kids"])[choice]
            par[:] = np.repeat(np.arange(rows.start, rows.stop), counts)
    if "triangle_edges" not in out:
        return

    def enodes(k: int, sub) -> np.ndarray:
        inner = plan.first("inner", rows, sub) + plan.first_inner
        return edge_ids(tables[k], cedges[sub], fwd[sub], n_div, inner)

    apply_tables(choice, [t.child_edges for t in tables], flipped, enodes,
                 out["triangle_edges"][kid_span], EDGE_SWAP, local)  # fmt: skip
    edges = out["edges"]
    for k, sub in groups(choice, len(tables)):  # inner edges: endpoints from the node ids
        t = tables[k]
        if t.n_inner == 0:
            continue
        pairs = np.take(nodes(k, sub), t.inner_edges.ravel(), axis=1).reshape(-1, t.n_inner, 2)
        lo = np.minimum(pairs[..., 0], pairs[..., 1])  # lower id first, by min and max
        np.maximum(pairs[..., 0], pairs[..., 1], out=pairs[..., 1])  # (a sort along an
        pairs[..., 0] = lo  # axis of two costs a call per pair)
        at = plan.first("inner", rows, sub) + plan.first_inner
        if choice is None:
            edges[at[0] : at[0] + pairs.shape[0] * t.n_inner] = pairs.reshape(-1, 2)
        else:
            edges[(at[:, None] + np.arange(t.n_inner)).ravel()] = pairs.reshape(-1, 2)


def _topology_arrays(mesh_edges: np.ndarray, plan: _Plan, n_points: int, dtype) -> dict:
    """The refined mesh's ``edges`` (segments filled in, by formula) and ``triangle_edges``,
    for :func:`_block` to complete."""
    n_seg = plan.first_inner
    edges = np.empty((n_seg + plan.total["inner"], 2), dtype=dtype)
    segment_edges(mesh_edges, n_points, plan.n_div, out=edges[:n_seg])
    tri_edges = np.empty((plan.total["kids"], 3), dtype=dtype)
    return {"edges": edges, "triangle_edges": tri_edges}


def _topology(
    mesh_edges: np.ndarray, lab: Labelling | Codes, plan: _Plan, n_points: int, parts: list[slice],
    pool: ThreadPoolExecutor | None, dtype: type,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The refined mesh's ``edges`` and ``triangle_edges``, by formula and one gather."""
    topo = _topology_arrays(mesh_edges, plan, n_points, dtype)
    work = (lambda r: _block(r, lab, plan, n_points, topo))
    list(pool.map(work, parts) if pool is not None else map(work, parts))
    return topo["edges"], topo["triangle_edges"]


#: largest id an int32 index array holds
INT32_MAX = np.iinfo(np.int32).max


def index_dtype(mesh: TriMesh, s: Scheme, soup: bool) -> type:
    """``np.int32`` for the index arrays of ``mesh`` refined by ``s`` when every id they
    hold fits it (bounded by the largest table: the refined mesh's point and edge counts,
    before the tables are chosen), else ``np.int64``: nothing can overflow. In ``soup``
    mode no edge ids are written (the refined mesh numbers its edges afresh)."""
    n_div = 1 if soup else s.edge_division
    n_edges, m = (0 if soup else len(mesh.edges)), mesh.n_triangles
    own = max(len(t.names) - 3 if soup else len(t.interior_nodes) for t in s.tables)
    inner = max(t.n_inner for t in s.tables)
    points = mesh.n_points + (n_div - 1) * n_edges + m * own
    edges = 0 if soup else n_div * n_edges + m * inner
    return np.int32 if max(points, edges, mesh.n_points, m) < INT32_MAX else np.int64


def refine_once(
    mesh: TriMesh,
    s: Scheme,
    soup: bool = False,
    workers: int | None = None,
    topology: bool = False,
) -> RefineResult:
    """One level of global refinement by the scheme ``s``; see :func:`refine`.

    The refined mesh knows its edges by formula: computed here when
    ``topology``, else when first asked for (the labelling of ``mesh`` is kept
    until then). Soup meshes number their edges afresh when asked.
    """
    if not soup and not s.conforming:
        raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    m, n = mesh.n_triangles, mesh.n_points
    n_workers = check_workers(workers, m)
    several = len(s.tables) > 1
    idx = index_dtype(mesh, s, soup)  # numbers the input's edges first
    lab: Labelling | Codes
    if several:  # the table is chosen from the lengths
        lab = label(mesh, workers=n_workers, dtype=idx)
        assert lab.sq is not None  # label() measured the lengths
        choice = s.select(lab.sq)
        lab = Labelling(lab.abc, lab.edges, None, lab.flipped)  # kept for the topology
    else:  # a byte per triangle, expanded piece by piece where it is used
        lab, choice = Codes(mesh, workers=n_workers, dtype=idx), None
    plan = _Plan(s, soup, choice, mesh)
    # more parts than threads: the pool balances them with the interpolation of the points
    parts = blocks(m, n_workers * BALANCE if n_workers > 1 else 1)
    interp = Interpolation(n)
    if not soup:
        interp.add_edges(mesh.edges, s.edge_division)
    interp.reserve(plan.total["own"])
    for k, rows in groups(choice, len(s.tables)):  # each triangle's own points
        t = s.tables[k]
        own_nodes = list(range(3, len(t.names))) if soup else list(t.interior_nodes)
        if own_nodes:
            first = plan.first("own", slice(0, m), rows) + plan.first_own
            abc = lab.corners(rows) if isinstance(lab, Codes) else lab.abc[rows]
            for j, node in enumerate(own_nodes):
                interp.add_at(first + j, abc, t.weights[node][None, :])
    out: dict[str, np.ndarray] = {"triangles": np.empty((plan.total["kids"], 3), dtype=idx),
           "parent": np.empty(plan.total["kids"], dtype=idx)}  # fmt: skip
    eager = topology and not soup  # children and their edges in the same pass
    if eager:
        out.update(_topology_arrays(mesh.edges, plan, n, idx))
    with ThreadPoolExecutor(n_workers) if n_workers > 1 else nullcontext() as pool:
        future = pool.submit(interp, mesh.points) if pool is not None else None
        work = (lambda r: _block(r, lab, plan, n, out))
        list(pool.map(work, parts) if pool is not None else map(work, parts))
        points = interp(mesh.points) if future is None else future.result()
    topo: tuple[np.ndarray, np.ndarray] | Callable[[], tuple[np.ndarray, np.ndarray]] | None
    topo = (out.pop("edges"), out.pop("triangle_edges")) if eager else None
    # The level is final here: out["triangles"] holds the children of every triangle (parent
    # out["parent"]), with the parent's orientation, over ``points``; checks on the children
    # (such as the sign of their areas) go here, before anything is built from them.
    if soup:
        if len(mesh.lines):
            warnings.warn(
                "soup mode does not share edge points: line cells are dropped", stacklevel=3
            )
        lines, src, line_edges = np.empty((0, 2), dtype=np.int64), np.arange(0), None
    else:
        n_edges = len(mesh.edges)
        lines, src, line_edges = split_lines(mesh, np.arange(n_edges), n, s.edge_division)
        if topo is None:
            edges, w = mesh.edges, n_workers

            def lazy_topo() -> tuple[np.ndarray, np.ndarray]:  # on first use of the edges
                with ThreadPoolExecutor(w) if w > 1 else nullcontext() as pool:
                    return _topology(edges, lab, plan, n, parts, pool, idx)

            topo = lazy_topo

    result = assemble(mesh, interp, out["triangles"], out["parent"], lines, src, points,
                      topology=topo, line_edges=line_edges)  # fmt: skip
    return RefineResult(result, out["parent"], s.name, 1)


def refine(
    mesh: TriMesh | TetMesh,
    scheme: str | Scheme | TetScheme = "7t-le",
    levels: int = 1,
    soup: bool = False,
    workers: int | None = None,
    geometry: object = None,
) -> RefineResult:
    """Refine every triangle of ``mesh`` by ``scheme``, ``levels`` times.

    In the default conforming mode the scheme must split every edge the same
    way (``4t-le``, ``4t-similar``, ``7t-le``, ``7t-d``, ``9t-similar``,
    ``hybrid-bisect``, ``hybrid-trisect``); a conforming input then gives a
    conforming output. ``soup=True`` partitions every triangle on its own, with
    its own new points, and accepts every scheme, ``hybrid-paper`` included.

    The children of each triangle are contiguous, in the order of the scheme's
    table, with the parent's orientation. Point data is interpolated linearly,
    cell data inherited, and boundary lines are split and keep their tags. Each
    level's children are checked (:func:`tripart.core.robust.check_refined`).
    How a level is built (canonical labelling, ids by formula, the one kernel
    over the tables) is on :doc:`/design/refinement`.

    The triangles are processed in ``workers`` contiguous blocks, one thread
    each (numpy releases the GIL); the default is one block below 100,000
    triangles, else one per core up to 4. The result does not depend on it.

    Parameters
    ----------
    mesh : TriMesh or TetMesh
        The mesh to refine, ``(m, 3)`` triangles over 2-D or 3-D points, or tetrahedra.
    scheme : str, Scheme or TetScheme, default ``"7t-le"``
        A name of the registry (:data:`tripart.SCHEMES`) or a :class:`Scheme`, of the
        dimension of the mesh's cells: a triangle scheme (dimension 2) for a
        :class:`TriMesh`, a tetrahedron scheme (dimension 3) for a :class:`TetMesh`.
    levels : int, default 1
        Levels of refinement, ``>= 0`` (0 returns ``mesh`` itself).
    soup : bool, default False
        Partition every triangle independently (no shared edge points; line
        cells are dropped with a warning).
    workers : int or None, default None
        Threads, ``>= 1``; ``None`` picks from the size of the mesh.
    geometry : callable or dict, optional
        The true geometry (:mod:`tripart.geometry`; a callable ``(points (k, d),
        tags (k,)) -> points (k, d)``): after each level the new points on the
        mesh's lines (on a 3-D surface mesh: all; on a TetMesh: those on its
        ``faces``) are moved onto it, each by the tag of the line, triangle or
        face it lies on; a move that would invert or flatten a child (a tet) is
        refused (:doc:`/guide/geometry`, :mod:`tripart.refinement.onto_tets`).

    Returns
    -------
    RefineResult
        The refined mesh, of ``m * c**levels`` triangles for a scheme of ``c``
        children, and ``parent (k,)``, the input triangle of each output triangle.

    Raises
    ------
    ValueError
        For an unknown scheme name, a scheme of the other dimension (the message
        names its dimension), a scheme that cannot refine conformingly (without
        ``soup``), ``levels < 0``, ``workers < 1`` or a fractional count, a child
        that is inverted or too flat for double precision (naming the input cell
        it lies in), one that moving a point onto ``geometry`` would invert
        (naming the point and where), or ``geometry`` and no lines or faces.
    TypeError
        If ``levels`` or ``workers`` is not a number.

    Warns
    -----
    UserWarning
        In soup mode, when ``mesh`` has line cells (they are dropped).

    See Also
    --------
    refine_local : Refine only marked triangles, with a conforming closure.
    AdaptiveMesh : Refine and coarsen in a hierarchy.

    Examples
    --------
    >>> import tripart
    >>> r = tripart.refine(tripart.TriMesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]]), "7t-le")
    >>> r.mesh.n_triangles, r.parent.tolist()
    (7, [0, 0, 0, 0, 0, 0, 0])
    >>> r.mesh.triangles.shape, r.mesh.points.shape
    ((7, 3), (9, 2))

    A :class:`tripart.TetMesh` is refined by ``8t-le`` or ``8t-red``
    (:func:`tripart.refinement.tets.refine_tets`); ``workers`` is checked as for
    triangles, and the result is the same for every value of it.
    """
    if isinstance(mesh, TetMesh):  # tetrahedra: the 3-D tables
        from .onto_tets import refine_tets_onto
        from .tets import refine_tets
        if workers is not None:  # checked as for triangles; the result does not depend on it
            check_count(workers, "workers", 1)
        if geometry is None:
            return refine_tets(mesh, get_scheme(scheme, dim=3), levels, soup=soup, workers=workers)
        return refine_tets_onto(mesh, get_scheme(scheme, dim=3), levels, geometry, soup)
    check_mesh(mesh)
    s = get_scheme(scheme, dim=2)
    result = RefineResult(mesh, np.arange(mesh.n_triangles), s.name, 0)
    for result in refine_levels(mesh, s, levels, soup, workers, geometry):
        pass
    return result


def refine_levels(
    mesh: TriMesh,
    scheme: str | Scheme = "7t-le",
    levels: int = 1,
    soup: bool = False,
    workers: int | None = None,
    geometry: object = None,
) -> Iterator[RefineResult]:
    """:func:`refine`, level after level: yields the result after each level.

    Each level hands its topology to the next, and every level's children are
    checked (:func:`tripart.core.robust.check_refined`): a child that is inverted or
    too flat for double precision stops the refinement with a ``ValueError``
    naming the input triangle it lies in. With ``geometry``, each level's new boundary
    points are moved onto it (:func:`tripart.refinement.onto.onto_geometry`).
    """
    check_mesh(mesh)
    s = get_scheme(scheme, dim=2)
    levels = check_count(levels, "levels", 0)
    if not soup and not s.conforming:
        raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    parent = np.arange(mesh.n_triangles)
    source: TriMesh | None = mesh
    if geometry is not None:
        from .onto import onto_geometry, prepare

        if soup:
            raise ValueError("geometry= needs conforming refinement (soup shares no points)")
        geometry, key = prepare(mesh, geometry)
        source = None  # each level's children come from moved points, not from the input's
    for level in range(levels):
        step = refine_once(mesh, s, soup=soup, workers=workers, topology=level < levels - 1)
        check_refined(mesh, step.mesh, step.parent, root=parent, level=level + 1, source=source)
        if geometry is not None:
            moved = onto_geometry(mesh, step.mesh, step.parent, geometry, key, parent, level + 1)
            step = RefineResult(moved, step.parent, s.name, 1)
        mesh, parent = step.mesh, (
            step.parent if level == 0 else _compose(parent, step.parent, workers=workers)
        )
        yield RefineResult(mesh, parent, s.name, level + 1)


def _compose(
    parent: np.ndarray, step: np.ndarray, chunk: int = 1 << 20, workers: int | None = None
) -> np.ndarray:
    """``parent[step]``, written over ``step`` a chunk at a time (no second full array),
    the chunks on ``workers`` threads."""

    def part(rows: slice) -> None:
        for a in range(rows.start, rows.stop, chunk):
            b = min(a + chunk, rows.stop)
            np.take(parent, step[a:b], out=step[a:b], mode="clip")

    n_workers = check_workers(workers, len(step))
    run(part, blocks(len(step), n_workers), n_workers)
    return step


#: :func:`predicted_triangles` saturates here: more triangles than any index array can hold
MAX_PREDICTED = 2**63


def predicted_triangles(mesh: TriMesh, scheme: str | Scheme, levels: int) -> int:
    """Upper bound on the output size: triangles times the largest child count per level.

    Saturates at :data:`MAX_PREDICTED` (2**63), so a huge ``levels`` costs nothing: the
    power is only computed when its logarithm says it stays below that.
    """
    m, c, levels = mesh.n_triangles, get_scheme(scheme, dim=2).max_children, int(levels)
    if m == 0 or levels == 0:
        return m
    if math.log2(m) + levels * math.log2(c) >= 63:
        return MAX_PREDICTED
    return min(m * c**levels, MAX_PREDICTED)
