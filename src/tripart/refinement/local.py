"""Local refinement with guaranteed conformity (:doc:`/design/local`).

Marked triangles get all three edges split. The longest-edge closure then
splits, for every triangle with any split edge, its longest edge too, until
nothing changes; it always ends because it walks towards longer edges (the
order is length, then the edge's global vertex ids, so neighbours agree).
Every triangle is then cut by the table that matches its split edges:

=================  ================  ==================
split edges        ``bisect``        ``trisect``
=================  ================  ==================
AB (longest)       ``le``            ``3t-trisect``
AB + BC            ``3t-se``         ``5t-trisect-se``
AB + CA            ``3t-le``         ``5t-trisect-me``
all three          ``4t-le``         ``7t-le``
=================  ================  ==================

The pattern of each table is read from its ``edge_divisions``, so this module
and :mod:`tripart.partitions` cannot disagree. Only split edges get points
(at 1/2, or 1/3 and 2/3, from the lower vertex id), unsplit triangles are
copied unchanged, and data is carried as in global refinement.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import reduce
from operator import add

import numpy as np

from .. import partitions as P
from ..core.checks import check_count, check_mesh
from ..core.robust import check_refined
from ..core.threads import check_workers
from ..core.mesh import TriMesh
from ..core.tetmesh import TetMesh
from .ids import assemble, forward, node_ids, split_lines
from .interpolation import Interpolation
from ..partitions.kernel import VERTEX_SWAP, apply_tables
from .labelling import label
from .local_results import LocalRefineResult, LocalRefineStats
from ..partitions import Table

#: a boolean mask (m,), triangle indices, or a function of the centroids (m, d) -> mask (m,)
Marked = np.ndarray | Sequence[int] | Sequence[bool] | Callable[[np.ndarray], np.ndarray]

#: the tables each family may use; which pattern each one serves is read from its edges
FAMILY_TABLES: dict[str, tuple[Table, ...]] = {
    "bisect": (P.LE, P.T3_LE, P.T3_SE, P.T4_LE),
    "trisect": (P.T3_TRISECT, P.T5_TRISECT_ME, P.T5_TRISECT_SE, P.T7_LE),
}

#: split patterns that can survive the closure: bit 0 = AB, bit 1 = BC, bit 2 = CA
_PATTERNS = (0b001, 0b011, 0b101, 0b111)


def pattern_code(divisions: Sequence[int]) -> int:
    """Bit ``e`` set when canonical edge ``e`` (0 = AB, 1 = BC, 2 = CA) is split."""
    return sum(1 << e for e, d in enumerate(divisions) if d > 1)


def _pattern_tables(family: str) -> tuple[int, dict[int, Table]]:
    """Edge division and ``{pattern code: table}`` of a family, checked against the tables."""
    tables = FAMILY_TABLES[family]
    divs = {d for t in tables for d in t.edge_divisions if d > 1}
    if len(divs) != 1:
        raise ValueError(f"family {family!r} mixes edge divisions {sorted(divs)}")
    by_code: dict[int, Table] = {}
    for t in tables:
        code = pattern_code(t.edge_divisions)
        if code in by_code:
            raise ValueError(f"family {family!r} has two tables for split pattern {code:03b}")
        by_code[code] = t
    if sorted(by_code) != sorted(_PATTERNS):
        raise ValueError(f"family {family!r} covers patterns {sorted(by_code)}, not {_PATTERNS}")
    return divs.pop(), by_code


PATTERN_TABLES: dict[str, tuple[int, dict[int, Table]]] = {
    f: _pattern_tables(f) for f in FAMILY_TABLES
}


def centroids(mesh: TriMesh | TetMesh) -> np.ndarray:
    """Triangle centroids ``(m, d)`` (of a :class:`~tripart.TetMesh`: tetrahedron
    centroids ``(m, 3)``)."""
    if isinstance(mesh, TetMesh):
        return mesh.xyz.mean(axis=1)
    p, t = mesh.points, mesh.triangles
    return (p[t[:, 0]] + p[t[:, 1]] + p[t[:, 2]]) / 3.0


def marked_mask(mesh: TriMesh | TetMesh, marked: Marked, allow_empty: bool = True) -> np.ndarray:
    """A boolean mask ``(m,)`` from a mask, an index array or a function of the centroids.

    Raises ``ValueError`` (one line) for a mask of the wrong length, indices
    that are not integers (NaN named as such) or are out of range, a function
    that does not return a boolean mask (NaN named as such), and, unless
    ``allow_empty``, nothing marked. For a :class:`~tripart.TetMesh` the cells are
    its tetrahedra (and the messages say so).
    """
    if isinstance(mesh, TetMesh):
        m, cell = mesh.n_tets, "tet"
    else:
        m, cell = mesh.n_triangles, "triangle"
    if callable(marked):
        out = np.asarray(marked(centroids(mesh)))
        if out.dtype.kind == "f" and np.isnan(out).any():
            i = int(np.flatnonzero(np.isnan(out.ravel()))[0])
            raise ValueError(
                f"the marking function's result has NaN ({int(np.isnan(out).sum())} entries, "
                f"first at {i}); it must be a boolean mask"
            )
        if out.dtype != bool or out.shape != (m,):
            raise ValueError(
                f"the marking function must return a boolean mask of shape ({m},) "
                f"(one entry per {cell}), got dtype {out.dtype} and shape {out.shape}"
            )
        mask = out.copy()
    else:
        arr = np.asarray(marked)
        if arr.dtype == bool:
            if arr.shape != (m,):
                raise ValueError(
                    f"a boolean mask of marked {cell}s must have shape ({m},) "
                    f"(one entry per {cell}), got shape {arr.shape}"
                )
            mask = arr.copy()
        else:
            if arr.ndim != 1:
                raise ValueError(
                    f"marked {cell} indices must be a 1-D array, got shape {arr.shape}"
                )
            if arr.size and not np.issubdtype(arr.dtype, np.integer):
                nan = "NaN " if arr.dtype.kind == "f" and np.isnan(arr).any() else ""
                raise ValueError(
                    f"marked must be a boolean mask, integer {cell} indices or a function of "
                    f"the centroids; got {nan}values of dtype {arr.dtype}"
                )
            bad = (arr < 0) | (arr >= m)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise ValueError(
                    f"marked {cell} index {int(arr[i])} (position {i}) is out of range: "
                    f"the mesh has {m} {cell}s ({int(bad.sum())} such indices)"
                )
            mask = np.zeros(m, dtype=bool)
            mask[arr.astype(np.int64)] = True
    if not allow_empty and not mask.any():
        raise ValueError(f"no {cell} is marked (the marks select nothing)")
    return mask


def _owners(tri_edges: np.ndarray, n_edges: int) -> Callable[[np.ndarray], np.ndarray]:
    """A function giving every triangle on some edges, however many share each edge.

    When no edge has more than two of these triangles (a manifold mesh), two
    scatters find them without a sort: one writer per edge wins, and the rows
    whose write was lost are exactly the other owners. Otherwise (an edge in
    three or more triangles) the owners are listed by a stable sort, as CSR.
    """
    k = tri_edges.shape[1]
    flat = tri_edges.ravel()
    tri = np.repeat(np.arange(len(tri_edges)), k)
    count = np.bincount(flat, minlength=n_edges)
    if count.max(initial=0) <= 2:
        first = np.full(n_edges, -1, dtype=np.int64)
        first[flat] = tri
        lost = first[flat] != tri
        second = np.full(n_edges, -1, dtype=np.int64)
        second[flat[lost]] = tri[lost]

        def pair(edges: np.ndarray) -> np.ndarray:
            t = np.concatenate([first[edges], second[edges]])
            return t[t >= 0]

        return pair
    owner = np.argsort(flat, kind="stable") // k
    start = np.zeros(n_edges + 1, dtype=np.int64)
    np.cumsum(count, out=start[1:])

    def every(edges: np.ndarray) -> np.ndarray:  # CSR rows of these edges, concatenated
        n = start[edges + 1] - start[edges]
        first_ = np.repeat(start[edges] - (np.cumsum(n) - n), n)
        return owner[first_ + np.arange(int(n.sum()))]

    return every


def longest_edge_closure(cedges: np.ndarray, split: np.ndarray) -> int:
    """Split longest edges until every triangle with a split edge has its ``AB`` split.

    ``cedges (m, 3)``: global ids of the canonical edges ``AB, BC, CA`` of each
    triangle; ``split (E,)`` bool, updated in place. Works on the frontier of
    newly split edges, as array operations; returns the number of sweeps.
    """
    ab = cedges[:, 0]
    owners = _owners(cedges[:, 1:], len(split))
    frontier, rounds = np.flatnonzero(split), 0
    while frontier.size:  # at most E rounds: each one splits a new, longer edge
        target = ab[owners(frontier)]  # every owner, however many
        target = target[~split[target]]
        if target.size == 0:
            break
        split[target] = True
        frontier = target  # repeats only cost a little work, never a wrong answer
        rounds += 1
    return rounds


def _assemble(
    mesh: TriMesh, lab, code: np.ndarray, by_code: dict[int, Table], pos: np.ndarray,
    first: int, n_div: int,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Output triangles, the children of each input triangle contiguous and in input order.

    Triangles with no split edge are copied as they are (one row scatter);
    for the others the pattern code picks the table, and the one kernel
    gathers the children of every table. Every triangle's pattern is checked
    to have a table, and the rows written are counted, so no output row is
    ever left as it was allocated.
    """
    codes = sorted(by_code)
    table_of = np.full(8, -1, dtype=np.int64)
    table_of[codes] = np.arange(len(codes))
    table_of[0] = len(codes)  # unsplit
    choice = table_of[code]
    if (choice < 0).any():
        bad = int(np.flatnonzero(choice < 0)[0])
        raise RuntimeError(f"internal error: triangle {bad} has split pattern {code[bad]:03b}")
    tables = [by_code[c] for c in codes]
    counts = np.array([t.n_children for t in tables] + [1])[choice]
    parent = np.repeat(np.arange(mesh.n_triangles), counts)
    start = np.cumsum(counts) - counts
    triangles = np.empty((len(parent), 3), dtype=np.int64)
    rows_of = np.dtype((np.void, 3 * triangles.itemsize))  # a row as one item: fast scatter
    same = np.flatnonzero(code == 0)
    own = np.ascontiguousarray(mesh.triangles, np.int64).view(rows_of).ravel()
    triangles.view(rows_of).ravel()[start[same]] = own[same]
    cut = np.flatnonzero(code != 0)
    abc, cedges = lab.abc[cut], lab.edges[cut]
    fwd, blocks = forward(abc), np.take(pos, cedges)

    def nodes(k: int, rows) -> np.ndarray:
        return node_ids(tables[k], abc[rows], blocks[rows], fwd[rows], first, n_div, None)

    apply_tables(choice[cut], [t.children for t in tables], lab.flipped[cut], nodes,
                 triangles, VERTEX_SWAP, start[cut], expected=len(parent) - len(same))
    return triangles, parent


