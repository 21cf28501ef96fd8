"""scikit-fem's named boundaries of ``MeshTet`` files, carried through refinement exactly.

A ``MeshTet.save`` file stores each named boundary as cell data ``skfem:b:NAME`` of
the tetrahedra: one integer per tetrahedron whose bit ``j`` says that its local facet
``j`` belongs to the boundary, set on the tetrahedron on the boundary's side (for a
facet on the outer boundary, its only tetrahedron). Unlike ``MeshTri``, ``MeshTet``
keeps each tetrahedron's vertices in the order stored (``sort_t=False``) and numbers
its facets by the reference tetrahedron, ``[[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2,
3]]``, as positions in that order: facet ``j`` omits the vertex in column ``3 - j``.
The masks are therefore read against the file's vertex order (before tripart turns a
negatively oriented tetrahedron, which exchanges its columns 2 and 3) and written
against the order tripart writes. Copied to the children, a mask would flag facets that are not
on the boundary (the children's facets are other ones), so, as for triangles
(:mod:`tripart.io.skfem`):

* :func:`decode` turns every flagged facet into a face of the
  :class:`~tripart.TetMesh` (face data ``skfem:b:NAME`` = 1, marked by face data
  :data:`~tripart.io.skfem.FACET`), oriented so that the flagged tetrahedron lies on
  the positive side of its normal; refinement splits it with its face and keeps its
  orientation;
* :func:`encode` turns the marked faces back into masks on the (refined) tetrahedra:
  each face flags the tetrahedron on the positive side of its normal, so every
  child facet is flagged on the child on the same side as its parent was.

Subdomains (``skfem:s:NAME``) describe cells and are inherited. Point data indicators
written with ``encode_point_data=True`` are dropped on reading and recomputed on
writing (the vertices of the boundary's facets, of the subdomain's cells), as in 2-D.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..core.tetmesh import TET_FACES, TetMesh
from .skfem import BOUNDARY, FACET, POINT_DATA, _fill, _masks, indicator_values, point_indicators

#: scikit-fem's reference tetrahedron facets, as columns of the stored vertex order; facet
#: ``j`` omits the vertex in column ``3 - j`` (the face ``TET_FACES[3 - j]``)
FACETS = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])


def _side(points: np.ndarray, faces: np.ndarray, apex: np.ndarray) -> np.ndarray:
    """``det[b - a, c - a, apex - a]`` of each face ``a b c``: > 0 where ``apex`` lies on
    the positive side of the face's normal."""
    a, b, c = (points[faces[:, i]] for i in range(3))
    return np.einsum("mi,mi->m", np.cross(b - a, c - a), points[apex] - a)


