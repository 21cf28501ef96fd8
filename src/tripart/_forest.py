"""The refinement forest behind :class:`tripart.AdaptiveMesh`: storage and growth.

Every triangle ever made by a regular refinement (``7t-le`` or ``4t-le``) is a
*node*; the input triangles are nodes ``0 .. m - 1``. Nodes and *edges* are
never deleted: coarsening only switches a node off, and refining it again
reuses its children. An edge is split at most once into ``n_div`` child edges
with ``n_div - 1`` points, at ``k / n_div`` from its lower vertex id; every
triangle on either side names those points alike, so the leaves conform.

The tables come from :func:`tripart.partitions.get_scheme` by name and carry
their topology (:mod:`tripart.tables`): which node lies on which canonical edge
at which lattice step, and what each child edge is. The children and their
edges are gathered, and their orientation restored, by the one kernel
(:func:`tripart.kernel.apply_tables`); this module only says what a table
node is here (a point id) and what a child-edge code is (an edge id).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from .geometry import canonical_from_comparisons, pairwise_longer
from .ids import forward
from .kernel import EDGE_SWAP, VERTEX_SWAP, apply_tables
from .partitions import get_scheme
from .tables import Table

#: (edge division, {split-edge code: scheme name}); bit 0 = AB, 1 = BC, 2 = CA
FAMILIES: dict[str, tuple[int, dict[int, str]]] = {
    "trisect": (3, {0b001: "3t-trisect", 0b011: "5t-trisect-se", 0b101: "5t-trisect-me",
                    0b111: "7t-le"}),
    "bisect": (2, {0b001: "le", 0b011: "3t-se", 0b101: "3t-le", 0b111: "4t-le"}),
}  # fmt: skip

_BIG = np.int64(1) << 31  # tie-break key lo * _BIG + hi (point ids stay below 2^31)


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
    tables = {code: get_scheme(name).tables[0] for code, name in names.items()}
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
    views taken before an :meth:`append` may be stale after it.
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
        """Room for ``capacity`` rows (never shrinks): appends up to it copy nothing."""
        if capacity > self.capacity:
            for name, a in self._a.items():
                grown = np.empty((capacity,) + a.shape[1:], dtype=a.dtype)
                grown[: self.n] = a[: self.n]
                self._a[name] = grown

    def append(self, **blocks) -> int:
        """Append rows (every array gets ``k`` rows); returns the first new row."""
        k = len(next(iter(blocks.values())))
        first = self.n
        if first + k > self.capacity:
            self.reserve(max(2 * self.capacity, (3 * (first + k)) // 2, 16))
        for name, a in self._a.items():
            a[first : first + k] = blocks[name]
        self.n = first + k
        return first


class Forest:
    """Nodes, edges and points of a refinement forest (structure only, no on/off state).

    Node arrays: ``tri (N, 3)`` oriented vertices, ``abc (N, 3)`` canonical
    corners, ``cedge (N, 3)`` edges ``AB, BC, CA``, ``flipped``, ``parent``,
    ``level``, ``root``, ``kid0`` (first child or ``-1``). Edge arrays:
    ``ev (E, 2)`` (lower id first), ``esq``, ``eparent``, ``ekid0``, ``epts``
    (first edge point or ``-1``), ``eown (E, 2)`` the nodes that have the edge.
    """

    def __init__(self, points: np.ndarray, triangles: np.ndarray, edges: np.ndarray,
                 tri_edges: np.ndarray, point_data: dict, family: str):  # fmt: skip
        self.n_div, self.patterns = family_patterns(family)
        self.regular = self.patterns[0b111]
        m = len(triangles)
        pts = np.asarray(points, dtype=np.float64)
        self._data_keys = list(point_data)
        self._points = Store(points=pts, **{f"d{i}": np.asarray(point_data[k])
                                            for i, k in enumerate(self._data_keys)})  # fmt: skip
        ev = np.asarray(edges, dtype=np.int64)
        E = len(ev)
        d = take_rows(pts, ev[:, 1]) - take_rows(pts, ev[:, 0])
        full = np.full(E, -1, dtype=np.int64)
        self._edges = Store(
            ev=ev, esq=squared_lengths(d), eparent=full, ekid0=full.copy(),
            epts=full.copy(), eown=np.full((E, 2), -1),
        )  # fmt: skip
        z = np.zeros(0, dtype=np.int64)
        z3 = np.zeros((0, 3), dtype=np.int64)
        self._nodes = Store(tri=z3, abc=z3, cedge=z3, flipped=np.zeros(0, bool), parent=z,
                            level=z, root=z, kid0=z)  # fmt: skip
        # room to grow (memory is committed only when written): refining 10% of a mesh
        # (and its closure) makes 1.6 (bisect) to 2 (trisect) times the nodes, 2 to 2.7
        # times the edges, 2.1 to 3.2 times the points; so it appends without copying
        self._nodes.reserve(3 * m + 16)
        self._edges.reserve(3 * E + 16)
        self._points.reserve(4 * len(pts) + 16)
        self._add_nodes(np.asarray(triangles, np.int64), np.asarray(tri_edges, np.int64),
                        np.full(m, -1), np.zeros(m, np.int64), np.arange(m))  # fmt: skip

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
    def _add_nodes(self, tri, local_edges, parent, level, root, own: bool = True) -> int:
        """Append nodes with oriented vertices ``tri`` and local edges (``i -> i+1``);
        returns the first new node. ``own=False``: the caller records the edges' owners."""
        sq = np.take(self.esq, local_edges)
        ev = self.ev

        def keys(rows: np.ndarray) -> np.ndarray:
            e = take_rows(ev, local_edges[rows])
            return e[..., 0] * _BIG + e[..., 1]

        longest, keep = canonical_from_comparisons(pairwise_longer(sq, keys))
        r3 = 3 * np.arange(len(tri))  # flat positions: no (r, 3) fancy indexing
        at_l = r3 + longest
        at_n = r3 + (longest + 1) % 3
        at_p = r3 + (longest + 2) % 3
        tf, ef = tri.reshape(-1), local_edges.reshape(-1)
        t_l, t_n = np.take(tf, at_l), np.take(tf, at_n)
        e_n, e_p = np.take(ef, at_n), np.take(ef, at_p)
        abc = np.stack([np.where(keep, t_l, t_n), np.where(keep, t_n, t_l), np.take(tf, at_p)],
                       axis=1)  # fmt: skip
        cedge = np.stack([np.take(ef, at_l), np.where(keep, e_n, e_p), np.where(keep, e_p, e_n)],
                         axis=1)  # fmt: skip
        first = self._nodes.append(tri=tri, abc=abc, cedge=cedge, flipped=~keep, parent=parent,
                                   level=level, root=root, kid0=np.int64(-1))
        if own:
            self._own(ef, np.repeat(np.arange(first, first + len(tri)), 3))
        return first

    def _own(self, e: np.ndarray, t: np.ndarray) -> None:
        """Record node ``t`` as having edge ``e`` (at most two nodes per edge)."""
        flat = self.eown.reshape(-1)  # (E, 2) row-major: owner 0 of e at 2e, owner 1 at 2e+1
        at0 = 2 * e
        free = np.take(flat, at0) < 0
        flat[at0[free]] = t[free]
        lost = np.take(flat, at0) != t
        flat[at0[lost] + 1] = t[lost]

    def _add_edges(self, ev: np.ndarray, parent: np.ndarray, esq: np.ndarray | None = None,
                   ordered: bool = False) -> int:  # fmt: skip
        """Append edges ``ev (k, 2)`` (``ordered``: lower id first already); ``esq``, their
        squared lengths, is computed from the points when not given."""
        if not ordered:
            a, b = ev[:, 0], ev[:, 1]
            ev = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
        if esq is None:
            pts = self.points
            esq = squared_lengths(take_rows(pts, ev[:, 1]) - take_rows(pts, ev[:, 0]))
        return self._edges.append(ev=ev, esq=esq, eparent=parent, ekid0=np.int64(-1),
                                  epts=np.int64(-1), eown=np.int64(-1))  # fmt: skip

    def ensure_split(self, edges: np.ndarray) -> None:
        """Give edges that never were split their points and child edges."""
        e = unique_ids(edges[np.take(self.ekid0, edges) < 0], self.n_edges)
        if e.size == 0:
            return
        n = self.n_div
        evf = self.ev.reshape(-1)
        lo, hi = np.take(evf, 2 * e), np.take(evf, 2 * e + 1)
        p0 = len(self.points)
        frac = np.arange(1, n) / n
        new = {}
        for key in self._points._a:  # edge points: lo + k / n (hi - lo), data alike
            val = getattr(self._points, key)
            a, b = take_rows(val, lo), take_rows(val, hi)
            add = a[:, None] + frac.reshape((1, -1) + (1,) * (a.ndim - 1)) * (b - a)[:, None]
            new[key] = add.reshape((-1,) + a.shape[1:])
            if key == "points":  # the segments along each edge: lo, its points, hi
                d = np.empty((len(e), n) + a.shape[1:])
                d[:, 0], d[:, -1] = add[:, 0] - a, b - add[:, -1]
                d[:, 1:-1] = add[:, 1:] - add[:, :-1]
        self._points.append(**new)
        chain = np.empty((len(e), n + 1), dtype=np.int64)
        chain[:, 0], chain[:, -1] = lo, hi
        chain[:, 1:-1] = p0 + (n - 1) * np.arange(len(e))[:, None] + np.arange(n - 1)
        # segment k joins chain[k] and chain[k + 1]; all but the last run from the lower id
        # (new points have the highest ids, and lo < hi), the last from new point to hi
        kids = np.empty((len(e), n, 2), dtype=np.int64)
        kids[:, :, 0], kids[:, :, 1] = chain[:, :-1], chain[:, 1:]
        kids[:, -1, 0], kids[:, -1, 1] = hi, chain[:, -2]
        esq = squared_lengths(d)  # the values a gather of the two points gives
        first = self._add_edges(kids.reshape(-1, 2), np.repeat(e, n), esq.reshape(-1), True)
        self.epts[e] = p0 + (n - 1) * np.arange(len(e))
        self.ekid0[e] = first + n * np.arange(len(e))

    # -- what the table nodes and child-edge codes are here --------------------------
    def corners(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``abc``, ``cedge`` and :func:`tripart.ids.forward` of ``nodes``, gathered once for
        :meth:`pattern_nodes` and :meth:`edge_values`."""
        abc = take_rows(self.abc, nodes)
        return abc, take_rows(self.cedge, nodes), forward(abc)

    def pattern_nodes(self, table: Table, nodes: np.ndarray, rows=None) -> np.ndarray:
        """Point ids ``(r, p)`` of the table's nodes on ``nodes`` (edges already split).

        Edge point ``k`` (from the lower vertex id) of edge ``e`` is ``epts[e] + k - 1``;
        a node ``step`` lattice steps from its edge's first corner is ``k = step`` when
        the edge runs from its lower id, ``n_div - step`` when not. ``rows``:
        :meth:`corners` of ``nodes``, when known.
        """
        abc, ce, fwd = self.corners(nodes) if rows is None else rows
        out = np.empty((len(nodes), len(table.names)), dtype=np.int64)
        out[:, :3] = abc
        idx, edge, step = _edge_node_columns(table)
        if len(idx):
            k = np.where(fwd[:, edge], step, self.n_div - step)
            out[:, idx] = np.take(self.epts, ce[:, edge]) - 1 + k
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
        out = np.empty((r, 3 * n + q), dtype=np.int64)
        s = np.arange(n)
        seg = np.where(fwd[:, :, None], s, n - 1 - s)
        out[:, : 3 * n] = (np.take(self.ekid0, ce)[:, :, None] + seg).reshape(r, 3 * n)
        for e, div in enumerate(table.edge_divisions):
            if div == 1:
                out[:, e * n] = ce[:, e]
        out[:, 3 * n :] = inner0 + q * np.arange(r)[:, None] + np.arange(q)
        return out

    # -- children, through the one kernel ----------------------------------------------
    def children_vertices(self, tables: list[Table], choice: np.ndarray | None,
                          nodes: np.ndarray, out: np.ndarray, start: np.ndarray | None = None,
                          expected: int | None = None) -> int:  # fmt: skip
        """Write the children of ``nodes`` as point ids into ``out (N, 3)``, oriented like
        each node: :func:`tripart.kernel.apply_tables` with table ``tables[choice[i]]``
        for node ``i`` (``choice=None``: ``tables[0]`` for all), ``start`` and
        ``expected`` as there. Returns the rows written."""
        return apply_tables(choice, [t.children for t in tables], self.flipped[nodes],
                            lambda k, rows: self.pattern_nodes(tables[k], nodes[rows]),
                            out, VERTEX_SWAP, start, expected)  # fmt: skip

    def make_children(self, nodes: np.ndarray) -> None:
        """Create the regular children of ``nodes`` (which have none yet)."""
        if nodes.size == 0:
            return
        t = self.regular
        rows = self.corners(nodes)
        ce = rows[1]
        self.ensure_split(ce.ravel())
        r, c, q = len(nodes), t.n_children, t.n_inner
        pn = self.pattern_nodes(t, nodes, rows)
        inner0 = self._add_edges(pn[:, t.inner_edges].reshape(-1, 2), np.full(r * q, -1))
        flipped = np.take(self.flipped, nodes)
        tri = np.empty((r * c, 3), dtype=np.int64)
        apply_tables(None, [t.children], flipped, lambda k, rows: pn, tri)
        ledges = np.empty((r * c, 3), dtype=np.int64)
        vals = self.edge_values(t, nodes, inner0, rows)
        apply_tables(None, [t.child_edges], flipped, lambda k, rows: vals, ledges, EDGE_SWAP)
        first = self._add_nodes(tri, ledges, np.repeat(nodes, c),
                                np.repeat(self.level[nodes] + 1, c),
                                np.repeat(self.root[nodes], c), own=False)  # fmt: skip
        self.kid0[nodes] = first + c * np.arange(r)
        # owners by the table, with no search: inner edge j of row i (edge inner0 + q i + j)
        # has two children of row i; a segment of a parent edge has one child of each of
        # the edge's two nodes, in the slot of its node
        seg_kid, inner_kids = _edge_owners(t)
        kid0 = first + c * np.arange(r)
        self.eown[inner0 : inner0 + r * q] = (kid0[:, None, None] + inner_kids).reshape(-1, 2)
        slot = np.take(self.eown.reshape(-1), 2 * ce) != nodes[:, None]  # (r, 3): 0 or 1
        n = self.n_div
        at = 2 * vals[:, : 3 * n] + np.repeat(slot, n, axis=1)
        self.eown.reshape(-1)[at.ravel()] = (kid0[:, None] + seg_kid).ravel()
