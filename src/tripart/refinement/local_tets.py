"""Conforming local refinement of tetrahedral meshes by longest-edge bisection.

Rivara's LE-local algorithm (the ``le`` table, :doc:`/design/tetrahedra`), one
round at a time, each round array operations over the whole mesh:

1. round 0 bisects every marked tetrahedron at its longest edge;
2. an edge that got a midpoint is *split*; every tetrahedron that still has a
   split edge among its six edges has a hanging point and is bisected, in the
   next round, at **its own** longest edge (which may be another edge: the
   split then propagates towards longer edges);
3. this repeats until no tetrahedron has a split edge.

Every "longest edge" is taken in the global edge order of
:func:`tripart.refinement.tets.edge_order` (one float ``l^2`` per edge, ties to
the smaller sorted pair of point ids), so all tetrahedra on an edge or a face
agree. The midpoint of an edge is created once, the first round the edge is
bisected, and found again by its pair of point ids in later rounds. A
bisection cuts the two faces on the bisected edge at the edge, which is the
longest edge of both: every face is cut by the longest-edge bisection of the
face, from whichever side, which is why the result conforms once no edge is
split. The children of ``A B C D`` (``AB`` the longest edge, ``M = m(AB)``)
are ``(A, M, C, D)`` and ``(M, B, C, D)`` with the parent's orientation.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..core.tetmesh import TET_FACES, TetMesh
from ..partitions.kernel import apply_tables
from ..partitions.tets import TET_SWAP, get_tet_scheme, label_tets
from .interpolation import Interpolation
from .local_results import LocalRefineResult, LocalRefineStats
from .tets import _check_children, edge_order

__all__ = ["TET_FAMILIES", "refine_local_tets", "tet_family"]

#: the families of local refinement of tetrahedra (``"auto"`` picks the first)
TET_FAMILIES = ("bisect",)
#: base of the integer key ``lo * BASE + hi`` of a pair of point ids
BASE = np.int64(1 << 31)
#: rounds after which the propagation is an internal error (it ends long before: each
#: round bisects longest edges only)
MAX_ROUNDS = 10_000
#: the two faces of ``A B C D`` that hold ``AB``, as labelled corners: ``ABC`` and ``ABD``
_AB_FACES = np.array([[0, 1, 2], [0, 1, 3]])


def tet_family(family: str) -> str:
    """The family of tetrahedral local refinement: ``"auto"`` or ``"bisect"`` (the only one)."""
    if not isinstance(family, str):
        raise TypeError(f"a family is a name, got {type(family).__name__}: {family!r}")
    if family == "auto":
        return TET_FAMILIES[0]
    if family not in TET_FAMILIES:
        raise ValueError(
            f"unknown family {family!r} for tetrahedra; use one of: {', '.join(TET_FAMILIES)}"
        )
    return family


class _Midpoints:
    """The midpoint of every split edge, by the edge's key ``lo * BASE + hi`` (sorted)."""

    def __init__(self) -> None:
        self.keys = np.empty(0, dtype=np.int64)
        self.ids = np.empty(0, dtype=np.int64)

    def find(self, keys: np.ndarray) -> np.ndarray:
        """The midpoint of each edge key, ``-1`` where the edge is not split."""
        if len(self.keys) == 0:
            return np.full(keys.shape, -1, dtype=np.int64)
        at = np.searchsorted(self.keys, keys).clip(max=len(self.keys) - 1)
        return np.where(self.keys[at] == keys, self.ids[at], -1)

    def add(self, keys: np.ndarray, ids: np.ndarray) -> None:
        """Add edges not held yet (``keys`` distinct): merged in, no sort of the whole."""
        order = np.argsort(keys, kind="stable")
        keys, ids = keys[order], ids[order]
        at = np.searchsorted(self.keys, keys)
        self.keys, self.ids = np.insert(self.keys, at, keys), np.insert(self.ids, at, ids)


