"""Quality of tetrahedra: mean ratio, radius ratio, dihedral and solid angles.

Every function takes tetrahedra ``(..., 4, 3)`` (one ``(4, 3)`` or an array of
them) and returns one value per tetrahedron, ``(...)``; each normalized measure
is 1 for the regular tetrahedron and tends to 0 as the tetrahedron flattens.
The orientation does not matter (absolute volumes). Check values for the Kuhn
tetrahedron ``(0,0,0), (1,0,0), (1,1,0), (1,1,1)``: mean ratio 0.755953,
radius ratio 0.717439, normalized minimum solid angle 0.479584.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "TetSummary", "tet_dihedral_angles", "tet_eta", "tet_max_dihedral", "tet_min_dihedral",
    "tet_min_solid_angle", "tet_radius_ratio", "tet_solid_angles", "tet_summary",
]  # fmt: skip

_EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])
#: face opposite vertex ``i``
_FACES = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])
#: sine of half the solid angle ``arccos(23/27)`` at a vertex of the regular tetrahedron
SIN_HALF_REGULAR = float(np.sin(np.arccos(23 / 27) / 2))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``numpy.cross`` of 3-vectors on the last axis, with its operations in its order
    (the same values), without its axis moves."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _norm(v: np.ndarray) -> np.ndarray:
    """``numpy.linalg.norm(v, axis=-1)`` of 3-vectors: the squares summed in order."""
    return np.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1] + v[..., 2] * v[..., 2])


def _tets(tets: np.ndarray) -> np.ndarray:
    x = np.asarray(tets, dtype=float)
    if x.ndim < 2 or x.shape[-2:] != (4, 3):
        raise ValueError(f"tetrahedra must have shape (..., 4, 3), got {x.shape}")
    return x


def _volume(x: np.ndarray) -> np.ndarray:
    """Six times the (absolute) volume."""
    d = x[..., 1:, :] - x[..., :1, :]
    return np.abs(np.einsum("...i,...i->...", d[..., 0, :], _cross(d[..., 1, :], d[..., 2, :])))


def _sq_edges(x: np.ndarray) -> np.ndarray:
    d = x[..., _EDGES[:, 1], :] - x[..., _EDGES[:, 0], :]
    return np.einsum("...i,...i->...", d, d)


def tet_eta(tets: np.ndarray) -> np.ndarray:
    """Mean ratio ``eta = 12 (3 |V|)^(2/3) / sum of the six l^2``, in ``[0, 1]``.

    The measure of Plaza et al. (Liu and Joe, BIT 34 (1994) 268-287); 1 only for
    the regular tetrahedron.

    >>> round(float(tet_eta([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]])), 6)
    0.755953
    """
    x = _tets(tets)
    return _eta(_volume(x), _sq_edges(x))


def _eta(vol6: np.ndarray, l2: np.ndarray) -> np.ndarray:
    vol = vol6 / 6
    return 12 * np.cbrt((3 * vol) ** 2) / l2.sum(axis=-1)


def _normals(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The faces' corners ``(..., 4, 3, 3)`` and their normals (twice the area long)."""
    f = x[..., _FACES, :]
    return f, _cross(f[..., 1, :] - f[..., 0, :], f[..., 2, :] - f[..., 0, :])


def _face_areas2(x: np.ndarray) -> np.ndarray:
    """Twice the area of the face opposite each vertex, ``(..., 4)``."""
    return _norm(_normals(x)[1])


def tet_radius_ratio(tets: np.ndarray) -> np.ndarray:
    """Radius ratio ``rho = 3 r_in / R_circ``, in ``[0, 1]``.

    ``r_in = 3 |V| / (sum of face areas)``; ``R_circ`` from the products of
    opposite edge lengths ``p, q, r``:
    ``24 |V| R = sqrt((p+q+r)(p+q-r)(p-q+r)(-p+q+r))``.
    """
    x = _tets(tets)
    return _radius_ratio(_volume(x), _face_areas2(x), _sq_edges(x))


def _radius_ratio(vol6: np.ndarray, areas2: np.ndarray, l2: np.ndarray) -> np.ndarray:
    r_in = vol6 / areas2.sum(axis=-1)  # 3 V / (sum of areas) = 6V / (sum of 2 areas)
    p, q, r = (np.sqrt(l2[..., a] * l2[..., b]) for a, b in ((0, 5), (1, 4), (2, 3)))
    prod = (p + q + r) * (p + q - r) * (p - q + r) * (-p + q + r)
    r_circ = np.sqrt(np.maximum(prod, 0)) / (4 * vol6)
    return 3 * r_in / r_circ


