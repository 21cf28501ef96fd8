"""The refined tetrahedral mesh's edges and faces by formula, carried from level to level.

Only the input's faces are numbered by a sort (:attr:`tripart.TetMesh.tet_faces`);
after that every entity is named from its parent, as in 2-D:

* edges: segment ``h`` of parent edge ``e`` is ``2 e + h`` (``h = 0`` at the lower
  vertex id), then the three inner edges of every parent face ``f``,
  ``2E + 3 f + j``, then the inner edge of every tetrahedron ``t``, ``2E + 3F + t``;
* faces: sub-face ``j`` of parent face ``f`` is ``4 f + j``, then the eight inner
  faces of every tetrahedron, ``4F + 8 t + j``.

A face's ``j`` is fixed by the face alone: its split (4T-LE from its own longest
edge, or the four midpoint triangles) is gathered once per face from the 2-D
table, and a tetrahedron finds which of those three edges or four triangles its
child holds from where its own corners sit among the face's (one of six orders,
found by comparing ids; then a lookup table, :func:`_lookup`). Every other code
comes from the tetrahedron's table (:func:`codes`) and is gathered with the
same kernel as the children, through the permutation a flipped labelling
applies to a child's edges.
"""

from __future__ import annotations

from functools import cache
from itertools import combinations, permutations

import numpy as np

from ..core.tetmesh import TET_EDGES, TET_FACES
from ..core.threads import blocks, run
from ..partitions.kernel import gather
from ..partitions.registry import T4_LE, T4_SIMILAR
from ..partitions.tet_order import composed
from ..partitions.tets import (
    CANONICAL_TET_EDGES,
    EDGE_MAPS,
    ODD,
    PERMS,
    TET_SWAP,
    TetScheme,
    TetTable,  # fmt: skip
)

__all__ = ["codes", "face_split", "faces_of", "refined_topology"]

#: a child's edges 01 02 03 12 13 23 after its vertices 2 and 3 are exchanged
EDGE_PERM = (0, 2, 1, 4, 3, 5)
_LOCAL = {e: k for k, e in enumerate(CANONICAL_TET_EDGES)}
#: local edges (v0 v1, v1 v2, v2 v0) of the face opposite each vertex, in TET_FACES order
FACE_EDGES = np.array([[_LOCAL[tuple(sorted((f[a], f[b])))] for a, b in ((0, 1), (1, 2), (2, 0))]
                       for f in TET_FACES])  # fmt: skip


def _support(node: int) -> frozenset[int]:
    """Corners a node lies on: itself, or the two ends of its edge."""
    return frozenset([node]) if node < 4 else frozenset(CANONICAL_TET_EDGES[node - 4])


def _face_pairs() -> list[tuple[int, tuple[int, int]]]:
    """The 24 possible inner edges of the canonical faces, as (face, sorted node pair),
    face ``g`` omitting corner ``g``: two midpoints, or a corner and the midpoint of
    the opposite edge of the face (never a half of an edge, never two corners)."""
    out = []
    for g in range(4):
        nodes = [v for v in range(4) if v != g]
        nodes += [4 + k for k, e in enumerate(CANONICAL_TET_EDGES) if g not in e]
        for u, v in combinations(nodes, 2):
            if v >= 4 and not (u < 4 and u in _support(v)):
                out.append((g, (u, v)))
    return out


FACE_PAIRS = _face_pairs()
N_SEG, N_FACE_PAIRS = 12, len(FACE_PAIRS)
#: the face of each of :data:`FACE_PAIRS` and its row in :func:`_lookup`'s edges
_PAIR_FACES, _PAIR_ROWS = np.array([g for g, _ in FACE_PAIRS]), np.arange(len(FACE_PAIRS))
#: the corners at the two ends of each canonical edge (columns u, then v)
_ENDS = (
    np.array([u for u, _ in CANONICAL_TET_EDGES]),
    np.array([v for _, v in CANONICAL_TET_EDGES]),
)