def _pair_keys(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.minimum(a, b) * BASE + np.maximum(a, b)


def _tet_edge_keys(tets: np.ndarray) -> np.ndarray:
    """``(m, 6)`` keys of the local edges 01 02 03 12 13 23."""
    i, j = np.array([0, 0, 0, 1, 1, 2]), np.array([1, 2, 3, 2, 3, 3])
    return _pair_keys(tets[:, i], tets[:, j])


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


def _check_faces(mesh: TetMesh) -> None:
    """``ValueError`` when a tagged face is not a face of the mesh's tetrahedra."""
    if len(mesh.faces) == 0:
        return
    tf = mesh.tets[:, TET_FACES].reshape(-1, 3)
    own, given = _triangle_ids(tf, mesh.faces)
    bad = ~np.isin(given, own)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"face {i} {mesh.faces[i].tolist()} is not a face of the mesh's tetrahedra"
        )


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


def _round(points: np.ndarray, tets: np.ndarray, target: np.ndarray, mids: _Midpoints,
           split: np.ndarray | None = None
           ) -> tuple[np.ndarray, np.ndarray, Interpolation, np.ndarray, np.ndarray]:  # fmt: skip
    """Bisect the ``target`` tetrahedra at their longest edges (with ``split``, sorted
    edge keys: at their longest edge among those; each target has one).

    Returns the new tetrahedra (the children of each tetrahedron contiguous, the
    others copied), the parent of each, the interpolation of the new points,
    and the cut faces ``(2k, 3)`` with their midpoints ``(2k,)``.
    """
    n, m = len(points), len(tets)
    t = np.flatnonzero(target)
    k = len(t)
    sub = TetMesh(points, tets[t], validate=False)  # the targets' edges, ordered globally
    l2, key = edge_order(sub)
    te = sub.tet_edges
    sq = l2[te]
    if split is not None:
        sq = np.where(np.isin(_tet_edge_keys(tets[t]), split), sq, -1.0)
    perm, _, flipped = label_tets(sq, key[te])
    abcd = np.take_along_axis(tets[t], perm, axis=1)
    ab = _pair_keys(abcd[:, 0], abcd[:, 1])
    mid = mids.find(ab)
    new = mid < 0
    fresh, inv = np.unique(ab[new], return_inverse=True)
    mid[new] = n + inv.ravel()
    mids.add(fresh, n + np.arange(len(fresh)))
    interp = Interpolation(n)
    interp.add_edges(np.stack(np.divmod(fresh, BASE), axis=1), 2)
    counts = 1 + target.astype(np.int64)
    start = np.cumsum(counts) - counts
    out = np.empty((m + k, 4), dtype=np.int64)
    out[start[~target]] = tets[~target]
    nodes = np.concatenate([abcd, mid[:, None]], axis=1)  # node 4 of the table: m(AB)
    table = get_tet_scheme("le").tables[0]
    apply_tables(None, [table.children], np.asarray(flipped), lambda _k, rows: nodes[rows],
                 out, TET_SWAP, start[t], expected=2 * k)  # fmt: skip
    cut = abcd[:, _AB_FACES].reshape(-1, 3)
    return out, np.repeat(np.arange(m), counts), interp, cut, np.repeat(mid, 2)


class _Incidence:
    """Edge -> tetrahedra of the current mesh, kept through the rounds of one refine.

    A tetrahedron has a stable id (the input rows ``0 .. m - 1``, then the children in
    the order they are made); ``chunks`` hold ``(edge keys sorted, ids)``, one for the
    input (one argsort) and one per round for its children; ``row`` is the current
    row of each id, ``-1`` once it is bisected.
    """

    def __init__(self, tets: np.ndarray) -> None:
        self.chunks: list[tuple[np.ndarray, np.ndarray]] = []
        self.sid = np.arange(len(tets))
        self.row = self.sid.copy()
        self._add(tets, self.sid)

    def _add(self, tets: np.ndarray, ids: np.ndarray) -> None:
        keys = _tet_edge_keys(tets).ravel()
        order = np.argsort(keys)  # the order of the ids on one edge does not matter
        self.chunks.append((keys[order], np.repeat(ids, 6)[order]))

    def step(self, tets: np.ndarray, step: np.ndarray, kids: np.ndarray) -> None:
        """After a round: ``step`` the old row of each new row, ``kids`` the new rows."""
        n = len(self.row)
        self.row[self.sid[step[kids]]] = -1  # the bisected ones
        self.sid = self.sid[step]
        self.sid[kids] = n + np.arange(len(kids))
        self.row = np.concatenate([self.row, np.empty(len(kids), dtype=np.int64)])
        self.row[self.sid] = np.arange(len(self.sid))
        self._add(tets[kids], self.sid[kids])

    def rows(self, keys: np.ndarray) -> np.ndarray:
        """The current rows of the tetrahedra on the edges ``keys`` (sorted)."""
        found = []
        for k, ids in self.chunks:
            lo, hi = np.searchsorted(k, keys, "left"), np.searchsorted(k, keys, "right")
            c = hi - lo
            at = np.repeat(lo - np.cumsum(c) + c, c) + np.arange(int(c.sum()))
            found.append(self.row[ids[at]])
        rows = np.concatenate(found)
        return rows[rows >= 0]


