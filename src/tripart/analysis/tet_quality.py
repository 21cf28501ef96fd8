"""Quality of tetrahedra: mean ratio, radius ratio, dihedral and solid angles.

Every function takes tetrahedra ``(..., 4, 3)`` (one ``(4, 3)`` or an array of
them) and returns one value per tetrahedron, ``(...)``; each normalized measure
is 1 for the regular tetrahedron and tends to 0 as the tetrahedron flattens.
The orientation does not matter (absolute volumes). Check values for the Kuhn
tetrahedron ``(0,0,0), (1,0,0), (1,1,0), (1,1,1)``: mean ratio 0.755953,
radius ratio 0.717439, normalized minimum solid angle 0.479584.

One set of kernels serves every measure and :func:`tet_summary`: chunks of
``CHUNK`` tetrahedra as component arrays ``(4, 3, n)`` (vertex, axis,
tetrahedron), so each term is an elementwise operation on contiguous rows of
``n`` values (:class:`_Chunk`); edge vectors, squared lengths, face normals and
volumes are computed once per chunk and shared.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..core import threads as _threads

__all__ = [
    "TetSummary", "tet_dihedral_angles", "tet_eta", "tet_max_dihedral", "tet_min_dihedral",
    "tet_min_solid_angle", "tet_radius_ratio", "tet_solid_angles", "tet_summary",
]  # fmt: skip

_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])
#: the normal of the face opposite vertex ``k`` (corners ``f0, f1, f2`` in order) is
#: ``(f1 - f0) x (f2 - f0)``: these two edges (numbers in ``_EDGES``)
_FACE_EDGES = ([3, 1, 0, 0], [4, 2, 2, 1])
#: the edges from each vertex to the three others in order, and their signs
#: (``x0 - x1`` is minus edge 01)
_FROM = np.array([[0, 1, 2], [0, 3, 4], [1, 3, 5], [2, 4, 5]])
_FROM_SIGN = np.array([[1, 1, 1], [-1, 1, 1], [-1, -1, 1], [-1, -1, -1]], dtype=float)
#: the two faces on each edge (01, 02, 03, 12, 13, 23)
_EDGE_FACES = ([2, 1, 1, 0, 0, 0], [3, 3, 2, 3, 2, 1])
#: sine of half the solid angle ``arccos(23/27)`` at a vertex of the regular tetrahedron
SIN_HALF_REGULAR = float(np.sin(np.arccos(23 / 27) / 2))
#: tetrahedra per chunk: the chunk's terms (some 0.8 KB a tetrahedron) stay in cache
CHUNK = 1 << 13


class _Buffers:
    """Arrays by name, allocated once and reused by every chunk of a loop: a fresh
    temporary per chunk would be paged in again each time (the allocator hands big
    freed blocks back to the system)."""

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def __call__(self, name: str, *shape: int, dtype: type = float) -> np.ndarray:
        a = self._arrays.get(name)
        if a is None or a.shape != shape:
            a = self._arrays[name] = np.empty(shape, dtype)
        return a


def _dot(a: np.ndarray, b: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """Dot products of vectors with their components on axis -2 into ``out``, the
    products summed in ``numpy.einsum``'s order (``(0 + 2) + 1``, the same values)."""
    np.multiply(a[..., 0, :], b[..., 0, :], out=out)
    out += np.multiply(a[..., 2, :], b[..., 2, :], out=tmp)
    out += np.multiply(a[..., 1, :], b[..., 1, :], out=tmp)
    return out


