"""scikit-fem's named boundaries and subdomains, carried through refinement exactly.

scikit-fem saves a mesh's named boundaries as cell data ``skfem:b:NAME``: one
integer per triangle whose bit ``j`` says that the triangle's local facet ``j``
belongs to the boundary (the bit is set on the triangle on the inner side of
an oriented boundary). Subdomains are cell data ``skfem:s:NAME`` (1 in the
subdomain), and with ``encode_point_data=True`` it also writes 0/1 point data
under the same names. Copied to the children, a facet mask would flag facets
that are not on the boundary, so :func:`decode` turns every flagged facet into
a line cell (line data ``skfem:b:NAME`` = 1, marked by line data
:data:`FACET`), directed so that the flagged triangle lies on its left (in
3-D: in the direction that triangle walks it), which refinement splits like
any boundary line, keeping its direction; and :func:`encode` turns the lines
back into masks on the refined triangles, each child facet flagged on the
child on the same side. (In 3-D the side is known only through orientation:
on a surface whose neighbours walk a shared edge the same way, a facet
flagged on one side may come back on the other.)

**scikit-fem's local facet order.** ``MeshTri`` sorts the vertex ids of each
triangle (``sort_t=True``) and numbers facets by its reference triangle,
``[[0, 1], [1, 2], [0, 2]]``: with sorted vertices ``a < b < c``, facet 0 is
``ab``, facet 1 is ``bc`` and facet 2 is ``ac``, whatever order the file
stores.

Point data indicators with a cell data counterpart are not interpolated: they
are dropped on reading and recomputed on writing from the refined boundary
facets (their vertices) or subdomain cells (their vertices), as scikit-fem's
``_encode_point_data`` computes them. Indicators without a counterpart are
ordinary point data, with a warning.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

from ..core.mesh import TriMesh
from ..core.tetmesh import TetMesh

BOUNDARY = "skfem:b:"
SUBDOMAIN = "skfem:s:"
#: line data marking the lines :func:`decode` made from facet masks (removed on writing)
FACET = "tripart:skfem-facet"
#: field data naming the point data indicators to recompute on writing
POINT_DATA = "tripart:skfem-point-data"
#: scikit-fem's reference triangle facets, as positions in the sorted vertex ids
_FACETS = np.array([[0, 1], [1, 2], [0, 2]])


def _fill(like: np.ndarray, n: int) -> np.ndarray:
    value = np.nan if np.issubdtype(like.dtype, np.inexact) else 0
    return np.full((n,) + like.shape[1:], value, dtype=like.dtype)


def _masks(
    cell_data: Mapping[str, np.ndarray], n_facets: int = 3, cell: str = "triangle"
) -> dict[str, np.ndarray]:
    """The ``skfem:b:`` cell data that are valid facet masks (an integer ``0 .. 2**n_facets
    - 1`` a cell: 0..7 a triangle, 0..15 a tetrahedron)."""
    out = {}
    top = 1 << n_facets
    for key, val in cell_data.items():
        if not key.startswith(BOUNDARY):
            continue
        v = np.asarray(val)
        real = np.issubdtype(v.dtype, np.integer) or np.issubdtype(v.dtype, np.floating)
        ok = v.ndim == 1 and real
        if ok and not np.issubdtype(v.dtype, np.integer):  # Gmsh and others store doubles
            ok = bool(np.all(np.isfinite(v))) and np.array_equal(v, np.round(v))
        ok = ok and (len(v) == 0 or (v.min() >= 0 and v.max() < top))
        if not ok:
            warnings.warn(
                f"cell data {key!r} looks like a scikit-fem facet mask but is not one "
                f"(an integer 0..{top - 1} per {cell}); it is carried as per-cell data",
                stacklevel=4,
            )
            continue
        out[key] = v.astype(np.int64)
    return out


def point_indicators(
    point_data: Mapping[str, np.ndarray], cell_data: Mapping[str, np.ndarray],
    masks: Mapping[str, np.ndarray],
) -> list[str]:  # fmt: skip
    """The point data indicators to drop on reading and recompute on writing: those with
    a facet mask or a subdomain counterpart (the others warn: they are interpolated)."""
    subdomains = {k for k in cell_data if k.startswith(SUBDOMAIN)}
    recompute = [
        k for k in point_data
        if (k.startswith(BOUNDARY) and k in masks) or (k.startswith(SUBDOMAIN) and k in subdomains)
    ]  # fmt: skip
    for key in point_data:
        if key.startswith((BOUNDARY, SUBDOMAIN)) and key not in recompute:
            warnings.warn(
                f"point data {key!r} is a scikit-fem indicator without its cell data; "
                "it is interpolated like other point data",
                stacklevel=5,
            )
    return recompute


def decode(mesh: TriMesh) -> TriMesh:
    """Facet masks as tagged line cells; point indicators with a counterpart dropped."""
    masks = _masks(mesh.cell_data)
    recompute = point_indicators(mesh.point_data, mesh.cell_data, masks)
    if not masks and not recompute:
        return mesh
    t = mesh.triangles
    any_bit = np.zeros(len(t), dtype=np.int64)
    for m in masks.values():
        any_bit |= m
    flagged = np.flatnonzero(any_bit)
    bits = (any_bit[flagged, None] >> np.arange(3)) & 1
    row, j = np.nonzero(bits)  # one line per flagged (triangle, local facet)
    cell = flagged[row]
    s, at = np.sort(t[cell], axis=1), np.arange(len(cell))
    new = _directions(mesh, cell, s[at, _FACETS[j, 0]], s[at, _FACETS[j, 1]])
    k_old, k_new = len(mesh.lines), len(new)
    line_data = {
        key: np.concatenate([val, _fill(val, k_new)]) for key, val in mesh.line_data.items()
    }
    line_data[FACET] = np.r_[np.zeros(k_old, np.int8), np.ones(k_new, np.int8)]
    for key, m in masks.items():
        line_data[key] = np.r_[np.zeros(k_old, np.int8), ((m[cell] >> j) & 1).astype(np.int8)]
    field_data = dict(mesh.field_data)
    if recompute:
        field_data[POINT_DATA] = np.array(recompute)
    return TriMesh(
        mesh.points, t,
        {k: v for k, v in mesh.point_data.items() if k not in recompute},
        {k: v for k, v in mesh.cell_data.items() if k not in masks},
        np.concatenate([mesh.lines, new]), line_data, field_data, validate=False,
    )  # fmt: skip


def _on_left(points: np.ndarray, u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Does ``w`` lie left of the directed segment ``u -> v``? (2-D; for 3-D points the
    side has no sign and this is all False)"""
    if points.shape[1] != 2:
        return np.zeros(len(u), dtype=bool)
    a, b = points[v] - points[u], points[w] - points[u]
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0] > 0


