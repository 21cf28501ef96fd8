"""7T-D, the Delaunay triangulation of the nine trisection points, as tables.

Every triangulation of the nine points of 7T-LE (the corners and the two
trisection points of each edge) is enumerated once; a triangle's Delaunay
triangulation is reached from 7T-LE by Lawson flips, vectorized over all
triangles, with the incircle test written in the triangle's canonical squared
edge lengths. See the design page on partitions in ``docs/``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .tables import NAMED_POINTS, Table

# ----------------------------------------------------------------------------
# 7T-D: Delaunay triangulation of the nine points, by Lawson flips from 7T-LE
# ----------------------------------------------------------------------------
# The nine nodes of 7T-LE in counter-clockwise order around the triangle.
_RING = ("A", "P1", "P2", "B", "Q1", "Q2", "C", "R1", "R2")
_SIDES = ({"A", "P1", "P2", "B"}, {"B", "Q1", "Q2", "C"}, {"C", "R1", "R2", "A"})


def _triangulations(i: int, j: int) -> list[list[tuple[int, int, int]]]:
    """All triangulations of the ring positions i..j closed by the chord (i, j)."""
    if j - i < 2:
        return [[]]
    out = []
    for k in range(i + 1, j):
        for left in _triangulations(i, k):
            for right in _triangulations(k, j):
                out.append(left + right + [(i, k, j)])
    return out


def _flat(tri: tuple[int, int, int]) -> bool:
    names = {_RING[p] for p in tri}
    return any(names <= side for side in _SIDES)


def _lattice(name: str) -> tuple[int, int]:
    """Coordinates (3 wB, 3 wC) of a node in the basis u = B - A, v = C - A."""
    w = NAMED_POINTS[name]
    return round(3 * w[1]), round(3 * w[2])


def _incircle_coefficients(p: str, q: str, r: str, s: str) -> tuple[int, int, int]:
    """Integer ``c`` with ``sign(incircle(p, q, r; s)) = sign(c . (|AB|^2, |BC|^2, |CA|^2))``.

    For points ``x = i u + j v`` the incircle determinant is ``det(u, v)`` times
    the determinant of rows ``(di, dj, d^T G d)``, with ``G`` the Gram matrix of
    ``u, v``; that is linear in ``g11 = |AB|^2``, ``g22 = |CA|^2`` and
    ``g12 = (|AB|^2 + |CA|^2 - |BC|^2) / 2``. Positive means ``s`` is strictly
    inside the circle through ``p, q, r`` (counter-clockwise).
    """
    s0 = np.array(_lattice(s))
    rows = [np.array(_lattice(x)) - s0 for x in (p, q, r)]
    d = np.array(rows, dtype=np.int64)

    def det3(col: np.ndarray) -> int:
        return round(np.linalg.det(np.column_stack([d[:, 0], d[:, 1], col])))

    d1 = det3(d[:, 0] ** 2)  # coefficient of g11
    d2 = det3(2 * d[:, 0] * d[:, 1])  # coefficient of g12
    d3 = det3(d[:, 1] ** 2)  # coefficient of g22
    return 2 * d1 + d2, -d2, 2 * d3 + d2


@dataclass(frozen=True, eq=False)
class Delaunay7:
    """Every triangulation of the nine points, and the Lawson flip graph on them."""

    tables: tuple[Table, ...]
    coef: np.ndarray  # (K, 6, 3) incircle coefficients of each interior edge
    flip_to: np.ndarray  # (K, 6) state after flipping that edge, -1 for none

    @classmethod
    def build(cls, start_table: Table) -> Delaunay7:
        """Every triangulation, ``start_table`` (7T-LE) first as state 0."""
        tris = [t for t in _triangulations(0, 8) if not any(_flat(x) for x in t)]
        start = frozenset(frozenset(_RING.index(n) for n in c) for c in _names(start_table))
        keyed = {frozenset(frozenset(x) for x in t): t for t in tris}
        # 7T-LE first, so that state 0 is the starting point
        order = [start] + sorted((k for k in keyed if k != start), key=_sort_key)
        index = {k: i for i, k in enumerate(order)}
        tables, coef, flip_to = [], [], []
        for key in order:
            t = sorted(keyed[key])
            tables.append(Table.from_names([tuple(_RING[p] for p in x) for x in t]))
            c_rows, f_rows = [], []
            for a, b in itertools.combinations(range(9), 2):
                owners = [x for x in t if a in x and b in x]
                if len(owners) != 2:
                    continue
                (p, q, r), other = _ccw_with_edge(owners[0], a, b), owners[1]
                s = next(v for v in other if v not in (a, b))
                new = (key - {frozenset(owners[0]), frozenset(other)}) | {
                    frozenset((p, r, s)),
                    frozenset((q, r, s)),
                }
                c_rows.append(_incircle_coefficients(*(_RING[v] for v in (p, q, r, s))))
                f_rows.append(index.get(frozenset(new), -1))
            coef.append(c_rows)
            flip_to.append(f_rows)
        coef_a = np.array(coef, dtype=np.int64)
        flip_a = np.array(flip_to, dtype=np.int64)
        for arr in (coef_a, flip_a):
            arr.setflags(write=False)
        return cls(tuple(tables), coef_a, flip_a)

    def select(
        self, sq: np.ndarray, rtol: float = 1e-12, flips: list[int] | None = None
    ) -> np.ndarray:
        """Lawson flips from 7T-LE, all triangles at once; returns the table index.

        An edge is flipped only when the opposite point is inside the
        circumcircle by more than ``rtol`` relative to the magnitude of the
        terms, so co-circular points keep the 7T-LE edge. With ``flips`` (a
        list), the number of triangles that flip an edge in each sweep is
        appended to it (the last sweep, which finds none, appends 0).
        """
        sq = np.asarray(sq, dtype=float)
        state = np.zeros(len(sq), dtype=np.int64)
        active = np.arange(len(sq))
        coef = self.coef.astype(float)
        for _ in range(64):
            if active.size == 0:
                return state
            s, x = state[active], sq[active]
            moving = np.zeros(len(active), dtype=bool)
            states = np.unique(s)
            for k in states:  # loop over the triangulations in use, not triangles
                rows = None if len(states) == 1 else np.flatnonzero(s == k)
                xk = x if rows is None else x[rows]
                val, scale = xk @ coef[k].T, xk @ np.abs(coef[k]).T  # (r, 6) incircle signs
                illegal = (val > rtol * scale) & (self.flip_to[k] >= 0)
                mv = illegal.any(axis=1)
                to = self.flip_to[k][np.argmax(illegal, axis=1)[mv]]
                at = np.flatnonzero(mv) if rows is None else rows[mv]
                state[active[at]] = to
                moving[at] = True
            if flips is not None:
                flips.append(int(moving.sum()))
            active = active[moving]
        raise RuntimeError("7t-d: Lawson flips did not converge")  # pragma: no cover


def _names(table: Table) -> list[list[str]]:
    return [[table.names[k] for k in c] for c in table.children]


def _sort_key(key: frozenset) -> list:
    return sorted(tuple(sorted(x)) for x in key)


def _ccw_with_edge(tri: tuple[int, int, int], a: int, b: int) -> tuple[int, int, int]:
    """Rotate a counter-clockwise triangle so that it reads (p, q, r) with {p, q} = {a, b}."""
    t = tuple(sorted(tri))  # ring positions in increasing order are counter-clockwise
    for k in range(3):
        r = (t[k], t[(k + 1) % 3], t[(k + 2) % 3])
        if {r[0], r[1]} == {a, b}:
            return r
    raise ValueError("edge not in triangle")  # pragma: no cover