def _check_family(family: str) -> None:
    if not isinstance(family, str):
        raise TypeError(f"a family is a name, got {type(family).__name__}: {family!r}")
    if family not in FAMILY_TABLES:
        raise ValueError(f"unknown family {family!r}; use one of: {', '.join(FAMILY_TABLES)}")


def refine_local(
    mesh: TriMesh | TetMesh, marked: Marked, family: str = "auto"
) -> LocalRefineResult:
    """Refine the ``marked`` triangles of ``mesh``, and as few others as conformity needs.

    Marked triangles get all three edges split; the longest-edge closure then
    splits, for every triangle with any split edge, its longest edge too, until
    nothing changes, and each triangle is cut by the table that matches its
    split edges (see the module :mod:`tripart.refinement.local` and
    :doc:`/design/local`). A conforming input gives a
    conforming output. Triangles with no split edge are copied as they are;
    the children of each triangle are contiguous, in input order, with the
    parent's orientation. Point data (floating point) is interpolated linearly,
    cell data inherited, line cells on split edges cut at the new points with
    their data.

    A :class:`~tripart.TetMesh` is refined by longest-edge bisection with its
    conforming propagation (Rivara's LE-local, the ``le`` table:
    :func:`tripart.refinement.local_tets.refine_local_tets`); the result has the
    same type, its statistics counting tetrahedra.

    Parameters
    ----------
    mesh : TriMesh or TetMesh
        The mesh, ``m`` triangles (or tetrahedra).
    marked : array_like or callable
        A boolean mask ``(m,)``, triangle indices ``(j,)``, or a function that
        takes the centroids ``(m, d)`` and returns a boolean mask ``(m,)``.
    family : {"auto", "trisect", "bisect"}, default ``"auto"``
        ``"trisect"`` (thirds: ``3t-trisect``, ``5t-trisect-*``, ``7t-le``) or
        ``"bisect"`` (halves: ``le``, ``3t-*``, ``4t-le``); ``"auto"`` is
        ``"trisect"`` for triangles and ``"bisect"`` (the only family) for
        tetrahedra.

    Returns
    -------
    LocalRefineResult
        The refined mesh, ``parent (k,)`` into ``mesh``, the split edges and
        the statistics.

    Raises
    ------
    ValueError
        For an unknown family; a mask of the wrong length; indices that are
        not integers (NaN named as such) or out of range; a marking function
        that does not return a boolean mask; or a child that is inverted or too
        flat for double precision.

    Examples
    --------
    >>> import tripart
    >>> from tripart.refinement.local import refine_local
    >>> sq = tripart.TriMesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]])
    >>> r = refine_local(sq, [0], family="bisect")
    >>> r.parent.tolist(), r.stats.n_closure
    ([0, 0, 0, 0, 1, 1], 1)
    """
    if isinstance(mesh, TetMesh):
        from .local_tets import refine_local_tets

        return refine_local_tets(mesh, marked, family)
    check_mesh(mesh)
    family = "trisect" if family == "auto" else family
    _check_family(family)
    mask = marked_mask(mesh, marked)
    n_div, by_code = PATTERN_TABLES[family]
    lab = label(mesh, workers=check_workers(None, mesh.n_triangles))
    edges = mesh.edges
    split = np.zeros(len(edges), dtype=bool)
    split[lab.edges[mask].ravel()] = True
    rounds = longest_edge_closure(lab.edges, split)

    code = split[lab.edges]  # (m, 3) bool
    code = code[:, 0] + 2 * code[:, 1].astype(np.int8) + 4 * code[:, 2].astype(np.int8)
    split_ids = np.flatnonzero(split)
    pos = np.full(len(edges), -1, dtype=np.int64)
    pos[split_ids] = np.arange(len(split_ids))
    interp = Interpolation(mesh.n_points)
    first = interp.add_edges(edges[split_ids], n_div)

    triangles, parent = _assemble(mesh, lab, code, by_code, pos, first, n_div)
    points = interp(mesh.points)
    # The round is final here: ``triangles`` (parent ``parent``) over ``points``; checks on the
    # children (such as the sign of their areas) go here, before anything is built from them.

    lines, src, _ = split_lines(mesh, pos, first, n_div)
    out = assemble(mesh, interp, triangles, parent, lines, src, points)
    check_refined(mesh, out, parent, changed=code != 0)
    n_marked = int(mask.sum())
    stats = LocalRefineStats(
        n_marked=n_marked,
        n_closure=int(np.count_nonzero(code)) - n_marked,
        n_new_points=out.n_points - mesh.n_points,
        n_triangles_in=mesh.n_triangles,
        n_triangles_out=len(triangles),
        closure_rounds=rounds,
    )
    return LocalRefineResult(out, parent, family, stats, split_ids, (stats,))


