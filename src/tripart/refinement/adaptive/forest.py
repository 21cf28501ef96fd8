"""The refinement forest behind :class:`tripart.AdaptiveMesh`: storage and growth.

Every triangle ever made by a regular refinement (``7t-le`` or ``4t-le``) is a
*node*; the input triangles are nodes ``0 .. m - 1``. Nodes and *edges* are
never deleted: coarsening only switches a node off, and refining it again
reuses its children. An edge is split at most once into ``n_div`` child edges
with ``n_div - 1`` points, at ``k / n_div`` from its lower vertex id; every
triangle on either side names those points alike, so the leaves conform.

The tables come from :func:`tripart.partitions.get_scheme` by name and carry
their topology (:mod:`tripart.partitions.tables`): which node lies on which canonical edge
at which lattice step, and what each child edge is. The children and their
edges are gathered, and their orientation restored, by the one kernel
(:func:`tripart.partitions.kernel.apply_tables`); this module only says what a table
node is here (a point id) and what a child-edge code is (an edge id).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np

from ...core.geometry import canonical_from_comparisons, pairwise_longer
from ..ids import forward
from ...partitions.kernel import EDGE_SWAP, VERTEX_SWAP, apply_tables
from ...partitions import get_scheme
from ...partitions.tables import Table

#: (edge division, {split-edge code: scheme name}); bit 0 = AB, 1 = BC, 2 = CA
FAMILIES: dict[str, tuple[int, dict[int, str]]] = {
    "trisect": (3, {0b001: "3t-trisect", 0b011: "5t-trisect-se", 0b101: "5t-trisect-me",
                    0b111: "7t-le"}),
    "bisect": (2, {0b001: "le", 0b011: "3t-se", 0b101: "3t-le", 0b111: "4t-le"}),
}  # fmt: skip

_BIG = np.int64(1) << 31  # tie-break key lo * _BIG + hi (point ids stay below 2^31)

#: the dtype of node, edge and point ids in the forest (half the bytes of int64: a
#: refinement writes mostly ids, and fresh memory is what it costs); no store grows
#: past ``MAX_ROWS`` rows, so every id fits
ID = np.int32
MAX_ROWS = int(np.iinfo(ID).max)

#: rows per block when nodes are made and labelled: work arrays small enough for the
#: cache, which the allocator hands out again instead of fresh memory
BLOCK = 1 << 15

#: flat offsets from a node's longest local edge ``L`` to edges ``L + 1`` and ``L + 2``
_TO_NEXT = np.array([1, 1, -2])
_TO_PREV = np.array([2, -1, -1])


def take_rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[idx]`` for a 2-D ``a``: ``np.take`` along axis 0 is several times faster."""
    return np.take(a, idx, axis=0)


def squared_lengths(d: np.ndarray) -> np.ndarray:
    """``|d|^2`` of vectors ``d (..., k)``, summed in coordinate order (one formula for
    every edge of the forest, so equal edges compare equal wherever they come from)."""
    sq = d[..., 0] * d[..., 0]
    for k in range(1, d.shape[-1]):
        sq += d[..., k] * d[..., k]
    return sq


def unique_ids(ids: np.ndarray, n: int) -> np.ndarray:
    """Sorted distinct values of ``ids`` (all in ``0 .. n - 1``), by a mask: no sort."""
    if ids.size == 0:
        return np.zeros(0, dtype=np.int64)
    if ids.size * 16 < n:  # few: sort them (np.unique's hash table is slower)
        s = np.sort(ids)
        return s[np.concatenate([[True], s[1:] != s[:-1]])]
    mask = np.zeros(n, dtype=bool)
    mask[ids] = True
    return np.flatnonzero(mask)


