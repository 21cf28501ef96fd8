"""The children of single cells: :func:`partition` of one triangle or tetrahedron, or of
an array of them, by a scheme of the registry (:mod:`tripart.partitions.registry`) of the
cells' dimension."""

from __future__ import annotations

import numpy as np

from ..core.geometry import ZERO_AREA_RTOL, areas, squared_edge_lengths
from .registry import Scheme, get_scheme
from .tets import TetScheme, partition_tets

__all__ = ["partition"]


def partition(scheme: str | Scheme | TetScheme, triangle: np.ndarray) -> np.ndarray:
    """Children of one triangle, or of an array of triangles, under ``scheme``.

    A tetrahedron ``(4, 3)`` or ``(..., 4, 3)`` gets its children ``(..., c, 4, 3)``
    under a scheme of dimension 3 (``le``, ``8t-le``, ``8t-red``: ``SCHEMES.of_dim(3)``);
    ``le`` then names longest-edge bisection of tetrahedra.

    For a scheme with several tables (``7t-d``, the hybrids) every triangle
    must get the same number of children; otherwise use :meth:`Scheme.apply`,
    which also returns the parent of each child.

    Parameters
    ----------
    scheme : str, Scheme or TetScheme
        A name of :data:`tripart.SCHEMES` or a scheme, of the dimension of the cells.
    triangle : array_like, shape ``(3, d)`` or ``(..., 3, d)``
        One triangle, or an array of triangles, ``d`` = 2 or 3.

    Returns
    -------
    numpy.ndarray, shape ``(c, 3, d)`` or ``(..., c, 3, d)``
        The ``c`` children of each triangle, with its orientation.

    Raises
    ------
    ValueError
        For an unknown scheme, a scheme of the other dimension (a tetrahedron
        scheme on triangles, or the reverse), a wrong shape, a non-finite
        coordinate, a zero-area triangle, or triangles that get different numbers of
        children under a scheme with several tables.

    Examples
    --------
    >>> partition("7t-le", [[0, 0], [3, 0], [1, 1]]).shape
    (7, 3, 2)
    >>> partition("4t-le", np.zeros((5, 2, 3, 2)) + [[0, 0], [3, 0], [1, 1]]).shape
    (5, 2, 4, 3, 2)
    """
    tri = np.asarray(triangle, dtype=float)
    if tri.ndim >= 2 and tri.shape[-2] == 4:  # tetrahedra: the schemes of dimension 3
        return partition_tets(get_scheme(scheme, dim=3), tri)
    if tri.ndim < 2 or tri.shape[-2] != 3 or tri.shape[-1] not in (2, 3):
        raise ValueError(
            f"a triangle is a (3, 2) or (3, 3) array (or (..., 3, d) for many), got shape "
            f"{tri.shape}"
        )
    flat = tri.reshape(-1, 3, tri.shape[-1])
    bad = ~np.isfinite(flat).all(axis=(1, 2))
    where = (lambda i: "") if tri.ndim == 2 else (lambda i: f" (triangle {i} of the array)")
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"the triangle has a non-finite coordinate: {flat[i].tolist()}{where(i)}")
    flat_ = areas(flat) <= ZERO_AREA_RTOL * squared_edge_lengths(flat).max(axis=1)
    if flat_.any():
        i = int(np.flatnonzero(flat_)[0])
        raise ValueError(f"the triangle has zero area: {flat[i].tolist()}{where(i)}")
    s = get_scheme(scheme, dim=2)
    children, parent = s.apply(flat)
    counts = np.bincount(parent, minlength=len(flat))
    if len(flat) and counts.min() != counts.max():
        raise ValueError(
            f"scheme {s.name!r} gives these triangles different numbers of "
            "children; use Scheme.apply for a flat list with parents"
        )
    c = int(counts[0]) if len(flat) else s.max_children
    return children.reshape(tri.shape[:-2] + (c, 3, tri.shape[-1]))
