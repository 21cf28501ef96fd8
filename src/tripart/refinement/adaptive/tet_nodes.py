"""The node arrays of the tetrahedral bisection forest of
:class:`tripart.refinement.adaptive.tets.AdaptiveTetMesh` (:doc:`/design/tetrahedra`):
corners, parent, first child, level, root and midpoint of every tetrahedron ever made,
in buffers that grow by doubling."""

from __future__ import annotations

import numpy as np

__all__: list[str] = []


class _Nodes:
    """Growable node arrays of a forest: corners, parent, first child, level, root, mid.

    Each is a view of the first ``n`` rows of a buffer that grows by doubling, so a
    round of splits writes only its new rows."""

    FIELDS = ("cells", "parent", "kid0", "level", "root", "mid")

    def __init__(self, cells: np.ndarray) -> None:
        m = len(cells)
        self.cells = np.asarray(cells, dtype=np.int64)
        self.parent = np.full(m, -1, dtype=np.int64)
        self.kid0 = np.full(m, -1, dtype=np.int64)
        self.level = np.zeros(m, dtype=np.int64)
        self.root = np.arange(m, dtype=np.int64)
        self.mid = np.full(m, -1, dtype=np.int64)
        self._buf: dict[str, np.ndarray] = {}

    def copy(self) -> _Nodes:
        out = _Nodes.__new__(_Nodes)
        for name in self.FIELDS:
            setattr(out, name, getattr(self, name).copy())
        out._buf = {}
        return out

    def _grow(self, size: int) -> None:
        """Make every field ``size`` rows long (the new rows not yet written)."""
        for name in self.FIELDS:
            cur, buf = getattr(self, name), self._buf.get(name)
            if buf is None or len(buf) < size:
                buf = np.empty((max(size, 2 * len(cur)), *cur.shape[1:]), dtype=cur.dtype)
                buf[: len(cur)] = cur
                self._buf[name] = buf
            setattr(self, name, buf[:size])

    def split(self, rows_node: np.ndarray, hit: np.ndarray, new_cells: np.ndarray,
              mid: np.ndarray | None) -> np.ndarray:  # fmt: skip
        """Give each node ``rows_node[hit]`` two children ``new_cells (2k, d)``; returns
        their ids (pairs)."""
        par = rows_node[hit]
        n, k = len(self.parent), len(par)
        ids = n + np.arange(2 * k)
        self.kid0[par] = ids[::2]
        if mid is not None:
            self.mid[par] = mid
        rep = np.repeat(par, 2)
        self._grow(n + 2 * k)
        self.cells[n:] = new_cells
        self.parent[n:] = rep
        self.kid0[n:] = -1
        self.level[n:] = self.level[rep] + 1
        self.root[n:] = self.root[rep]
        self.mid[n:] = -1
        return ids


    def extend(self, cells: np.ndarray, parent: np.ndarray, level: np.ndarray,
               root: np.ndarray) -> np.ndarray:  # fmt: skip
        """Append nodes (pairs of children, first child first, each pair's parent given
        its first child and, where ``mid`` is set, its midpoint by the caller); returns
        their ids."""
        n = len(self.parent)
        self._grow(n + len(cells))
        self.cells[n:], self.parent[n:], self.level[n:], self.root[n:] = cells, parent, level, root
        self.kid0[n:] = -1
        self.mid[n:] = -1
        return n + np.arange(len(cells))


def _merge(rows: np.ndarray, nodes: _Nodes, hit: np.ndarray) -> np.ndarray:
    """The rows with every ``hit`` pair of children (adjacent, first child first)
    replaced by their parent."""
    first = hit & (nodes.kid0[np.maximum(nodes.parent[rows], 0)] == rows)
    out = np.where(first, nodes.parent[rows], rows)
    return out[~hit | first]