@cache
def codes(table: TetTable) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, list]:
    """What the table knows of its children's edges and faces, as codes.

    Returns ``edge_codes (c, 6)`` (child edges 01 ... 23: ``2 k + end`` for the half
    at corner ``CANONICAL_TET_EDGES[k][end]`` of canonical edge ``k``; ``12 + i`` for
    :data:`FACE_PAIRS` ``[i]``; ``36`` the tetrahedron's inner edge), ``face_codes
    (c, 4)`` (the face opposite each child vertex: ``i`` for the on-face triple
    ``triples[i]``; ``len(triples) + j`` for inner face ``j``), ``inner (8, 3)`` the
    inner faces' nodes, ``diagonal`` (the canonical edges whose midpoints the inner
    edge joins, as an index of the opposite pairs AB-CD, AC-BD, AD-BC), and
    ``triples``: (face, sorted node triple) of the on-face child faces.
    """
    pair_index = {p: i for i, p in enumerate(FACE_PAIRS)}
    opposite = [(0, 5), (1, 4), (2, 3)]
    edge_codes = np.empty((table.n_children, 6), dtype=np.int64)
    diagonals = set()
    for c, kid in enumerate(table.children.tolist()):
        for l, (a, b) in enumerate(TET_EDGES):
            u, v = sorted((kid[a], kid[b]))
            if u < 4 and u in _support(v):  # a half of a parent edge
                k = v - 4
                edge_codes[c, l] = 2 * k + CANONICAL_TET_EDGES[k].index(u)
                continue
            corners = _support(u) | _support(v)
            if len(corners) == 4:  # midpoints of opposite edges: the inner edge
                diagonals.add(opposite.index((u - 4, v - 4)))
                edge_codes[c, l] = N_SEG + N_FACE_PAIRS
                continue
            (g,) = set(range(4)) - corners
            edge_codes[c, l] = N_SEG + pair_index[(g, (u, v))]
    if len(diagonals) != 1:
        raise ValueError(f"table {table.name}: not one inner edge ({sorted(diagonals)})")
    triples: list = []
    inner: list = []
    face_codes = np.empty((table.n_children, 4), dtype=np.int64)
    for c, kid in enumerate(table.children.tolist()):
        for i in range(4):
            tri = tuple(sorted(kid[x] for x in TET_FACES[i]))
            corners = frozenset().union(*(_support(x) for x in tri))
            if len(corners) == 3:
                (g,) = set(range(4)) - corners
                if (g, tri) not in triples:
                    triples.append((g, tri))
                face_codes[c, i] = triples.index((g, tri))
            else:
                if tri not in inner:
                    inner.append(tri)
                face_codes[c, i] = -1 - inner.index(tri)  # resolved below
    if len(inner) != 8:
        raise ValueError(f"table {table.name}: {len(inner)} inner faces, not 8")
    face_codes[face_codes < 0] = len(triples) - 1 - face_codes[face_codes < 0]
    return edge_codes, face_codes, np.array(inner), diagonals.pop(), triples