def refine_local_rounds(
    mesh: TriMesh | TetMesh, marked: Marked, rounds: int = 1, family: str = "auto"
) -> LocalRefineResult:
    """Repeat :func:`refine_local` ``rounds`` times.

    A marking function is called again on the centroids of each new mesh; a
    fixed mask or index array marks, in later rounds, every descendant of the
    triangles it marks in ``mesh``. The result's ``parent`` maps into ``mesh``,
    ``history`` holds the statistics of each round and ``stats`` their sum.

    Parameters
    ----------
    mesh : TriMesh or TetMesh
        The mesh, ``m`` triangles (or tetrahedra).
    marked : array_like or callable
        As in :func:`refine_local`: a mask ``(m,)``, indices, or a function of
        the centroids ``(m, d)`` returning a mask.
    rounds : int, default 1
        Rounds, ``>= 0`` (0 returns ``mesh`` with empty statistics).
    family : {"auto", "trisect", "bisect"}, default ``"auto"``
        The family of tables, as in :func:`refine_local`.

    Returns
    -------
    LocalRefineResult
        The last mesh, ``parent (k,)`` into ``mesh``, and the statistics.

    Raises
    ------
    ValueError
        As :func:`refine_local`, and for ``rounds < 0`` or a fractional count.
    TypeError
        If ``rounds`` is not a number.

    Examples
    --------
    >>> import tripart
    >>> r = tripart.refine_local_rounds(tripart.examples.example("pentagon"), [0], rounds=2)
    >>> len(r.history), r.parent.shape == (r.mesh.n_triangles,)
    (2, True)
    """
    if isinstance(mesh, TetMesh):
        from .local_tets import tet_family

        family = tet_family(family)
    else:
        check_mesh(mesh)
        family = "trisect" if family == "auto" else family
        _check_family(family)
    rounds = check_count(rounds, "rounds", 0)
    fixed = None if callable(marked) else marked_mask(mesh, marked)
    parent = np.arange(len(mesh))
    history: list[LocalRefineStats] = []
    split_ids = np.arange(0)
    for _ in range(int(rounds)):
        step = refine_local(mesh, marked if fixed is None else fixed[parent], family)
        mesh, parent, split_ids = step.mesh, parent[step.parent], step.split_edges
        history.append(step.stats)
    n = len(parent)
    cells = "tets" if isinstance(mesh, TetMesh) else "triangles"
    total = reduce(add, history) if history else LocalRefineStats(0, 0, 0, n, n, 0, cells)
    split_ids = split_ids if len(history) == 1 else np.arange(0)
    # ``mesh`` a TriMesh or a TetMesh (LocalRefineResult is annotated TriMesh)
    return LocalRefineResult(
        mesh, parent, family, total, split_ids, tuple(history)  # type: ignore[arg-type]
    )
