"""The rounds of longest-edge bisection of :func:`tripart.refine_local` on tetrahedra and
of :class:`tripart.AdaptiveMesh` (:doc:`/design/tetrahedra`).

:func:`bisect_rounds` bisects the targets of a round at their longest edges, then
every tetrahedron with a hanging point, until none has one. A round costs what it
changes, not the size of the mesh: every tetrahedron made is appended to growable
arrays (corners, parent, first child, root, midpoint) under a stable id and never
moved, a bisected one is only marked dead, and the tetrahedra on an edge are found
from the first holders of the edge down
(:class:`~tripart.refinement.tet_lookup._Incidence`). The mesh's row order (the
children of a tetrahedron contiguous where it was, first child first) is made once, at
the end (:meth:`TetRounds.leaf_order`), and so is the point data of the midpoints.
"""

from __future__ import annotations

import numpy as np

from ..partitions.kernel import apply_tables
from ..partitions.tets import TET_SWAP, get_tet_scheme, label_tets
from .tet_lookup import (
    _EI,
    _EJ,
    BASE,
    _distinct,
    _Grow,
    _Incidence,
    _key_order,
    _Midpoints,
    _pair_keys,
    _rows,
    _tet_edge_keys,
)

__all__ = ["MAX_ROUNDS", "TetRounds", "bisect_rounds"]
#: rounds after which the propagation is an internal error (it ends long before: each
#: round bisects longest edges only)
MAX_ROUNDS = 10_000
#: the two faces of ``A B C D`` that hold ``AB``, as labelled corners: ``ABC`` and ``ABD``
_AB_FACES = np.array([[0, 1, 2], [0, 1, 3]])