def _hanging(tets: np.ndarray, kids: np.ndarray, ab: np.ndarray, mids: _Midpoints,
             used: np.ndarray, inc: _Incidence) -> np.ndarray:  # fmt: skip
    """The tetrahedra with a hanging point after a round that bisected tetrahedra at the
    edges ``ab (k, 2)``: ``tets`` the new rows, ``kids`` the children's rows, ``used``
    the corners, ``inc`` the edge incidence.

    Before the round no tetrahedron but the targets had one (the mesh conformed, or
    the targets were all of them), and a point only becomes a corner when its edge is
    bisected: so an untouched tetrahedron has one exactly when one of its edges is
    among ``ab`` (found by ``inc``), and only the children need the whole search.
    """
    out = np.zeros(len(tets), dtype=bool)
    found = mids.find(_tet_edge_keys(tets[kids]))
    out[kids] = ((found >= 0) & used[found]).any(axis=1)
    out[inc.rows(np.unique(_pair_keys(ab[:, 0], ab[:, 1])))] = True
    return out


def bisect_rounds(points, tets, target, mids, faces, point_data, on_round=None, move=None,
                  split=None):
    """Bisect the ``target`` tetrahedra, then every tetrahedron with a hanging point,
    round after round, until the mesh conforms (the loop of :func:`refine_local_tets`).

    ``mids`` (:class:`_Midpoints`) holds the midpoint of every edge ever split; a
    midpoint found there is used again, and it is a hanging point only while one of
    the tetrahedra has it as a corner. ``on_round(target, step, mid, tets, fstep, faces)``, when
    given, is told of each round: the bisected rows, the row of the previous round's
    tetrahedra each new row comes from, the midpoint of each bisected row, the new
    tetrahedra, and the same row map and the new rows for the faces. ``move(points, n_old,
    tets, parent, faces, face_parent) -> points``, when given, may move the round's new
    points (ids from ``n_old`` on) before the next round labels its tetrahedra (the
    faces: those before the round's cut). Returns the points, tetrahedra, the input row of each
    tetrahedron, the point data, the faces, the input row of each face and the rounds.
    ``split`` (sorted edge keys, the skeleton closure of
    :mod:`tripart.refinement.adaptive.tets_closure`): bisect every tetrahedron that
    holds one of these edges at the longest of them, round after round, instead.
    """
    parent, face_parent = np.arange(len(tets)), np.arange(len(faces))
    rounds = 0
    used = np.zeros(len(points) + 1, dtype=bool)  # the corners of the tets (one slot more)
    used[tets.ravel()] = True
    inc = _Incidence(tets) if split is None else None  # the closure's rounds need none
    while target.any():
        if rounds == MAX_ROUNDS:
            raise RuntimeError(f"internal error: no conforming mesh after {rounds} rounds")
        n_old = len(points)
        tets, step, interp, cut, mid = _round(points, tets, target, mids, split)
        parent = parent[step]
        points = interp(points)
        if move is not None:
            points = move(points, n_old, tets, parent, faces, face_parent)
        point_data = {k: interp(v) for k, v in point_data.items()}
        faces, fstep = _split_faces(faces, cut, mid)
        face_parent = face_parent[fstep]
        if on_round is not None:
            on_round(target, step, mid[::2], tets, fstep, faces)
        rounds += 1
        if split is not None:
            target = np.isin(_tet_edge_keys(tets), split).any(axis=1)
            continue
        used = np.concatenate([used[:-1], np.zeros(len(points) + 1 - len(used[:-1]), bool)])
        used[mid] = True
        kids = np.flatnonzero(np.diff(step, prepend=-1) == 0)  # the second children
        kids = np.sort(np.concatenate([kids - 1, kids]))
        assert inc is not None
        inc.step(tets, step, kids)
        target = _hanging(tets, kids, cut[::2, :2], mids, used, inc)
    return points, tets, parent, point_data, faces, face_parent, rounds


