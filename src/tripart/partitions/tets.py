"""Partitions of tetrahedra as data: tables of edge midpoints and 4-node children.

After the canonical labelling ``A B C D`` (``AB`` the longest edge by the global
edge order: largest squared length, ties to the smallest sorted pair of ids),
a partition is a :class:`TetTable`: its nodes are the four corners and the six
edge midpoints, each midpoint named by its edge (``AB AC AD BC BD CD``, node
``4 + k`` on canonical edge ``k``), and its children are 4-tuples of node
numbers, positively oriented when ``A B C D`` is. A :class:`TetScheme` is a
few tables and a rule that picks one per tetrahedron. The tables are applied
by the same kernel as the triangle schemes
(:func:`tripart.partitions.kernel.apply_tables`, cells of 4 nodes); a child
of a tetrahedron whose labelling is an odd permutation of its vertices gets its
columns 2 and 3 exchanged, so every child keeps its parent's orientation.

* ``le``: longest-edge bisection (Rivara and Levin 1992), children
  ``(A, M, C, D), (M, B, C, D)``.
* ``8t-le``: Plaza and Rivara's 8T-LE (IMR 2003; Plaza, Padrón and Suárez,
  Appl. Numer. Math. 55 (2005) 458-472): nine tables, chosen by the longest
  edge of the faces ``ACD`` and ``BCD`` (each face then carries its own 4T-LE).
* ``8t-red``: red refinement (Bey 1995, Zhang 1995, Ong 1994): four corner
  tetrahedra and the inner octahedron cut along its shortest diagonal; ties to
  the diagonal whose two parent edges have the smallest sorted pair of edge keys.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from itertools import product
from typing import Any

import numpy as np

from .kernel import apply_tables

__all__ = [
    "CANONICAL_TET_EDGES", "NODE_NAMES", "TET_SCHEMES", "TetScheme", "TetTable",
    "edge_keys_local", "get_tet_scheme", "label_tets", "local_ranks", "longest_of",
    "partition_tets",
]  # fmt: skip

#: canonical edges AB AC AD BC BD CD as corner pairs (the order of ``TetMesh.tet_edges``)
CANONICAL_TET_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
#: node names: the corners, then the midpoint of every canonical edge, named by the edge
NODE_NAMES = ("A", "B", "C", "D", "AB", "AC", "AD", "BC", "BD", "CD")
#: the letters of docs/design/tetrahedra.md for the midpoints (M = m(AB), N = m(CD), P, R, Q, S)
LETTERS = {"A": "A", "B": "B", "C": "C", "D": "D", "M": "AB", "N": "CD", "P": "AC",
           "R": "AD", "Q": "BC", "S": "BD"}  # fmt: skip
#: exchanged to restore the orientation of a child of an odd-labelled tetrahedron
TET_SWAP = (2, 3)
#: barycentric weights on (A, B, C, D) of every node
WEIGHTS = np.vstack([np.eye(4)] + [np.eye(4)[[i]] / 2 + np.eye(4)[[j]] / 2
                                   for i, j in CANONICAL_TET_EDGES])  # fmt: skip


@dataclass(frozen=True, eq=False)
class TetTable:
    """One partition of the labelled tetrahedron ``A B C D``: ``children (c, 4)`` node
    numbers into :data:`NODE_NAMES`; each child positively oriented (checked exactly)."""

    name: str
    children: np.ndarray

    def __post_init__(self) -> None:
        kids = np.asarray(self.children, dtype=np.int64)
        kids.setflags(write=False)
        object.__setattr__(self, "children", kids)
        det = np.linalg.det(WEIGHTS[kids])  # volume of each child over the parent's
        if (det <= 0).any() or not np.isclose(det.sum(), 1.0):
            raise ValueError(f"table {self.name}: children not positive or not a partition")

    @classmethod
    def from_letters(cls, name: str, tuples: list[str]) -> TetTable:
        """A table from children written in the design page's letters (``"A M P R"``)."""
        index = {n: i for i, n in enumerate(NODE_NAMES)}
        return cls(name, np.array([[index[LETTERS[x]] for x in t.split()] for t in tuples]))

    @property
    def n_children(self) -> int:
        return len(self.children)

    @cached_property
    def edges_split(self) -> tuple[int, ...]:
        """Canonical edges whose midpoint the table uses."""
        return tuple(sorted({int(k) - 4 for k in self.children.ravel() if k >= 4}))


