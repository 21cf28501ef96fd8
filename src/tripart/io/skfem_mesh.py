"""scikit-fem meshes in memory: :func:`to_skfem` and :func:`from_skfem`.

The files of :mod:`tripart.io.skfem` store scikit-fem's named boundaries as facet
masks; in memory a tripart mesh holds them as tagged lines (faces for tetrahedra)
and a scikit-fem mesh as arrays of facet indices. These two functions convert
between the two without a file, so one loop can refine with tripart and solve with
scikit-fem. A named boundary ``NAME`` is the line data ``skfem:b:NAME`` (1 on its
lines), a subdomain ``NAME`` the cell data ``skfem:s:NAME`` (1 in it), the names
scikit-fem's own files use. scikit-fem is imported inside the functions only.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from ..core.mesh import TriMesh
from ..core.tetmesh import TetMesh
from .skfem import BOUNDARY, FACET, SUBDOMAIN, _directions, _on_left
from .skfem_tets import positive_side, toward

#: Gmsh's physical tags, named by ``field_data`` entries ``name: [tag, dim]``
_PHYSICAL = "gmsh:physical"


def from_skfem(m: Any) -> TriMesh | TetMesh:
    """A scikit-fem ``MeshTri`` (or ``MeshTet``) as a tripart mesh, with its tags.

    Points and cells are copied in the same order (``m.p.T``, ``m.t.T``). Every
    named boundary becomes line cells (faces for a ``MeshTet``) with line data
    ``skfem:b:NAME`` = 1, every subdomain cell data ``skfem:s:NAME`` = 1 (0
    elsewhere). A triangle mesh's boundary lines are directed so that the
    triangle on the boundary's side (``m.f2t[ori, facet]``; the first one
    without orientation) lies on their left, a tetrahedral mesh's faces oriented
    so that the tetrahedron on that side lies on the positive side of their normal
    (:mod:`tripart.io.skfem_tets`), so refinement keeps the side, and
    :func:`tripart.io.write` stores them as scikit-fem's facet masks.

    Parameters
    ----------
    m : skfem.MeshTri or skfem.MeshTet
        A mesh of linear triangles (2-D or 3-D points) or linear tetrahedra.

    Returns
    -------
    TriMesh or TetMesh
        :class:`~tripart.TriMesh` for a ``MeshTri``, :class:`~tripart.TetMesh`
        for a ``MeshTet`` (a tetrahedron of negative volume is turned, with a
        warning, so its vertex order may differ; the set of vertices is kept).

    Raises
    ------
    ValueError
        For another kind of scikit-fem mesh (quadrilaterals, hexahedra, meshes of
        higher order), or an oriented boundary that names the outer side of a
        facet on the boundary.

    See Also
    --------
    to_skfem : the other way.

    Examples
    --------
    >>> import skfem, tripart
    >>> m = skfem.MeshTri.init_symmetric().with_boundaries({"left": lambda x: x[0] == 0})
    >>> mesh = tripart.io.from_skfem(m)
    >>> mesh.n_triangles, mesh.lines.tolist(), mesh.line_data["skfem:b:left"].tolist()
    (4, [[3, 0]], [1])
    """
    import skfem

    if type(m) not in (skfem.MeshTri1, skfem.MeshTet1):
        raise ValueError(
            f"from_skfem takes a MeshTri or a MeshTet of linear cells, not {type(m).__name__}"
        )
    points, cells = np.asarray(m.p, dtype=float).T, np.asarray(m.t).T.astype(np.int64)
    tets = cells.shape[1] == 4
    cell_data = {
        SUBDOMAIN + name: np.isin(np.arange(len(cells)), np.asarray(s)).astype(np.int8)
        for name, s in (m.subdomains or {}).items()
    }
    f2t = np.asarray(m.f2t)
    pairs, names = [], {}
    for name, b in (m.boundaries or {}).items():
        facets = np.asarray(b, dtype=np.int64).ravel()
        ori = getattr(b, "ori", None)
        ori = np.zeros(len(facets), np.int64) if ori is None else np.asarray(ori, np.int64)
        cell = f2t[ori, facets]
        if np.any(cell < 0):
            raise ValueError(
                f"boundary {name!r} is oriented to the outside of a facet on the boundary "
                f"(facet {int(facets[np.argmax(cell < 0)])})"
            )
        names[name] = facets * 2 + ori
        pairs.append(names[name])
    key = np.unique(np.concatenate(pairs)) if pairs else np.zeros(0, np.int64)
    facet, side = key // 2, key % 2
    vertices = np.asarray(m.facets).T[facet].astype(np.int64)
    data = {BOUNDARY + name: np.isin(key, k).astype(np.int8) for name, k in names.items()}
    if tets:  # faces toward the tetrahedron on the boundary's side, as files give them
        faces = toward(points, vertices, cells[f2t[side, facet]])
        data[FACET] = np.ones(len(faces), np.int8)
        return TetMesh(points, cells, cell_data=cell_data, faces=faces, face_data=data)
    base = TriMesh(points, cells, validate=False)
    lines = _directions(base, f2t[side, facet], vertices[:, 0], vertices[:, 1])
    data[FACET] = np.ones(len(lines), np.int8)
    return TriMesh(points, cells, cell_data=cell_data, lines=lines, line_data=data)


def to_skfem(mesh: TriMesh | TetMesh, sort_t: bool = False) -> Any:
    """A tripart mesh as a scikit-fem ``MeshTri`` (or ``MeshTet``), with its tags.

    The arrays are contiguous copies in the same order (``p = points.T``,
    ``t = cells.T``). Named boundaries come from the line data (face data of a
    :class:`~tripart.TetMesh`), subdomains from the cell data:

    - ``skfem:b:NAME`` / ``skfem:s:NAME`` give ``NAME`` (the lines or cells
      where it is not 0);
    - any other integer tag ``KEY`` gives ``KEY`` when it is 0/1, else one set
      ``KEY:VALUE`` per nonzero value, named by ``field_data`` for
      ``gmsh:physical`` (``{name: [tag, dim]}``).

    Boundaries are sorted arrays of facet indices. The lines (faces)
    :func:`from_skfem` or :func:`tripart.io.read` made keep their side: where it
    is the second cell of a facet (``m.f2t[1]``), the boundary is a
    ``skfem.generic_utils.OrientedBoundary``.

    Parameters
    ----------
    mesh : TriMesh or TetMesh
        The mesh; its points must have the dimension scikit-fem expects.
    sort_t : bool, default False
        Sort each cell's vertex ids, as ``MeshTri`` does by default; the default
        keeps tripart's order, so the round trip is exact.

    Returns
    -------
    skfem.MeshTri or skfem.MeshTet
        The mesh with ``boundaries`` and ``subdomains`` (``None`` when there are
        none).

    Warns
    -----
    UserWarning
        For tagged lines (faces) that are not facets of the mesh: they are left
        out.

    See Also
    --------
    from_skfem : the other way.

    Examples
    --------
    >>> import tripart
    >>> m = tripart.io.to_skfem(tripart.examples.example("square"))
    >>> type(m).__name__, sorted(m.boundaries), len(m.boundaries["boundary:1"])
    ('MeshTri1', ['boundary:1', 'boundary:2', 'boundary:3', 'boundary:4'], 8)
    """
    import skfem
    from skfem.generic_utils import OrientedBoundary

    tets = isinstance(mesh, TetMesh)
    if isinstance(mesh, TetMesh):
        cls, cells, facets, fdata = skfem.MeshTet1, mesh.tets, mesh.faces, mesh.face_data
    elif isinstance(mesh, TriMesh):
        cls, cells, facets, fdata = skfem.MeshTri1, mesh.triangles, mesh.lines, mesh.line_data
    else:
        raise ValueError(f"to_skfem takes a TriMesh or a TetMesh, not {type(mesh).__name__}")
    p = np.ascontiguousarray(np.asarray(mesh.points, dtype=np.float64).T)
    m = cls(p, np.ascontiguousarray(np.asarray(cells).T), sort_t=sort_t)
    dim = 3 if tets else 2
    subdomains = {k: np.flatnonzero(v) for k, v in _tags(mesh.cell_data, SUBDOMAIN, mesh, dim)}
    fid = _facet_ids(np.asarray(m.facets).T, np.asarray(facets))
    if np.any(fid < 0):
        warnings.warn(
            f"{int(np.sum(fid < 0))} tagged {'faces' if tets else 'lines'} are not facets of "
            "the mesh; they are left out of the boundaries",
            stacklevel=2,
        )
    ori = np.zeros(len(fid), dtype=np.int64)
    if isinstance(mesh, TriMesh) and FACET in fdata:
        ori = _sides(mesh, np.asarray(m.f2t), fid, np.asarray(fdata[FACET]) == 1)
    elif FACET in fdata:  # a face names the tetrahedron on its positive side
        f2t, at = np.asarray(m.f2t), np.flatnonzero((np.asarray(fdata[FACET]) == 1) & (fid >= 0))
        at = at[f2t[1, fid[at]] >= 0]  # a facet of one tetrahedron has one side
        ori[at] = positive_side(mesh.points, facets[at], cells[f2t[1, fid[at]]])
    boundaries = {}
    for name, on in _tags(fdata, BOUNDARY, mesh, dim - 1):
        on = on & (fid >= 0)
        key = np.unique(fid[on] * 2 + ori[on])
        f, o = key // 2, key % 2
        boundaries[name] = OrientedBoundary(f, o) if o.any() else f
    return cls(m.p, m.t, _boundaries=boundaries or None, _subdomains=subdomains or None,
               sort_t=False)  # (m.t is sorted already if asked)


def _tags(data, prefix: str, mesh, dim: int):
    """``(name, mask)`` for the sets in ``data`` (see :func:`to_skfem`), skfem's first."""
    names = {}
    for key, val in mesh.field_data.items():
        v = np.asarray(val).ravel()
        if len(v) == 2 and np.issubdtype(v.dtype, np.number) and int(v[1]) == dim:
            names[int(v[0])] = key
    ours, others = [], []
    for key, val in data.items():
        v = np.asarray(val)
        if key == FACET or v.ndim != 1 or not np.issubdtype(v.dtype, np.number):
            continue
        if not np.all(np.isfinite(v)) or not np.array_equal(v, np.round(v)):
            continue
        if key.startswith((BOUNDARY, SUBDOMAIN)):
            if key.startswith(prefix):
                ours.append((key[len(prefix):], v != 0))
            continue
        values = np.unique(v[v != 0]).astype(np.int64)
        if set(values.tolist()) <= {1}:
            others.append((key, v != 0))
            continue
        for x in values.tolist():
            label = names.get(x) if key == _PHYSICAL else None
            others.append((label or f"{key}:{x}", v == x))
    return others + ours  # (a later name wins in the dict: scikit-fem's own)


