"""The partitions of SPEC section 2, as data: one registry of tables.

After the canonical labelling (``AB`` longest, ``|BC| <= |AC|``), every
partition is a :class:`Table`: the nodes it uses, as barycentric weights on
``A, B, C`` (the three corners first), and its children, as triples of node
numbers. A :class:`Scheme` is one table, or several tables with a rule that
picks one per triangle from its canonical squared edge lengths (the hybrids,
and ``7t-d``, whose Delaunay triangulation depends on the shape).

Global refinement, local refinement and the shape analysis all read these
tables; nothing else in tripart knows what 7T-LE is.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .geometry import ZERO_AREA_RTOL, areas, canonical_vertices, squared_edge_lengths
from .kernel import apply_tables
from .tables import CANONICAL_EDGES, NAMED_POINTS, Table

__all__ = ["CANONICAL_EDGES", "CONFORMING", "NAMED_POINTS", "SCHEMES", "Scheme", "Table",
           "get_scheme", "partition"]  # fmt: skip

def _t(*triples: str) -> Table:
    return Table.from_names([tuple(t.split()) for t in triples])


LE = _t("A M C", "M B C")
T3_LE = _t("A M Mac", "M C Mac", "M B C")
T3_SE = _t("A M C", "M B Mbc", "M Mbc C")
T4_LE = _t("A M Mac", "M B Mbc", "M Mbc C", "M C Mac")
T4_SIMILAR = _t("A M Mac", "M B Mbc", "Mac Mbc C", "M Mbc Mac")
T7_LE = _t("A P1 R2", "P2 B Q1", "R1 Q2 C", "P1 R1 R2", "P2 Q1 Q2", "P1 P2 R1", "P2 Q2 R1")
T9_SIMILAR = _t(
    "A P1 R2", "P1 P2 G", "P2 B Q1", "R2 G R1", "G Q1 Q2", "R1 Q2 C",
    "G R2 P1", "Q1 G P2", "Q2 R1 G",
)  # fmt: skip
T3_TRISECT = _t("A P1 C", "P1 P2 C", "P2 B C")
T5_TRISECT_SE = _t("A P1 C", "P1 P2 C", "P2 B Q1", "P2 Q1 Q2", "P2 Q2 C")
T5_TRISECT_ME = _t("A P1 R2", "P1 R1 R2", "P1 C R1", "P1 P2 C", "P2 B C")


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
class _Delaunay7:
    """Every triangulation of the nine points, and the Lawson flip graph on them."""

    tables: tuple[Table, ...]
    coef: np.ndarray  # (K, 6, 3) incircle coefficients of each interior edge
    flip_to: np.ndarray  # (K, 6) state after flipping that edge, -1 for none

    @classmethod
    def build(cls) -> _Delaunay7:
        tris = [t for t in _triangulations(0, 8) if not any(_flat(x) for x in t)]
        start = frozenset(frozenset(_RING.index(n) for n in c) for c in _names(T7_LE))
        keyed = {frozenset(frozenset(x) for x in t): t for t in tris}
        # 7T-LE first, so that state 0 is the starting point
        order = [start] + sorted((k for k in keyed if k != start), key=_sort_key)
        index = {k: i for i, k in enumerate(order)}
        tables, coef, flip_to = [], [], []
        for key in order:
            t = sorted(keyed[key])
            tables.append(_t(*(" ".join(_RING[p] for p in x) for x in t)))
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
        for a in (coef_a, flip_a):
            a.setflags(write=False)
        return cls(tuple(tables), coef_a, flip_a)

    def select(self, sq: np.ndarray, rtol: float = 1e-12) -> np.ndarray:
        """Lawson flips from 7T-LE, all triangles at once; returns the table index.

        An edge is flipped only when the opposite point is inside the
        circumcircle by more than ``rtol`` relative to the magnitude of the
        terms, so co-circular points keep the 7T-LE edge.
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
        r = t[k:] + t[:k]
        if {r[0], r[1]} == {a, b}:
            return r
    raise ValueError("edge not in triangle")  # pragma: no cover


# ----------------------------------------------------------------------------
# Schemes and the registry
# ----------------------------------------------------------------------------
Selector = Callable[[np.ndarray], np.ndarray]


