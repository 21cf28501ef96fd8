"""The red-green closure of a regular tree, and the leaf mesh it gives (:doc:`/design/local`).

A :class:`State` switches forest nodes on and off: ``refined`` nodes are cut by
the regular pattern (``7t-le`` / ``4t-le``), ``active`` nodes are the roots and
the children of refined nodes, ``esplit`` flags the edges that carry points.
:func:`close` makes a state conforming, in waves of array operations over the
*frontier* (the nodes next to edges split in the wave before):

* a regular leaf with any edge split must have its longest edge ``AB`` split;
* a regular leaf whose three edges are split, or one of whose edges has a split
  child edge (a neighbour two levels finer), is refined regularly instead.

The other leaves with split edges are cut by a partial pattern (the *closure*
or green triangles), which is never refined: refining near it refines its
parent node regularly. The least such state above the given one is unique, so
the result does not depend on the order of the waves.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .forest import Forest, take_rows, unique_ids
from ...core.mesh import TriMesh
from ...partitions.kernel import EDGE_SWAP, apply_tables

_EMPTY = np.zeros(0, dtype=np.int64)


@dataclass(eq=False)
class State:
    """On/off flags over a forest; :meth:`grow` pads them when the forest grows.

    ``eflag`` (uint8) is ``esplit`` in bit 0 and, in bit 1, whether a child edge
    is split (kept with ``esplit`` by :func:`close` and :func:`reset_split`, so the
    closure reads one byte per edge).
    """

    refined: np.ndarray
    active: np.ndarray
    esplit: np.ndarray
    eflag: np.ndarray

    @classmethod
    def initial(cls, forest: Forest, m: int) -> State:
        n, e = forest.node_capacity, forest.edge_capacity
        active = np.zeros(n, dtype=bool)
        active[:m] = True
        return cls(np.zeros(n, dtype=bool), active, np.zeros(e, dtype=bool),
                   np.zeros(e, dtype=np.uint8))  # fmt: skip

    def copy(self, forest: Forest | None = None) -> State:
        """A copy; with ``forest``, only its nodes' and edges' flags are copied (the room
        beyond is zeros, in memory that is committed only when written)."""
        if forest is None:
            return State(self.refined.copy(), self.active.copy(), self.esplit.copy(),
                         self.eflag.copy())  # fmt: skip

        def part(a: np.ndarray, k: int, room: int) -> np.ndarray:
            out = np.zeros(max(len(a), room), a.dtype)
            k = min(k, len(a))
            out[:k] = a[:k]
            return out

        n, e = forest.n_nodes, forest.n_edges
        cn, ce = forest.node_capacity, forest.edge_capacity
        return State(part(self.refined, n, cn), part(self.active, n, cn),
                     part(self.esplit, e, ce), part(self.eflag, e, ce))  # fmt: skip

    def grow(self, forest: Forest) -> None:
        """Pad to the forest's capacity (so this reallocates only when the forest does)."""
        n, e = forest.node_capacity, forest.edge_capacity
        if len(self.refined) < n:
            pad = np.zeros(n - len(self.refined), dtype=bool)
            self.refined = np.concatenate([self.refined, pad])
            self.active = np.concatenate([self.active, pad])
        if len(self.esplit) < e:
            pad = np.zeros(e - len(self.esplit), dtype=bool)
            self.esplit = np.concatenate([self.esplit, pad])
            self.eflag = np.concatenate([self.eflag, pad.view(np.uint8)])


