"""New point values as fixed linear combinations of old ones (exact for P1 fields)."""

from __future__ import annotations

import numpy as np

#: edges per piece when interpolating (the temporaries of a piece stay in cache)
PIECE = 1 << 15


class Interpolation:
    """New point values as fixed linear combinations of old ones (exact for P1 fields).

    Applied to coordinates and to every floating point data array alike, so
    points and data can never disagree. Two kinds of block: the points at
    ``k / n`` of every edge of a list (``add_edges``), and reserved points
    that are a weighted sum of a few old points each (``reserve``, ``add_at``).
    """

    def __init__(self, n_old: int):
        self.n_old = n_old
        self.n_new = 0
        self._edge_blocks: list[tuple[int, np.ndarray, int]] = []  # (start, edges (E, 2), n)
        self._sum_blocks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # where, ids, w

    def reserve(self, n: int) -> int:
        """Append ``n`` points to be defined by :meth:`add_at`; returns the first index."""
        first = self.n_old + self.n_new
        self.n_new += int(n)
        return first

    def add_at(self, where: np.ndarray, ids: np.ndarray, weights: np.ndarray) -> None:
        """Define reserved points ``where (r,)``, each ``sum_j weights[:, j] * v[ids[:, j]]``
        (``weights`` of shape ``(r, k)`` or ``(1, k)``)."""
        self._sum_blocks.append((where, ids, weights))

    def add_edges(self, edges: np.ndarray, n_div: int) -> int:
        """Append the points at ``k / n_div`` (``k = 1 .. n_div - 1``) from ``edges[:, 0]``
        to ``edges[:, 1]``, edge by edge. Returns the index of the first."""
        first = self.n_old + self.n_new
        self._edge_blocks.append((first, edges, n_div))
        self.n_new += len(edges) * (n_div - 1)
        return first

    def __call__(self, values: np.ndarray) -> np.ndarray:
        values = np.asarray(values)
        out = np.empty((self.n_old + self.n_new,) + values.shape[1:], np.result_type(values, 0.0))
        out[: self.n_old] = values
        for start, all_edges, n_div in self._edge_blocks:
            for a in range(0, len(all_edges), PIECE):  # pieces that stay in cache
                edges = all_edges[a : a + PIECE]
                lo = np.take(values, edges[:, 0], axis=0)
                d = np.take(values, edges[:, 1], axis=0) - lo
                at = start + a * (n_div - 1)
                block = out[at : at + len(edges) * (n_div - 1)]
                block = block.reshape((len(edges), n_div - 1) + values.shape[1:])
                for k in range(1, n_div):
                    np.multiply(d, k / n_div, out=block[:, k - 1])
                    block[:, k - 1] += lo
        for where, ids, w in self._sum_blocks:
            w = w.reshape(w.shape + (1,) * (values.ndim - 1))
            acc = w[:, 0] * np.take(values, ids[:, 0], axis=0)  # column by column: no
            for j in range(1, ids.shape[1]):  # (r, k, ...) temporary
                acc += w[:, j] * np.take(values, ids[:, j], axis=0)
            out[where] = acc
        return out
