"""The refinement forest behind :class:`tripart.AdaptiveMesh`: storage and growth.

Every triangle ever made by a regular refinement (``7t-le`` or ``4t-le``) is a
*node*; the input triangles are nodes ``0 .. m - 1``. Nodes and *edges* are
never deleted: coarsening only switches a node off, and refining it again
reuses its children. An edge is split at most once into ``n_div`` child edges
with ``n_div - 1`` points, at ``k / n_div`` from its lower vertex id; every
triangle on either side names those points alike, so the leaves conform.

The tables come from :func:`tripart.partitions.get_scheme` by name, and only
their ``weights`` and ``children`` are read (see :class:`Pattern`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import canonical_from_comparisons, pairwise_longer
from .partitions import get_scheme

#: (edge division, {split-edge code: scheme name}); bit 0 = AB, 1 = BC, 2 = CA
FAMILIES: dict[str, tuple[int, dict[int, str]]] = {
    "trisect": (3, {0b001: "3t-trisect", 0b011: "5t-trisect-se", 0b101: "5t-trisect-me",
                    0b111: "7t-le"}),
    "bisect": (2, {0b001: "le", 0b011: "3t-se", 0b101: "3t-le", 0b111: "4t-le"}),
}  # fmt: skip

_EDGE_CORNERS = ((0, 1), (1, 2), (2, 0))  # canonical edge k runs from corner k to corner k+1
_BIG = np.int64(1) << 31  # tie-break key lo * _BIG + hi (point ids stay below 2^31)


@dataclass(frozen=True, eq=False)
class Pattern:
    """A table read as index arithmetic.

    ``children (c, 3)`` node numbers; ``node_edge (p,)`` the canonical edge of
    each edge node (``-1`` for corners) and ``node_pos (p,)`` its position on
    that edge in units of ``1 / n_div`` from the edge's first corner;
    ``child_edges (c, 3)``: edge ``i`` (nodes ``i -> i+1``) of each child,
    coded ``k * n_div + s`` for segment ``s`` of canonical edge ``k`` (from
    its first corner), ``-1 - k`` for all of an unsplit edge ``k``, or
    ``3 * n_div + q`` for inner edge ``q``, whose node
    pairs are ``inner (q, 2)``.
    """

    name: str
    n_div: int
    children: np.ndarray
    node_edge: np.ndarray
    node_pos: np.ndarray
    child_edges: np.ndarray
    inner: np.ndarray

    @property
    def n_children(self) -> int:
        return len(self.children)

    @classmethod
    def build(cls, name: str, n_div: int) -> Pattern:
        table = get_scheme(name).tables[0]
        w = np.asarray(table.weights)
        node_edge = np.full(len(w), -1, dtype=np.int64)
        node_pos = np.zeros(len(w), dtype=np.int64)
        for j in range(3, len(w)):  # a few nodes: plain Python, at import
            (k,) = [k for k, (a, b) in enumerate(_EDGE_CORNERS) if w[j, a] + w[j, b] > 1 - 1e-12]
            node_edge[j], node_pos[j] = k, round(w[j, _EDGE_CORNERS[k][1]] * n_div)

        def on_edge(j: int, k: int) -> int | None:  # position of node j on edge k, or None
            a, b = _EDGE_CORNERS[k]
            if j == a:
                return 0
            if j == b:
                return n_div
            return int(node_pos[j]) if node_edge[j] == k else None

        children = np.asarray(table.children, dtype=np.int64)
        codes = np.empty(children.shape, dtype=np.int64)
        inner: list[tuple[int, int]] = []
        for c, tri in enumerate(children.tolist()):
            for i in range(3):
                u, v = tri[i], tri[(i + 1) % 3]
                for k in range(3):
                    pu, pv = on_edge(u, k), on_edge(v, k)
                    if pu is not None and pv is not None:
                        # a whole unsplit edge (partial patterns only): -1 - k
                        whole = abs(pu - pv) == n_div
                        codes[c, i] = -1 - k if whole else k * n_div + min(pu, pv)
                        break
                else:
                    key = (min(u, v), max(u, v))
                    if key not in inner:
                        inner.append(key)
                    codes[c, i] = 3 * n_div + inner.index(key)
        inner_arr = np.array(inner, dtype=np.int64).reshape(-1, 2)
        return cls(name, n_div, children, node_edge, node_pos, codes, inner_arr)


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


def family_patterns(family: str) -> tuple[int, dict[int, Pattern]]:
    """Edge division and ``{code: Pattern}`` of a family (``"trisect"`` or ``"bisect"``)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown family {family!r}; use one of: {', '.join(FAMILIES)}")
    n_div, names = FAMILIES[family]
    return n_div, {code: Pattern.build(name, n_div) for code, name in names.items()}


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

    def append(self, **blocks) -> int:
        """Append rows (every array gets ``k`` rows); returns the first new row."""
        k = len(next(iter(blocks.values())))
        first = self.n
        if first + k > self.capacity:
            cap = max(2 * self.capacity, (3 * (first + k)) // 2, 16)
            for name, a in self._a.items():
                grown = np.empty((cap,) + a.shape[1:], dtype=a.dtype)
                grown[:first] = a[:first]
                self._a[name] = grown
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
        d = pts[ev[:, 1]] - pts[ev[:, 0]]
        full = np.full(E, -1, dtype=np.int64)
        self._edges = Store(
            ev=ev, esq=np.einsum("ij,ij->i", d, d), eparent=full, ekid0=full.copy(),
            epts=full.copy(), eown=np.full((E, 2), -1),
        )  # fmt: skip
        z = np.zeros(0, dtype=np.int64)
        z3 = np.zeros((0, 3), dtype=np.int64)
        self._nodes = Store(tri=z3, abc=z3, cedge=z3, flipped=np.zeros(0, bool), parent=z,
                            level=z, root=z, kid0=z)  # fmt: skip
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
    def _add_nodes(self, tri, local_edges, parent, level, root) -> None:
        """Append nodes with oriented vertices ``tri`` and local edges (``i -> i+1``)."""
        sq = self.esq[local_edges]
        ev = self.ev

        def keys(rows: np.ndarray) -> np.ndarray:
            e = ev[local_edges[rows]]
            return e[..., 0] * _BIG + e[..., 1]

        longest, keep = canonical_from_comparisons(pairwise_longer(sq, keys))
        nxt, prv = (longest + 1) % 3, (longest + 2) % 3
        r = np.arange(len(tri))
        abc = np.stack([np.where(keep, tri[r, longest], tri[r, nxt]),
                        np.where(keep, tri[r, nxt], tri[r, longest]), tri[r, prv]], axis=1)
        cedge = np.stack([local_edges[r, longest], np.where(keep, local_edges[r, nxt],
                          local_edges[r, prv]), np.where(keep, local_edges[r, prv],
                          local_edges[r, nxt])], axis=1)  # fmt: skip
        first = self._nodes.append(tri=tri, abc=abc, cedge=cedge, flipped=~keep, parent=parent,
                                   level=level, root=root, kid0=-1 * np.ones(len(tri), np.int64))
        ids = np.repeat(np.arange(first, first + len(tri)), 3)
        self._own(local_edges.ravel(), ids)

    def _own(self, e: np.ndarray, t: np.ndarray) -> None:
        """Record node ``t`` as having edge ``e`` (at most two nodes per edge)."""
        eown = self.eown
        own0 = eown[:, 0]
        free = own0[e] < 0
        own0[e[free]] = t[free]
        lost = own0[e] != t
        eown[e[lost], 1] = t[lost]

    def _add_edges(self, ev: np.ndarray, parent: np.ndarray) -> int:
        a, b = ev[:, 0], ev[:, 1]
        ev = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
        pts = self.points
        d = pts[ev[:, 1]] - pts[ev[:, 0]]
        n = len(ev)
        m1 = np.full(n, -1, dtype=np.int64)
        return self._edges.append(ev=ev, esq=np.einsum("ij,ij->i", d, d), eparent=parent,
                                  ekid0=m1, epts=m1, eown=np.full((n, 2), -1))  # fmt: skip

    def ensure_split(self, edges: np.ndarray) -> None:
        """Give edges that never were split their points and child edges."""
        e = unique_ids(edges[self.ekid0[edges] < 0], self.n_edges)
        if e.size == 0:
            return
        n = self.n_div
        lo, hi = self.ev[e, 0], self.ev[e, 1]
        p0 = len(self.points)
        frac = np.arange(1, n) / n
        new = {}
        for key in self._points._a:  # edge points: lo + k / n (hi - lo), data alike
            val = getattr(self._points, key)
            a, b = val[lo], val[hi]
            add = a[:, None] + frac.reshape((1, -1) + (1,) * (a.ndim - 1)) * (b - a)[:, None]
            new[key] = add.reshape((-1,) + a.shape[1:])
        self._points.append(**new)
        chain = np.empty((len(e), n + 1), dtype=np.int64)
        chain[:, 0], chain[:, -1] = lo, hi
        chain[:, 1:-1] = p0 + (n - 1) * np.arange(len(e))[:, None] + np.arange(n - 1)
        kids = np.stack([chain[:, :-1], chain[:, 1:]], axis=2).reshape(-1, 2)
        first = self._add_edges(kids, np.repeat(e, n))
        self.epts[e] = p0 + (n - 1) * np.arange(len(e))
        self.ekid0[e] = first + n * np.arange(len(e))

    # -- index arithmetic ------------------------------------------------------------
    def pattern_nodes(self, pat: Pattern, nodes: np.ndarray) -> np.ndarray:
        """Point ids ``(r, p)`` of the pattern's nodes on ``nodes`` (edges already split)."""
        abc, cedge, n = self.abc[nodes], self.cedge[nodes], self.n_div
        out = np.empty((len(nodes), len(pat.node_edge)), dtype=np.int64)
        out[:, :3] = abc
        used = sorted({int(k) for k in pat.node_edge[3:]})
        # per split edge: its first point, and whether it runs from its lower id
        base, fwd = {}, {}
        for k in used:
            e = cedge[:, k]
            fwd[k] = abc[:, _EDGE_CORNERS[k][0]] == self.ev[e, 0]
            base[k] = self.epts[e] - 1
        for j in range(3, len(pat.node_edge)):  # a few columns
            k, pos = int(pat.node_edge[j]), int(pat.node_pos[j])
            out[:, j] = base[k] + np.where(fwd[k], pos, n - pos)
        return out

    def children_vertices(self, pat: Pattern, nodes: np.ndarray) -> np.ndarray:
        """Children ``(r, c, 3)`` as point ids, with the orientation of each node."""
        kids = self.pattern_nodes(pat, nodes)[:, pat.children]
        f = self.flipped[nodes]
        kids[f] = kids[f][:, :, [0, 2, 1]]
        return kids

    def make_children(self, nodes: np.ndarray) -> None:
        """Create the regular children of ``nodes`` (which have none yet)."""
        if nodes.size == 0:
            return
        pat, n = self.regular, self.n_div
        self.ensure_split(self.cedge[nodes].ravel())
        r, c = len(nodes), pat.n_children
        pn = self.pattern_nodes(pat, nodes)
        q = len(pat.inner)
        inner0 = self._add_edges(pn[:, pat.inner].reshape(-1, 2), np.full(r * q, -1))
        code = pat.child_edges  # (c, 3)
        ledges = np.empty((r, c, 3), dtype=np.int64)
        sub = code < 3 * n
        k, s = code // n, code % n
        cedge, abc, ev, ekid0 = self.cedge[nodes], self.abc[nodes], self.ev, self.ekid0
        fwd = [abc[:, _EDGE_CORNERS[j][0]] == ev[cedge[:, j], 0] for j in range(3)]
        kid = [ekid0[cedge[:, j]] for j in range(3)]
        for ci in range(c):  # a few children: columns of index arithmetic
            for i in range(3):
                if sub[ci, i]:
                    j, sj = k[ci, i], s[ci, i]
                    ledges[:, ci, i] = kid[j] + np.where(fwd[j], sj, n - 1 - sj)
                else:
                    ledges[:, ci, i] = inner0 + q * np.arange(r) + (code[ci, i] - 3 * n)
        tri = pn[:, pat.children]
        f = self.flipped[nodes]
        tri[f] = tri[f][:, :, [0, 2, 1]]  # (n0, n2, n1): its edges are table edges 2, 1, 0
        ledges[f] = ledges[f][:, :, [2, 1, 0]]
        first_kid = self.n_nodes
        self._add_nodes(
            tri.reshape(-1, 3), ledges.reshape(-1, 3), np.repeat(nodes, c),
            np.repeat(self.level[nodes] + 1, c), np.repeat(self.root[nodes], c),
        )  # fmt: skip
        self.kid0[nodes] = first_kid + c * np.arange(r)
