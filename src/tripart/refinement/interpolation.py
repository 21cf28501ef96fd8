"""New point values as fixed linear combinations of old ones (exact for P1 fields)."""

from __future__ import annotations

import numpy as np

from ..core.threads import blocks, run

#: edges per piece when interpolating (the temporaries of a piece stay in cache)
PIECE = 1 << 15


class Interpolation:
    """New point values as fixed linear combinations of old ones (exact for P1 fields).

    Applied to coordinates and to every floating point data array alike, so
    points and data can never disagree. Two kinds of block: the points at
    ``k / n`` of every edge of a list (``add_edges``), and reserved points
    that are a weighted sum of a few old points each (``reserve``, ``add_at``).
    """

    def __init__(self, n_old: int, workers: int = 1):
        self.n_old = n_old
        self.workers = workers  # threads for the edge blocks (each on its own pieces)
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
        width = int(np.prod(values.shape[1:], dtype=np.int64))  # components of a value
        flat = out.reshape(len(out), width)
        vals = np.ascontiguousarray(values.reshape(len(values), width))
        # each row as one item: a gather of single items, much faster than one of rows
        rows = vals.view(np.dtype((np.void, vals.itemsize * width))).ravel() if width else None
        row = np.dtype((np.void, out.itemsize * width))  # an output row as one item
        out_rows = flat.view(row).ravel() if width else None
        for start, all_edges, n_div in self._edge_blocks if width else ():
            assert rows is not None and out_rows is not None  # width > 0

            def part(p: slice, start=start, all_edges=all_edges, n_div=n_div) -> None:
                for a in range(p.start, p.stop, PIECE):  # pieces that stay in cache
                    b = min(a + PIECE, p.stop)
                    lo_id, hi_id = all_edges[a:b, 0], all_edges[a:b, 1]
                    at = start + a * (n_div - 1)
                    block = out_rows[at : at + len(lo_id) * (n_div - 1)].reshape(len(lo_id), -1)
                    lo = np.take(rows, lo_id).view(vals.dtype).reshape(-1, width)
                    d = np.take(rows, hi_id).view(vals.dtype).reshape(-1, width)
                    d -= lo
                    for k in range(1, n_div):  # lo + (k / n) d, stored as rows (single items)
                        val = d * (k / n_div)
                        val += lo
                        block[:, k - 1] = val.view(row).ravel()

            run(part, blocks(len(all_edges), self.workers), self.workers)
        for where, ids, w in self._sum_blocks:
            w = w.reshape(w.shape + (1,) * (values.ndim - 1))
            acc = w[:, 0] * np.take(values, ids[:, 0], axis=0)  # column by column: no
            for j in range(1, ids.shape[1]):  # (r, k, ...) temporary
                acc += w[:, j] * np.take(values, ids[:, j], axis=0)
            out[where] = acc
        return out