def _facet_ids(facets: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The index in ``facets`` (sorted vertex ids per row) of each row; -1 if none."""
    if len(rows) == 0:
        return np.zeros(0, dtype=np.int64)
    both = np.concatenate([np.sort(facets, axis=1), np.sort(rows, axis=1)]).astype(np.int64)
    _, inv = np.unique(both, axis=0, return_inverse=True)
    inv = inv.ravel()
    ids = np.full(int(inv.max()) + 1, -1, dtype=np.int64)
    ids[inv[: len(facets)]] = np.arange(len(facets))
    return ids[inv[len(facets):]]


def _sides(mesh: TriMesh, f2t: np.ndarray, fid: np.ndarray, directed: np.ndarray) -> np.ndarray:
    """1 where a directed line names the second triangle of its facet (``f2t[1]``)."""
    ori = np.zeros(len(fid), dtype=np.int64)
    at = np.flatnonzero(directed & (fid >= 0))
    at = at[f2t[1, fid[at]] >= 0]  # a facet of one triangle has one side
    u, v = mesh.lines[at, 0], mesh.lines[at, 1]
    t = mesh.triangles[f2t[1, fid[at]]]
    if mesh.dim == 2:
        ori[at] = _on_left(mesh.points, u, v, t.sum(axis=1) - u - v)
    else:  # the triangle walks u -> v
        pu, pv = np.argmax(t == u[:, None], axis=1), np.argmax(t == v[:, None], axis=1)
        ori[at] = (pv - pu) % 3 == 1
    return ori