def tet_dihedral_angles(tets: np.ndarray) -> np.ndarray:
    """The six dihedral angles in degrees ``(..., 6)``, at edges 01, 02, 03, 12, 13, 23.

    At edge ``ij`` the angle between the two faces on it is 180 degrees minus
    the angle between their outward normals (the faces opposite ``k`` and ``l``).
    """
    x = _tets(tets)
    f, n = _normals(x)
    return _dihedral(x, f, n, _norm(n))


def _dihedral(x: np.ndarray, f: np.ndarray, n: np.ndarray, length: np.ndarray) -> np.ndarray:
    """:func:`tet_dihedral_angles` from the faces, their normals and the normals' lengths
    (the same with either sign)."""
    # orient each normal away from its opposite vertex
    side = np.einsum("...ki,...ki->...k", n, x - f[..., 0, :])
    n = n * np.where(side > 0, -1.0, 1.0)[..., None]
    n /= length[..., None]
    other = np.array([[2, 3], [1, 3], [1, 2], [0, 3], [0, 2], [0, 1]])  # faces on each edge
    cos = np.einsum("...ki,...ki->...k", n[..., other[:, 0], :], n[..., other[:, 1], :])
    return 180.0 - np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def tet_min_dihedral(tets: np.ndarray) -> np.ndarray:
    """Smallest dihedral angle in degrees (70.53 for the regular tetrahedron)."""
    return tet_dihedral_angles(tets).min(axis=-1)


def tet_max_dihedral(tets: np.ndarray) -> np.ndarray:
    """Largest dihedral angle in degrees (70.53 for the regular tetrahedron)."""
    return tet_dihedral_angles(tets).max(axis=-1)


def _half_solid(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of ``tan(Omega / 2)`` at each vertex (Van Oosterom and
    Strackee, IEEE Trans. Biomed. Eng. 30 (1983) 125-126), ``(..., 4)`` each."""
    others = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])
    v = x[..., others, :] - x[..., :, None, :]  # (..., 4, 3, 3)
    a, b, c = v[..., 0, :], v[..., 1, :], v[..., 2, :]
    la, lb, lc = (_norm(w) for w in (a, b, c))
    dot = lambda u, w: np.einsum("...i,...i->...", u, w)
    num = np.abs(dot(a, _cross(b, c)))
    den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la
    return num, den


def tet_solid_angles(tets: np.ndarray) -> np.ndarray:
    """The solid angle at each vertex in steradians ``(..., 4)`` (``arccos(23/27)`` each for
    the regular tetrahedron)."""
    num, den = _half_solid(_tets(tets))
    return 2 * np.arctan2(num, den)


def tet_min_solid_angle(tets: np.ndarray) -> np.ndarray:
    """Normalized minimum solid angle: the smallest ``sin(Omega / 2)`` over the vertices,
    divided by its value at the regular tetrahedron, in ``[0, 1]``.

    The sine of the half angle is Liu and Joe's measure (BIT 34 (1994) 268-287),
    ``sin(Omega/2) = 12 V / prod((|a|+|b|+|c|)^2 - ...)^(1/2)`` in closed form;
    for the Kuhn tetrahedron it gives 0.479584 (the ratio of the angles themselves
    would give 0.474889).
    """
    num, den = _half_solid(_tets(tets))
    return (num / np.hypot(num, den)).min(axis=-1) / SIN_HALF_REGULAR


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


def tet_summary(tets: np.ndarray) -> TetSummary:
    """:class:`TetSummary` of tetrahedra ``(..., 4, 3)``; ``ValueError`` when there are none."""
    x = _tets(tets).reshape(-1, 4, 3)
    if len(x) == 0:
        raise ValueError("cannot summarise no tetrahedra")
    # every shared term once (the same values as the measures' own functions)
    vol6, l2, (f, n) = _volume(x), _sq_edges(x), _normals(x)
    areas2 = _norm(n)
    eta, dih = _eta(vol6, l2), _dihedral(x, f, n, areas2)
    num, den = _half_solid(x)
    return TetSummary(
        tets=len(x),
        mean_eta=float(eta.mean()),
        min_eta=float(eta.min()),
        min_radius_ratio=float(_radius_ratio(vol6, areas2, l2).min()),
        min_dihedral=float(dih.min()),
        max_dihedral=float(dih.max()),
        min_solid_angle=float((2 * np.arctan2(num, den)).min()),
        min_solid_angle_normalized=float(
            ((num / np.hypot(num, den)).min(axis=-1) / SIN_HALF_REGULAR).min()
        ),
    )
