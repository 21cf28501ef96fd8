"""New points on the tagged faces of a tetrahedral mesh onto the true geometry.

After a level of ``8t-le`` or ``8t-red`` (:mod:`tripart.refinement.tets`), the new
points (edge midpoints) that lie on the mesh's ``faces`` are moved by the
geometry, as surface points (dimension 2), each with the tag of the refined face
it lies on: the first of the geometry's :func:`~tripart.geometry.tag_keys` that
the ``face_data`` carries (``gmsh:geometrical``, then ``gmsh:physical`` for a CAD
model; tag 0 when it has none), the faces inheriting their parent's tags. A point
on faces of several tags (on a curve between two tagged surfaces) takes the
lowest tag other than 0. Inner points never move. Every tetrahedron with a moved
corner must then keep a positive volume, above ``ZERO_VOLUME_RTOL`` times the
cube of its longest edge (:mod:`tripart.core.tetmesh`); otherwise a
``ValueError`` names the input tetrahedron, the level, the point and where it was
to go, and nothing is returned (:doc:`/guide/geometry`).
"""

from __future__ import annotations

import numpy as np

from ..core.checks import check_count
from ..core.tetmesh import TET_EDGES, ZERO_VOLUME_RTOL, TetMesh, signed_volumes
from ..geometry import as_geometry, tag_keys
from ..partitions.tets import TetScheme
from .onto import _tags, apply_moves, refuse

__all__ = [
    "check_moved_tets", "face_targets", "lowest_tags", "onto_faces", "prepare_tets",
    "refine_tets_onto",
]  # fmt: skip

#: cached properties of a refined mesh that depend on its connectivity only (kept by a move)
_TOPOLOGY = ("_edges", "_faces", "boundary_faces")


def prepare_tets(mesh: TetMesh, geometry: object) -> tuple[object, str | None]:
    """``geometry`` as a callable and the ``face_data`` key its tags come from.

    ``ValueError`` for a mesh without faces (no point would ever move)."""
    g = as_geometry(geometry)
    if len(mesh.faces) == 0:
        raise ValueError(
            "geometry= moves the new points on the mesh's faces, and this tetrahedral mesh "
            "has none: give it its boundary triangles with their tags (from Gmsh: physical "
            "surfaces)"
        )
    return g, next((k for k in tag_keys(g) if k in mesh.face_data), None)


def face_targets(n_old: int, mesh: TetMesh, key: str | None) -> tuple[np.ndarray, np.ndarray]:
    """The points of ``mesh``'s faces from ``n_old`` on, and the tag each moves by: the
    lowest tag other than 0 of the faces that have it (0 if it has no other)."""
    flat = mesh.faces.ravel()
    at = np.flatnonzero(flat >= n_old)
    return lowest_tags(flat[at], np.repeat(_tags(mesh.face_data, key, len(mesh.faces)), 3)[at])


def lowest_tags(ids: np.ndarray, tags: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct point ``ids`` (sorted), each with the lowest of its ``tags`` (one per
    occurrence) other than 0, or 0 if it has no other."""
    order = np.lexsort((tags, tags == 0, ids))  # by point, then nonzero tags first, lowest
    ids, tags = ids[order], tags[order]
    first = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]]) if len(ids) else np.arange(0)
    return ids[first], tags[first]


def onto_faces(
    n_old: int, after: TetMesh, geometry: object, key: str | None, root: np.ndarray, level: int
) -> TetMesh:
    """``after`` (one level of refinement of a mesh of ``n_old`` points) with its new
    points on faces moved by ``geometry``, every tetrahedron they touch checked.

    ``root`` maps ``after``'s tetrahedra into the input mesh, for the message; the
    mesh returned shares the tetrahedra, faces, data and topology of ``after``."""
    ids, tags = face_targets(n_old, after, key)
    done = apply_moves(geometry, after.points, ids, tags, np.full(len(ids), 2), key)
    if done is None:
        return after
    points, moved, ids, tags, old, new = done
    check_moved_tets(points, after.tets, moved, (ids, tags, old, new), root, level)
    out = TetMesh(points, after.tets, after.point_data, after.cell_data, after.faces,
                  after.face_data, after.field_data, validate=False)  # fmt: skip
    for name in _TOPOLOGY:  # the connectivity is the same: its numbering by formula too
        if name in after.__dict__:
            out.__dict__[name] = after.__dict__[name]
    return out


def check_moved_tets(
    points: np.ndarray, tets: np.ndarray, moved: np.ndarray, moves: tuple[np.ndarray, ...],
    root: np.ndarray, level: int | None, number: np.ndarray | None = None,
) -> None:  # fmt: skip
    """The one-line ``ValueError`` of :func:`~tripart.refinement.onto.refuse` if a
    tetrahedron of ``tets`` with a ``moved`` corner is not positive (above
    ``ZERO_VOLUME_RTOL`` times its longest edge cubed). ``moves``: the ``ids`` (sorted),
    ``tags``, ``old`` and ``new`` coordinates of the moved points; ``root`` names each
    row's input tetrahedron, ``number`` (optional) the point as the user sees it."""
    ids, tags, old, new = moves
    rows = np.flatnonzero(moved[tets].any(axis=1))
    xyz = points[tets[rows]]
    vol6 = 6 * signed_volumes(xyz)
    d = xyz[:, TET_EDGES[:, 1]] - xyz[:, TET_EDGES[:, 0]]
    longest = np.sqrt(np.einsum("mki,mki->mk", d, d).max(axis=1))
    bad = vol6 <= ZERO_VOLUME_RTOL * longest**3
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        kid = tets[rows[j]]
        p = int(kid[moved[kid]][0])
        i = int(np.searchsorted(ids, p))
        shown = p if number is None else int(number[p])
        refuse(int(root[rows[j]]), level, shown, old[i], new[i], int(tags[i]),
               bool(vol6[j] > 0), cell="tet")  # fmt: skip


def refine_tets_onto(
    mesh: TetMesh, s: TetScheme, levels: int, geometry: object, soup: bool = False
):  # fmt: skip
    """:func:`tripart.refinement.tets.refine_tets` with each level's new points on the
    faces moved onto ``geometry`` (:func:`onto_faces`); a ``RefineResult``."""
    from .tets import _check_children, refine_tets_once
    from .uniform import RefineResult

    levels = check_count(levels, "levels", 0)
    if soup:
        raise ValueError("geometry= needs conforming refinement (soup shares no points)")
    if not s.conforming:
        raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    g, key = prepare_tets(mesh, geometry)
    parent = np.arange(mesh.n_tets)
    for level in range(1, levels + 1):
        n_old = mesh.n_points
        coarse = mesh
        mesh, step = refine_tets_once(mesh, s, topology=level < levels)
        parent = parent[step]
        _check_children(mesh, parent, s.name, level, coarse=coarse)
        del coarse
        mesh = onto_faces(n_old, mesh, g, key, parent, level)
    return RefineResult(mesh, parent, s.name, levels)  # type: ignore[arg-type]