def is_obtuse(sq: np.ndarray) -> np.ndarray:
    """Strictly obtuse, from canonical squared lengths ``(|AB|^2, |BC|^2, |CA|^2)``."""
    return sq[:, 0] > sq[:, 1] + sq[:, 2]


def _select_obtuse(sq: np.ndarray) -> np.ndarray:
    """Table 0 on obtuse triangles, table 1 otherwise."""
    return np.where(is_obtuse(sq), 0, 1)


def _select_paper(sq: np.ndarray) -> np.ndarray:
    """The paper's rule: 4T-LE where ``(a-1)^2 + b^2 < 1/2`` (i.e. ``2|CA|^2 < |AB|^2``),
    else 7T-LE on obtuse triangles, else the self-similar 4T partition."""
    return np.where(2 * sq[:, 2] < sq[:, 0], 0, np.where(is_obtuse(sq), 1, 2))


@dataclass(frozen=True, eq=False)
class Scheme:
    """A named partition: one table, or several with a per-triangle rule."""

    name: str
    summary: str
    tables: tuple[Table, ...]
    selector: Selector | None = None
    #: why the scheme cannot be used for conforming global refinement, if it cannot
    refusal: str | None = field(default=None)

    def select(self, sq: np.ndarray) -> np.ndarray:
        """Table index for each triangle from canonical squared lengths ``(m, 3)``."""
        if self.selector is None:
            return np.zeros(len(sq), dtype=np.int64)
        return np.asarray(self.selector(sq), dtype=np.int64)

    @property
    def conforming(self) -> bool:
        return self.refusal is None

    @cached_property
    def edge_division(self) -> int:
        """Parts each edge is cut into (2 or 3 for the registered schemes) when the scheme is
        conforming; ``ValueError`` when its tables do not cut every edge into the same
        number of parts (a scheme built without a ``refusal`` that is not conforming)."""
        divs = {d for t in self.tables for d in t.edge_divisions}
        if len(divs) != 1 or divs == {1}:
            raise ValueError(
                f"scheme {self.name!r} cannot refine a mesh conformingly: its tables cut the "
                f"edges into {sorted(divs)} parts, not all into the same number (> 1)"
            )
        return divs.pop()

    @cached_property
    def max_children(self) -> int:
        return max(t.n_children for t in self.tables)

    @cached_property
    def min_children(self) -> int:
        return min(t.n_children for t in self.tables)

    def apply(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Partition independent triangles ``xyz (m, 3, d)``.

        Returns ``(children (k, 3, d), parent (k,))``; the children of each
        triangle are contiguous and keep its orientation.
        """
        xyz = np.asarray(xyz, dtype=float)
        if xyz.ndim != 3 or xyz.shape[1] != 3 or xyz.shape[2] not in (2, 3):
            raise ValueError(f"expected triangles of shape (m, 3, 2|3), got {xyz.shape}")
        abc, flipped = canonical_vertices(xyz)
        choice = self.select(squared_edge_lengths(abc)) if self.selector is not None else None
        counts = np.array([t.n_children for t in self.tables])
        n_out = len(xyz) * counts[0] if choice is None else int(counts[choice].sum())
        out = np.empty((n_out, 3, xyz.shape[2]))
        parent = np.repeat(np.arange(len(xyz)), len(out) // max(len(xyz), 1) if choice is None
                           else counts[choice])  # fmt: skip

        def corners(k: int, rows) -> np.ndarray:  # node coordinates: weights @ corners
            return np.einsum("pk,mkd->mpd", self.tables[k].weights, abc[rows])

        apply_tables(choice, [t.children for t in self.tables], flipped, corners, out)
        return out, parent


_NOT_ALL = (
    "it does not split every edge, so neighbours disagree and leave hanging nodes; "
    "use soup mode, or local refinement"
)
_D7 = _Delaunay7.build()

SCHEMES: dict[str, Scheme] = {
    s.name: s
    for s in (
        Scheme("le", "longest-edge bisection: join M to C (2 children)", (LE,), refusal=_NOT_ALL),
        Scheme("3t-le", "LE, then AMC bisected by M-Mac (3 children)", (T3_LE,), refusal=_NOT_ALL),
        Scheme("3t-se", "LE, then MBC bisected by M-Mbc (3 children)", (T3_SE,), refusal=_NOT_ALL),
        Scheme("4t-le", "Rivara's 4T longest-edge partition: M joined to C, Mac, Mbc", (T4_LE,)),
        Scheme("4t-similar", "self-similar red partition: join the midpoints", (T4_SIMILAR,)),
        Scheme("7t-le", "seven-triangle longest-edge partition (trisection)", (T7_LE,)),
        Scheme(
            "7t-d",
            "seven-triangle Delaunay partition of the nine trisection points",
            _D7.tables,
            _D7.select,
        ),
        Scheme("9t-similar", "self-similar 9T partition: thirds of each edge and G", (T9_SIMILAR,)),
        Scheme(
            "3t-trisect", "longest-edge trisection: P1, P2 joined to C", (T3_TRISECT,),
            refusal=_NOT_ALL,
        ),
        Scheme(
            "5t-trisect-se", "3T-trisect, then P2BC split by P2-Q1, P2-Q2", (T5_TRISECT_SE,),
            refusal=_NOT_ALL,
        ),
        Scheme(
            "5t-trisect-me", "3T-trisect, then AP1C split by P1-R2, P1-R1", (T5_TRISECT_ME,),
            refusal=_NOT_ALL,
        ),
        Scheme(
            "hybrid-bisect",
            "4T-LE on obtuse triangles, 4T-similar otherwise (midpoints only: conforming)",
            (T4_LE, T4_SIMILAR),
            _select_obtuse,
        ),
        Scheme(
            "hybrid-trisect",
            "7T-LE on obtuse triangles, 9T-similar otherwise (thirds only: conforming)",
            (T7_LE, T9_SIMILAR),
            _select_obtuse,
        ),
        Scheme(
            "hybrid-paper",
            "the paper's best-partition rule: 4T-LE, 7T-LE or 4T-similar by diagram zone",
            (T4_LE, T7_LE, T4_SIMILAR),
            _select_paper,
            refusal=(
                "it mixes bisection (4T-LE, 4T-similar) with trisection (7T-LE), so "
                "neighbouring triangles cut their shared edge at different points and "
                "leave hanging nodes; only soup mode (independent triangles, for shape "
                "statistics) allows it"
            ),
        ),
    )
}  # fmt: skip

#: the schemes usable for conforming global refinement (SPEC section 4)
CONFORMING = tuple(name for name, s in SCHEMES.items() if s.conforming)


def get_scheme(name: str | Scheme) -> Scheme:
    """Look a scheme up by name; a ``ValueError`` lists the known names."""
    if isinstance(name, Scheme):
        return name
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown scheme {name!r}; known schemes: {', '.join(SCHEMES)}") from None


def partition(scheme: str | Scheme, triangle: np.ndarray) -> np.ndarray:
    """Children of one triangle ``(3, d)``, ``(c, 3, d)``, or of an array of triangles
    ``(..., 3, d)``, ``(..., c, 3, d)``, under ``scheme``.

    For a scheme with several tables (``7t-d``, the hybrids) every triangle
    must get the same number of children; otherwise use :meth:`Scheme.apply`,
    which also returns the parent of each child.

    >>> partition("7t-le", [[0, 0], [3, 0], [1, 1]]).shape
    (7, 3, 2)
    >>> partition("4t-le", np.zeros((5, 2, 3, 2)) + [[0, 0], [3, 0], [1, 1]]).shape
    (5, 2, 4, 3, 2)
    """
    tri = np.asarray(triangle, dtype=float)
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
    children, parent = get_scheme(scheme).apply(flat)
    counts = np.bincount(parent, minlength=len(flat))
    if len(flat) and counts.min() != counts.max():
        raise ValueError(
            f"scheme {get_scheme(scheme).name!r} gives these triangles different numbers of "
            "children; use Scheme.apply for a flat list with parents"
        )
    c = int(counts[0]) if len(flat) else get_scheme(scheme).max_children
    return children.reshape(tri.shape[:-2] + (c, 3, tri.shape[-1]))