def toward(points: np.ndarray, faces: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """``faces (k, 3)``, each turned where needed so that its tetrahedron of ``tets (k, 4)``
    (the one on the boundary's side) lies on the positive side of its normal."""
    faces = np.array(faces, dtype=np.int64).reshape(-1, 3)
    apex = np.asarray(tets, dtype=np.int64).sum(axis=1) - faces.sum(axis=1)
    turn = _side(points, faces, apex) < 0
    faces[turn] = faces[turn][:, [0, 2, 1]]
    return faces


def positive_side(points: np.ndarray, faces: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Whether each tetrahedron of ``tets (k, 4)`` lies on the positive side of its face."""
    faces, tets = np.asarray(faces, dtype=np.int64), np.asarray(tets, dtype=np.int64)
    return _side(points, faces, tets.sum(axis=1) - faces.sum(axis=1)) > 0


def decode(mesh: TetMesh, stored: np.ndarray | None = None) -> TetMesh:
    """Facet masks as marked faces, oriented toward their flagged tetrahedron; point
    indicators with a cell data counterpart dropped (see the module docstring).

    ``stored (m, 4)``: the tetrahedra in the file's vertex order, which the masks
    refer to (default ``mesh.tets``)."""
    masks = _masks(mesh.cell_data, 4, "tetrahedron")
    recompute = point_indicators(mesh.point_data, mesh.cell_data, masks)
    if not masks and not recompute:
        return mesh
    t = mesh.tets
    s = np.asarray(t if stored is None else stored, dtype=np.int64)
    any_bit = np.zeros(len(t), dtype=np.int64)
    for m in masks.values():
        any_bit |= m
    flagged = np.flatnonzero(any_bit)
    row, j = np.nonzero((any_bit[flagged, None] >> np.arange(4)) & 1)
    cell = flagged[row]  # one face per flagged (tetrahedron, local facet)
    new = toward(mesh.points, np.take_along_axis(s[cell], FACETS[j], axis=1), s[cell])
    k_old, k_new = len(mesh.faces), len(new)
    face_data = {
        key: np.concatenate([val, _fill(val, k_new)]) for key, val in mesh.face_data.items()
    }
    face_data[FACET] = np.r_[np.zeros(k_old, np.int8), np.ones(k_new, np.int8)]
    for key, m in masks.items():
        face_data[key] = np.r_[np.zeros(k_old, np.int8), ((m[cell] >> j) & 1).astype(np.int8)]
    field_data = dict(mesh.field_data)
    if recompute:
        field_data[POINT_DATA] = np.array(recompute)
    return TetMesh(
        mesh.points, t,
        point_data={k: v for k, v in mesh.point_data.items() if k not in recompute},
        cell_data={k: v for k, v in mesh.cell_data.items() if k not in masks},
        faces=np.concatenate([mesh.faces, new]), face_data=face_data, field_data=field_data,
        validate=False,
    )  # fmt: skip


def _owners(mesh: TetMesh, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tetrahedron on the positive side of each face and its local face (``TET_FACES``
    order, face ``i`` opposite vertex ``i``); ``-1, -1`` where no tetrahedron has it there."""
    t = mesh.tets
    local = np.sort(t[:, TET_FACES].reshape(-1, 3), axis=1)
    both = np.concatenate([local, np.sort(faces, axis=1)]).astype(np.int64)
    _, inv = np.unique(both, axis=0, return_inverse=True)
    inv = inv.ravel()
    tet_inv, face_inv = inv[: len(local)], inv[len(local):]
    order = np.argsort(tet_inv, kind="stable")
    lo = np.searchsorted(tet_inv[order], face_inv, side="left")
    hi = np.searchsorted(tet_inv[order], face_inv, side="right")
    cell = np.full(len(faces), -1, dtype=np.int64)
    where = np.full(len(faces), -1, dtype=np.int64)
    for k in range(2):  # a face has at most two tetrahedra (a conforming mesh)
        at = np.flatnonzero(lo + k < hi)
        h = order[lo[at] + k]
        c, i = h // 4, h % 4
        pos = _side(mesh.points, faces[at], t[c, i]) > 0
        cell[at[pos]], where[at[pos]] = c[pos], i[pos]
    return cell, where


def encode(mesh: TetMesh) -> TetMesh:
    """The faces :func:`decode` made, back into facet masks on the (refined) tetrahedra,
    and the point indicators recomputed; a mesh without them is returned as it is."""
    if FACET not in mesh.face_data and POINT_DATA not in mesh.field_data:
        return mesh
    t = mesh.tets
    synthetic = np.asarray(mesh.face_data.get(FACET, np.zeros(len(mesh.faces)))) == 1
    keys = [k for k in mesh.face_data if k.startswith(BOUNDARY)]
    faces = mesh.faces[synthetic]
    cell, local = _owners(mesh, faces)
    if np.any(cell < 0):
        warnings.warn(
            f"{int(np.sum(cell < 0))} scikit-fem boundary facets are not faces of the "
            "tetrahedra; they are left out of the boundary masks",
            stacklevel=4,
        )
    ok = cell >= 0
    j = 3 - local  # local face i omits vertex i: scikit-fem's facet 3 - i
    cell_data = dict(mesh.cell_data)
    facet_vertices = {}
    for key in keys:
        on = ok & (np.asarray(mesh.face_data[key])[synthetic] != 0)
        mask = np.zeros(len(t), dtype=np.int64)
        np.bitwise_or.at(mask, cell[on], np.left_shift(1, j[on]))
        cell_data[key] = mask
        facet_vertices[key] = faces[on].ravel()
    point_data = indicator_values(mesh, t, cell_data, facet_vertices)
    drop = {FACET, *keys}
    return TetMesh(
        mesh.points, t, point_data=point_data, cell_data=cell_data,
        faces=mesh.faces[~synthetic],
        face_data={k: v[~synthetic] for k, v in mesh.face_data.items() if k not in drop},
        field_data={k: v for k, v in mesh.field_data.items() if k != POINT_DATA},
        validate=False,
    )  # fmt: skip


__all__ = ["FACETS", "decode", "encode", "positive_side", "toward"]