def family_patterns(family: str) -> tuple[int, dict[int, Table]]:
    """Edge division and ``{code: Table}`` of a family (``"trisect"`` or ``"bisect"``)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; use one of: {', '.join(FAMILIES)}")
    n_div, names = FAMILIES[family]
    tables = {code: get_scheme(name, dim=2).tables[0] for code, name in names.items()}
    for code, t in tables.items():  # what the forest's numbering relies on
        split = tuple(n_div if code >> k & 1 else 1 for k in range(3))
        if t.n_div != n_div or t.edge_divisions != split or t.interior_nodes:  # pragma: no cover
            raise AssertionError(f"table {names[code]!r} does not fit the {family} family")
    return n_div, tables


@cache
def _edge_node_columns(table: Table) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The table's edge nodes, their canonical edges and lattice steps (from the first corner)."""
    idx = np.array(sorted(table.edge_nodes), dtype=np.int64)
    edge = np.array([table.edge_nodes[j][0] for j in idx.tolist()], dtype=np.int64)
    step = np.array([table.edge_nodes[j][1] for j in idx.tolist()], dtype=np.int64)
    return idx, edge, step


@cache
def _edge_owners(table: Table) -> tuple[np.ndarray, np.ndarray]:
    """The children of a table (all of whose edges are split) that have each child edge:
    ``(3 n_div,)`` for the segments (code ``e n_div + s``; one child each) and
    ``(n_inner, 2)`` for the inner edges (two children each)."""
    codes = table.child_edges.ravel()
    kid = np.repeat(np.arange(len(table.child_edges)), 3)
    n3 = 3 * table.n_div
    seg = np.full(n3, -1, dtype=np.int64)
    seg[codes[codes < n3]] = kid[codes < n3]
    inner = [kid[codes == n3 + j] for j in range(table.n_inner)]
    if (seg < 0).any() or any(len(k) != 2 for k in inner):  # pragma: no cover
        raise AssertionError("a table's child edges are not each on one or two children")
    return seg, np.array(inner, dtype=np.int64).reshape(-1, 2)


