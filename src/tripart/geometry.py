"""Vectorized triangle geometry: edge lengths, areas, angles, canonical labelling.

Every function works on whole arrays of triangles at once. A triangle is given
either by vertex coordinates ``(..., 3, d)`` with ``d`` 2 or 3, or by a mesh
``points (n, d)`` with ``triangles (m, 3)``. Local edge ``i`` of a triangle
joins vertex ``i`` to vertex ``(i + 1) % 3``.
"""

from __future__ import annotations

import numpy as np

#: local edges of a triangle: edge i joins vertex EDGES[i, 0] to EDGES[i, 1]
EDGES = np.array([[0, 1], [1, 2], [2, 0]])


def squared_edge_lengths(xyz: np.ndarray) -> np.ndarray:
    """Squared lengths of the three local edges, ``(..., 3)``, for ``xyz (..., 3, d)``.

    Entry ``i`` is ``|v[i+1] - v[i]|^2``.
    """
    xyz = np.asarray(xyz, dtype=float)
    diff = np.roll(xyz, -1, axis=-2) - xyz
    return np.einsum("...ij,...ij->...i", diff, diff)


def doubled_area_vector(xyz: np.ndarray) -> np.ndarray:
    """Twice the signed area (2-D, shape ``(...)``) or the area normal (3-D, ``(..., 3)``)."""
    xyz = np.asarray(xyz, dtype=float)
    u = xyz[..., 1, :] - xyz[..., 0, :]
    v = xyz[..., 2, :] - xyz[..., 0, :]
    if xyz.shape[-1] == 2:
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return np.cross(u, v)


def areas(xyz: np.ndarray) -> np.ndarray:
    """Unsigned triangle areas ``(...)`` for ``xyz (..., 3, d)``."""
    w = doubled_area_vector(xyz)
    if w.ndim == np.asarray(xyz).ndim - 2:  # 2-D: signed scalar
        return 0.5 * np.abs(w)
    return 0.5 * np.linalg.norm(w, axis=-1)


def signed_areas(xyz: np.ndarray) -> np.ndarray:
    """Signed areas of 2-D triangles (positive when counter-clockwise)."""
    xyz = np.asarray(xyz, dtype=float)
    if xyz.shape[-1] != 2:
        raise ValueError("signed areas are defined for 2-D triangles only")
    return 0.5 * doubled_area_vector(xyz)


def angles_from_squared_lengths(sq: np.ndarray) -> np.ndarray:
    """Interior angles in radians, ``(..., 3)``, from squared edge lengths ``(..., 3)``.

    Angle ``i`` sits at vertex ``i``, between local edges ``i`` and ``i - 1``;
    it is opposite edge ``i + 1``. Uses the law of cosines with clipping, which
    is accurate to about 1e-8 rad for the flattest triangles tripart accepts.
    """
    sq = np.asarray(sq, dtype=float)
    a = sq  # edge i
    b = np.roll(sq, 1, axis=-1)  # edge i-1
    c = np.roll(sq, -1, axis=-1)  # opposite edge i+1
    cos = (a + b - c) / (2.0 * np.sqrt(a * b))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def angles(xyz: np.ndarray) -> np.ndarray:
    """Interior angles in radians at the three vertices, ``(..., 3)``.

    Computed as ``atan2(|u x v|, u . v)``, accurate for flat triangles too.
    """
    xyz = np.asarray(xyz, dtype=float)
    u = np.roll(xyz, -1, axis=-2) - xyz  # to next vertex
    v = np.roll(xyz, 1, axis=-2) - xyz  # to previous vertex
    dot = np.einsum("...ij,...ij->...i", u, v)
    if xyz.shape[-1] == 2:
        cr = np.abs(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])
    else:
        cr = np.linalg.norm(np.cross(u, v), axis=-1)
    return np.arctan2(cr, dot)


def canonical_permutation(edge_rank: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Canonical labelling (SPEC section 1) from a strict ranking of the local edges.

    ``edge_rank (m, 3)`` holds, for local edge ``i`` of each triangle, a number
    that orders the edges by length with all ties already broken (larger is
    longer). Returns ``perm (m, 3)``, the local vertex indices of ``A, B, C``
    (``AB`` the longest edge, ``|BC| <= |AC|``), and ``flipped (m,)``, true where
    ``(A, B, C)`` has the opposite orientation of ``(v0, v1, v2)``.
    """
    edge_rank = np.asarray(edge_rank)
    m = edge_rank.shape[0]
    rows = np.arange(m)
    longest = np.argmax(edge_rank, axis=1)
    nxt = (longest + 1) % 3  # edge (v[L+1], v[L+2])
    prv = (longest + 2) % 3  # edge (v[L+2], v[L])
    # edge L+1 shorter than edge L+2  ->  it is BC, so B = v[L+1], A = v[L]
    keep = edge_rank[rows, nxt] < edge_rank[rows, prv]
    perm = np.empty((m, 3), dtype=np.int64)
    perm[:, 0] = np.where(keep, longest, nxt)
    perm[:, 1] = np.where(keep, nxt, longest)
    perm[:, 2] = prv
    return perm, ~keep


def rank_by_length(sq: np.ndarray, tiebreak: np.ndarray | None = None) -> np.ndarray:
    """Strict ranks ``(m, 3)`` of the local edges of each triangle from squared lengths.

    Ties in length are broken by ``tiebreak (m, 3)`` (smaller wins, i.e. counts
    as longer), then by local position (edge 0 before 1 before 2), so the result
    is deterministic. With the global vertex ids of the edge as ``tiebreak``
    the rule depends only on the edge, and neighbours agree on it.
    """
    sq = np.asarray(sq, dtype=float)
    m = sq.shape[0]
    pos = np.broadcast_to(np.arange(3), (m, 3))
    if tiebreak is None:
        tiebreak = np.zeros((m, 3), dtype=np.int64)
    # rank within each row: count the edges that beat edge i
    rank = np.zeros((m, 3), dtype=np.int64)
    for i in range(3):  # loop over the three local edges, not over triangles
        for j in range(3):
            if i == j:
                continue
            beats = (sq[:, i] > sq[:, j]) | (
                (sq[:, i] == sq[:, j])
                & (
                    (tiebreak[:, i] < tiebreak[:, j])
                    | ((tiebreak[:, i] == tiebreak[:, j]) & (pos[:, i] < pos[:, j]))
                )
            )
            rank[:, i] += beats
    return rank


def canonical_vertices(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relabel each triangle of ``xyz (m, 3, d)`` canonically.

    Returns ``(abc, flipped)``: the coordinates in the order ``A, B, C`` and a
    boolean that is true where that order reverses the input orientation.
    Ties between equal edge lengths are broken by local position: among equal
    edges the one that comes first (edge 0 = v0v1, then v1v2, then v2v0) counts
    as longer.
    """
    xyz = np.asarray(xyz, dtype=float)
    perm, flipped = canonical_permutation(rank_by_length(squared_edge_lengths(xyz)))
    abc = np.take_along_axis(xyz, perm[:, :, None], axis=1)
    return abc, flipped
