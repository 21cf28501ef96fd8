"""The immutable triangle mesh, and edge numbering by integer keys."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from ._robust import check_magnitude, unsound
from ._threads import blocks, check_workers, run
from .geometry import areas


def _frozen(a: np.ndarray, copy: bool = False) -> np.ndarray:
    """A read-only array; a copy when ``copy`` (the caller keeps its own array writable)."""
    a = np.array(a, copy=True) if copy else np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _frozen_data(
    data: Mapping[str, Any] | None, n: int, what: str, copy: bool
) -> Mapping[str, np.ndarray]:
    out = {}
    for key, value in (data or {}).items():
        arr = np.asarray(value)
        if arr.ndim == 0 or arr.shape[0] != n:
            raise ValueError(
                f"{what} {key!r} has {arr.shape[0] if arr.ndim else 0} rows, expected {n}"
            )
        out[str(key)] = _frozen(arr, copy)
    return MappingProxyType(out)


def unique_edges(
    triangles: np.ndarray, n_points: int, workers: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Number the edges of a triangle array by integer keys.

    Returns ``edges (E, 2)`` with ``edges[:, 0] < edges[:, 1]``, sorted by
    ``(lo, hi)``, and ``tri_edges (m, 3)``: the edge id of local edge ``i``
    (vertex ``i`` to ``i + 1``) of each triangle.

    The key ``lo * n + hi`` turns the rows into one integer. When the key and
    the half-edge number fit together in 63 bits they are packed into one
    int64 and sorted as values (a vectorized sort, several times faster than
    an argsort), and the passes before and after the sort run in row blocks on
    ``workers`` threads; otherwise ``np.unique(key, return_inverse=True)``.
    Both are an order of magnitude faster than ``np.unique(axis=0)`` on pairs.
    """
    t = np.asarray(triangles, dtype=np.int64)
    m, n = len(t), np.int64(max(n_points, 1))
    if m == 0:
        return np.empty((0, 2), dtype=np.int64), np.empty((0, 3), dtype=np.int64)
    hbits = max(int(3 * m - 1).bit_length(), 1)
    kbits = max(int(n * n - 1).bit_length(), 1)
    if hbits + kbits > 63:
        nxt = np.take(t, [1, 2, 0], axis=1)
        key = np.minimum(t, nxt) * n + np.maximum(t, nxt)
        ukey, inv = np.unique(key.ravel(), return_inverse=True)
    else:
        ukey, inv = _packed_unique(t, n, hbits, check_workers(workers, m))
    edges = np.empty((len(ukey), 2), dtype=np.int64)
    np.divmod(ukey, n, out=(edges[:, 0], edges[:, 1]))
    return edges, inv.reshape(-1, 3)


def _packed_unique(
    t: np.ndarray, n: np.int64, hbits: int, workers: int
) -> tuple[np.ndarray, np.ndarray]:
    """Unique keys and inverse by sorting ``key << hbits | half-edge`` as values."""
    m = len(t)
    packed = np.empty(3 * m, dtype=np.int64)

    def keys(rows: slice) -> None:  # the packed keys of a block of triangles
        tt = t[rows]
        nxt = np.take(tt, [1, 2, 0], axis=1)
        out = packed[3 * rows.start : 3 * rows.stop].reshape(-1, 3)
        np.minimum(tt, nxt, out=out)
        out *= n
        out += np.maximum(tt, nxt, out=nxt)
        out <<= hbits
        out |= np.arange(3 * rows.start, 3 * rows.stop, dtype=np.int64).reshape(-1, 3)

    run(keys, blocks(m, workers), workers)
    packed.sort()
    skey = np.empty_like(packed)
    new = np.empty(len(packed), dtype=bool)
    parts = blocks(len(packed), workers)

    def split(part: slice) -> None:  # key and half-edge of a block of the sorted values
        np.right_shift(packed[part], hbits, out=skey[part])
        packed[part] &= (np.int64(1) << hbits) - 1

    def first_of_run(part: slice) -> None:  # does a new key start here?
        a, b = part.start, part.stop
        if b > a:
            new[a] = a == 0 or skey[a] != skey[a - 1]
            np.not_equal(skey[a + 1 : b], skey[a : b - 1], out=new[a + 1 : b])

    run(split, parts, workers)
    run(first_of_run, parts, workers)
    edge_id = np.cumsum(new, dtype=np.int64)
    edge_id -= 1
    inv = np.empty(len(packed), dtype=np.int64)

    def scatter(part: slice) -> None:
        inv[packed[part]] = edge_id[part]

    run(scatter, parts, workers)
    return skey[new], inv


