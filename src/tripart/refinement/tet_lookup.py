"""The lookups of the rounds of :mod:`tripart.refinement.tet_rounds`
(:doc:`/design/tetrahedra`): the midpoint of a split edge by the edge's key
(:class:`_Midpoints`, a hash table), and the living tetrahedra on an edge
(:class:`_Incidence`, from the first holders of the edge down), on growable arrays."""

from __future__ import annotations

import numpy as np

from ..core.edges import sort_values
from ..core.threads import default_workers

__all__ = ["BASE"]

#: base of the integer key ``lo * BASE + hi`` of a pair of point ids
BASE = np.int64(1 << 31)
#: the multiplier of the hash of an edge key (2**64 over the golden ratio)
_MULT = np.uint64(0x9E3779B97F4A7C15)
#: the local edges 01 02 03 12 13 23 of a tetrahedron
_EI, _EJ = np.array([0, 0, 0, 1, 1, 2]), np.array([1, 2, 3, 2, 3, 3])




class _Midpoints:
    """The midpoint of every split edge, by the edge's key ``lo * BASE + hi``: ``keys``
    (sorted) and ``ids``, and a hash table of them (open addressing, linear probing,
    at most half full) for :meth:`find`."""

    def __init__(self) -> None:
        self.keys = np.empty(0, dtype=np.int64)
        self.ids = np.empty(0, dtype=np.int64)
        self._bits = 4
        self._tk = np.full(1 << self._bits, -1, dtype=np.int64)  # -1: an empty slot
        self._tv = np.empty(1 << self._bits, dtype=np.int64)

    def copy(self) -> _Midpoints:
        out = _Midpoints.__new__(_Midpoints)
        out.keys, out.ids, out._bits = self.keys.copy(), self.ids.copy(), self._bits
        out._tk, out._tv = self._tk.copy(), self._tv.copy()
        return out

    def _slot(self, keys: np.ndarray) -> np.ndarray:
        h = keys.astype(np.uint64) * _MULT  # (wraps around: a multiplicative hash)
        return (h >> np.uint64(64 - self._bits)).astype(np.int64)

    def find(self, keys: np.ndarray) -> np.ndarray:
        """The midpoint of each edge key, ``-1`` where the edge is not split."""
        flat = np.asarray(keys, dtype=np.int64).ravel()
        out = np.full(len(flat), -1, dtype=np.int64)
        todo, at, mask = np.arange(len(flat)), self._slot(flat), len(self._tk) - 1
        while len(todo):  # probe on where the slot holds another key
            held = self._tk[at]
            hit = held == flat
            out[todo[hit]] = self._tv[at[hit]]
            more = ~hit & (held != -1)
            todo, at, flat = todo[more], (at[more] + 1) & mask, flat[more]
        return out.reshape(np.shape(keys))

    def add(self, keys: np.ndarray, ids: np.ndarray) -> None:
        """Add edges not held yet (``keys`` distinct): merged in, no sort of the whole."""
        if (keys[1:] < keys[:-1]).any():
            order = np.argsort(keys, kind="stable")
            keys, ids = keys[order], ids[order]
        at = np.searchsorted(self.keys, keys)
        self.keys, self.ids = np.insert(self.keys, at, keys), np.insert(self.ids, at, ids)
        if 2 * len(self.keys) > len(self._tk):
            while (1 << self._bits) < 2 * len(self.keys):
                self._bits += 1
            self._tk = np.full(1 << self._bits, -1, dtype=np.int64)
            self._tv = np.empty(1 << self._bits, dtype=np.int64)
            keys, ids = self.keys, self.ids
        self._put(keys, ids)

    def _put(self, keys: np.ndarray, ids: np.ndarray) -> None:
        at, mask = self._slot(keys), len(self._tk) - 1
        while len(keys):  # the free slots taken; of keys on the same slot one wins
            free = self._tk[at] == -1
            self._tk[at[free]] = keys[free]
            won = np.zeros(len(keys), dtype=bool)
            won[free] = self._tk[at[free]] == keys[free]
            self._tv[at[won]] = ids[won]
            keys, ids, at = keys[~won], ids[~won], (at[~won] + 1) & mask