def _float_point_data(mesh: TetMesh) -> dict[str, np.ndarray]:
    out = {}
    for name, val in mesh.point_data.items():
        if np.issubdtype(val.dtype, np.inexact):
            out[name] = val
        else:
            warnings.warn(f"point data {name!r} is not floating point ({val.dtype}), so it "
                          "cannot be interpolated to the new points; it is dropped",
                          stacklevel=4)  # fmt: skip
    return out


def refine_local_tets(mesh: TetMesh, marked, family: str = "auto") -> LocalRefineResult:
    """Bisect the ``marked`` tetrahedra at their longest edges, and as many others as
    conformity needs (Rivara's LE-local; see the module docstring).

    Called as :func:`tripart.refine_local` on a :class:`~tripart.TetMesh`. The
    children of each input tetrahedron are contiguous, in input order, with its
    orientation; untouched tetrahedra are copied. Floating-point point data is
    interpolated linearly at the midpoints, cell data inherited, and the mesh's
    ``faces`` are cut with their tetrahedra, keeping their ``face_data``.

    Parameters
    ----------
    mesh : TetMesh
        The mesh, ``m`` tetrahedra.
    marked : array_like or callable
        A boolean mask ``(m,)``, tetrahedron indices ``(j,)``, or a function that
        takes the centroids ``(m, 3)`` and returns a boolean mask ``(m,)``.
    family : {"auto", "bisect"}, default ``"auto"``
        Longest-edge bisection, the only family for tetrahedra.

    Returns
    -------
    LocalRefineResult
        The refined mesh, ``parent (k,)`` into ``mesh``, the split input edges
        and the statistics (their ``n_triangles_in`` and ``n_triangles_out``
        count tetrahedra).

    Raises
    ------
    ValueError
        For an unknown family, bad marks (see :func:`tripart.refine_local`), a
        face that is not a face of the tetrahedra, or a child that is inverted
        or flat in double precision.

    Examples
    --------
    >>> import tripart
    >>> cube = tripart.TetMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1], [0, 1, 0]],
    ...                        [[0, 1, 2, 3], [0, 2, 4, 3]])
    >>> r = refine_local_tets(cube, [1])
    >>> r.parent.tolist(), r.stats.n_closure, r.mesh.n_points
    ([0, 0, 1, 1], 1, 6)
    """
    from .local import marked_mask

    family = tet_family(family)
    mask = marked_mask(mesh, marked)
    _check_faces(mesh)
    n_in, m_in = mesh.n_points, mesh.n_tets
    point_data = _float_point_data(mesh)
    points, tets, faces = mesh.points, mesh.tets, mesh.faces
    mids = _Midpoints()
    points, tets, parent, point_data, faces, face_parent, rounds = bisect_rounds(
        points, tets, mask, mids, faces, point_data
    )
    take = lambda data, rows: {k: np.take(v, rows, axis=0) for k, v in data.items()}
    out = TetMesh(
        points, tets, point_data, take(mesh.cell_data, parent),
        faces, take(mesh.face_data, face_parent),
        mesh.field_data, validate=False,
    )  # fmt: skip
    if rounds:
        _check_children(out, parent, "le", rounds)
    lo, hi = np.divmod(mids.keys, BASE)
    old = hi < n_in
    split = mesh.edge_ids(np.stack([lo[old], hi[old]], axis=1)) if old.any() else np.arange(0)
    n_marked = int(mask.sum())
    stats = LocalRefineStats(
        n_marked=n_marked,
        n_closure=int(np.count_nonzero(np.bincount(parent, minlength=m_in) > 1)) - n_marked,
        n_new_points=out.n_points - n_in,
        n_triangles_in=m_in,
        n_triangles_out=out.n_tets,
        closure_rounds=max(rounds - 1, 0),
        cells="tets",
    )
    # the same result type as in 2-D: ``mesh`` a TetMesh (LocalRefineResult is annotated TriMesh)
    return LocalRefineResult(
        out, parent, family, stats, np.sort(split), (stats,)  # type: ignore[arg-type]
    )