@dataclass(frozen=True, eq=False)
class TriMesh:
    """An immutable triangle mesh in 2-D or 3-D.

    ``points (n, 2|3)`` float64 and ``triangles (m, 3)`` integer indices, with
    optional ``point_data`` (arrays of ``n`` rows), ``cell_data`` (``m`` rows,
    one per triangle), boundary or feature ``lines (k, 2)`` with ``line_data``
    (``k`` rows), and ``field_data`` (names of tags, carried to the file as
    they came, e.g. Gmsh physical names). All arrays are read-only.

    Validation raises ``ValueError`` naming the problem and where: wrong
    shapes, non-finite coordinates, indices out of range, a repeated vertex in
    a triangle, zero-area triangles (area at most ``ZERO_AREA_RTOL`` times the
    longest edge squared). Unused points are allowed. Input arrays are copied;
    ``validate=False`` is for tripart's own results, which are valid by
    construction: no checks, no copies.
    """

    points: np.ndarray
    triangles: np.ndarray
    point_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    cell_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    lines: np.ndarray = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))
    line_data: Mapping[str, np.ndarray] = field(default_factory=dict)
    field_data: Mapping[str, Any] = field(default_factory=dict)
    validate: bool = field(default=True, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points)
        tri = np.asarray(self.triangles)
        lines = np.asarray(self.lines)
        if self.validate:
            _check_arrays(pts, tri, lines)
        pts = pts.astype(np.float64, copy=False)
        tri = tri.astype(np.int64, copy=False)
        lines = lines.astype(np.int64, copy=False).reshape(-1, 2)
        if self.validate:
            _check_triangles(pts, tri)
        set_, copy = object.__setattr__, self.validate
        set_(self, "points", _frozen(pts, copy))
        set_(self, "triangles", _frozen(tri, copy))
        set_(self, "lines", _frozen(lines, copy))
        set_(self, "point_data", _frozen_data(self.point_data, len(pts), "point data", copy))
        set_(self, "cell_data", _frozen_data(self.cell_data, len(tri), "cell data", copy))
        set_(self, "line_data", _frozen_data(self.line_data, len(lines), "line data", copy))
        set_(self, "field_data", MappingProxyType(dict(self.field_data)))

    # -- derived data, computed once -------------------------------------------------
    @property
    def dim(self) -> int:
        return self.points.shape[1]

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    def __len__(self) -> int:
        return self.n_triangles

    @property
    def xyz(self) -> np.ndarray:
        """Vertex coordinates of every triangle, ``(m, 3, d)``."""
        return self.points[self.triangles]

    @cached_property
    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        edges, tri_edges = unique_edges(self.triangles, self.n_points)
        return _frozen(edges), _frozen(tri_edges)

    @property
    def edges(self) -> np.ndarray:
        """Unique edges ``(E, 2)``, lower vertex id first, sorted."""
        return self._edges[0]

    @property
    def triangle_edges(self) -> np.ndarray:
        """Edge id of local edge ``i`` (vertex ``i`` to ``i+1``) of each triangle, ``(m, 3)``."""
        return self._edges[1]

    @cached_property
    def edge_squared_lengths(self) -> np.ndarray:
        """Squared length of every unique edge, ``(E,)``: neighbours see the same number."""
        d = np.take(self.points, self.edges[:, 1], axis=0)
        d -= np.take(self.points, self.edges[:, 0], axis=0)
        return _frozen(np.einsum("ij,ij->i", d, d))

    @cached_property
    def areas(self) -> np.ndarray:
        return _frozen(areas(self.xyz))

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        """Ids of edges that belong to exactly one triangle."""
        count = np.bincount(self.triangle_edges.ravel(), minlength=len(self.edges))
        return _frozen(np.flatnonzero(count == 1))

    # -- new values ------------------------------------------------------------------
    def with_point_data(self, **data: np.ndarray) -> TriMesh:
        """A mesh with these point data arrays added (or replaced)."""
        new = {k: np.array(v) for k, v in data.items()}
        return replace(self, point_data={**self.point_data, **new}, validate=False)

    def with_cell_data(self, **data: np.ndarray) -> TriMesh:
        """A mesh with these cell data arrays (one row per triangle) added or replaced."""
        new = {k: np.array(v) for k, v in data.items()}
        return replace(self, cell_data={**self.cell_data, **new}, validate=False)

    def refined(self, scheme: str = "7t-le", levels: int = 1, soup: bool = False) -> TriMesh:
        """The mesh refined globally; see :func:`tripart.refine` for the parent map."""
        from .refine import refine

        return refine(self, scheme, levels=levels, soup=soup).mesh

    def __repr__(self) -> str:
        return (
            f"TriMesh({self.n_points} points in {self.dim}-D, {self.n_triangles} triangles, "
            f"{len(self.lines)} lines)"
        )


def _check_arrays(pts: np.ndarray, tri: np.ndarray, lines: np.ndarray) -> None:
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must have shape (n, 2) or (n, 3), got {pts.shape}")
    if not np.issubdtype(pts.dtype, np.number) or np.issubdtype(pts.dtype, np.complexfloating):
        raise ValueError(f"points must be real numbers, got dtype {pts.dtype}")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"point {i} has a non-finite coordinate {pts[i].tolist()} "
            f"({int(bad.sum())} such points)"
        )
    check_magnitude(pts)
    if tri.ndim != 2 or tri.shape[1] != 3:
        raise ValueError(f"triangles must have shape (m, 3), got {tri.shape}")
    if lines.size and (lines.ndim != 2 or lines.shape[1] != 2):
        raise ValueError(f"lines must have shape (k, 2), got {lines.shape}")
    for name, idx in (("triangle", tri), ("line", lines)):
        if idx.size == 0:
            continue
        if not np.issubdtype(idx.dtype, np.integer):
            if np.issubdtype(idx.dtype, np.floating) and np.array_equal(idx, np.round(idx)):
                pass
            else:
                raise ValueError(f"{name} indices must be integers, got dtype {idx.dtype}")
        out = (idx < 0) | (idx >= len(pts))
        if out.any():
            i = int(np.flatnonzero(out.any(axis=1))[0])
            raise ValueError(
                f"{name} {i} has vertex index out of range {idx[i].tolist()} "
                f"(there are {len(pts)} points)"
            )


def _check_triangles(pts: np.ndarray, tri: np.ndarray) -> None:
    if len(tri) == 0:
        return
    rep = (tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 2] == tri[:, 0])
    if rep.any():
        i = int(np.flatnonzero(rep)[0])
        raise ValueError(
            f"triangle {i} repeats a vertex {tri[i].tolist()} ({int(rep.sum())} such triangles)"
        )
    flat = unsound(pts, tri)
    if flat.any():
        i = int(np.flatnonzero(flat)[0])
        raise ValueError(
            f"triangle {i} {tri[i].tolist()} has zero area ({int(flat.sum())} such triangles)"
        )