def close(
    forest: Forest,
    st: State,
    to_refine: np.ndarray = _EMPTY,
    split: np.ndarray = _EMPTY,
    check: np.ndarray = _EMPTY,
) -> tuple[int, int]:
    """Refine ``to_refine`` (active leaves), split ``split``, and close ``st`` in place.

    ``check``: leaves to look at in the first wave (besides the neighbours of
    the split edges). Returns ``(waves, regular refinements made)``.
    """
    f = forest
    c = f.regular.n_children
    waves = n_refined = 0
    while to_refine.size or split.size or check.size:
        waves += 1
        kids = _EMPTY
        if to_refine.size:
            to_refine = unique_ids(to_refine, f.n_nodes)
            f.make_children(to_refine[f.kid0[to_refine] < 0])
            st.grow(f)
            st.refined[to_refine] = True
            n_refined += len(to_refine)
            kids = (f.kid0[to_refine][:, None] + np.arange(c)).ravel()
            st.active[kids] = True
            split = np.concatenate([split, take_rows(f.cedge, to_refine).ravel()])
        if split.size:
            split = unique_ids(split[~np.take(st.esplit, split)], f.n_edges)
            f.ensure_split(split)
            st.grow(f)
            st.esplit[split] = True
            st.eflag[split] |= 1
        par = np.take(f.eparent, split)
        par = par[par >= 0]
        st.eflag[par] |= 2
        own = f.eown
        cand = np.concatenate([check, kids, take_rows(own, split).ravel(),
                               take_rows(own, par).ravel()])  # fmt: skip
        cand = unique_ids(cand[cand >= 0], f.n_nodes)
        cand = cand[np.take(st.active, cand) & ~np.take(st.refined, cand)]
        ce = take_rows(f.cedge, cand)
        code = np.zeros(len(cand), dtype=np.uint8)
        forced = np.zeros(len(cand), dtype=np.uint8)
        for col in range(3):  # column by column: no (m, 3) reductions
            flag = np.take(st.eflag, ce[:, col])
            code |= (flag & 1) << col
            forced |= flag  # bit 1: a neighbour two levels finer
        full = (code == 7) | (forced >= 2)
        to_refine = cand[full]
        split = ce[~full & (code != 0) & (code % 2 == 0), 0]
        check = _EMPTY
    return waves, n_refined


def reset_split(forest: Forest, st: State) -> np.ndarray:
    """Clear ``esplit`` and return the edges of the refined nodes (to close from scratch)."""
    st.esplit[: forest.n_edges] = False  # none is set beyond the forest's edges
    st.eflag[: forest.n_edges] = 0
    return forest.cedge[np.flatnonzero(st.refined[: forest.n_nodes])].ravel()


@dataclass(frozen=True, eq=False)
class Leaves:
    """The leaf mesh of a closed state.

    ``node (m,)``: the forest node of each leaf (for closure triangles, the
    node they cut); ``green (m,)`` (int8): ``-1`` for regular leaves, else the
    child number in the partial pattern; ``tri (m, 3)`` the leaf mesh's
    triangles (int64, in its point numbers: the :class:`TriMesh` array itself);
    :attr:`gid` the forest points in use (increasing; the input points always) of
    the forest's first ``n_points`` (``used``: those points, ``None`` for all of
    them), :attr:`local` their number in the leaf mesh (``-1`` elsewhere), so a
    triangle's forest points are ``gid[tri]``; ``active``, ``esplit``: the state's flags, for
    transfers later (its arrays: a state is never changed once its leaves are made,
    the next step works on a copy); ``cut``: the nodes cut by a partial pattern, in leaf
    order.
    """

    node: np.ndarray
    green: np.ndarray
    tri: np.ndarray
    used: np.ndarray | None
    n_points: int
    active: np.ndarray
    esplit: np.ndarray
    cut: np.ndarray = field(default_factory=lambda: _EMPTY)

    @property
    def every_point(self) -> bool:
        """Whether every forest point (of the first ``n_points``) is in the leaf mesh, in
        the same numbers (as after refinements only)."""
        return self.used is None

    @property
    def n_used(self) -> int:
        """Points of the leaf mesh."""
        return self.n_points if self.used is None else len(self.used)

    @cached_property
    def gid(self) -> np.ndarray:
        """The forest id of each point of the leaf mesh."""
        return np.arange(self.n_points) if self.used is None else self.used

    @cached_property
    def local(self) -> np.ndarray:
        """The number of each forest point in the leaf mesh (``-1`` where not used)."""
        if self.every_point:
            return np.arange(self.n_points)
        local = np.full(self.n_points, -1, dtype=np.int64)
        local[self.gid] = np.arange(len(self.gid))
        return local

    @property
    def order(self) -> np.ndarray:
        """The regular leaves in depth-first order (each cut node once)."""
        return self.node[self.green < 1]