def _directions(mesh: TriMesh, cell: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Facets ``lo``-``hi`` of ``cell`` as directed lines that say which side ``cell`` is on:
    in 2-D with ``cell`` on the left, in 3-D the way ``cell`` walks the edge."""
    t = mesh.triangles[cell]
    w = t.sum(axis=1) - lo - hi
    keep: np.ndarray
    if mesh.dim == 2:
        keep = _on_left(mesh.points, lo, hi, w)
    else:
        pos_lo = np.argmax(t == lo[:, None], axis=1)
        pos_hi = np.argmax(t == hi[:, None], axis=1)
        keep = (pos_hi - pos_lo) % 3 == 1
    fwd: np.ndarray = np.c_[lo, hi]  # (np.c_ is untyped: a typed name for np.where)
    rev: np.ndarray = np.c_[hi, lo]
    return np.where(keep[:, None], fwd, rev)


def _owners(mesh: TriMesh, lines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each directed line, the triangle on the side the line names (see
    :func:`_directions`; the only one when one triangle has the edge) and its local edge
    (``i`` to ``i + 1``); ``-1`` where no triangle has the edge. Only triangles with two
    vertices on lines are searched."""
    t, n = mesh.triangles, np.int64(max(mesh.n_points, 1))
    on = np.zeros(mesh.n_points, dtype=bool)
    on[lines.ravel()] = True
    x = on[t]
    a, b, c = x[:, 0], x[:, 1], x[:, 2]
    near = np.flatnonzero((a & b) | (c & (a | b)))  # two of three vertices on lines
    tn = t[near]
    nxt = np.roll(tn, -1, axis=1)
    key = (np.minimum(tn, nxt) * n + np.maximum(tn, nxt)).ravel()
    order = np.argsort(key, kind="stable")
    skey = key[order]
    u, v = lines[:, 0], lines[:, 1]
    q = np.minimum(u, v) * n + np.maximum(u, v)
    first = np.searchsorted(skey, q, side="left")
    count = np.searchsorted(skey, q, side="right") - first
    found = np.full(len(lines), -1, dtype=np.int64)
    has = count > 0
    found[has] = order[first[has]]
    two = np.flatnonzero(count > 1)  # an edge of two triangles: pick by side
    if len(two):
        a, b = order[first[two]], order[first[two] + 1]
        found[two] = np.where(_named_side(tn, mesh.points, a, u[two], v[two]), a, b)
    cell = np.where(found >= 0, near[found // 3], -1)
    return cell, found % 3


def _named_side(
    triangles: np.ndarray, points: np.ndarray, half: np.ndarray, u: np.ndarray, v: np.ndarray
) -> np.ndarray:
    """Is the triangle of half-edge ``half`` (``3 * row + local`` of ``triangles``) on the
    side that the directed line ``u -> v`` names?"""
    t = triangles[half // 3]
    if points.shape[1] == 2:
        return _on_left(points, u, v, t.sum(axis=1) - u - v)
    return t[np.arange(len(half)), half % 3] == u


def indicator_values(
    mesh: TriMesh | TetMesh, cells: np.ndarray, cell_data: Mapping[str, np.ndarray],
    facet_vertices: Mapping[str, np.ndarray],
) -> dict[str, np.ndarray]:  # fmt: skip
    """``mesh``'s point data with the indicators named in its field data recomputed (on
    writing, triangles or tetrahedra alike): 1 at the vertices of a boundary's facets
    (``facet_vertices``) or of a subdomain's ``cells``, else 0."""
    point_data = dict(mesh.point_data)
    for key in np.asarray(mesh.field_data.get(POINT_DATA, [])).tolist():
        ind = np.zeros(mesh.n_points)
        if key.startswith(BOUNDARY):
            ind[facet_vertices.get(key, [])] = 1
        elif key in cell_data:
            ind[cells[np.asarray(cell_data[key]) != 0].ravel()] = 1
        point_data[key] = ind
    return point_data


def encode(mesh: TriMesh) -> TriMesh:
    """The lines :func:`decode` made, back into facet masks on the (refined) triangles,
    and the point indicators recomputed; a mesh without them is returned as it is."""
    if FACET not in mesh.line_data and POINT_DATA not in mesh.field_data:
        return mesh
    t = mesh.triangles
    synthetic = np.asarray(mesh.line_data.get(FACET, np.zeros(len(mesh.lines)))) == 1
    keys = [k for k in mesh.line_data if k.startswith(BOUNDARY)]
    lines = mesh.lines[synthetic]
    cell, local = _owners(mesh, lines)
    if np.any(cell < 0):
        warnings.warn(
            f"{int(np.sum(cell < 0))} scikit-fem boundary facets are not edges of the "
            "triangles; they are left out of the boundary masks",
            stacklevel=4,
        )
    ok = cell >= 0
    cell_data = dict(mesh.cell_data)
    facet_vertices = {}
    for key in keys:
        on = ok & (np.asarray(mesh.line_data[key])[synthetic] != 0)
        c, i = cell[on], local[on]
        u, v = t[c, i], t[c, (i + 1) % 3]
        lo, hi = np.minimum(u, v), np.maximum(u, v)
        s = np.sort(t[c], axis=1)
        r_lo, r_hi = np.argmax(s == lo[:, None], axis=1), np.argmax(s == hi[:, None], axis=1)
        j = np.where(r_lo + r_hi == 1, 0, np.where(r_lo + r_hi == 3, 1, 2))  # _FACETS order
        mask = np.zeros(len(t), dtype=np.int64)
        np.bitwise_or.at(mask, c, np.left_shift(1, j))
        cell_data[key] = mask
        facet_vertices[key] = np.r_[lo, hi]
    empty = [] if synthetic.any() else [k for k in keys if not np.any(cell_data[k])]
    if empty:
        warnings.warn(
            f"scikit-fem boundaries {', '.join(map(repr, empty))} are written without facets "
            "(the mesh has no facet lines left: --soup drops lines)",
            stacklevel=4,
        )
    point_data = indicator_values(mesh, t, cell_data, facet_vertices)
    drop = {FACET, *keys}
    line_data = {k: v[~synthetic] for k, v in mesh.line_data.items() if k not in drop}
    field_data = {k: v for k, v in mesh.field_data.items() if k != POINT_DATA}
    return TriMesh(
        mesh.points, t, point_data, cell_data, mesh.lines[~synthetic], line_data, field_data,
        validate=False,
    )  # fmt: skip


def n_file_lines(mesh: TriMesh) -> int:
    """How many line cells writing ``mesh`` puts in a file: the lines :func:`decode` made
    from facet masks go back into the masks."""
    mark = mesh.line_data.get(FACET)
    return len(mesh.lines) if mark is None else int(np.count_nonzero(np.asarray(mark) != 1))