def _rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """``a[idx]`` for a C-contiguous ``a (n, c)``: each row taken as one item (a gather
    of single items is much faster than one of rows), the same bytes."""
    if not a.flags.c_contiguous or a.ndim != 2 or a.shape[1] == 0:
        return a[idx]
    item = np.dtype((np.void, a.itemsize * a.shape[1]))
    out = np.take(a.view(item).ravel(), idx)
    return out.view(a.dtype).reshape(*np.shape(idx), a.shape[1])


def _pair_keys(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.minimum(a, b) * BASE + np.maximum(a, b)


def _tet_edge_keys(tets: np.ndarray) -> np.ndarray:
    """``(m, 6)`` keys of the local edges 01 02 03 12 13 23."""
    return _pair_keys(tets[:, _EI], tets[:, _EJ])


def _distinct(a: np.ndarray) -> np.ndarray:
    """``np.unique(a)`` by one sort (numpy's hashing unique is slower on these sizes)."""
    a = np.sort(a)
    keep = np.ones(len(a), dtype=bool)
    keep[1:] = a[1:] != a[:-1]
    return a[keep]


class _Grow:
    """An array that grows at its end: the first ``n`` rows of a buffer that doubles."""

    def __init__(self, a: np.ndarray, spare: float = 1.0) -> None:
        self.buf = np.empty((max(int(len(a) * (1 + spare)), 16), *a.shape[1:]), a.dtype)
        self.buf[: len(a)] = a
        self.n = len(a)

    @property
    def a(self) -> np.ndarray:
        return self.buf[: self.n]

    def append(self, rows: np.ndarray) -> None:
        need = self.n + len(rows)
        if need > len(self.buf):
            buf = np.empty((max(need, 2 * len(self.buf)), *self.buf.shape[1:]), self.buf.dtype)
            buf[: self.n] = self.buf[: self.n]
            self.buf = buf
        self.buf[self.n : need] = rows
        self.n = need


def _key_order(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The order of the pairs ``(lo, hi)``: one sort of values (a compact key and the
    position packed into one int64) where they fit, else an argsort."""
    n = int(hi.max(initial=0)) + 1
    bits = max(int(len(lo) - 1).bit_length(), 1)
    if bits + (n * n - 1).bit_length() > 63:  # pragma: no cover (2**31 points)
        return np.argsort(lo * BASE + hi)
    packed = lo * np.int64(n) + hi
    packed <<= bits
    packed |= np.arange(len(lo), dtype=np.int64)
    packed = sort_values(packed, default_workers(len(packed)))  # on two threads when big
    return packed & np.int64((1 << bits) - 1)


def _merged(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]
            ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Two sorted runs ``(keys, ids)`` as one (``b``'s rows placed by a binary search)."""
    at = np.searchsorted(a[0], b[0]) + np.arange(len(b[0]))
    keep = np.ones(len(a[0]) + len(b[0]), dtype=bool)
    keep[at] = False
    out = []
    for x, y in zip(a, b, strict=True):
        z = np.empty(len(keep), dtype=x.dtype)
        z[at], z[keep] = y, x
        out.append(z)
    return out[0], out[1]


class _Incidence:
    """The living tetrahedra on an edge (:meth:`ids`), as descendants of those that have
    it first: an edge of the input is held by the input's tetrahedra on it (sorted edge
    keys, one search), an edge at a midpoint ``M`` made in these rounds by the children
    of the tetrahedra bisected at ``M`` (one entry a bisection: sorted runs ``(M,
    tetrahedron)``, one per round, a run as long as the one before merged into it)."""

    def __init__(self, tets: np.ndarray, store: dict[str, _Grow]) -> None:
        self.store = store
        lo, hi = np.minimum(tets[:, _EI], tets[:, _EJ]), np.maximum(tets[:, _EI], tets[:, _EJ])
        order = _key_order(lo.ravel(), hi.ravel())
        #: the sorted keys of the input's local edges (each edge as often as it has tets)
        self.input_keys = (lo.ravel() * BASE + hi.ravel())[order]
        self.input_ids = order // 6
        self.runs: list[tuple[np.ndarray, np.ndarray]] = []

    def add(self, mid: np.ndarray, ids: np.ndarray) -> None:
        """The tetrahedra ``ids`` were bisected at the midpoints ``mid``."""
        order = _key_order(np.zeros_like(mid), mid)
        run = mid[order], ids[order]
        while self.runs and len(self.runs[-1][0]) <= 2 * len(run[0]):
            run = _merged(self.runs.pop(), run)
        self.runs.append(run)

    @staticmethod
    def _holders(runs, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The ids of every run entry on each of ``keys``, and the index of its key."""
        found, which = [], []
        for k, ids in runs:
            lo, hi = np.searchsorted(k, keys, "left"), np.searchsorted(k, keys, "right")
            c = hi - lo
            at = np.repeat(lo - np.cumsum(c) + c, c) + np.arange(int(c.sum()))
            found.append(ids[at])
            which.append(np.repeat(np.arange(len(keys)), c))
        if not found:
            return np.arange(0), np.arange(0)
        return np.concatenate(found), np.concatenate(which)

    def ids(self, keys: np.ndarray, made: np.ndarray, start: np.ndarray, before: int
            ) -> np.ndarray:  # fmt: skip
        """The living tetrahedra with ids below ``before`` on the edges ``keys`` (sorted,
        distinct), each once. ``made``: the points that are the midpoint of a bisection
        of these rounds, ``start``: the corners of the input.

        A tetrahedron holds a point not in the input because its line bisected at it: an
        edge at such a point is found from there, by the point; any other from the input
        (and, at a point of both kinds, from there as well)."""
        x, y = np.divmod(keys, BASE)
        new = made & ~start
        by_y = new[y]
        at_m = by_y | new[x]
        t, i = self._holders([(self.input_keys, self.input_ids)], keys[~at_m])
        out = self._down(t, x[~at_m][i], y[~at_m][i], False, before)
        out += self._at(np.where(by_y, y, x)[at_m], np.where(by_y, x, y)[at_m], before)
        both = made & start  # (after coarsening: a corner of the input bisected at again)
        for p, o in ((x, y), (y, x)):
            w = ~at_m & both[p]
            if w.any():
                out += self._at(p[w], o[w], before)
        return _distinct(np.concatenate(out)) if out else np.arange(0)

    def _at(self, m: np.ndarray, o: np.ndarray, before: int) -> list[np.ndarray]:
        """The living tetrahedra below ``before`` on the edges ``m o`` that got ``m`` by a
        bisection of these rounds: down from the children of those bisected at ``m``."""
        t, i = self._holders(self.runs, m)
        kid0 = self.store["kid0"].a
        t, i = np.stack([kid0[t], kid0[t] + 1], axis=1).ravel(), np.repeat(i, 2)
        return self._down(t, m[i], o[i], True, before)

    def _down(self, t: np.ndarray, a: np.ndarray, b: np.ndarray, by_a: bool, before: int
              ) -> list[np.ndarray]:  # fmt: skip
        """The living descendants below ``before`` of ``t`` that hold ``a`` and ``b``,
        down through the children that hold both (``by_a``: that hold ``a``; the ``t``
        hold what they are followed by)."""
        alive, kid0, cells = (self.store[f].a for f in ("alive", "kid0", "cells"))
        out = []
        while len(t):
            live = alive[t]
            keep = live & (t < before)
            if by_a:
                keep[keep] = (cells[t[keep]] == b[keep, None]).any(axis=1)
            out.append(t[keep])
            t, a, b = t[~live], a[~live], b[~live]
            t = np.stack([kid0[t], kid0[t] + 1], axis=1).ravel()
            a, b = np.repeat(a, 2), np.repeat(b, 2)
            c = cells[t]
            has = (c == a[:, None]).any(axis=1)
            if not by_a:
                has &= (c == b[:, None]).any(axis=1)
            t, a, b = t[has], a[has], b[has]
        return out