def _expand(order: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Repeat ``order`` by ``counts``; also each copy's number and each group's start."""
    start = np.cumsum(counts) - counts
    rep = np.repeat(order, counts)
    offs = np.arange(len(rep)) - np.repeat(start, counts)
    return rep, offs, start


def _subtrees(f: Forest, st: State, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The regular leaves below each of ``nodes`` in depth-first order, concatenated, and
    how many each has: one pass per level, over these subtrees only."""
    c = f.regular.n_children
    order, group = nodes, np.arange(len(nodes))
    while True:
        r = np.take(st.refined, order)
        if not r.any():
            return order, np.bincount(group, minlength=len(nodes))
        counts = np.where(r, c, 1)
        out = np.repeat(order, counts)
        start = np.cumsum(counts) - counts
        rows = np.flatnonzero(r)
        out[start[rows, None] + np.arange(c)] = np.take(f.kid0, order[rows])[:, None] + np.arange(c)
        order, group = out, np.repeat(group, counts)


def _regular_leaves(f: Forest, st: State, order: np.ndarray, shrank: bool) -> np.ndarray:
    """The regular leaves of ``st`` in depth-first order, from ``order``, those of a state
    that ``st`` refines (coarsens, when ``shrank``) further: leaves that lost their
    parent's refinement are replaced by the ancestor that is a leaf now (the descendants of
    a node are contiguous, so their copies are too), refined leaves by their subtrees."""
    if shrank:
        x = order.copy()
        p = np.take(f.parent, x)
        move = np.flatnonzero(p >= 0)
        move = move[~np.take(st.refined, p[move])]
        while move.size:  # one step up per level at most
            x[move] = p[move]
            q = np.take(f.parent, x[move])
            up = q >= 0
            up[up] = ~np.take(st.refined, q[up])
            move = move[up]
            p[move] = q[up]
        keep = np.ones(len(x), dtype=bool)
        np.not_equal(x[1:], x[:-1], out=keep[1:])
        order = x[keep]
    rows = np.flatnonzero(np.take(st.refined, order))
    if rows.size == 0:
        return order
    sub, n_sub = _subtrees(f, st, order[rows])
    extra = n_sub - 1
    at = rows + (np.cumsum(extra) - extra)  # where each subtree starts
    pos = np.repeat(at - (np.cumsum(n_sub) - n_sub), n_sub) + np.arange(len(sub))
    out = np.empty(len(order) + len(sub) - len(rows), dtype=order.dtype)
    slot = np.ones(len(out), dtype=bool)
    slot[pos] = False
    keep = np.ones(len(order), dtype=bool)
    keep[rows] = False
    out[slot] = order[keep]
    out[pos] = sub
    return out


#: leaves per block when their triangles are gathered and renumbered (cache-sized work
#: arrays, which the allocator hands out again instead of fresh memory)
_BLOCK = 1 << 15


def leaves(forest: Forest, st: State, m0: int, n0: int,
           prev: tuple[Leaves, State] | None = None) -> Leaves:  # fmt: skip
    """Leaves in depth-first order: the descendants of each node contiguous, roots in order.

    ``prev``: the leaves of a state that ``st`` only refines or only coarsens, and that
    state; the walk then starts from its leaves (work near the changes only), else from
    the roots.
    """
    f = forest
    if prev is None:
        order = _regular_leaves(f, st, np.arange(m0, dtype=f.tri.dtype), False)
    else:
        before, old = prev
        k = min(len(old.refined), len(st.refined), f.n_nodes)
        shrank = bool(np.any(old.refined[:k] & ~st.refined[:k]))
        order = _regular_leaves(f, st, before.order, shrank)
    flags = st.esplit.view(np.uint8)
    code = np.empty(len(order), dtype=np.uint8)  # split edges AB, BC, CA as bits 0, 1, 2
    for a in range(0, len(order), _BLOCK):
        s = np.take(flags, take_rows(f.cedge, order[a : a + _BLOCK]))
        out = code[a : a + _BLOCK]
        np.left_shift(s[:, 2], 2, out=out)
        out |= s[:, 0]
        out |= s[:, 1] << 1
    invalid = np.zeros(8, dtype=bool)
    invalid[[2, 4, 6, 7]] = True  # AB not split, or all three (refined instead)
    if np.take(invalid, code).any():  # pragma: no cover
        raise AssertionError("the closure left a leaf without a valid pattern")
    partial = sorted(k for k in f.patterns if k != 7)
    tables = [f.patterns[k] for k in partial]
    n_kids = np.ones(8, dtype=np.int64)
    n_kids[partial] = [t.n_children for t in tables]
    sizes = sorted({t.n_children for t in tables})
    which = np.zeros(8, dtype=np.int64)
    which[partial] = np.arange(len(partial))
    m = int(np.take(n_kids, code).sum()) if len(code) else 0
    n_pts = len(f.points)  # in use: the input's points and those of split edges
    p0 = np.take(f.epts, np.flatnonzero(st.esplit[: f.n_edges]))
    if n0 + (f.n_div - 1) * len(p0) == n_pts:  # every point (as after refinements only):
        gid = local = None  # the same numbers
    else:
        used = np.zeros(n_pts, dtype=bool)
        used[:n0] = True
        for k in range(f.n_div - 1):
            used[p0 + k] = True
        gid = np.flatnonzero(used)
        del used
        local = np.full(n_pts, -1, dtype=np.int64)
        local[gid] = np.arange(len(gid))
    del p0
    node = np.empty(m, dtype=order.dtype)
    green = np.full(m, -1, dtype=np.int8)  # regular leaves -1, else the child number
    tri = np.empty((m, 3), dtype=np.int64)  # the leaf mesh's triangles, in its numbers
    rows_of = _rows(tri)
    first = 0
    for a in range(0, len(order), _BLOCK):  # blocks of leaves: small work arrays
        o, c = order[a : a + _BLOCK], code[a : a + _BLOCK]
        counts = np.take(n_kids, c)
        start = np.cumsum(counts)
        start -= counts - first
        first = int(start[-1] + counts[-1])
        plain = np.flatnonzero(c == 0)  # regular leaves: one row each
        node[start[plain]] = o[plain]
        plain_tri = take_rows(f.tri, o[plain])
        if local is None:
            rows_of[start[plain]] = _rows(plain_tri.astype(np.int64))
        else:
            rows_of[start[plain]] = _rows(np.take(local, plain_tri))
        cut = np.flatnonzero(c)  # the green triangles: their pattern, by the one kernel
        cc = counts[cut]
        for n in sizes:  # the partial patterns' child counts
            r = cut[cc == n]
            if r.size == 0:
                continue
            at = start[r, None] + np.arange(n)
            node[at] = o[r, None]
            green[at] = np.arange(n, dtype=np.int8)
        f.children_vertices(tables, np.take(which, c[cut]), o[cut], tri, start[cut],
                            int(counts[cut].sum()), ids=local)  # fmt: skip
    cut = order[code != 0]
    lv = Leaves(node, green, tri, gid, n_pts, st.active, st.esplit, cut)
    if local is not None:
        lv.__dict__["local"] = local  # made already: the cached property's value
    return lv


def leaf_topology(forest: Forest, lv: Leaves) -> tuple[np.ndarray, np.ndarray]:
    """The edges of a leaf mesh from the forest, with no sort: ``(edges (E, 2),
    triangle_edges (m, 3))`` in the leaf mesh's point numbers (``lv.local``), lower
    first; edge ``i`` of a triangle joins its vertices ``i`` and ``i + 1``.

    A regular leaf has its forest node's edges (local edge ``i`` is the canonical
    edge opposite vertex ``i + 2``); a closure triangle has the segments of its node's
    edges and the partial pattern's inner edges, through the one kernel as the
    forest's children are. The edges in use are then numbered in forest order.
    """
    f = forest
    m = len(lv.node)
    tri_e = np.empty((m, 3), dtype=np.int64)
    reg = np.flatnonzero(lv.green < 0)
    node = lv.node[reg]
    abc, ce = np.take(lv.local, f.canonical(node)), take_rows(f.cedge, node)
    tri = lv.tri[reg]
    for i in range(3):  # opposite C: AB (0), opposite A: BC (1), opposite B: CA (2)
        v = tri[:, (i + 2) % 3]
        col = np.where(v == abc[:, 2], 0, np.where(v == abc[:, 0], 1, 2))
        tri_e[reg, i] = np.take(ce.reshape(-1), 3 * np.arange(len(reg)) + col)
    first = np.flatnonzero(lv.green == 0)  # the first closure triangle of each cut node
    cut = lv.node[first]
    s = np.take(lv.esplit, take_rows(f.cedge, cut)).view(np.uint8)
    code = s[:, 0] | (s[:, 1] << 1) | (s[:, 2] << 2)
    partial = sorted(k for k in f.patterns if k != 7)
    tables = [f.patterns[k] for k in partial]
    which = np.zeros(8, dtype=np.int64)
    which[partial] = np.arange(len(partial))
    choice = np.take(which, code)
    count = np.bincount(choice, minlength=len(tables))
    q = np.array([t.n_inner for t in tables], dtype=np.int64)
    base = f.n_edges + np.cumsum(q * count) - q * count  # each table's block of inner edges
    pairs = np.empty((int((q * count).sum()), 2), dtype=np.int64)

    def values(k: int, rows) -> np.ndarray:
        t, nodes = tables[k], cut[rows]
        pn = f.pattern_nodes(t, nodes)[:, t.inner_edges].reshape(-1, 2)
        pairs[base[k] - f.n_edges : base[k] - f.n_edges + len(pn)] = pn
        return f.edge_values(t, nodes, int(base[k])).astype(np.int64)

    apply_tables(choice, [t.child_edges for t in tables], np.take(f.flipped, cut), values,
                 tri_e, EDGE_SWAP, first, m - len(reg))  # fmt: skip
    ev = np.concatenate([f.ev, np.sort(pairs, axis=1)])
    used = unique_ids(tri_e.ravel(), len(ev))
    number = np.full(len(ev), -1, dtype=np.int64)
    number[used] = np.arange(len(used))
    return np.take(lv.local, take_rows(ev, used)), np.take(number, tri_e)


def _rows(a: np.ndarray) -> np.ndarray:
    """Rows of a C-contiguous ``(m, k)`` integer array as ``m`` single items (fast row scatters)."""
    return a.view(np.dtype((np.void, a.itemsize * a.shape[1]))).reshape(-1)


def expand_lines(forest: Forest, esplit: np.ndarray, edge: np.ndarray, start: np.ndarray):
    """Cut line segments on forest ``edge`` (``-1``: not an edge) at every split edge.

    ``start``: the first point of each segment in the line's direction. Returns
    ``(edges, start, source)``: the leaf edges in the lines' order, the first
    point of each, and the index of the input segment it came from.
    """
    f, n = forest, forest.n_div
    src = np.arange(len(edge))
    while True:
        s = np.zeros(len(edge), dtype=bool)
        on = edge >= 0
        s[on] = esplit[edge[on]]
        if not s.any():
            return edge, start, src
        counts = np.where(s, n, 1)
        rep, offs, _ = _expand(np.arange(len(edge)), counts)
        sr = s[rep]
        e = np.where(sr, edge[rep], 0)
        fwd = start[rep] == f.ev[e, 0]
        j = np.where(fwd, offs, n - 1 - offs)  # child number, counted from the lower id
        first = np.where(fwd, j, j + 1)  # the child's first point along the line: chain[first]
        inner = f.epts[e] + first - 1
        pt = np.where(first == 0, f.ev[e, 0], np.where(first == n, f.ev[e, 1], inner))
        edge = np.where(sr, f.ekid0[e] + j, edge[rep])
        start, src = np.where(sr, pt, start[rep]), src[rep]


def line_edges(mesh: TriMesh) -> tuple[np.ndarray, np.ndarray]:
    """The input edge of every line of ``mesh`` (``-1``: not an edge, with a warning) and
    its first vertex."""
    lines = mesh.lines
    if len(lines) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    n = np.int64(max(mesh.n_points, 1))
    key = mesh.edges[:, 0] * n + mesh.edges[:, 1]
    lk = lines.min(axis=1) * n + lines.max(axis=1)
    eid = np.searchsorted(key, lk).clip(max=max(len(key) - 1, 0))
    found = key[eid] == lk if len(key) else np.zeros(len(lines), bool)
    if not found.all():
        warnings.warn(
            f"{int((~found).sum())} line cells are not edges of the triangles "
            f"(first: line {int(np.flatnonzero(~found)[0])}); they are kept unsplit",
            stacklevel=3,
        )
    return np.where(found, eid, -1), lines[:, 0].copy()