def faces_of(tets: np.ndarray, tet_faces: np.ndarray, tet_edges: np.ndarray,
             n_faces: int) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Vertices ``(F, 3)`` and edges ``(F, 3)`` (v0 v1, v1 v2, v2 v0) of every face, read
    from one tetrahedron holding it (a scatter, no sort)."""
    rep = np.empty(n_faces, dtype=np.int64)
    rep[tet_faces.ravel()] = np.arange(tet_faces.size)  # any holder will do
    t, i = np.divmod(rep, 4)
    tri = tets[t[:, None], TET_FACES[i]]
    edges = tet_edges[t[:, None], FACE_EDGES[i]]
    return tri, edges


def face_split(tri: np.ndarray, fedges: np.ndarray, l2: np.ndarray, key: np.ndarray,
               n: int, longest_first: bool, children: bool = True,
               ) -> tuple[np.ndarray | None, np.ndarray, np.ndarray]:  # fmt: skip
    """Every face's four triangles ``(F, 4, 3)`` (``None`` without ``children``) and three
    inner edges ``(F, 3, 2)`` (node ids, each pair sorted): its 4T-LE from its longest
    edge, or its red split; and the face's corners ``(F, 3)`` in the order of its
    split's table (``A B C``)."""
    if longest_first:  # rotate (orientation kept): v0 v1 the face's longest edge
        s, k = l2[fedges.T], key[fedges.T]  # (3, F): edges v0 v1, v1 v2, v2 v0

        def longer(i: int, j: int) -> np.ndarray:  # edge i after edge j in the edge order
            return (s[i] > s[j]) | ((s[i] == s[j]) & (k[i] < k[j]))

        first = np.where(longer(0, 1), np.where(longer(0, 2), 0, 2),
                         np.where(longer(1, 2), 1, 2))  # fmt: skip
        at = 3 * np.arange(len(tri))[:, None] + (first[:, None] + np.arange(3)) % 3
        tri, fedges = np.take(tri.ravel(), at), np.take(fedges.ravel(), at)
    table = T4_LE if longest_first else T4_SIMILAR
    # nodes A B C M Mac Mbc: midpoints of v0 v1, v2 v0, v1 v2
    nodes = np.empty((len(tri), 6), dtype=np.int64)
    nodes[:, :3] = tri
    np.add(fedges[:, [0, 2, 1]], n, out=nodes[:, 3:])
    sub = gather(nodes, table.children, None) if children else None  # the 2-D table
    ends = nodes[:, table.inner_edges]  # (F, 3, 2), each pair sorted (min, max: no sort)
    inner = np.stack([np.minimum(ends[..., 0], ends[..., 1]),
                      np.maximum(ends[..., 0], ends[..., 1])], axis=2)  # fmt: skip
    return sub, inner, tri


#: local node (A B C M Mac Mbc of the face's table) of the midpoint of local edge (i, j)
_MID = {(0, 1): 3, (0, 2): 4, (1, 2): 5}


@cache
def _lookup(longest_first: bool) -> tuple[np.ndarray, dict]:
    """Which inner edge or sub-triangle of its face a canonical node pair or triple is,
    for every way the face's corners can sit in its split's table.

    A face ``g`` of the labelled tetrahedron (omitting corner ``g``) has its corners,
    in increasing canonical order, at positions ``(p0, p1, p2)`` of the face's ``A B C``:
    code ``3 p0 + p1``. Returns ``edges (24, 9)``: the index among the face's three
    inner edges of :data:`FACE_PAIRS` ``[i]`` under each code (-1: not one), and
    ``faces``: for a (face, sorted node triple), the ``(9,)`` index among the face's
    four triangles. Both from the node sets, as bit masks of the face's six nodes."""
    table = T4_LE if longest_first else T4_SIMILAR
    inner_masks = [sum(1 << int(x) for x in e) for e in table.inner_edges]
    sub_masks = [sum(1 << int(x) for x in c) for c in table.children]

    def local(g: int, code_perm: tuple[int, ...], node: int) -> int:
        corners = [c for c in range(4) if c != g]
        pos = dict(zip(corners, code_perm, strict=True))
        if node < 4:
            return pos[node]
        a, b = CANONICAL_TET_EDGES[node - 4]
        return _MID[(min(pos[a], pos[b]), max(pos[a], pos[b]))]

    def index(g: int, nodes: tuple[int, ...], masks: list[int]) -> np.ndarray:
        out = np.full(9, -1, dtype=np.int64)
        for p in permutations(range(3)):
            mask = sum(1 << local(g, p, x) for x in nodes)
            out[3 * p[0] + p[1]] = masks.index(mask) if mask in masks else -1
        return out

    edges = np.array([index(g, pair, inner_masks) for g, pair in FACE_PAIRS])
    faces = {(g, t): index(g, t, sub_masks) for g in range(4)
             for t in combinations(range(10), 3) if all(x != g and g not in _support(x)
                                                        for x in t)}  # fmt: skip
    return edges, faces