def _norm(v: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """Lengths of vectors with their components on axis -2, the squares summed in order."""
    np.multiply(v[..., 0, :], v[..., 0, :], out=out)
    out += np.multiply(v[..., 1, :], v[..., 1, :], out=tmp)
    out += np.multiply(v[..., 2, :], v[..., 2, :], out=tmp)
    return np.sqrt(out, out=out)


def _cross(a: np.ndarray, b: np.ndarray, out: np.ndarray, tmp: np.ndarray) -> np.ndarray:
    """Cross products of vectors with their components on axis -2 (``numpy.cross``'s
    operations in its order)."""
    a0, a1, a2 = a[..., 0, :], a[..., 1, :], a[..., 2, :]
    b0, b1, b2 = b[..., 0, :], b[..., 1, :], b[..., 2, :]
    for k, (u, v, w, z) in enumerate(((a1, b2, a2, b1), (a2, b0, a0, b2), (a0, b1, a1, b0))):
        np.multiply(u, v, out=out[..., k, :])
        out[..., k, :] -= np.multiply(w, z, out=tmp)
    return out


def _sum_rows(a: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``a.sum(axis=0)`` in order, as numpy sums a short last axis."""
    np.copyto(out, a[0])
    for row in a[1:]:
        out += row
    return out


class _Chunk:
    """Tetrahedra ``(4, 3, n)`` by their coordinates (vertex, axis, tetrahedron); each
    term on first use, from the edge vectors ``d (6, 3, n)`` (``x_j - x_i``), into the
    arrays of ``buf``."""

    def __init__(self, c: np.ndarray, buf: _Buffers | None = None) -> None:
        self.n = n = c.shape[-1]
        self.buf = buf = buf or _Buffers()
        d = self.d = buf("d", 6, 3, n)
        np.subtract(c[1:], c[0], out=d[:3])
        np.subtract(c[2:], c[1], out=d[3:5])
        np.subtract(c[3], c[2], out=d[5])

    @cached_property
    def l2(self) -> np.ndarray:
        """Squared edge lengths ``(6, n)``."""
        return _dot(self.d, self.d, self.buf("l2", 6, self.n), self.buf("tmp6", 6, self.n))

    @cached_property
    def lengths(self) -> np.ndarray:
        """Edge lengths ``(6, n)``, the squares summed in order (as ``numpy.linalg.norm``;
        ``l2`` sums them in ``einsum``'s order)."""
        return _norm(self.d, self.buf("lengths", 6, self.n), self.buf("tmp6", 6, self.n))

    @cached_property
    def normals(self) -> np.ndarray:
        """Face normals ``(4, 3, n)``, twice the area long, face ``k`` opposite vertex ``k``."""
        out, tmp, d = self.buf("normals", 4, 3, self.n), self.buf("tmp", self.n), self.d
        for k, (a, b) in enumerate(zip(*_FACE_EDGES, strict=True)):
            _cross(d[a], d[b], out[k], tmp)
        return out

    @cached_property
    def areas2(self) -> np.ndarray:
        """Twice the area of each face ``(4, n)``."""
        return _norm(self.normals, self.buf("areas2", 4, self.n), self.buf("tmp4", 4, self.n))

    @cached_property
    def sides(self) -> np.ndarray:
        """``n_k . (x_k - f0)`` for faces 1-3 and minus it for face 0 ``(4, n)``: positive
        where the normal points towards the opposite vertex (face 0: negative)."""
        out, tmp, n = self.buf("sides", 4, self.n), self.buf("tmp", self.n), self.normals
        for k, e in enumerate((0, 0, 1, 2)):  # face 0: x0 - x1 is minus edge 01
            _dot(n[k], self.d[e], out[k], tmp)
        return out

    @cached_property
    def vol6(self) -> np.ndarray:
        """Six times the (absolute) volume ``(n,)``: ``|d01 . (d02 x d03)|``."""
        return np.abs(self.sides[1], out=self.buf("vol6", self.n))

    @property
    def eta(self) -> np.ndarray:
        """Mean ratio ``(n,)``."""
        out = np.divide(self.vol6, 6, out=self.buf("eta", self.n))
        out *= 3
        out *= out
        np.cbrt(out, out=out)
        out *= 12
        out /= _sum_rows(self.l2, self.buf("tmp", self.n))
        return out

    @property
    def radius_ratio(self) -> np.ndarray:
        """Radius ratio ``(n,)``: ``3 r_in / R_circ``."""
        vol6, l2, buf, n = self.vol6, self.l2, self.buf, self.n
        r_in = np.divide(vol6, _sum_rows(self.areas2, buf("tmp", n)), out=buf("rho", n))
        pqr = np.multiply(l2[:3], l2[::-1][:3], out=buf("pqr", 3, n))  # 0-5, 1-4, 2-3
        p, q, r = np.sqrt(pqr, out=pqr)
        prod, t = buf("prod", n), buf("tmp", n)
        np.add(p, q, out=prod)
        prod += r  # p + q + r
        np.add(p, q, out=t)
        prod *= np.subtract(t, r, out=t)  # p + q - r
        np.subtract(p, q, out=t)
        prod *= np.add(t, r, out=t)  # p - q + r
        np.negative(p, out=t)
        t += q
        prod *= np.add(t, r, out=t)  # -p + q + r
        r_circ = np.sqrt(np.maximum(prod, 0, out=prod), out=prod)
        r_circ /= np.multiply(vol6, 4, out=t)
        r_in *= 3
        r_in /= r_circ
        return r_in

    @property
    def cos(self) -> np.ndarray:
        """Cosine of the angle between the outward normals of the two faces on each edge
        ``(6, n)``: the dihedral angle is 180 degrees minus its arccosine."""
        buf, n, s = self.buf, self.n, self.sides
        length = buf("length", 4, n)
        np.copyto(length, self.areas2)
        inward = np.greater(s, 0, out=buf("inward", 4, n, dtype=bool))
        np.less(s[0], 0, out=inward[0])
        np.negative(length, out=length, where=inward)  # n / -|n|: the normal turned out
        u = np.divide(self.normals, length[:, None, :], out=buf("u", 4, 3, n))
        out, tmp = buf("cos", 6, n), buf("tmp", n)
        for e, (f, g) in enumerate(zip(*_EDGE_FACES, strict=True)):
            _dot(u[f], u[g], out[e], tmp)
        return out

    @property
    def half_solid(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator of ``tan(Omega / 2)`` at each vertex ``(4, n)`` each
        (Van Oosterom and Strackee, IEEE Trans. Biomed. Eng. 30 (1983) 125-126):
        ``|a . (b x c)|`` and ``|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|`` of the edges
        ``a, b, c`` from the vertex to the three others (the signs of the edges taken
        out of the products: the same values)."""
        buf, n, d, length = self.buf, self.n, self.d, self.lengths
        num, den = buf("num", 4, n), buf("den", 4, n)
        dot, t, x = buf("dot", n), buf("tmp", n), buf("x", 3, n)
        np.abs(self.sides[1], out=num[0])  # d01 . (d02 x d03): normal 1
        np.abs(self.sides[0], out=num[1])  # -d01 . (d12 x d13): normal 0
        for v in range(4):
            (a, b, c), (sa, sb, sc) = _FROM[v], _FROM_SIGN[v]
            if v >= 2:
                _dot(d[a], _cross(d[b], d[c], x, t), num[v], t)
                np.abs(num[v], out=num[v])
            out = np.multiply(length[a], length[b], out=den[v])
            out *= length[c]
            for (e, f, g), s in (((a, b, c), sa * sb), ((a, c, b), sa * sc), ((b, c, a), sb * sc)):
                _dot(d[e], d[f], dot, t)
                dot *= length[g]
                (np.add if s > 0 else np.subtract)(out, dot, out=out)
        return num, den


def _tets(tets: Any) -> np.ndarray:
    x = np.asarray(tets, dtype=float)
    if x.ndim < 2 or x.shape[-2:] != (4, 3):
        raise ValueError(f"tetrahedra must have shape (..., 4, 3), got {x.shape}")
    return x


def _per_tet(tets: Any, measure, k: int = 0) -> np.ndarray:
    """``measure(chunk)`` (``(n,)``, or ``(k, n)``) of tetrahedra ``(..., 4, 3)``, chunk by
    chunk, as ``(...)`` or ``(..., k)``."""
    x = _tets(tets)
    shape, x = x.shape[:-2], x.reshape(-1, 4, 3)
    out, buf = np.empty((len(x), k) if k else len(x)), _Buffers()
    for a in range(0, len(x), CHUNK):
        c = np.ascontiguousarray(x[a : a + CHUNK].transpose(1, 2, 0))
        out[a : a + CHUNK] = measure(_Chunk(c, buf)).T
    return out.reshape(shape + out.shape[1:])


def _degrees(cos: np.ndarray) -> np.ndarray:
    """Dihedral angles (degrees) from the cosines of :attr:`_Chunk.cos`."""
    return 180.0 - np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _solid(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    return 2 * np.arctan2(num, den)


def _sin_half(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    return num / np.hypot(num, den)


def tet_eta(tets: np.ndarray) -> np.ndarray:
    """Mean ratio ``eta = 12 (3 |V|)^(2/3) / sum of the six l^2``, in ``[0, 1]``.

    The measure of Plaza et al. (Liu and Joe, BIT 34 (1994) 268-287); 1 only for
    the regular tetrahedron.

    >>> round(float(tet_eta([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]])), 6)
    0.755953
    """
    return _per_tet(tets, lambda t: t.eta)


def tet_radius_ratio(tets: np.ndarray) -> np.ndarray:
    """Radius ratio ``rho = 3 r_in / R_circ``, in ``[0, 1]``.

    ``r_in = 3 |V| / (sum of face areas)``; ``R_circ`` from the products of
    opposite edge lengths ``p, q, r``:
    ``24 |V| R = sqrt((p+q+r)(p+q-r)(p-q+r)(-p+q+r))``.
    """
    return _per_tet(tets, lambda t: t.radius_ratio)


def tet_dihedral_angles(tets: np.ndarray) -> np.ndarray:
    """The six dihedral angles in degrees ``(..., 6)``, at edges 01, 02, 03, 12, 13, 23.

    At edge ``ij`` the angle between the two faces on it is 180 degrees minus
    the angle between their outward normals (the faces opposite ``k`` and ``l``).
    """
    return _per_tet(tets, lambda t: _degrees(t.cos), 6)


def tet_min_dihedral(tets: np.ndarray) -> np.ndarray:
    """Smallest dihedral angle in degrees (70.53 for the regular tetrahedron)."""
    return tet_dihedral_angles(tets).min(axis=-1)


def tet_max_dihedral(tets: np.ndarray) -> np.ndarray:
    """Largest dihedral angle in degrees (70.53 for the regular tetrahedron)."""
    return tet_dihedral_angles(tets).max(axis=-1)


def tet_solid_angles(tets: np.ndarray) -> np.ndarray:
    """The solid angle at each vertex in steradians ``(..., 4)`` (``arccos(23/27)`` each for
    the regular tetrahedron)."""
    return _per_tet(tets, lambda t: _solid(*t.half_solid), 4)


def tet_min_solid_angle(tets: np.ndarray) -> np.ndarray:
    """Normalized minimum solid angle: the smallest ``sin(Omega / 2)`` over the vertices,
    divided by its value at the regular tetrahedron, in ``[0, 1]``.

    The sine of the half angle is Liu and Joe's measure (BIT 34 (1994) 268-287),
    ``sin(Omega/2) = 12 V / prod((|a|+|b|+|c|)^2 - ...)^(1/2)`` in closed form;
    for the Kuhn tetrahedron it gives 0.479584 (the ratio of the angles themselves
    would give 0.474889).
    """
    return _per_tet(tets, lambda t: _sin_half(*t.half_solid).min(axis=0)) / SIN_HALF_REGULAR


@dataclass(frozen=True)
class TetSummary:
    """Quality of a set of tetrahedra: mean and minimum of each normalized measure,
    extreme dihedral angles (degrees) and the smallest solid angle (steradians)."""

    tets: int
    mean_eta: float
    min_eta: float
    min_radius_ratio: float
    min_dihedral: float
    max_dihedral: float
    min_solid_angle: float
    min_solid_angle_normalized: float


def _reduce(t: _Chunk) -> tuple[float, ...]:
    """One chunk's sum and minimum of eta, minimum radius ratio, extreme cosines, and
    smallest solid angle and ``sin(Omega / 2)``.

    The dihedral angle grows with the cosine, so the extremes are those of the
    cosines. ``Omega / 2 = atan2(num, den)`` (``num >= 0``) falls as ``den / num``
    grows, and ``sin(Omega / 2)`` as ``|den / num|`` grows: only the vertex at each
    extreme goes through ``atan2`` and ``hypot`` (``0 / 0``, coincident points, is
    NaN, which ``argmax`` picks first: ``atan2(0, 0) = 0`` and the sine NaN, as the
    NaN minimum over all)."""
    eta, cos = t.eta, t.cos
    num, den = t.half_solid
    with np.errstate(divide="ignore", invalid="ignore"):
        cot = den / num
    i = int(np.argmax(cot))
    j = int(np.argmax(np.abs(cot, out=cot)))
    num, den = num.reshape(-1)[[i, j]], den.reshape(-1)[[i, j]]
    return (float(eta.sum()), float(eta.min()), float(t.radius_ratio.min()), float(cos.min()),
            float(cos.max()), float(_solid(num[:1], den[:1])[0]),
            float(_sin_half(num[1:], den[1:])[0]))  # fmt: skip


def tet_summary(tets: Any) -> TetSummary:
    """:class:`TetSummary` of tetrahedra ``(..., 4, 3)`` or of a :class:`~tripart.TetMesh`;
    ``ValueError`` when there are none.

    Chunks of ``CHUNK`` tetrahedra (a loop over chunks, not over tetrahedra), each
    reduced (:func:`_reduce`) into the same buffers; on threads for big meshes, one
    block of chunks each (numpy releases the GIL). The same values as the measures'
    own functions (the mean summed by chunks).
    """
    if hasattr(tets, "points") and hasattr(tets, "tets"):
        points, index = np.ascontiguousarray(np.asarray(tets.points, float).T), tets.tets
        m = len(index)

        def coords(part: slice, buf: _Buffers) -> np.ndarray:  # (3, 4, n) seen as (4, 3, n)
            idx = buf("idx", 4, part.stop - part.start, dtype=index.dtype)
            np.copyto(idx, index[part].T)  # a mesh's indices are in range: no checks
            c = np.take(points, idx, axis=1, out=buf("c", 3, *idx.shape), mode="clip")
            return c.transpose(1, 0, 2)
    else:
        x = _tets(tets).reshape(-1, 4, 3)
        m = len(x)

        def coords(part: slice, buf: _Buffers) -> np.ndarray:
            c = buf("c", 4, 3, len(x[part]))
            np.copyto(c, x[part].transpose(1, 2, 0))
            return c

    if m == 0:
        raise ValueError("cannot summarise no tetrahedra")
    chunks = [slice(a, min(a + CHUNK, m)) for a in range(0, m, CHUNK)]
    workers, err = _threads.default_workers(m), np.geterr()

    def block(part: slice) -> list[tuple[float, ...]]:
        buf = _Buffers()
        with np.errstate(**err):  # the caller's, on every thread
            return [_reduce(_Chunk(coords(c, buf), buf)) for c in chunks[part]]

    parts = _threads.run(block, _threads.blocks(len(chunks), workers), workers)
    r = np.array([row for p in parts for row in p])
    lo = r.min(axis=0)  # NaN wherever a chunk has NaN
    cos_lo, cos_hi = _degrees(np.array([lo[3], r[:, 4].max()]))
    return TetSummary(
        tets=m, mean_eta=float(r[:, 0].sum() / m), min_eta=float(lo[1]),
        min_radius_ratio=float(lo[2]), min_dihedral=float(cos_lo), max_dihedral=float(cos_hi),
        min_solid_angle=float(lo[5]), min_solid_angle_normalized=float(lo[6] / SIN_HALF_REGULAR),
    )  # fmt: skip
