"""Conforming local refinement of tetrahedral meshes by longest-edge bisection.

Rivara's LE-local algorithm (the ``le`` table, :doc:`/design/tetrahedra`), one
round at a time, each round array operations over the tetrahedra it bisects and
their neighbours (:mod:`tripart.refinement.tet_rounds`):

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
from .local_results import LocalRefineResult, LocalRefineStats
from .tet_lookup import BASE, _Midpoints
from .tet_rounds import _triangle_ids, bisect_rounds
from .tets import _check_children

__all__ = ["TET_FAMILIES", "refine_local_tets", "tet_family"]

#: the families of local refinement of tetrahedra (``"auto"`` picks the first)
TET_FAMILIES = ("bisect",)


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


def _input_edge_ids(mesh: TetMesh, keys: np.ndarray, local: np.ndarray) -> np.ndarray:
    """The edge ids of the input's edges ``keys`` (:meth:`~tripart.TetMesh.edge_ids`).
    A mesh built from arrays numbers its edges in the order of their sorted keys, so
    before its edges are made the ids are ranks among the keys of its tets' local edges
    ``local`` (sorted), with no sort of the mesh's edges."""
    if len(keys) == 0:
        return np.arange(0)
    if "_edges" in mesh.__dict__ or len(local) == 0:  # numbered already (maybe by formula)
        return mesh.edge_ids(np.stack(np.divmod(keys, BASE), axis=1))
    first = np.ones(len(local), dtype=np.int64)
    first[1:] = local[1:] != local[:-1]
    return (np.cumsum(first) - 1)[np.searchsorted(local, keys)]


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
    mids = _Midpoints()
    res = bisect_rounds(mesh.points, mesh.tets, mask, mids, mesh.faces, point_data)
    parent, rounds = res.parent, res.n_rounds
    take = lambda data, rows: {k: np.take(v, rows, axis=0) for k, v in data.items()}
    out = TetMesh(
        res.points, res.tets, res.point_data, take(mesh.cell_data, parent),
        res.faces, take(mesh.face_data, res.face_parent),
        mesh.field_data, validate=False,
    )  # fmt: skip
    if rounds:
        _check_children(out, parent, "le", rounds)
    split = _input_edge_ids(mesh, mids.keys[mids.keys % BASE < n_in], res.input_keys)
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
