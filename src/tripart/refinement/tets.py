"""Global conforming refinement of tetrahedral meshes by ``8t-le`` or ``8t-red``.

One level is the 2-D recipe with 4-node cells: number the edges (one sort),
order them globally (one float ``l^2`` per edge, ties to the smaller sorted pair
of ids), label every tetrahedron canonically (``AB`` its longest edge for
8T-LE; as given for red), pick each one's table (8T-LE: by the longest edges of
its faces ``ACD`` and ``BCD``; red: by the shortest diagonal), name every node
by formula (a corner's own id; the midpoint of edge ``e`` is point ``n + e``)
and gather all children through the tables with the kernel
(:func:`tripart.partitions.kernel.gather`), orientation restored. Under 8T-LE the
labelling and the table both follow from the order of the tetrahedron's six
edges, so they are one lookup of a composed table (the scheme's table with the
labelling folded in, :mod:`tripart.partitions.tet_order`). Two
tetrahedra on a face see the same edge order, so they cut the face the same
way (its 4T-LE under 8T-LE, its four midpoint triangles under red) and the
result is conforming. Point data is interpolated at the midpoints, cell data
inherited, and the mesh's ``faces`` are split the way the tetrahedra split
them, keeping their ``face_data``. The rows go in chunks, on threads.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..core.checks import check_count
from ..core.mesh import _frozen
from ..core.tetmesh import TetMesh
from ..core.threads import blocks, check_workers, run
from ..partitions.kernel import gather
from ..partitions.tet_order import composed, order_codes
from ..partitions.tets import TetScheme, get_tet_scheme
from .interpolation import Interpolation
from .tet_topology import face_split, refined_topology

__all__ = ["edge_order", "refine_tets", "refine_tets_once"]

#: the face's local edges (v0 v1, v1 v2, v2 v0), as in the triangle tables
_FACE_EDGES = np.array([[0, 1], [1, 2], [2, 0]])


def edge_order(mesh: TetMesh) -> tuple[np.ndarray, np.ndarray]:
    """``(l2, key)`` per edge: the squared length, one float per edge, and the integer key
    ``lo * n + hi`` of its sorted pair of point ids. The global edge order is the order
    of ``(l2, key)``: among equal ``l2`` the smaller key is the longer edge (every use
    compares keys only where the lengths tie, or ranks the six edges of a tetrahedron
    by the pair), so no sort of the edges is needed."""
    e = mesh.edges  # lower id first (sorted, or numbered by formula in a refined mesh)
    return mesh.edge_squared_lengths, e[:, 0] * np.int64(max(mesh.n_points, 1)) + e[:, 1]


def refine_tets_once(
    mesh: TetMesh, scheme: str | TetScheme, topology: bool = True, workers: int = 1,
    parents: bool = True, name_faces: bool = True,
) -> tuple[TetMesh, np.ndarray]:  # fmt: skip
    """One level; returns the refined mesh and the parent of every output tetrahedron
    (with ``parents=False`` an empty array instead: the parent of output row ``i`` is
    ``i // 8``, and :func:`refine_tets` composes the levels' maps itself).

    With ``topology`` the refined mesh's edges and faces are named by formula
    (:mod:`tripart.refinement.tet_topology`; its faces only with ``name_faces``, which a next
    level needs only when it names the entities of the level after it); else their
    first use sorts them.
    ``workers``: threads for the gather of the children (blocks of rows; the same
    result for any number).
    """
    s = get_tet_scheme(scheme)
    if not s.conforming:
        raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    n, m = mesh.n_points, mesh.n_tets
    l2, key = edge_order(mesh)
    out = np.empty((m * s.tables[0].n_children, 4), dtype=np.int64)
    tid = _children(mesh, s, l2, key, out, workers)
    parent = np.repeat(np.arange(m), s.tables[0].n_children) if parents else np.arange(0)
    topo = refined_topology(mesh, s, tid, l2, key, workers, name_faces) if topology else None
    interp = Interpolation(n, workers)
    interp.add_edges(mesh.edges, 2)
    faces, face_parent = _split_faces(mesh, s, l2, key)
    point_data = {}
    for name, val in mesh.point_data.items():
        if np.issubdtype(val.dtype, np.inexact):
            point_data[name] = interp(val)
        else:
            warnings.warn(f"point data {name!r} is not floating point ({val.dtype}), so it "
                          "cannot be interpolated to the new points; it is dropped",
                          stacklevel=4)  # fmt: skip
    refined = TetMesh(
        interp(mesh.points), out, point_data,
        {k: np.repeat(v, s.tables[0].n_children, axis=0) for k, v in mesh.cell_data.items()},
        faces, {k: np.take(v, face_parent, axis=0) for k, v in mesh.face_data.items()},
        mesh.field_data, validate=False,
    )  # fmt: skip
    if topo is not None:  # the refined mesh's edges and faces, known by formula
        edges, tet_edges, tet_faces, n_faces = topo
        refined.__dict__["_edges"] = (_frozen(edges), _frozen(tet_edges))
        if tet_faces is not None:
            refined.__dict__["_faces"] = (_frozen(tet_faces), n_faces)
    return refined, parent


#: tetrahedra per chunk of :func:`_children` (its temporaries stay in cache)
CHILD_CHUNK = 1 << 13


def _children(mesh: TetMesh, s: TetScheme, l2: np.ndarray, key: np.ndarray,
              out: np.ndarray, workers: int) -> np.ndarray:  # fmt: skip
    """Write the children of every tetrahedron into ``out`` and return the table each
    one went through, in chunks of rows on ``workers`` threads.

    8T-LE: the composed table of the order of its six edges
    (:mod:`tripart.partitions.tet_order`), gathered from the tetrahedron's own corners
    and edge midpoints; red (no labelling): the table of its shortest diagonal.
    """
    n, m, c = mesh.n_points, mesh.n_tets, s.tables[0].n_children
    tets, te = mesh.tets, mesh.tet_edges
    if s.longest_first:
        lut, tables, _, _ = composed(s)
    else:
        tables = np.stack([t.children for t in s.tables])
    tid = np.zeros(m, dtype=np.intp)
    if s.select_columns is not None:
        xyz = [np.ascontiguousarray(mesh.points[:, k]) for k in range(3)]

    def block(part: slice) -> None:
        code = np.empty(min(CHILD_CHUNK, m), dtype=np.uint16)
        for a in range(part.start, part.stop, CHILD_CHUNK):  # chunks, not tetrahedra
            b = min(a + CHILD_CHUNK, part.stop)
            ta, ea = tets[a:b], te[a:b]
            if s.longest_first:
                cols = ea.T
                tid[a:b] = lut[order_codes(l2[cols], key[cols], code[: b - a])]
            elif s.select_columns is not None:  # the corners' coordinates, one row a corner
                tid[a:b] = s.select_columns([np.take(x, ta.T) for x in xyz], l2[ea], key[ea])
            elif s.selector is not None:
                tid[a:b] = np.asarray(s.select(mesh.points[ta], l2[ea], key[ea]))
            nodes = np.empty((b - a, 10), dtype=np.int64)  # corners, then edge midpoints
            nodes[:, :4] = ta
            np.add(ea, n, out=nodes[:, 4:])  # the midpoint of edge e is point n + e
            gather(nodes, tables, None, out=out[c * a : c * b], choice=tid[a:b])

    run(block, blocks(m, workers), workers)
    return tid


def _split_faces(
    mesh: TetMesh, s: TetScheme, l2: np.ndarray, key: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The mesh's faces split as the tetrahedra split them, with the parent of each:
    the face's 4T-LE from its own longest edge (8T-LE), or its four midpoint
    triangles (red): :func:`tripart.refinement.tet_topology.face_split`."""
    f = mesh.faces
    k = len(f)
    if k == 0:
        return np.empty((0, 3), dtype=np.int64), np.arange(0)
    eid = mesh.edge_ids(f[:, _FACE_EDGES])
    if (eid < 0).any():
        i = int(np.flatnonzero((eid < 0).any(axis=1))[0])
        raise ValueError(f"face {i} {f[i].tolist()} is not a face of the mesh's tetrahedra")
    sub, _, _ = face_split(f, eid, l2, key, mesh.n_points, s.longest_first)
    assert sub is not None  # asked for
    return sub.reshape(-1, 3), np.repeat(np.arange(k), sub.shape[1])


def refine_tets(
    mesh: TetMesh, scheme: object = "8t-le", levels: int = 1,
    soup: bool = False, workers: int | None = None,
):  # fmt: skip
    """Refine every tetrahedron of ``mesh`` by ``scheme`` (``8t-le`` or ``8t-red``),
    ``levels`` times; a :class:`tripart.refinement.uniform.RefineResult` whose
    ``parent[i]`` is the input tetrahedron that output tetrahedron ``i`` lies in.

    The children of each tetrahedron are contiguous, in the order of its table,
    with its orientation. ``soup`` is not available for tetrahedra; ``workers``
    threads (default: one per core, up to 4, for 1e5 tetrahedra or more) gather
    the children and check their orientation, each on contiguous blocks of rows:
    the result does not depend on it.

    >>> import tripart
    >>> cube = tripart.TetMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1], [0, 1, 0]],
    ...                        [[0, 1, 2, 3], [0, 2, 4, 3]])
    >>> r = tripart.refine(cube, "8t-red", levels=2)
    >>> r.mesh.n_tets, r.mesh.n_points, r.parent[:3].tolist(), r.parent[-1].item()
    (128, 55, [0, 0, 0], 1)
    """
    from .uniform import RefineResult

    s = get_tet_scheme(scheme)
    levels = check_count(levels, "levels", 0)
    if soup:
        raise ValueError("soup mode is not available for tetrahedral meshes")
    if not s.conforming:
        raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    parent = np.arange(mesh.n_tets)
    for level in range(levels):
        w = check_workers(workers, mesh.n_tets)
        coarse = mesh
        mesh, _ = refine_tets_once(mesh, s, topology=level < levels - 1, workers=w,
                                   parents=False, name_faces=level < levels - 2)  # fmt: skip
        parent = np.repeat(parent, s.tables[0].n_children)  # = parent[step], without a gather
        _check_children(mesh, parent, s.name, level + 1, workers=w, coarse=coarse)
        del coarse
    # the same result type as in 2-D: ``mesh`` a TetMesh (RefineResult is annotated TriMesh)
    return RefineResult(mesh, parent, s.name, levels)  # type: ignore[arg-type]


#: tetrahedra per chunk of the orientation check (its coordinates stay in cache)
CHUNK = 1 << 13
#: the screening constant of :func:`_screened`: ``1024 u`` with ``u = 2**-53`` the unit
#: roundoff, above the ``u W^2 (720 W + 288 R)`` derived in docs/design/tetrahedra.md
SCREEN = 2.0**-43
#: below this bound the screen does not trust it (underflow): the children are computed
SCREEN_TINY = 2.0**-900


def _volumes(points: np.ndarray, tets: np.ndarray, screen: bool = False) -> np.ndarray:
    """Indices of the tetrahedra whose volume, computed in double precision as
    ``d0 . (d1 x d2)`` (``d_i`` the edges from vertex 0, the cross product as
    ``numpy.cross`` takes it), is not positive; with ``screen``, of those whose
    computed volume is not above the bound of :func:`_screened` instead. One pass
    over chunks, each gathered into the same buffers (no temporary of the whole
    mesh's coordinates)."""
    m = len(tets)
    n = min(CHUNK, m)
    cols = [np.ascontiguousarray(points[:, k]) for k in range(3)]  # one array a coordinate
    x = np.empty((3, 4, n))  # x[k, i]: coordinate k of vertex i
    d = np.empty((3, 3, n))  # d[i, k]: coordinate k of edge i, contiguous per coordinate
    c, w = np.empty(n), np.empty(n)
    hi, lo = np.empty((3, n)), np.empty((3, n))
    bad = []
    for a in range(0, m, CHUNK):  # a loop over chunks, not over tetrahedra
        r = min(CHUNK, m - a)
        xa, da, ca, wa = x[:, :, :r], d[:, :, :r], c[:r], w[:r]
        corners = tets[a : a + r].T
        for k in range(3):
            np.take(cols[k], corners, out=xa[k])
            np.subtract(xa[k, 1:], xa[k, 0], out=da[:, k])
        (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = da
        np.multiply(y1, z2, out=ca)  # the volume, term by term in the order of
        ca -= np.multiply(z1, y2, out=wa)  # np.cross and then the dot product
        ca *= x0
        vol = ca
        for p, q, r_, s_, t in ((z1, x2, x1, z2, y0), (x1, y2, y1, x2, z0)):
            np.multiply(p, q, out=wa)
            wa -= r_ * s_
            wa *= t
            vol += wa
        if screen:  # W: the widest coordinate range, R: a bound of every |coordinate|
            ha, la = hi[:, :r], lo[:, :r]
            for k in range(3):  # the range of coordinate k, from vertex 0's differences
                np.maximum(np.maximum(da[0, k], da[1, k]), np.maximum(da[2, k], 0), out=ha[k])
                np.minimum(np.minimum(da[0, k], da[1, k]), np.minimum(da[2, k], 0), out=la[k])
            ha -= la
            width = np.maximum(np.maximum(ha[0], ha[1]), ha[2])
            np.abs(xa[:, 0], out=la)
            bound = np.maximum(np.maximum(la[0], la[1]), la[2])
            bound += width  # R: |vertex 0| + W
            bound += width
            bound *= width
            bound *= width
            bound *= SCREEN
            fail = ~(vol > bound) | ~(bound >= SCREEN_TINY)  # NaN or overflow: not trusted
        else:
            fail = ~(vol > 0)
        if fail.any():
            bad.append(a + np.flatnonzero(fail))
    return np.concatenate(bad) if bad else np.arange(0)


def _inverted(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Indices of the tetrahedra whose computed volume (:func:`_volumes`) is not positive."""
    return _volumes(points, tets)


def _screened(coarse: TetMesh, fine: TetMesh, n_children: int, part: slice) -> np.ndarray:
    """The inverted children (:func:`_inverted`) of the coarse tetrahedra ``part``, whose
    children are the rows ``n_children * i ...`` of ``fine``, each exactly
    ``1 / n_children`` of its parent's volume with corners and edge midpoints as vertices
    (8T-LE, red). A child's computed volume can only be non-positive when its parent's
    computed volume is at most ``SCREEN W^2 (W + R)`` (``W`` the parent's widest
    coordinate range, ``R`` its largest coordinate; docs/design/tetrahedra.md derives
    it): only the children of those parents are computed."""
    near = part.start + _volumes(coarse.points, coarse.tets[part], screen=True)
    if len(near) == 0:
        return near
    rows = (n_children * near[:, None] + np.arange(n_children)).ravel()
    return rows[_inverted(fine.points, fine.tets[rows])]


def _check_children(mesh: TetMesh, root: np.ndarray, name: str, level: int,
                    workers: int = 1, coarse: TetMesh | None = None) -> None:  # fmt: skip
    """``ValueError`` naming the input tetrahedron when a child is inverted or flat in
    double precision (its computed volume not positive): refinement stops there.
    ``workers`` threads check contiguous blocks; the first bad child is named.
    ``coarse``: the mesh refined into ``mesh`` by 8T-LE or red (the children of its tet
    ``i`` the rows ``8 i ... 8 i + 7``); then only the children of its nearly flat
    tetrahedra are computed (:func:`_screened`), with the same result."""
    if coarse is not None and mesh.n_tets == 8 * coarse.n_tets:
        parts = blocks(coarse.n_tets, workers)
        found = run(lambda r: _screened(coarse, mesh, 8, r), parts, workers)
    else:
        parts = blocks(mesh.n_tets, workers)
        found = run(lambda r: r.start + _inverted(mesh.points, mesh.tets[r]), parts, workers)
    bad = np.concatenate(found) if found else np.arange(0)
    if len(bad):
        i = int(bad[0])
        raise ValueError(
            f"{name} level {level}: a child of input tet {int(root[i])} is inverted or "
            "flat in double precision; the input tet is too flat to refine this far"
        )
