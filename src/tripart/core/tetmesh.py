"""The immutable tetrahedral mesh; its edges numbered by integer keys, one sort.

Local edge ``k`` of a tetrahedron ``(v0, v1, v2, v3)`` joins the vertices
:data:`TET_EDGES` ``[k]``: 01, 02, 03, 12, 13, 23. Boundary or tagged triangles
(``faces``, the analogue of :attr:`tripart.TriMesh.lines`) carry ``face_data``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from .edges import sorted_unique
from .mesh import _frozen, _frozen_data, check_indices, check_points
from .threads import blocks, default_workers, run

__all__ = ["TET_EDGES", "TET_FACES", "TetMesh", "signed_volumes", "tet_edge_keys", "tet_face_keys"]

#: local edges of a tetrahedron, in the order of ``tet_edges``
TET_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])
#: local faces of a tetrahedron, face ``i`` opposite vertex ``i``, outward when the tet is
#: positively oriented
TET_FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
#: relative size under which a tetrahedron's volume counts as zero: ``6 |V|`` at most this
#: times the cube of its longest edge
ZERO_VOLUME_RTOL = 1e-12


def signed_volumes(xyz: np.ndarray) -> np.ndarray:
    """Signed volumes ``det[B-A, C-A, D-A] / 6`` of tetrahedra ``xyz (..., 4, 3)``."""
    xyz = np.asarray(xyz, dtype=float)
    d = xyz[..., 1:, :] - xyz[..., :1, :]
    return np.einsum("...i,...i->...", d[..., 0, :], np.cross(d[..., 1, :], d[..., 2, :])) / 6


def tet_edge_keys(tets: np.ndarray, n_points: int) -> np.ndarray:
    """Integer key ``lo * n + hi`` of the six local edges of every tetrahedron, ``(m, 6)``."""
    t = np.asarray(tets, dtype=np.int64)
    a, b = t[:, TET_EDGES[:, 0]], t[:, TET_EDGES[:, 1]]
    return np.minimum(a, b) * np.int64(max(n_points, 1)) + np.maximum(a, b)


def tet_face_keys(tets: np.ndarray, n_points: int) -> np.ndarray:
    """Integer key ``(lo * n + mid) * n + hi`` of the sorted vertex triple of the four
    faces of every tetrahedron (opposite vertex 0, 1, 2, 3), flat ``(4 m,)``; the middle
    id as ``a + b + c - lo - hi`` (no sort). The caller checks that ``n**3`` fits."""
    f = np.asarray(tets, dtype=np.int64)[:, TET_FACES].reshape(-1, 3)
    n = np.int64(max(n_points, 1))
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    lo, hi = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
    keys = a + b
    keys += c
    keys -= hi
    keys -= lo  # the middle vertex
    keys += lo * n
    keys *= n
    keys += hi  # (lo n + mid) n + hi
    return keys


@dataclass(frozen=True, eq=False)
class TetMesh:
    """An immutable tetrahedral mesh.

    ``points (n, 3)`` float64 and ``tets (m, 4)`` integer indices, with
    optional ``point_data`` (``n`` rows), ``cell_data`` (``m`` rows), triangles
    ``faces (k, 3)`` (boundary or tagged inner faces) with ``face_data``
    (``k`` rows) and ``field_data``. All arrays are read-only.

    Negatively oriented tetrahedra (``det[B-A, C-A, D-A] < 0``) are turned
    (vertices 2 and 3 swapped), with one warning saying how many.
    ``validate=False`` is for tripart's own results: no checks, no copies.

    Parameters
    ----------
    points : array_like, shape ``(n, 3)``
        Real, finite coordinates, stored as float64.
    tets : array_like of int, shape ``(m, 4)``
        Vertex indices into ``points`` (whole-valued floats are accepted).
    point_data : mapping of str to array_like, optional
        Arrays of ``n`` rows.
    cell_data : mapping of str to array_like, optional
        Arrays of ``m`` rows, one per tetrahedron.
    faces : array_like of int, shape ``(k, 3)``, optional
        Boundary or tagged inner triangles (the analogue of
        :attr:`tripart.TriMesh.lines`); none by default.
    face_data : mapping of str to array_like, optional
        Arrays of ``k`` rows (tags of the faces).
    field_data : mapping, optional
        Names of tags, carried unchanged.
    validate : bool, default True
        Check, orient and copy the input; ``False`` only for arrays valid by
        construction.

    Raises
    ------
    ValueError
        Naming the problem and the tetrahedron (or face): wrong shapes,
        non-real or non-finite coordinates, non-integer indices, indices out of
        range, a repeated vertex, zero volume (``6|V|`` at most
        ``ZERO_VOLUME_RTOL`` times the cube of the longest edge), or a data
        array with the wrong number of rows.

    Warns
    -----
    UserWarning
        When some tetrahedra were negatively oriented and have been turned.

    Examples
    --------
    >>> m = TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])
    >>> m
    TetMesh(4 points, 1 tets, 0 faces)
    >>> m.n_tets, len(m.edges), m.tet_edges.tolist()
    (1, 6, [[0, 1, 2, 3, 4, 5]])
    >>> m.refined("8t-le", levels=2).n_tets
    64
    >>> TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], [[0, 1, 2, 3]])
    Traceback (most recent call last):
    ...
    ValueError: tet 0 [0, 1, 2, 3] has zero volume (1 such tets)
    """

    points: np.ndarray
    tets: np.ndarray
    point_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    cell_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    faces: np.ndarray = field(default_factory=lambda: np.empty((0, 3), dtype=np.int64))
    face_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    field_data: Mapping[str, Any] = field(default_factory=dict)
    validate: bool = field(default=True, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts, tets, faces = (np.asarray(a) for a in (self.points, self.tets, self.faces))
        copy = self.validate
        if self.validate:
            _check_arrays(pts, tets, faces)
            pts = pts.astype(np.float64)
            tets = tets.astype(np.int64).reshape(-1, 4)
            faces = faces.astype(np.int64).reshape(-1, 3)
            tets = _check_tets(pts, tets)
        set_ = object.__setattr__
        set_(self, "points", _frozen(pts.astype(np.float64, copy=False), copy))
        set_(self, "tets", _frozen(tets, copy))
        set_(self, "faces", _frozen(faces.astype(np.int64, copy=False).reshape(-1, 3), copy))
        set_(self, "point_data", _frozen_data(self.point_data, len(pts), "point data", copy))
        set_(self, "cell_data", _frozen_data(self.cell_data, len(tets), "cell data", copy))
        set_(self, "face_data", _frozen_data(self.face_data, len(self.faces), "face data", copy))
        set_(self, "field_data", MappingProxyType(dict(self.field_data)))

    @property
    def n_points(self) -> int:
        """Number of points ``n`` (unused points included)."""
        return len(self.points)

    @property
    def n_tets(self) -> int:
        """Number of tetrahedra ``m`` (also ``len(mesh)``)."""
        return len(self.tets)

    def __len__(self) -> int:
        return self.n_tets

    @property
    def xyz(self) -> np.ndarray:
        """Vertex coordinates of every tetrahedron, ``(m, 4, 3)``."""
        return self.points[self.tets]

    @cached_property
    def volumes(self) -> np.ndarray:
        """Volume of every tetrahedron ``(m,)`` (positive: every tet is positively oriented)."""
        return _frozen(signed_volumes(self.xyz))

    @cached_property
    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        m, n = self.n_tets, np.int64(max(self.n_points, 1))
        hbits = max(int(6 * m - 1).bit_length(), 1)
        if hbits + max(int(n * n - 1).bit_length(), 1) <= 63:  # the one sort, of values:
            workers = default_workers(m)  # key and position packed into one int64
            keys = np.empty((m, 6), dtype=np.int64)

            def pack(rows: slice) -> None:  # the packed keys of a block of tetrahedra
                k = keys[rows]
                k[:] = tet_edge_keys(self.tets[rows], self.n_points)
                k <<= hbits
                k |= np.arange(6 * rows.start, 6 * rows.stop, dtype=np.int64).reshape(-1, 6)

            run(pack, blocks(m, workers), workers)
            ukey, inv = sorted_unique(keys.ravel(), hbits, workers)
        else:
            ukey, inv = np.unique(tet_edge_keys(self.tets, self.n_points), return_inverse=True)
        edges = np.stack(np.divmod(ukey, n), axis=1)
        return _frozen(edges), _frozen(inv.reshape(-1, 6))

    @cached_property
    def _faces(self) -> tuple[np.ndarray, int]:
        """``(tet_faces (m, 4), n_faces)``: by one sort of the sorted vertex triples, or as
        a refinement named them by formula."""
        n = np.int64(max(self.n_points, 1))
        keys = tet_face_keys(self.tets, self.n_points)
        hbits = max(int(len(keys) - 1).bit_length(), 1)
        if hbits + max(int(n) ** 3 - 1, 1).bit_length() <= 63:  # as np.unique, by one sort
            keys <<= hbits  # of values: key and position packed into one int64
            keys |= np.arange(len(keys), dtype=np.int64)
            inv = sorted_unique(keys, hbits, default_workers(len(keys)))[1]
        else:
            inv = np.unique(keys, return_inverse=True)[1]
        inv = inv.reshape(-1, 4)
        return _frozen(inv), int(inv.max(initial=-1)) + 1

    @property
    def tet_faces(self) -> np.ndarray:
        """Face id of the face opposite each vertex of every tetrahedron ``(m, 4)``."""
        return self._faces[0]

    @property
    def n_faces(self) -> int:
        """Number of distinct triangles of the tetrahedra (not the tagged ``faces``)."""
        return self._faces[1]

    @property
    def edges(self) -> np.ndarray:
        """Unique edges ``(E, 2)``, lower vertex id first: sorted for a mesh built from
        arrays, numbered by formula for a refined one (segment ``h`` of parent edge ``e``
        is ``2 e + h``, then the faces' and the tetrahedra's inner edges)."""
        return self._edges[0]

    @property
    def tet_edges(self) -> np.ndarray:
        """Edge id of the local edges 01, 02, 03, 12, 13, 23 of every tetrahedron ``(m, 6)``."""
        return self._edges[1]

    @cached_property
    def edge_squared_lengths(self) -> np.ndarray:
        """Squared length of every unique edge ``(E,)``, one float per edge: every
        tetrahedron on an edge compares the same number (the global edge order)."""
        e, out = self.edges, np.empty(len(self.edges))
        cols = [np.ascontiguousarray(self.points[:, k]) for k in range(3)]

        def part(rows: slice) -> None:  # dx^2 + dy^2 + dz^2, in that order, per block
            lo, hi, acc = e[rows, 0], e[rows, 1], out[rows]
            for k, c in enumerate(cols):
                d = np.take(c, hi)
                d -= np.take(c, lo)
                if k == 0:
                    np.multiply(d, d, out=acc)
                else:
                    acc += d * d

        workers = default_workers(len(e))
        run(part, blocks(len(e), workers), workers)
        return _frozen(out)

    def edge_ids(self, pairs: np.ndarray) -> np.ndarray:
        """Edge id of every vertex pair; ``-1`` where the pair is not an edge.

        The pair's order does not matter (``(a, b)`` and ``(b, a)`` are the same
        edge), found by a binary search in the edges' integer keys.

        Parameters
        ----------
        pairs : array_like of int, shape ``(..., 2)``
            Vertex ids, two per pair.

        Returns
        -------
        numpy.ndarray of int64, shape ``(...)``
            The row of :attr:`edges` of each pair, or ``-1``.

        Examples
        --------
        >>> m = TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])
        >>> m.edge_ids([[1, 0], [2, 3]]).tolist()
        [0, 5]
        >>> m.edge_ids([[0, 0]]).tolist()
        [-1]
        """
        pairs = np.asarray(pairs, dtype=np.int64)
        n = np.int64(max(self.n_points, 1))
        key = pairs.min(axis=-1) * n + pairs.max(axis=-1)
        ekey = self.edges[:, 0] * n + self.edges[:, 1]
        if len(ekey) == 0:
            return np.full(key.shape, -1, dtype=np.int64)
        order = None if (ekey[1:] > ekey[:-1]).all() else np.argsort(ekey)  # by formula
        skey = ekey if order is None else ekey[order]
        at = np.searchsorted(skey, key).clip(max=len(ekey) - 1)
        found = skey[at] == key
        return np.where(found, at if order is None else order[at], -1)

    @cached_property
    def boundary_faces(self) -> np.ndarray:
        """Triangles that belong to exactly one tetrahedron ``(k, 3)``, outward oriented."""
        f = self.tets[:, TET_FACES].reshape(-1, 3)
        s = np.sort(f, axis=1)
        n = np.int64(max(self.n_points, 1))
        key = (s[:, 0] * n + s[:, 1]) * n + s[:, 2]
        _, first, counts = np.unique(key, return_index=True, return_counts=True)
        return _frozen(f[first[counts == 1]])

    def refined(self, scheme: str = "8t-le", levels: int = 1) -> TetMesh:
        """The mesh refined globally; see :func:`tripart.refine` for the parent map.

        Parameters
        ----------
        scheme : str, default ``"8t-le"``
            A tetrahedron scheme that refines a mesh conformingly: ``"8t-le"``
            or ``"8t-red"``.
        levels : int, default 1
            Levels of refinement, ``>= 0``.

        Returns
        -------
        TetMesh
            The refined mesh (``8 ** levels`` times as many tetrahedra).

        Raises
        ------
        TypeError
            If ``levels`` is not a number.
        ValueError
            For an unknown scheme, one that cannot refine a mesh conformingly
            (``"le"``), or ``levels`` not a whole number ``>= 0``.

        Examples
        --------
        >>> m = TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])
        >>> fine = m.refined("8t-red")
        >>> fine.n_tets, fine.n_points
        (8, 10)
        >>> bool(abs(fine.volumes.sum() - m.volumes.sum()) < 1e-15)
        True
        """
        from ..refinement.tets import refine_tets

        return refine_tets(self, scheme, levels=levels).mesh

    def __repr__(self) -> str:
        return f"TetMesh({self.n_points} points, {self.n_tets} tets, {len(self.faces)} faces)"


def _check_arrays(pts: np.ndarray, tets: np.ndarray, faces: np.ndarray) -> None:
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
    check_points(pts)  # real, finite, not too large: as in TriMesh
    if tets.ndim != 2 or tets.shape[1] != 4:
        raise ValueError(f"tets must have shape (m, 4), got {tets.shape}")
    if faces.size and (faces.ndim != 2 or faces.shape[1] != 3):
        raise ValueError(f"faces must have shape (k, 3), got {faces.shape}")
    for name, idx in (("tet", tets), ("face", faces)):
        check_indices(name, idx, len(pts))
        if idx.size == 0:
            continue
        s = np.sort(idx, axis=1)
        rep = (s[:, 1:] == s[:, :-1]).any(axis=1)
        if rep.any():
            i = int(np.flatnonzero(rep)[0])
            raise ValueError(
                f"{name} {i} repeats a vertex {idx[i].astype(np.int64).tolist()} "
                f"({int(rep.sum())} such {name}s)"
            )


#: tetrahedra per chunk of :func:`_volumes_and_longest` (its arrays stay in cache)
CHECK_CHUNK = 1 << 13


def _volumes_and_longest(pts: np.ndarray, tets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``6 * signed_volumes`` and the longest edge of every tetrahedron, chunk by chunk
    on coordinate rows ``(3, 4, n)`` (slices, not gathers on the middle axis): the same
    operations in the same order as ``signed_volumes`` (``np.cross``, ``einsum``'s
    ``(0 + 2) + 1``), so the same values."""
    p = np.ascontiguousarray(pts.T)
    vol6, longest = np.empty(len(tets)), np.empty(len(tets))
    for lo in range(0, len(tets), CHECK_CHUNK):
        c = np.take(p, tets[lo : lo + CHECK_CHUNK].T, axis=1)
        (a0, a1, a2), (b0, b1, b2), (e0, e1, e2) = (c[:, k] - c[:, 0] for k in (1, 2, 3))
        v = a0 * (b1 * e2 - b2 * e1)
        v += a2 * (b0 * e1 - b1 * e0)
        v += a1 * (b2 * e0 - b0 * e2)
        v /= 6
        vol6[lo : lo + CHECK_CHUNK] = v * 6
        e = c[:, TET_EDGES[:, 1]] - c[:, TET_EDGES[:, 0]]  # (3, 6, n)
        s = e[0] * e[0]
        s += e[2] * e[2]
        s += e[1] * e[1]
        longest[lo : lo + CHECK_CHUNK] = np.sqrt(s.max(axis=0))
    return vol6, longest


def _check_tets(pts: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Zero volumes refused; negative ones turned."""
    if len(tets) == 0:
        return tets
    vol6, longest = _volumes_and_longest(pts, tets)
    flat = np.abs(vol6) <= ZERO_VOLUME_RTOL * longest**3
    if flat.any():
        i = int(np.flatnonzero(flat)[0])
        raise ValueError(
            f"tet {i} {tets[i].tolist()} has zero volume ({int(flat.sum())} such tets)"
        )
    neg = vol6 < 0
    if not neg.any():
        return tets
    warnings.warn(
        f"{int(neg.sum())} of {len(tets)} tets were negatively oriented and have been turned "
        "(vertices 2 and 3 swapped)",
        stacklevel=4,
    )
    tets = tets.copy()
    tets[np.ix_(neg, np.array([2, 3]))] = tets[np.ix_(neg, np.array([3, 2]))]
    return tets