class Store:
    """Arrays of equal length that grow at the end, with doubling capacity.

    ``store.name`` is a view of the first ``n`` rows (writes go through);
    views taken before an :meth:`extend` may be stale after it.
    """

    def __init__(self, **arrays: np.ndarray):
        self._a = {k: np.asarray(v) for k, v in arrays.items()}
        self.n = len(next(iter(self._a.values())))

    @property
    def capacity(self) -> int:
        return len(next(iter(self._a.values())))

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["_a"][name][: self.__dict__["n"]]
        except KeyError:
            raise AttributeError(name) from None

    def reserve(self, capacity: int) -> None:
        """Room for ``capacity`` rows (never shrinks; at most :data:`MAX_ROWS`): appends
        up to it copy nothing."""
        capacity = min(capacity, MAX_ROWS)
        if capacity > self.capacity:
            for name, a in self._a.items():
                grown = np.empty((capacity,) + a.shape[1:], dtype=a.dtype)
                grown[: self.n] = a[: self.n]
                self._a[name] = grown

    def truncate(self, n: int) -> None:
        """Forget the rows from ``n`` on (the memory stays reserved)."""
        self.n = min(self.n, n)

    def extend(self, k: int) -> int:
        """``k`` more rows in use, not yet written (the caller writes them through the
        views, with no block to copy); returns the first new row."""
        first = self.n
        if first + k > MAX_ROWS:
            raise ValueError(
                f"the refinement forest would need {first + k} rows, more than its ids "
                f"can number ({MAX_ROWS})"
            )
        if first + k > self.capacity:
            self.reserve(max(2 * self.capacity, (3 * (first + k)) // 2, 16))
        self.n = first + k
        return first


class Forest:
    """Nodes, edges and points of a refinement forest (structure only, no on/off state).

    Node arrays: ``tri (N, 3)`` oriented vertices, ``longest`` the local number of
    the longest edge (so the canonical corners are :meth:`canonical`), ``cedge (N, 3)``
    edges ``AB, BC, CA``, ``flipped``, ``parent``, ``level``, ``root``, ``kid0``
    (first child or ``-1``). Edge arrays:
    ``ev (E, 2)`` (lower id first), ``eparent``, ``ekid0``, ``epts`` (first edge
    point or ``-1``), ``eown (E, 2)`` the nodes that have the edge. Ids are
    :data:`ID` (``int32``), levels ``int16``. An edge's squared length is not kept:
    it is computed from its two points, one formula wherever it is needed, so equal
    edges compare equal.
    """

    def __init__(self, points: np.ndarray, triangles: np.ndarray, edges: np.ndarray,
                 tri_edges: np.ndarray, point_data: dict, family: str):  # fmt: skip
        self.n_div, self.patterns = family_patterns(family)
        self.regular = self.patterns[0b111]
        #: called as ``on_split(edges, first_point)`` once new edge points are written
        self.on_split: Callable[[np.ndarray, int], None] | None = None
        m = len(triangles)
        pts = np.asarray(points, dtype=np.float64)
        if len(pts) > MAX_ROWS or len(edges) > MAX_ROWS or m > MAX_ROWS:
            raise ValueError(f"a refinement forest numbers at most {MAX_ROWS} points, edges "
                             "and triangles")  # fmt: skip
        self._data_keys = list(point_data)
        self._points = Store(points=pts, **{f"d{i}": np.asarray(point_data[k])
                                            for i, k in enumerate(self._data_keys)})  # fmt: skip
        ev = np.asarray(edges, dtype=ID)
        E = len(ev)
        full = np.full(E, -1, dtype=ID)
        self._edges = Store(ev=ev, eparent=full, ekid0=full.copy(), epts=full.copy(),
                            eown=np.full((E, 2), -1, dtype=ID))  # fmt: skip
        z = np.zeros(0, dtype=ID)
        z3 = np.zeros((0, 3), dtype=ID)
        self._nodes = Store(tri=z3, longest=np.zeros(0, np.uint8), cedge=z3,
                            flipped=np.zeros(0, bool), parent=z, level=np.zeros(0, np.int16),
                            root=z, kid0=z)  # fmt: skip
        # room to grow (memory is committed only when written): refining 10% of a mesh
        # (and its closure) makes 1.6 (bisect) to 2 (trisect) times the nodes, 2 to 2.7
        # times the edges, 2.1 to 3.2 times the points; so it appends without copying
        self._nodes.reserve(3 * m + 16)
        self._edges.reserve(3 * E + 16)
        self._points.reserve(4 * len(pts) + 16)
        first = self._nodes.extend(m)
        self.tri[first:] = triangles
        self.parent[first:] = -1
        self.level[first:] = 0
        self.root[first:] = np.arange(m)
        self.kid0[first:] = -1
        self._label(first, np.asarray(tri_edges, ID))

    def __getattr__(self, name: str) -> np.ndarray:
        for store in ("_nodes", "_edges"):
            st = self.__dict__.get(store)
            if st is not None and name in st._a:
                return getattr(st, name)
        raise AttributeError(name)

    @property
    def points(self) -> np.ndarray:
        return self._points.points

    @property
    def point_data(self) -> dict[str, np.ndarray]:
        return {k: getattr(self._points, f"d{i}") for i, k in enumerate(self._data_keys)}

    @property
    def n_nodes(self) -> int:
        return self._nodes.n

    @property
    def n_edges(self) -> int:
        return self._edges.n

    @property
    def node_capacity(self) -> int:
        return self._nodes.capacity

    @property
    def edge_capacity(self) -> int:
        return self._edges.capacity

    # -- growth ----------------------------------------------------------------------
    def checkpoint(self) -> tuple[int, int, int]:
        """Nodes, edges and points now: :meth:`rollback` returns to them."""
        return self._nodes.n, self._edges.n, self._points.n

    def rollback(self, mark: tuple[int, int, int]) -> None:
        """Undo the growth since :meth:`checkpoint` ``mark``: drop the nodes, edges and
        points made since, and the links to them of the older rows (the only older
        fields growth writes: ``kid0``, ``ekid0``, ``epts``, ``eown``, each from ``-1``)."""
        n_nodes, n_edges, n_points = mark
        kid0 = self.kid0[:n_nodes]
        kid0[kid0 >= n_nodes] = -1
        for name, limit in (("ekid0", n_edges), ("epts", n_points), ("eown", n_nodes)):
            a = getattr(self, name)[:n_edges]
            a[a >= limit] = -1
        self._nodes.truncate(n_nodes)
        self._edges.truncate(n_edges)
        self._points.truncate(n_points)

    def _label(self, first: int, local_edges: np.ndarray, own: bool = True) -> None:
        """Longest local edge ``longest``, canonical edges ``cedge`` and ``flipped`` of the
        nodes from ``first`` on, whose ``tri`` is written, from their local edges (``i ->
        i+1``); written in place, in blocks of :data:`BLOCK` nodes. ``own=False``: the
        caller records the edges' owners."""
        for a in range(0, len(local_edges), BLOCK):
            self._label_block(first + a, local_edges[a : a + BLOCK])
        if own:
            k = len(local_edges)
            self._own(local_edges.reshape(-1), np.repeat(np.arange(first, first + k), 3))

    def _label_block(self, first: int, local_edges: np.ndarray) -> None:
        k = len(local_edges)
        tri = self.tri[first : first + k]
        xyz = np.take(self.points, tri, axis=0)  # local edge i: vertex i to vertex i + 1
        sq = squared_lengths(np.take(xyz, [1, 2, 0], axis=1) - xyz)
        del xyz
        ev = self.ev

        def keys(rows: np.ndarray) -> np.ndarray:
            e = take_rows(ev, local_edges[rows]).astype(np.int64)
            return e[..., 0] * _BIG + e[..., 1]

        longest, keep = canonical_from_comparisons(pairwise_longer(sq, keys))
        del sq
        self.longest[first : first + k] = longest
        at_l = np.arange(0, 3 * k, 3)  # flat positions: no (r, 3) fancy indexing
        at_l += longest
        at_n = at_l + np.take(_TO_NEXT, longest)
        at_p = at_l + np.take(_TO_PREV, longest)
        ef = local_edges.reshape(-1)
        cedge = self.cedge[first : first + k]
        e_n, e_p = np.take(ef, at_n), np.take(ef, at_p)
        cedge[:, 0] = np.take(ef, at_l)
        cedge[:, 1] = np.where(keep, e_n, e_p)
        cedge[:, 2] = np.where(keep, e_p, e_n)
        np.logical_not(keep, out=self.flipped[first : first + k])

    def _own(self, e: np.ndarray, t: np.ndarray) -> None:
        """Record node ``t`` as having edge ``e`` (at most two nodes per edge)."""
        flat = self.eown.reshape(-1)  # (E, 2) row-major: owner 0 of e at 2e, owner 1 at 2e+1
        at0 = 2 * e.astype(np.int64)
        free = np.take(flat, at0) < 0
        flat[at0[free]] = t[free]
        lost = np.take(flat, at0) != t
        flat[at0[lost] + 1] = t[lost]

    def _add_edges(self, ev: np.ndarray, parent: np.ndarray | int) -> int:
        """Append edges ``ev (k, 2)`` (either end first) with parent edges ``parent``;
        returns the first new edge."""
        first = self._edges.extend(len(ev))
        out = self.ev[first:]
        np.minimum(ev[:, 0], ev[:, 1], out=out[:, 0])
        np.maximum(ev[:, 0], ev[:, 1], out=out[:, 1])
        self.eparent[first:] = parent
        for name in ("ekid0", "epts", "eown"):
            getattr(self, name)[first:] = -1
        return first

    def ensure_split(self, edges: np.ndarray) -> None:
        """Give edges that never were split their points and child edges."""
        e = unique_ids(edges[np.take(self.ekid0, edges) < 0], self.n_edges)
        for a in range(0, len(e), BLOCK):
            self._split(e[a : a + BLOCK])

    def _split(self, e: np.ndarray) -> None:
        n, k = self.n_div, len(e)
        evf = self.ev.reshape(-1)
        lo, hi = np.take(evf, 2 * e), np.take(evf, 2 * e + 1)
        p0 = self._points.extend((n - 1) * k)
        frac = np.arange(1, n) / n
        for key in self._points._a:  # edge points: lo + k / n (hi - lo), data alike
            val = getattr(self._points, key)
            a, b = take_rows(val, lo), take_rows(val, hi)
            add = val[p0:].reshape((k, n - 1) + a.shape[1:])
            add[:] = a[:, None] + frac.reshape((1, -1) + (1,) * (a.ndim - 1)) * (b - a)[:, None]
            del a, b
        # segment j joins point j and j + 1 of the chain lo, the edge's points, hi; all but
        # the last run from the lower id (new points have the highest ids, and lo < hi),
        # the last from hi to its new point
        first = self._edges.extend(n * k)
        kids = self.ev[first:].reshape(k, n, 2)
        new = p0 + (n - 1) * np.arange(k)
        kids[:, 0, 0] = lo
        kids[:, 1:, 0] = new[:, None] + np.arange(n - 1)  # segment j >= 1 from point j - 1
        kids[:, n - 1, 0] = hi
        kids[:, : n - 1, 1] = new[:, None] + np.arange(n - 1)
        kids[:, n - 1, 1] = new + (n - 2)
        self.eparent[first:].reshape(k, n)[:] = e[:, None]
        for name in ("ekid0", "epts", "eown"):
            getattr(self, name)[first:] = -1
        self.epts[e] = new
        self.ekid0[e] = first + n * np.arange(k)
        if self.on_split is not None:  # (before any child is labelled from the points)
            self.on_split(e, p0)

    # -- what the table nodes and child-edge codes are here --------------------------
    def canonical(self, nodes: np.ndarray) -> np.ndarray:
        """Canonical corners ``(A, B, C)`` of ``nodes``, ``(r, 3)``: ``AB`` the longest
        edge ``L``, ``(A, B, C) = (v[L], v[L+1], v[L+2])`` where not ``flipped``, else
        ``(v[L+1], v[L], v[L+2])``."""
        lng = np.take(self.longest, nodes).astype(np.intp)
        at_l = 3 * np.asarray(nodes, dtype=np.intp)
        at_l += lng
        at_n = at_l + np.take(_TO_NEXT, lng)
        tf = self.tri.reshape(-1)
        t_l, t_n = np.take(tf, at_l), np.take(tf, at_n)
        flip = np.take(self.flipped, nodes)
        out = np.empty((len(at_l), 3), dtype=ID)
        out[:, 0] = np.where(flip, t_n, t_l)
        out[:, 1] = np.where(flip, t_l, t_n)
        out[:, 2] = np.take(tf, at_l + np.take(_TO_PREV, lng))
        return out

    @property
    def abc(self) -> np.ndarray:
        """Canonical corners of every node ``(N, 3)`` (made from ``tri``, not kept)."""
        return self.canonical(np.arange(self.n_nodes))

    def corners(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`canonical`, ``cedge`` and :func:`tripart.refinement.ids.forward` of ``nodes``,
        gathered once for :meth:`pattern_nodes` and :meth:`edge_values`."""
        abc = self.canonical(nodes)
        return abc, take_rows(self.cedge, nodes), forward(abc)

    def pattern_nodes(self, table: Table, nodes: np.ndarray, rows=None) -> np.ndarray:
        """Point ids ``(r, p)`` of the table's nodes on ``nodes`` (edges already split).

        Edge point ``k`` (from the lower vertex id) of edge ``e`` is ``epts[e] + k - 1``;
        a node ``step`` lattice steps from its edge's first corner is ``k = step`` when
        the edge runs from its lower id, ``n_div - step`` when not. ``rows``:
        :meth:`corners` of ``nodes``, when known.
        """
        abc, ce, fwd = self.corners(nodes) if rows is None else rows
        out = np.empty((len(nodes), len(table.names)), dtype=ID)
        out[:, :3] = abc
        idx, edge, step = _edge_node_columns(table)
        if len(idx):
            k = np.where(fwd[:, edge], step, self.n_div - step)
            k += np.take(self.epts, ce[:, edge]) - 1
            out[:, idx] = k
        return out

    def edge_values(self, table: Table, nodes: np.ndarray, inner0: int, rows=None) -> np.ndarray:
        """Edge ids ``(r, 3 n_div + n_inner)`` in the columns :attr:`Table.child_edges` names.

        Segment ``s`` (from the first corner) of canonical edge ``e`` is child edge
        ``ekid0[e] + k`` with ``k`` from the lower vertex id (an edge the table does not
        split is its segment 0 itself); inner edge ``j`` of row ``i`` is
        ``inner0 + n_inner i + j``. ``rows``: :meth:`corners` of ``nodes``, when known.
        """
        n, q, r = self.n_div, table.n_inner, len(nodes)
        _, ce, fwd = self.corners(nodes) if rows is None else rows
        out = np.empty((r, 3 * n + q), dtype=ID)
        s = np.arange(n, dtype=ID)
        seg = np.where(fwd[:, :, None], s, n - 1 - s)
        seg += np.take(self.ekid0, ce)[:, :, None]
        out[:, : 3 * n] = seg.reshape(r, 3 * n)
        for e, div in enumerate(table.edge_divisions):
            if div == 1:
                out[:, e * n] = ce[:, e]
        out[:, 3 * n :] = inner0 + q * np.arange(r)[:, None] + np.arange(q)
        return out

    # -- children, through the one kernel ----------------------------------------------
    def children_vertices(self, tables: list[Table], choice: np.ndarray | None,
                          nodes: np.ndarray, out: np.ndarray, start: np.ndarray | None = None,
                          expected: int | None = None, ids: np.ndarray | None = None) -> int:
        """Write the children of ``nodes`` as point ids into ``out (N, 3)``, oriented like
        each node: :func:`tripart.partitions.kernel.apply_tables` with table ``tables[choice[i]]``
        for node ``i`` (``choice=None``: ``tables[0]`` for all), ``start`` and
        ``expected`` as there. ``ids``: the point ids are ``ids[forest point]``. Returns
        the rows written."""

        def values(k: int, rows) -> np.ndarray:
            pn = self.pattern_nodes(tables[k], nodes[rows])
            return (pn if ids is None else np.take(ids, pn)).astype(out.dtype, copy=False)

        return apply_tables(choice, [t.children for t in tables], self.flipped[nodes], values,
                            out, VERTEX_SWAP, start, expected)  # fmt: skip

    def make_children(self, nodes: np.ndarray) -> None:
        """Create the regular children of ``nodes`` (which have none yet), in blocks of
        about :data:`BLOCK` children."""
        step = max(1, BLOCK // self.regular.n_children)
        for a in range(0, len(nodes), step):
            self._make_children(nodes[a : a + step])

    def _make_children(self, nodes: np.ndarray) -> None:
        t = self.regular
        rows = self.corners(nodes)
        ce = rows[1]
        self.ensure_split(ce.ravel())
        r, c, q = len(nodes), t.n_children, t.n_inner
        pn = self.pattern_nodes(t, nodes, rows)
        inner0 = self._add_edges(pn[:, t.inner_edges].reshape(-1, 2), -1)
        flipped = np.take(self.flipped, nodes)
        first = self._nodes.extend(r * c)  # the children's rows, written in place
        apply_tables(None, [t.children], flipped, lambda k, rows: pn, self.tri[first:])
        del pn
        ledges = np.empty((r * c, 3), dtype=ID)
        vals = self.edge_values(t, nodes, inner0, rows)
        apply_tables(None, [t.child_edges], flipped, lambda k, rows: vals, ledges, EDGE_SWAP)
        for name, val in (("parent", nodes), ("level", np.take(self.level, nodes) + 1),
                          ("root", np.take(self.root, nodes))):  # fmt: skip
            getattr(self, name)[first:].reshape(r, c)[:] = val[:, None]
        self.kid0[first:] = -1
        self._label(first, ledges, own=False)
        del ledges
        kid0 = first + c * np.arange(r)
        self.kid0[nodes] = kid0
        # owners by the table, with no search: inner edge j of row i (edge inner0 + q i + j)
        # has two children of row i; a segment of a parent edge has one child of each of
        # the edge's two nodes, in the slot of its node
        seg_kid, inner_kids = _edge_owners(t)
        self.eown[inner0 : inner0 + r * q] = (kid0[:, None, None] + inner_kids).reshape(-1, 2)
        slot = np.take(self.eown.reshape(-1), 2 * ce.astype(np.int64)) != nodes[:, None]
        n = self.n_div
        at = 2 * vals[:, : 3 * n].astype(np.int64) + np.repeat(slot, n, axis=1)
        self.eown.reshape(-1)[at.ravel()] = (kid0[:, None] + seg_kid).ravel()