def _positions(abcd: np.ndarray, tf: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """``(m, 4)``: the code ``3 p0 + p1`` of :func:`_lookup` of every face of every
    labelled tetrahedron, from the positions of its corners in the face's ``A B C``."""
    m = len(abcd)
    code = np.empty((m, 4), dtype=np.int64)
    for g in range(4):
        c0, c1 = [c for c in range(4) if c != g][:2]
        abc = tri[tf[:, g]]  # (m, 3)
        p0 = (abc[:, 1] == abcd[:, c0]) + 2 * (abc[:, 2] == abcd[:, c0])
        p1 = (abc[:, 1] == abcd[:, c1]) + 2 * (abc[:, 2] == abcd[:, c1])
        code[:, g] = 3 * p0 + p1
    return code


#: tetrahedra (or faces) per chunk of :func:`refined_topology` (temporaries in cache)
CHUNK = 1 << 13


def labelled(s: TetScheme, tets: np.ndarray, te: np.ndarray, tid: np.ndarray):
    """``(choice, flipped, perm, abcd, eid)`` of tetrahedra refined through the tables
    ``tid`` of :func:`tripart.refinement.tets._children`: the scheme's table, whether
    the labelling is odd, the labelling, the labelled corners and edges."""
    r = len(tid)
    if not s.longest_first:  # red: the tetrahedra as given
        return tid, np.zeros(r, dtype=bool), np.broadcast_to(np.arange(4), (r, 4)), tets, te
    _, _, longest, table_of = composed(s)
    k = longest[tid]
    perm = PERMS[k]
    base = np.arange(r)[:, None]
    abcd = np.take(tets.ravel(), 4 * base + perm)
    eid = np.take(te.ravel(), 6 * base + EDGE_MAPS[k])
    return table_of[tid], ODD[k], perm, abcd, eid


def refined_topology(
    mesh, s: TetScheme, tid: np.ndarray, l2: np.ndarray, key: np.ndarray, workers: int = 1,
    faces: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:  # fmt: skip
    """The refined mesh's ``edges (E', 2)``, ``tet_edges (m', 6)``, ``tet_faces (m', 4)``
    (``None`` without ``faces``: the next level needs the edges only, unless it names
    the entities of the level after it) and face count, by formula from the parent
    mesh's (see the module docstring), for tetrahedra refined through the tables
    ``tid`` (:func:`labelled`); in chunks of faces, then of tetrahedra, on ``workers``
    threads."""
    n, m, n_e = mesh.n_points, mesh.n_tets, len(mesh.edges)
    tet_faces, n_f = mesh._faces
    tri = np.empty((n_f, 3), dtype=np.int64)  # each face's corners in its split's order
    inner = np.empty((n_f, 3, 2), dtype=np.int64)  # and its three inner edges
    rep = np.empty(n_f, dtype=np.int64)
    rep[tet_faces.ravel()] = np.arange(tet_faces.size)  # one tetrahedron holding each face

    def face_block(part: slice) -> None:
        for a in range(part.start, part.stop, CHUNK):
            b = min(a + CHUNK, part.stop)
            t, i = np.divmod(rep[a:b], 4)
            fa = np.take(mesh.tets.ravel(), 4 * t[:, None] + TET_FACES[i])
            fe = np.take(mesh.tet_edges.ravel(), 6 * t[:, None] + FACE_EDGES[i])
            _, inner[a:b], tri[a:b] = face_split(fa, fe, l2, key, n, s.longest_first, False)

    run(face_block, blocks(n_f, workers), workers)
    edge_lut, face_lut = _lookup(s.longest_first)
    tables = s.tables
    all_codes = [codes(t) for t in tables]
    c = tables[0].n_children
    edge_tables = np.stack([x[0] for x in all_codes])
    triples = list(dict.fromkeys(t for x in all_codes for t in x[4]))
    face_tables = np.stack([  # each table's face codes into the one list of triples
        np.array([triples.index(t) for t in x[4]] + list(range(len(triples), len(triples) + 8)))[x[1]]
        for x in all_codes])  # fmt: skip
    lows = mesh.edges[:, 0]
    tri_faces = np.array([g for g, _ in triples])  # the face of each on-face triple
    tri_lut, tri_rows = np.stack([face_lut[t] for t in triples]), np.arange(len(triples))
    diag = np.array([[0, 5], [1, 4], [2, 3]])[[x[3] for x in all_codes]]  # per table
    tet_edges = np.empty((m * c, 6), dtype=np.int64)
    out_faces = np.empty((m * c, 4), dtype=np.int64) if faces else None
    tet_inner = np.empty((m, 2), dtype=np.int64)

    def block(part: slice) -> None:
        for a in range(part.start, part.stop, CHUNK):
            b = min(a + CHUNK, part.stop)
            choice, flipped, perm, abcd, eid = labelled(s, mesh.tets[a:b], mesh.tet_edges[a:b],
                                                        tid[a:b])  # fmt: skip
            tf = np.take_along_axis(tet_faces[a:b], perm, axis=1)  # face omitting corner g
            pos = _positions(abcd, tf, tri)
            ev = np.empty((b - a, N_SEG + N_FACE_PAIRS + 1), dtype=np.int64)  # every code
            lo = lows[eid]  # (r, 6): the lower end of each canonical edge
            seg = ev[:, :N_SEG].reshape(-1, 6, 2)  # half at corner u, then at corner v
            for end, corner in enumerate(_ENDS):
                np.not_equal(abcd[:, corner], lo, out=seg[:, :, end])
                seg[:, :, end] += 2 * eid
            j = edge_lut[_PAIR_ROWS, pos[:, _PAIR_FACES]]  # (r, 24), -1: not one of its edges
            ev[:, N_SEG:-1] = np.where(j >= 0, 2 * n_e + 3 * tf[:, _PAIR_FACES] + j, -1)
            ev[:, -1] = 2 * n_e + 3 * n_f + np.arange(a, b)
            gather(ev, edge_tables, flipped, EDGE_PERM, out=tet_edges[c * a : c * b],
                   choice=choice)  # fmt: skip
            if out_faces is not None:
                fv = np.empty((b - a, len(triples) + 8), dtype=np.int64)
                fv[:, : len(triples)] = 4 * tf[:, tri_faces] + tri_lut[tri_rows, pos[:, tri_faces]]
                fv[:, len(triples) :] = (4 * n_f + 8 * np.arange(a, b))[:, None] + np.arange(8)
                gather(fv, face_tables, flipped, TET_SWAP, out=out_faces[c * a : c * b],
                       choice=choice)  # fmt: skip
            ends = n + np.take_along_axis(eid, diag[choice], axis=1)  # each pair sorted
            np.minimum(ends[:, 0], ends[:, 1], out=tet_inner[a:b, 0])
            np.maximum(ends[:, 0], ends[:, 1], out=tet_inner[a:b, 1])

    run(block, blocks(m, workers), workers)
    # the refined mesh's edges: segments, the faces' inner edges, the tets' inner edges
    new_edges = np.empty((2 * n_e + 3 * n_f + m, 2), dtype=np.int64)
    seg = new_edges[: 2 * n_e].reshape(n_e, 2, 2)
    seg[:, :, 0] = mesh.edges
    seg[:, :, 1] = n + np.arange(n_e)[:, None]
    new_edges[2 * n_e : 2 * n_e + 3 * n_f] = inner.reshape(-1, 2)
    new_edges[2 * n_e + 3 * n_f :] = tet_inner
    return new_edges, tet_edges, out_faces, 4 * n_f + 8 * m
