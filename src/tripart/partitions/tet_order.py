"""A tetrahedron's table from the order of its six edges, as data.

Under a scheme whose choice reads nothing but the global edge order (8T-LE: the
labelling by the longest edge, then the longest edges of the faces ``ACD`` and
``BCD``), what a tetrahedron gets depends only on how its six edges are ordered:
one of ``6! = 720`` orders. Such an order is written as a 15-bit code, bit ``b``
set when local edge ``j`` comes after local edge ``k`` in the global edge order
(is longer), ``(j, k) = PAIRS[b]``; one table of ``2**15`` entries
(:func:`composed`, built by running the scheme's own labelling and selector on
the 720 orders) maps the code to a *composed table*: the scheme's table with the
labelling folded in, its children written as local node numbers (the four
vertices as the mesh gives them, then the midpoints of the local edges 01 02 03
12 13 23) and with the orientation restored. The kernel then gathers the
children straight from the mesh's own arrays: no labelled copy of the corners
and edges, no per-row permutation (docs/design/tetrahedra.md).
"""

from __future__ import annotations

from functools import cache
from itertools import combinations, permutations

import numpy as np

__all__ = ["PAIRS", "composed", "order_codes"]

#: the 15 pairs of local edges compared, bit ``b`` of the code for ``PAIRS[b]``
PAIRS = tuple(combinations(range(6), 2))


def order_codes(sq: np.ndarray, key: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The 15-bit order code of every tetrahedron from ``sq, key (6, r)``, the squared
    lengths and keys of its local edges (one row per local edge): bit ``b`` set when
    edge ``j`` is after edge ``k``, ``(j, k) = PAIRS[b]`` (a larger squared length, or
    an equal one and a smaller key: the global edge order)."""
    r = sq.shape[1]
    code = np.zeros(r, dtype=np.uint16) if out is None else out
    code[:] = 0
    gt = np.empty(r, dtype=bool)
    eq = np.empty(r, dtype=bool)
    bit = np.empty(r, dtype=np.uint16)
    for b, (j, k) in enumerate(PAIRS):
        np.greater(sq[j], sq[k], out=gt)
        np.equal(sq[j], sq[k], out=eq)
        if eq.any():  # ties of the squared length: the smaller key is the longer edge
            eq &= key[j] < key[k]
            gt |= eq
        np.left_shift(gt, b, out=bit, dtype=np.uint16)
        code |= bit
    return code


@cache
def composed(scheme) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(lut (2**15,), tables (6 T, c, 4), longest (6 T,), choice (6 T,))`` of a scheme
    labelled by its longest edge whose selector reads only ``sq`` and ``key``.

    ``lut[code]`` is the composed table of a tetrahedron whose edges are in the order
    ``code`` (:func:`order_codes`; -1 for the codes no order gives); composed table
    ``t = 6 i + T`` is scheme table ``choice[t]`` under the labelling with local edge
    ``longest[t] = i`` as ``AB``. Built by the scheme's own :meth:`label` and
    :meth:`select` on one tetrahedron per order (the ranks as squared lengths).
    """
    from .tets import EDGE_MAPS, ODD, PERMS, TET_SWAP

    if not scheme.longest_first or scheme.uses_points:
        raise ValueError(f"scheme {scheme.name!r}: its table is not a function of the edge order")
    n_tables = len(scheme.tables)
    ranks = np.array(list(permutations(range(6))), dtype=float)  # (720, 6): rank of each edge
    keys = np.zeros_like(ranks)  # no ties: the keys are never read
    perm, emap, _ = scheme.label(ranks, keys)
    longest = np.array([list(map(tuple, PERMS)).index(tuple(p)) for p in perm.tolist()])
    sq = np.take_along_axis(ranks, np.asarray(emap), axis=1)
    choice = scheme.select(None, sq, np.zeros_like(sq))
    choice = np.zeros(len(ranks), dtype=np.int64) if choice is None else choice
    code = sum((ranks[:, j] > ranks[:, k]).astype(np.int64) << b for b, (j, k) in enumerate(PAIRS))
    lut = np.full(1 << len(PAIRS), -1, dtype=np.int16)
    lut[code] = n_tables * longest + choice
    # local node of each canonical node under each labelling: corners, then edge midpoints
    local = np.concatenate([PERMS, 4 + EDGE_MAPS], axis=1)  # (6, 10)
    tables = np.stack([t.children for t in scheme.tables])  # (T, c, 4) canonical nodes
    out = local[np.arange(6)[:, None, None, None], tables[None]]  # (6, T, c, 4)
    swapped = out[..., _swap_order(TET_SWAP)]
    out = np.where(ODD[:, None, None, None], swapped, out)  # orientation restored
    t_longest = np.repeat(np.arange(6), n_tables)
    return (
        lut,
        out.reshape(6 * n_tables, *tables.shape[1:]),
        t_longest,
        np.tile(np.arange(n_tables), 6),
    )


def _swap_order(swap: tuple[int, ...]) -> list[int]:
    """The column order of a child with the columns of ``swap`` exchanged."""
    order = list(range(4))
    if len(swap) == 2:
        i, j = swap
        order[i], order[j] = j, i
        return order
    return list(swap)