def _oriented(name: str, sets: Sequence[Sequence[str]]) -> TetTable:
    """A table from children given as node sets, each turned to positive orientation."""
    index = {n: i for i, n in enumerate(NODE_NAMES)}
    kids = np.array([[index[LETTERS.get(x, x)] for x in s] for s in sets])
    neg = np.linalg.det(WEIGHTS[kids]) < 0
    kids[neg] = kids[neg][:, [0, 1, 3, 2]]
    return TetTable(name, kids)


LE_TET = TetTable.from_letters("le", ["A M C D", "M B C D"])
#: the A-side children for L_ACD = AC, AD, CD and the B-side ones for L_BCD = BC, BD, CD
A_SIDE = {
    "AC": ["A M P R", "R M P D", "P M C N", "P M N D"],
    "AD": ["A M P R", "P M C R", "R M C N", "R M N D"],
    "CD": ["A M P N", "P M C N", "A M N R", "R M N D"],
}
B_SIDE = {
    "BC": ["M B Q S", "M S Q D", "M Q C N", "M Q N D"],
    "BD": ["M B Q S", "M Q C S", "M S C N", "M S N D"],
    "CD": ["M B Q N", "M Q C N", "M B N S", "M S N D"],
}
#: table ``3 i + j``: the i-th choice of L_ACD (AC, AD, CD), the j-th of L_BCD (BC, BD, CD)
T8_LE = tuple(
    TetTable.from_letters(f"8t-le {a}/{b}", A_SIDE[a] + B_SIDE[b])
    for a, b in product(A_SIDE, B_SIDE)
)
#: the octahedron's diagonals m(01)-m(23), m(02)-m(13), m(03)-m(12), as canonical edge pairs
DIAGONALS = ((0, 5), (1, 4), (2, 3))
_CORNERS = [("A", "AB", "AC", "AD"), ("AB", "B", "BC", "BD"), ("AC", "BC", "C", "CD"),
            ("AD", "BD", "CD", "D")]  # fmt: skip


def _red(k: int) -> TetTable:
    """Red refinement with the octahedron cut along diagonal ``k``: its 4 tets around it."""
    ends = [NODE_NAMES[4 + e] for e in DIAGONALS[k]]
    ring = [NODE_NAMES[4 + e] for e in range(6) if e not in DIAGONALS[k]]
    # the ring in cyclic order: opposite midpoints (on opposite edges) are not neighbours
    opposite = {NODE_NAMES[4 + a]: NODE_NAMES[4 + b] for a, b in DIAGONALS}
    opposite.update({v: k_ for k_, v in opposite.items()})
    first = ring[0]
    nxt = [x for x in ring[1:] if x != opposite[first]]
    cycle = [first, nxt[0], opposite[first], nxt[1]]
    inner = [(ends[0], ends[1], cycle[i], cycle[(i + 1) % 4]) for i in range(4)]
    return _oriented(f"8t-red {'-'.join(ends)}", _CORNERS + inner)


T8_RED = tuple(_red(k) for k in range(3))

# ----------------------------------------------------------------------------
# The global edge order, and the labelling
# ----------------------------------------------------------------------------


def edge_keys_local(sq: np.ndarray) -> np.ndarray:
    """Ranks ``(m, 6)`` of the six edges of independent tetrahedra in the order of their
    keys ``(l^2, sorted local ids)``: the edge order of one tetrahedron on its own
    (local ids 0-3, the columns already in the order of their id pairs)."""
    sq = np.asarray(sq)
    i = np.arange(6)
    before = (sq[:, None, :] < sq[:, :, None]) | (
        (sq[:, None, :] == sq[:, :, None]) & (i[None, :] < i[:, None])
    )
    return before.sum(axis=2)


def longest_of(sq: np.ndarray, key: np.ndarray, cols) -> np.ndarray:
    """Index into ``cols`` of the longest of those edges of each row: the largest squared
    length, ties to the smallest key (the global edge order)."""
    s, k = sq[:, cols], key[:, cols]
    cand = s == s.max(axis=1, keepdims=True)
    return np.where(cand, k, np.iinfo(np.int64).max).argmin(axis=1)


def _perm_of(ab: tuple[int, int]) -> list[int]:
    return [*ab, *(v for v in range(4) if v not in ab)]


