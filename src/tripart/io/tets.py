"""Tetrahedral meshes in files: a ``meshio.Mesh`` with ``tetra`` cells to a
:class:`~tripart.TetMesh` and back.

**Reading.** Every ``tetra`` block becomes ``TetMesh.tets`` (with its cell data as
``cell_data``: Gmsh physical volumes arrive as ``gmsh:physical`` and
``gmsh:geometrical``), every ``triangle`` block ``TetMesh.faces`` (with its cell
data as ``face_data``: physical surfaces, boundary or inner). Triangles that are no
face of any tetrahedron (a surface beside the volume, not on it) cannot be split
with the tetrahedra: they are dropped, with a warning that says how many. Other
cells (lines, vertices) are dropped with a warning that names them. scikit-fem's facet
masks ``skfem:b:NAME`` of a ``MeshTet.save`` file become tagged faces
(:mod:`tripart.io.skfem_tets`), split with the tetrahedra.

**Writing.** A ``tetra`` block, then a ``triangle`` block of the faces; a data key
that only the tetrahedra (or only the faces) have is filled with 0 or NaN on the
other kind, as for triangles and lines. Gmsh files get blocks by tag group and
entities as :mod:`tripart.io.gmsh` writes them for triangles: volumes own the
nodes no face has. The faces read from scikit-fem's facet masks go back into the masks,
on the refined tetrahedra, for ``MeshTet.load``.
"""

from __future__ import annotations

import warnings

import meshio
import numpy as np

from . import gmsh as _gmsh
from . import skfem_tets as _skfem_tets
from ..core.tetmesh import TET_FACES, TetMesh

#: formats that store surfaces only: refused for a tetrahedral mesh
SURFACE_ONLY = {"stl", "off", "obj", "wkt", "ply", "neuroglancer", "svg"}


def _face_keys(tri: np.ndarray, n: int) -> np.ndarray:
    s = np.sort(np.asarray(tri, dtype=np.int64).reshape(-1, 3), axis=1)
    n = np.int64(max(n, 1))
    return (s[:, 0] * n + s[:, 1]) * n + s[:, 2]


def from_meshio(m: meshio.Mesh, entities: dict | None) -> TetMesh:
    """A :class:`~tripart.TetMesh` of the ``tetra`` and ``triangle`` blocks of ``m``
    (``entities``: a Gmsh 4.1 file's physical tags per entity, or ``None``)."""
    from .reading import _concat, _counts, _tagged

    types = [c.type for c in m.cells]
    tet_blocks = [i for i, t in enumerate(types) if t == "tetra"]
    tri_blocks = [i for i, t in enumerate(types) if t == "triangle"]
    dropped = {t: n for t, n in _counts(m).items() if t not in ("tetra", "triangle")}
    if dropped:
        names = ", ".join(f"{n} {t}" for t, n in dropped.items())
        warnings.warn(
            f"cells other than tetrahedra and triangles are dropped: {names}", stacklevel=4
        )
    points = np.asarray(m.points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"tetrahedra need points with three coordinates, got {points.shape}")
    tags = _gmsh.aligned_tags(m, entities)
    tets, cell_data = _tagged(
        np.concatenate([m.cells[i].data for i in tet_blocks]),
        _concat(tet_blocks, tags, len(types), "cell data"), entities is None,
    )  # fmt: skip
    faces, face_data = np.empty((0, 3), dtype=np.int64), dict[str, np.ndarray]()
    if tri_blocks:
        faces, face_data = _tagged(
            np.concatenate([m.cells[i].data for i in tri_blocks]),
            _concat(tri_blocks, tags, len(types), "face data"), entities is None,
        )  # fmt: skip
        tet_faces = np.asarray(tets, dtype=np.int64)[:, TET_FACES].reshape(-1, 3)
        on = np.isin(_face_keys(faces, len(points)), _face_keys(tet_faces, len(points)))
        if not on.all():
            warnings.warn(
                f"{int((~on).sum())} of {len(faces)} triangles are no face of the "
                "tetrahedra (a surface apart from the volume): they are dropped, and only "
                "faces of the tetrahedra are read (read the surface alone to refine it)",
                stacklevel=4,
            )
            faces = np.asarray(faces)[on]
            face_data = {k: np.asarray(v)[on] for k, v in face_data.items()}
    return _skfem_tets.decode(TetMesh(
        points, tets,
        point_data={k: v for k, v in m.point_data.items() if k != "gmsh:dim_tags"},
        cell_data=cell_data, faces=faces, face_data=face_data, field_data=dict(m.field_data),
    ), stored=tets)  # fmt: skip


def to_meshio(mesh: TetMesh, file_format: str = "vtu") -> meshio.Mesh:
    """A ``meshio.Mesh`` of ``mesh`` for ``file_format``: tetrahedra, then faces."""
    from .writing import blocks

    mesh = _skfem_tets.encode(mesh)
    kinds = [("tetra", mesh.tets, mesh.cell_data, 3)]
    if len(mesh.faces):
        kinds.append(("triangle", mesh.faces, mesh.face_data, 2))
    if file_format in ("gmsh", "gmsh22"):
        return _gmsh.kinds_to_meshio(
            kinds, mesh.points, mesh.point_data, mesh.field_data, file_format
        )
    cells, cell_data = blocks(kinds)
    return meshio.Mesh(
        mesh.points, cells, point_data=dict(mesh.point_data), cell_data=cell_data,
        field_data=dict(mesh.field_data),
    )  # fmt: skip
