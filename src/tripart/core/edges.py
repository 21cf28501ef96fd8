"""Edge numbering of a triangle array by integer keys, with no cliff at any size."""

from __future__ import annotations

import numpy as np

from .threads import blocks, check_workers, run

__all__ = ["sort_values", "sorted_unique", "unique_edges"]

#: bits available to the packed sort key (tests lower it to exercise the bucketed path)
_KEY_BITS = 63


def _bits(x: int) -> int:
    return max(int(x).bit_length(), 1)


def unique_edges(
    triangles: np.ndarray, n_points: int, workers: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Number the edges of a triangle array by integer keys.

    Returns ``edges (E, 2)`` with ``edges[:, 0] < edges[:, 1]``, sorted by
    ``(lo, hi)``, and ``tri_edges (m, 3)``: the edge id of local edge ``i``
    (vertex ``i`` to ``i + 1``) of each triangle.

    The key ``lo * n + hi`` turns the rows into one integer; packed with the
    half-edge number into one int64 it is sorted as values (a vectorized
    sort, several times faster than an argsort), with the passes before and
    after the sort in row blocks on ``workers`` threads. When key and
    half-edge number do not fit 63 bits together (past about 2e6 triangles),
    the half-edges are first distributed by the high bits of ``lo`` into
    buckets (a stable counting sort on a small integer), and each bucket is
    sorted the same way with the key relative to the bucket: the same result,
    at any size, with no slower fallback.
    """
    t = np.asarray(triangles, dtype=np.int64)
    m, n = len(t), np.int64(max(n_points, 1))
    if m == 0:
        return np.empty((0, 2), dtype=np.int64), np.empty((0, 3), dtype=np.int64)
    hbits = _bits(3 * m - 1)
    kbits = _bits(int(n) * int(n) - 1)
    if hbits + kbits <= _KEY_BITS:
        ukey, inv = _packed_unique(t, n, hbits, check_workers(workers, m))
        edges = np.empty((len(ukey), 2), dtype=np.int64)
        np.divmod(ukey, n, out=(edges[:, 0], edges[:, 1]))
        return edges, inv.reshape(-1, 3)
    return _bucketed_unique(t, n)


def _bucketed_unique(t: np.ndarray, n: np.int64) -> tuple[np.ndarray, np.ndarray]:
    """:func:`unique_edges` by buckets of ``lo``: each bucket's key fits the packed sort."""
    nxt = np.take(t, [1, 2, 0], axis=1)
    lo, hi = np.minimum(t, nxt).ravel(), np.maximum(t, nxt).ravel()
    del nxt
    shift = _bits(int(n) - 1)
    while True:  # fewer, wider buckets first: as few as the packed key allows
        counts = np.bincount(lo >> shift)
        fits = _bits((1 << shift) * int(n) - 1) + _bits(int(counts.max()) - 1) <= _KEY_BITS
        if fits or shift == 0:
            break
        shift -= 1
    if not fits:
        raise ValueError(f"too many points ({int(n)}) to number the edges by 63-bit keys")
    bucket = lo >> shift
    order = np.argsort(bucket.astype(np.min_scalar_type(len(counts))), kind="stable")
    bounds = np.concatenate([[0], np.cumsum(counts)])
    hbits = _bits(int(counts.max()) - 1)
    keys, inv, n_edges = [], np.empty(len(lo), dtype=np.int64), 0
    for b in np.flatnonzero(counts):  # a loop over a few buckets, not over edges
        half = order[bounds[b] : bounds[b + 1]]
        key = (lo[half] - (np.int64(b) << shift)) * n + hi[half]
        key <<= hbits
        key |= np.arange(len(half), dtype=np.int64)
        key.sort()
        local = key & ((np.int64(1) << hbits) - 1)
        key >>= hbits
        new = np.empty(len(key), dtype=bool)
        new[0] = True
        np.not_equal(key[1:], key[:-1], out=new[1:])
        inv[half[local]] = n_edges + np.cumsum(new) - 1
        keys.append(key[new] + (np.int64(b) << shift) * n)
        n_edges += int(new.sum())
    ukey = np.concatenate(keys)
    edges = np.empty((len(ukey), 2), dtype=np.int64)
    np.divmod(ukey, n, out=(edges[:, 0], edges[:, 1]))
    return edges, inv.reshape(-1, 3)


def _packed_unique(
    t: np.ndarray, n: np.int64, hbits: int, workers: int
) -> tuple[np.ndarray, np.ndarray]:
    """Unique keys and inverse by sorting ``key << hbits | half-edge`` as values."""
    m = len(t)
    packed = np.empty(3 * m, dtype=np.int64)

    def keys(rows: slice) -> None:  # the packed keys of a block of triangles
        tt = t[rows]
        nxt = np.take(tt, [1, 2, 0], axis=1)
        out = packed[3 * rows.start : 3 * rows.stop].reshape(-1, 3)
        np.minimum(tt, nxt, out=out)
        out *= n
        out += np.maximum(tt, nxt, out=nxt)
        out <<= hbits
        out |= np.arange(3 * rows.start, 3 * rows.stop, dtype=np.int64).reshape(-1, 3)

    run(keys, blocks(m, workers), workers)
    return sorted_unique(packed, hbits, workers)


#: below this many values one thread sorts them
SPLIT_MIN = 1 << 17


def sort_values(values: np.ndarray, workers: int = 1) -> np.ndarray:
    """``values`` sorted: in place on one thread; with ``workers > 1`` (and enough values)
    split at a pivot (the median of a sample) into the values below it and the rest,
    and the two parts sorted on two threads (numpy sorts without the GIL) in a new
    array. The same sorted array either way."""
    if workers < 2 or len(values) < SPLIT_MIN:
        values.sort()
        return values
    pivot = np.median(values[:: max(1, len(values) // 4096)]).astype(values.dtype)
    low = values < pivot
    k = int(np.count_nonzero(low))
    out = np.empty_like(values)
    np.compress(low, values, out=out[:k])
    np.compress(np.logical_not(low, out=low), values, out=out[k:])
    run(lambda part: out[part].sort(), [slice(0, k), slice(k, len(out))], 2)
    return out


def sorted_unique(packed: np.ndarray, hbits: int, workers: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(keys, return_inverse=True)`` of ``packed = keys << hbits | position``
    (``position`` the index of each key, below ``2**hbits``; overwritten): the values
    sorted (:func:`sort_values`), then split, marked and scattered in blocks on
    ``workers`` threads."""
    packed = sort_values(packed, workers)
    skey = np.empty_like(packed)
    new = np.empty(len(packed), dtype=bool)
    parts = blocks(len(packed), workers)

    def split(part: slice) -> None:  # key and half-edge of a block of the sorted values
        np.right_shift(packed[part], hbits, out=skey[part])
        packed[part] &= (np.int64(1) << hbits) - 1

    def first_of_run(part: slice) -> None:  # does a new key start here?
        a, b = part.start, part.stop
        if b > a:
            new[a] = a == 0 or skey[a] != skey[a - 1]
            np.not_equal(skey[a + 1 : b], skey[a : b - 1], out=new[a + 1 : b])

    run(split, parts, workers)
    run(first_of_run, parts, workers)
    ukey = skey[new]
    edge_id = np.cumsum(new, dtype=np.int64, out=skey)  # the keys' array, now free
    edge_id -= 1
    inv = np.empty(len(packed), dtype=np.int64)

    def scatter(part: slice) -> None:
        inv[packed[part]] = edge_id[part]

    run(scatter, parts, workers)
    return ukey, inv