#: the labelling A B C D as local vertices, for each local edge as the longest
PERMS = np.array([_perm_of(e) for e in CANONICAL_TET_EDGES])
#: whether that labelling is an odd permutation of the vertices
ODD = np.array([(np.linalg.det(np.eye(4)[p]) < 0) for p in PERMS])
_LOCAL = {e: k for k, e in enumerate(CANONICAL_TET_EDGES)}
#: local edge of each canonical edge, for each local edge as the longest
EDGE_MAPS = np.array([[_LOCAL[tuple(sorted((p[i], p[j])))] for i, j in CANONICAL_TET_EDGES]
                      for p in PERMS])  # fmt: skip


def label_tets(sq: np.ndarray, key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Canonical labelling: ``AB`` the longest edge of each tetrahedron.

    ``sq, key (m, 6)``: squared lengths and edge keys of the local edges.
    Returns ``perm (m, 4)`` (local vertex of A, B, C, D), ``edge_map (m, 6)``
    (local edge of AB, AC, AD, BC, BD, CD) and ``flipped (m,)`` (odd labelling).
    """
    k = longest_of(sq, key, slice(None))
    return PERMS[k], EDGE_MAPS[k], ODD[k]


def _rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    return np.take_along_axis(a, idx, axis=1)


Selector = Callable[[Any, np.ndarray, np.ndarray], np.ndarray]  # corners (or None), sq, key
#: rows per chunk of the red selector's diagonals
CHUNK = 1 << 14


def select_8t_le(abcd: np.ndarray | None, sq: np.ndarray, key: np.ndarray) -> np.ndarray:
    """Table ``3 i + j``: ``i`` the longest of AC, AD, CD (face ACD), ``j`` of BC, BD, CD."""
    return 3 * longest_of(sq, key, [1, 2, 5]) + longest_of(sq, key, [3, 4, 5])


def local_ranks(sq: np.ndarray, key: np.ndarray) -> np.ndarray:
    """Ranks ``(r, 6)`` of the six edges of each tetrahedron in the global edge order
    (``sq`` ascending, ties by ``key`` ascending): the order of the edges' ranks among
    all the mesh's edges, with the numbers 0-5."""
    before = (sq[:, None, :] < sq[:, :, None]) | (
        (sq[:, None, :] == sq[:, :, None]) & (key[:, None, :] < key[:, :, None])
    )
    return before.sum(axis=2)


def select_red(abcd: np.ndarray, sq: np.ndarray, key: np.ndarray) -> np.ndarray:
    """The shortest diagonal in 3-D; ties to the smallest sorted pair of its parent edges'
    ranks in the global edge order (:func:`local_ranks`, on the tied rows only).
    ``abcd (m, 4, 3)``: the corners (:func:`red_choice` on their coordinate columns)."""
    x = np.asarray(abcd)
    out = np.empty(len(x), dtype=np.int64)
    for r in range(0, len(x), CHUNK):  # chunks whose temporaries stay in cache
        xr = x[r : r + CHUNK]
        out[r : r + CHUNK] = red_choice([xr[:, :, k].T for k in range(3)], sq[r : r + CHUNK],
                                        key[r : r + CHUNK])  # fmt: skip
    return out


#: the corners whose sums give the three diagonals of the octahedron: ``A + B - C - D``
#: (midpoints of AB and CD), ``A + C - B - D``, ``A + D - B - C``
_DIAGONAL_CORNERS = ((0, 1, 2, 3), (0, 2, 1, 3), (0, 3, 1, 2))


def red_choice(x: Sequence[np.ndarray], sq: np.ndarray, key: np.ndarray) -> np.ndarray:
    """:func:`select_red` from ``x[k] (4, r)``, coordinate ``k`` of the corners
    ``A B C D`` of ``r`` tetrahedra: twice each diagonal, ``(A + B) - C - D`` per
    coordinate, its square summed over the coordinates in order and compared exactly."""
    r = x[0].shape[1]
    d2 = np.empty((3, r))
    v = np.empty(r)
    for j, (a, b, c, e) in enumerate(_DIAGONAL_CORNERS):
        for k in range(3):
            np.add(x[k][a], x[k][b], out=v)
            v -= x[k][c]
            v -= x[k][e]
            if k == 0:
                np.multiply(v, v, out=d2[j])
            else:
                d2[j] += v * v
    low = np.minimum(np.minimum(d2[0], d2[1]), d2[2])
    cand = d2 == low
    choice = np.where(cand[0], 0, np.where(cand[1], 1, 2))  # the first shortest
    tied = np.flatnonzero(cand.sum(axis=0) > 1)
    if len(tied):
        rank = local_ranks(np.asarray(sq)[tied], np.asarray(key)[tied])
        pairs = np.stack([np.sort(rank[:, list(p)], axis=1) for p in DIAGONALS], axis=1)
        tie = pairs[..., 0] * 6 + pairs[..., 1]
        choice[tied] = np.where(cand[:, tied].T, tie, np.iinfo(np.int64).max).argmin(axis=1)
    return choice


@dataclass(frozen=True, eq=False)
class TetScheme:
    """A named partition of tetrahedra: tables, the rule that picks one per tetrahedron,
    and whether the tetrahedra are labelled by their longest edge first.

    The schemes of dimension 3 of the one registry :data:`tripart.SCHEMES` (beside the
    triangle schemes, :class:`tripart.Scheme`, of dimension 2); :data:`TET_SCHEMES` is
    their view by name, ``SCHEMES.of_dim(3)``.

    Parameters
    ----------
    name : str
        Name in the registry (``"le"``, ``"8t-le"``, ``"8t-red"``).
    summary : str
        One line for humans.
    tables : tuple of TetTable
        The partitions of the labelled tetrahedron ``A B C D``.
    selector : callable, optional
        ``(abcd (m, 4, 3), sq (m, 6), key (m, 6))`` to a table index per
        tetrahedron; ``None`` for a single table.
    longest_first : bool, default True
        Label ``A B`` as the longest edge first (``False`` for red refinement).
    refusal : str, optional
        Why the scheme cannot refine a mesh conformingly, if it cannot.
    dim : int, default 3
        The dimension of the cells it partitions (3: tetrahedra).

    Examples
    --------
    >>> import tripart
    >>> s = tripart.get_scheme("8t-le")
    >>> s.dim, s.conforming, len(s.tables), s.min_children, s.max_children
    (3, True, 9, 8, 8)
    """

    name: str
    summary: str
    tables: tuple[TetTable, ...]
    selector: Selector | None = None
    longest_first: bool = True
    refusal: str | None = field(default=None)
    dim: int = 3
    #: whether the selector reads the corners' coordinates (else it is given ``None``)
    uses_points: bool = True
    #: the selector on coordinate columns (``x[k] (4, r)``: coordinate ``k`` of the
    #: corners), when it has that form (red: :func:`red_choice`)
    select_columns: Callable[[Sequence[np.ndarray], np.ndarray, np.ndarray], np.ndarray] | None = (
        None
    )

    @property
    def conforming(self) -> bool:
        """Whether the scheme can refine a mesh conformingly (no :attr:`refusal`)."""
        return self.refusal is None

    @cached_property
    def max_children(self) -> int:
        """The largest number of children of a table."""
        return max(t.n_children for t in self.tables)

    @cached_property
    def min_children(self) -> int:
        """The smallest number of children of a table."""
        return min(t.n_children for t in self.tables)

    def label(self, sq: np.ndarray, key: np.ndarray):
        """``perm, edge_map, flipped`` (see :func:`label_tets`); the identity when the
        scheme does not label by the longest edge."""
        if self.longest_first:
            return label_tets(sq, key)
        m = len(sq)
        return (np.broadcast_to(np.arange(4), (m, 4)), np.broadcast_to(np.arange(6), (m, 6)),
                np.zeros(m, dtype=bool))  # fmt: skip

    def select(self, abcd: np.ndarray | None, sq: np.ndarray, key: np.ndarray) -> np.ndarray | None:
        """Table of each labelled tetrahedron (``None``: table 0 for all)."""
        if self.selector is None:
            return None
        return np.asarray(self.selector(abcd, sq, key), dtype=np.int64)

    def apply(self, xyz: np.ndarray, selector: Selector | None = None,
              scale: int = 1) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
        """Partition independent tetrahedra ``xyz (m, 4, 3)``, each with its own edge order.

        Returns ``(children (m * c, 4, 3), parent (m * c,))``, the children of each
        tetrahedron contiguous and with its orientation. ``selector`` replaces the
        scheme's rule; ``scale = 2`` returns the coordinates doubled, exactly for
        integer input (midpoints as sums).
        """
        xyz = np.asarray(xyz)
        sq_local = _sq(xyz)
        perm, emap, flipped = self.label(sq_local, edge_keys_local(sq_local))
        abcd = _rows(xyz, perm[..., None].repeat(3, axis=2)) if self.longest_first else xyz
        sq = _rows(sq_local, emap)
        key = _rows(edge_keys_local(sq_local), emap)
        choice = (selector or self.select)(abcd, sq, key) if (selector or self.selector) else None
        w = (WEIGHTS * scale).astype(np.int64) if scale != 1 else WEIGHTS
        nodes = np.einsum("pk,mkd->mpd", w, abcd)
        c = self.tables[0].n_children
        out = np.empty((len(xyz) * c, 4, 3), dtype=nodes.dtype)
        apply_tables(choice, [t.children for t in self.tables], flipped,
                     lambda k, rows: nodes[rows], out, TET_SWAP)  # fmt: skip
        return out, np.repeat(np.arange(len(xyz)), c)


def _sq(xyz: np.ndarray) -> np.ndarray:
    e = np.array(CANONICAL_TET_EDGES)
    d = xyz[:, e[:, 1]] - xyz[:, e[:, 0]]
    return np.einsum("mkd,mkd->mk", d, d)


TET_SCHEMES: dict[str, TetScheme] = {
    s.name: s
    for s in (
        TetScheme("le", "longest-edge bisection: M = m(AB) joined to C and D (2 children)",
                  (LE_TET,), refusal="it splits only the longest edge: hanging nodes"),
        TetScheme("8t-le", "Plaza-Rivara 8T-LE: three bisections, faces by their longest edge",
                  T8_LE, select_8t_le, uses_points=False),
        TetScheme("8t-red", "red refinement: 4 corners, octahedron by its shortest diagonal",
                  T8_RED, select_red, longest_first=False, select_columns=red_choice),
    )
}  # fmt: skip


def get_tet_scheme(name: object) -> TetScheme:
    """Look a tetrahedron scheme up by name: ``tripart.get_scheme(name, dim=3)``.

    A ``ValueError`` names the dimension of a triangle scheme (a name or a
    :class:`tripart.Scheme`) and lists the known names for any other name or object.
    """
    if isinstance(name, TetScheme):
        return name
    if isinstance(name, str) and name in TET_SCHEMES:
        return TET_SCHEMES[name]
    from .registry import SCHEMES, Scheme, get_scheme  # the registry imports this module

    if isinstance(name, Scheme) or (isinstance(name, str) and name in SCHEMES):
        get_scheme(name, dim=3)  # raises: the scheme has dimension 2
    what = repr(name) if isinstance(name, str) else repr(getattr(name, "name", name))
    raise ValueError(f"unknown tetrahedron scheme {what}; known: {', '.join(TET_SCHEMES)}")


def partition_tets(scheme: str | TetScheme, tet: np.ndarray) -> np.ndarray:
    """Children ``(..., c, 4, 3)`` of one tetrahedron ``(4, 3)`` or many ``(..., 4, 3)``.

    Each tetrahedron is partitioned on its own, its edge order from its own
    coordinates and local ids (as a one-tet mesh would be).

    >>> tet = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]]
    >>> partition_tets("8t-le", tet).shape, partition_tets("le", [tet, tet]).shape
    ((8, 4, 3), (2, 2, 4, 3))
    """
    t = np.asarray(tet, dtype=float)
    if t.ndim < 2 or t.shape[-2:] != (4, 3):
        raise ValueError(f"a tetrahedron is a (4, 3) array (or (..., 4, 3)), got {t.shape}")
    s = get_tet_scheme(scheme)
    flat = t.reshape(-1, 4, 3)
    where = (lambda i: "") if t.ndim == 2 else (lambda i: f" (tetrahedron {i} of the array)")
    bad = ~np.isfinite(flat).all(axis=(1, 2))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(f"the tetrahedron has a non-finite coordinate{where(i)}")
    d = flat[:, 1:] - flat[:, :1]
    vol6 = np.abs(np.einsum("mi,mi->m", d[:, 0], np.cross(d[:, 1], d[:, 2])))
    flat_ = vol6 <= 1e-12 * _sq(flat).max(axis=1, initial=0) ** 1.5
    if flat_.any():
        i = int(np.flatnonzero(flat_)[0])
        raise ValueError(f"the tetrahedron has zero volume: {flat[i].tolist()}{where(i)}")
    kids, _ = s.apply(flat)
    c = s.tables[0].n_children
    return kids.reshape(t.shape[:-2] + (c, 4, 3))