def _edge_lengths(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """``(m, 6)`` squared lengths of the local edges, the very floats of
    :attr:`~tripart.TetMesh.edge_squared_lengths` (the same products summed in the same
    order; a difference's sign does not change its square)."""
    x = _rows(points, tets)
    d = np.empty((len(tets), 6, 3), dtype=x.dtype)
    for e in range(6):  # the six edges, each a subtraction of two corner columns
        np.subtract(x[:, _EJ[e]], x[:, _EI[e]], out=d[:, e])
    d = d.reshape(-1, 3)
    return np.einsum("ij,ij->i", d, d).reshape(-1, 6)


def _midpoint_values(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """``v[lo] + (v[hi] - v[lo]) / 2``, the operations of
    :class:`~tripart.refinement.interpolation.Interpolation` at the midpoint of an edge."""
    lo_v = _rows(values, lo) if values.ndim == 2 else values[lo]
    d = (_rows(values, hi) if values.ndim == 2 else values[hi]) - lo_v
    val = d * 0.5
    val += lo_v
    return val


class TetRounds:
    """What :func:`bisect_rounds` made: every tetrahedron under a stable id (the input
    rows ``0 .. m - 1``, then two children per bisection, in the order made), and the
    rounds (the ids bisected in each).

    ``points``, ``point_data``, ``faces`` and ``face_parent`` are those of the result;
    :attr:`tets` and :attr:`parent` its tetrahedra in the row order of the mesh."""

    def __init__(self, m: int) -> None:
        self.m = m
        self.targets: list[np.ndarray] = []
        self.points = np.empty((0, 3))
        self.point_data: dict[str, np.ndarray] = {}
        self.faces = np.empty((0, 3), dtype=np.int64)
        self.face_parent = np.arange(0)
        self.n_rounds = 0
        empty = np.arange(0)
        self.cells, self.root, self.kid0, self.mid = np.empty((0, 4), np.int64), empty, empty, empty
        self.alive = np.empty(0, dtype=bool)
        #: the input's local edge keys, sorted (without ``split``)
        self.input_keys = empty
        self.order, self.tets, self.parent, self._first = empty, self.cells, empty, empty

    def leaf_order(self, alive: np.ndarray, kid0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The living ids in the mesh's row order, and the first row of every id's
        tetrahedra (children contiguous where their parent was): sizes from the last
        round back, then first rows from the first round on."""
        size = alive.astype(np.int64)
        for t in reversed(self.targets):
            size[t] = size[kid0[t]] + size[kid0[t] + 1]
        first = np.empty(len(size), dtype=np.int64)
        first[: self.m] = np.cumsum(size[: self.m]) - size[: self.m]
        for t in self.targets:
            first[kid0[t]] = first[t]
            first[kid0[t] + 1] = first[t] + size[kid0[t]]
        live = np.flatnonzero(alive)
        order = np.empty(len(live), dtype=np.int64)
        order[first[live]] = live
        return order, first

    def finish(self) -> None:
        """The tetrahedra in row order (:attr:`tets`, :attr:`parent`, :attr:`order`)."""
        self.order, self._first = self.leaf_order(self.alive, self.kid0)
        self.tets = _rows(self.cells, self.order)
        self.parent = self.root[self.order]

    def record(self, nodes, rows: np.ndarray) -> tuple[np.ndarray, int]:
        """Give the forest ``nodes`` (:class:`~tripart.refinement.adaptive.tet_nodes._Nodes`,
        whose leaves ``rows`` were the input rows) the bisections of the rounds, each
        round's in row order, numbered as bisecting them round by round would; returns
        the forest node of every row of the result and the number of bisections."""
        if not self.targets:
            return rows[self.order], 0
        kid0, depth = self.kid0, np.zeros(len(self.cells), dtype=np.int64)
        for t in self.targets:
            depth[kid0[t]] = depth[kid0[t] + 1] = depth[t] + 1
        par = np.concatenate([t[np.argsort(self._first[t])] for t in self.targets])
        kid = np.stack([kid0[par], kid0[par] + 1], axis=1).ravel()
        fid = np.empty(len(self.cells), dtype=np.int64)
        fid[: self.m] = rows
        fid[kid] = len(nodes.parent) + np.arange(len(kid))
        top = rows[self.root[kid]]  # the forest node of the input row each comes from
        nodes.extend(_rows(self.cells, kid), np.repeat(fid[par], 2), nodes.level[top] + depth[kid],
                     nodes.root[top])  # fmt: skip
        nodes.kid0[fid[par]], nodes.mid[fid[par]] = fid[kid[::2]], self.mid[par]
        return fid[self.order], len(par)


def _split_faces(faces: np.ndarray, cut: np.ndarray, mid: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Cut the tracked ``faces`` that a bisected tetrahedron cuts this round.

    ``cut (2k, 3)``: the faces ``ABC`` and ``ABD`` of every bisected tetrahedron,
    ``A B`` first; ``mid (2k,)``: the midpoint of their ``AB``. A face found among
    them is cut at that edge into ``(v0, M, v2), (M, v1, v2)`` (``v0 v1`` the cut
    edge, orientation kept); returns the new faces and the row each comes from.
    """
    if len(faces) == 0:
        return faces, np.arange(0)
    fid, cid = _triangle_ids(faces, cut)
    which = np.full(int(max(fid.max(), cid.max())) + 1, -1, dtype=np.int64)
    which[cid] = np.arange(len(cid))  # any of the tets holding a face: they agree
    hit = which[fid]
    counts = 1 + (hit >= 0)
    start = np.cumsum(counts) - counts
    out = np.empty((int(counts.sum()), 3), dtype=np.int64)
    keep = hit < 0
    out[start[keep]] = faces[keep]
    h = np.flatnonzero(~keep)
    f, j = faces[h], hit[h]
    third = cut[j, 2]
    at = np.argmax(f == third[:, None], axis=1)  # the vertex opposite the cut edge
    r = np.take_along_axis(f, (np.arange(3) + at[:, None] + 1) % 3, axis=1)  # a rotation
    m = mid[j]
    out[start[h]] = np.stack([r[:, 0], m, r[:, 2]], axis=1)
    out[start[h] + 1] = np.stack([m, r[:, 1], r[:, 2]], axis=1)
    return out, np.repeat(np.arange(len(faces)), counts)


def _triangle_ids(*groups: np.ndarray) -> list[np.ndarray]:
    """One integer per distinct vertex triple (orientation and order ignored), for each
    group of triangles ``(k, 3)``: equal ids are the same triangle."""
    rows = np.sort(np.concatenate(groups), axis=1)
    if len(rows) == 0:
        return [np.empty(0, dtype=np.int64) for _ in groups]
    _, inv = np.unique(rows, axis=0, return_inverse=True)
    inv = inv.ravel()
    cuts = np.cumsum([len(g) for g in groups])[:-1]
    return np.split(inv, cuts)


def _bisect(points: np.ndarray, cells: np.ndarray, split: np.ndarray | None, mids: _Midpoints,
            n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """Bisect ``cells (k, 4)`` at their longest edges (with ``split``, sorted edge keys:
    at their longest edge among those). Returns the children ``(2k, 4)`` (pairs), the
    labelled corners ``A B C D`` and the midpoint of each ``AB``, and the keys of the
    edges split for the first time (their midpoints ``n, n + 1, ...``, added to
    ``mids``)."""
    sq, keys = _edge_lengths(points, cells), _tet_edge_keys(cells)
    if split is not None:
        sq = np.where(np.isin(keys, split), sq, -1.0)
    perm, _, flipped = label_tets(sq, keys)
    abcd = np.take_along_axis(cells, perm, axis=1)
    ab = _pair_keys(abcd[:, 0], abcd[:, 1])
    mid = mids.find(ab)
    new = mid < 0
    a, b = abcd[new, 0], abcd[new, 1]
    order = _key_order(np.minimum(a, b), np.maximum(a, b))  # np.unique, by one sort of values
    sorted_ab = ab[new][order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = sorted_ab[1:] != sorted_ab[:-1]
    fresh, inv = sorted_ab[first], np.empty(len(order), dtype=np.int64)
    inv[order] = np.cumsum(first) - 1
    mid[new] = n + inv
    mids.add(fresh, n + np.arange(len(fresh)))
    k = len(cells)
    out = np.empty((2 * k, 4), dtype=np.int64)
    nodes = np.concatenate([abcd, mid[:, None]], axis=1)  # node 4 of the table: m(AB)
    table = get_tet_scheme("le").tables[0]
    apply_tables(None, [table.children], np.asarray(flipped), lambda _k, rows: nodes[rows],
                 out, TET_SWAP, 2 * np.arange(k), expected=2 * k)  # fmt: skip
    return out, abcd, mid, fresh


def _hanging(abcd: np.ndarray, mid: np.ndarray, again: np.ndarray, was: np.ndarray,
             fresh: np.ndarray, t: np.ndarray, kid: np.ndarray, mids: _Midpoints,
             used: np.ndarray, made: np.ndarray, start: np.ndarray, inc: _Incidence
             ) -> np.ndarray:  # fmt: skip
    """The tetrahedra with a hanging point after a round that bisected ``A B C D`` at
    ``M = mid``, the tetrahedra ``t``, making the children ``kid`` (pairs; ``again``: ``M`` was made before,
    ``was``: ``M`` was a corner before the round; ``fresh``: the keys of the edges
    split for the first time, sorted).

    A child holds three edges of its parent (``AC AD CD``, ``BC BD CD``) and three at
    ``M`` (``AM MC MD``, ``MB MC MD``): those at a point made in the round have no
    midpoint. The new edges go into the incidence. The tetrahedra not made in the
    round with a hanging point are those on an edge ``AB`` whose ``M`` was no corner
    before: where it was one, every tetrahedron on ``AB`` had a hanging point, so was a
    target of the round, bisected."""
    A, B, C, D = abcd.T
    old = mids.find(np.stack([_pair_keys(A, C), _pair_keys(A, D), _pair_keys(B, C),
                              _pair_keys(B, D), _pair_keys(C, D)], axis=1))  # fmt: skip
    x = np.stack([A, B, C, D], axis=1)
    lo, hi = np.minimum(x, mid[:, None]), np.maximum(x, mid[:, None])
    at_m = lo * BASE + hi  # AM MB MC MD
    on = old >= 0
    on[on] = used[old[on]]
    h = np.stack([on[:, [0, 1, 4]].any(axis=1), on[:, [2, 3, 4]].any(axis=1)], axis=1)
    if again.any():
        f = mids.find(at_m[again])
        on = f >= 0
        on[on] = used[f[on]]
        h[again] |= np.stack([on[:, [0, 2, 3]].any(axis=1), on[:, [1, 2, 3]].any(axis=1)], 1)
    ab = fresh  # the edges split in the round, and those whose old midpoint came back
    if (back := again & ~was).any():
        ab = _distinct(np.concatenate([fresh, _pair_keys(A[back], B[back])]))
    out = np.concatenate([kid[h.ravel()], inc.ids(ab, made, start, int(kid[0]))])
    inc.add(mid, t)  # (their children: ids from ``kid[0]`` on, none of those found)
    return out


def bisect_rounds(points, tets, target, mids, faces, point_data, on_faces=None, move=None,
                  split=None) -> TetRounds:  # fmt: skip
    """Bisect the ``target`` tetrahedra, then every tetrahedron with a hanging point,
    round after round, until the mesh conforms (the loop of
    :func:`~tripart.refinement.local_tets.refine_local_tets`).

    ``mids`` (:class:`_Midpoints`) holds the midpoint of every edge ever split; a
    midpoint found there is used again, and it is a hanging point only while one of
    the tetrahedra has it as a corner. ``on_faces(fstep, faces)``, when given, is told
    of each round's faces: the row of the previous round's faces each new row comes
    from, and the new rows. ``move(points, n_old, tets, parent, faces, face_parent) ->
    points``, when given, may move the round's new points (ids from ``n_old`` on) before
    the next round labels its tetrahedra (``tets`` the round's mesh in row order, the
    faces: those before the round's cut). ``split`` (sorted edge keys, the skeleton
    closure of :mod:`tripart.refinement.adaptive.tets_closure`): bisect every
    tetrahedron that holds one of these edges at the longest of them, round after round,
    instead. Returns the :class:`TetRounds`.

    Before a round no tetrahedron but the targets has a hanging point (the mesh
    conformed, or the targets were all of them), and a point only becomes a corner when
    its edge is bisected: so after the round a tetrahedron not made in it has one
    exactly when it holds an edge bisected in it (found by the incidence), and only the
    children need the whole search of their six edges.
    """
    res = TetRounds(len(tets))
    pts = _Grow(np.asarray(points))
    cells, root = _Grow(tets), _Grow(np.arange(len(tets)))
    kid0, mid_of = _Grow(np.full(len(tets), -1)), _Grow(np.full(len(tets), -1))
    alive = _Grow(np.ones(len(tets), dtype=bool))
    store = {"cells": cells, "kid0": kid0, "alive": alive}
    used = _Grow(np.zeros(len(points), dtype=bool), 0.5)  # the corners of the tets
    used.a[tets.ravel()] = True
    start = _Grow(used.a, 0.5)  # the corners of the input
    made = _Grow(np.zeros(len(points), dtype=bool), 0.5)  # the midpoints of the rounds
    inc = _Incidence(tets, store) if split is None else None  # the closure's need none
    blocks = []  # the new points of each round: first id, edge ends
    face_parent = np.arange(len(faces))
    t = np.flatnonzero(target)
    while len(t):
        if res.n_rounds == MAX_ROUNDS:
            raise RuntimeError(f"internal error: no conforming mesh after {MAX_ROUNDS} rounds")
        n_old = pts.n
        kids, abcd, mid, fresh = _bisect(pts.a, _rows(cells.a, t), split, mids, n_old)
        lo, hi = np.divmod(fresh, BASE)
        blocks.append((n_old, lo, hi))
        pts.append(_midpoint_values(pts.a, lo, hi))
        kid = cells.n + np.arange(len(kids))
        cells.append(kids)
        root.append(np.repeat(root.a[t], 2))
        kid0.append(np.full(len(kid), -1))
        mid_of.append(np.full(len(kid), -1))
        alive.append(np.ones(len(kid), dtype=bool))
        kid0.a[t], mid_of.a[t], alive.a[t] = kid[::2], mid, False
        res.targets.append(t)
        if move is not None:
            order, _ = res.leaf_order(alive.a, kid0.a)
            now = pts.a
            moved = move(now, n_old, cells.a[order], root.a[order], faces, face_parent)
            if moved is not now:
                now[:] = moved
        cut = abcd[:, _AB_FACES].reshape(-1, 3)
        faces, fstep = _split_faces(faces, cut, np.repeat(mid, 2))
        face_parent = face_parent[fstep]
        if on_faces is not None:
            on_faces(fstep, faces)
        res.n_rounds += 1
        if split is not None:
            t = kid[np.isin(_tet_edge_keys(kids), split).any(axis=1)]
            continue
        for grown in (used, made, start):
            grown.append(np.zeros(pts.n - grown.n, dtype=bool))
        made.a[mid] = True
        was = used.a[mid]  # M a corner before the round: every tet on AB was a target
        used.a[mid] = True
        assert inc is not None
        t = _hanging(abcd, mid, mid < n_old, was, fresh, t, kid, mids, used.a, made.a, start.a,
                     inc)  # fmt: skip
    res.cells, res.root, res.kid0, res.mid = cells.a, root.a, kid0.a, mid_of.a
    res.alive = alive.a
    res.points = pts.a
    res.point_data = _interpolated(point_data, pts.n, blocks)
    res.faces, res.face_parent = faces, face_parent
    if inc is not None:
        res.input_keys = inc.input_keys
    res.finish()
    return res


def _interpolated(point_data: dict[str, np.ndarray], n: int, blocks: list
                  ) -> dict[str, np.ndarray]:  # fmt: skip
    """The point data at the midpoints of the rounds, block after block (a midpoint's
    ends are older points)."""
    out = {}
    for name, v in point_data.items():
        v = np.asarray(v)
        a = np.empty((n, *v.shape[1:]), dtype=np.result_type(v, 0.0))
        a[: len(v)] = v
        for start, lo, hi in blocks:
            a[start : start + len(lo)] = _midpoint_values(a, lo, hi)
        out[name] = a
    return out
