"""The one kernel: group rows by table, gather through the table, restore orientation, scatter.

Every partition in tripart is applied by :func:`apply_tables`: coordinates of
single triangles and the shape analysis (node values are coordinates,
``weights @ corners``), node ids in global refinement (node values are global
point ids; the same gather on edge ids gives the children's edges), and the
patterns of local refinement (the table of each triangle chosen by its split
edges). Only what a node *is* changes from one use to the next; that is the
``nodes`` callback.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..core.threads import blocks, run

#: columns that swap to restore the orientation of a child in a flipped triangle:
#: vertices (v0, v1, v2) -> (v0, v2, v1), and then its edges (e0, e1, e2) -> (e2, e1, e0)
VERTEX_SWAP = (1, 2)
EDGE_SWAP = (0, 2)


#: rows per chunk of the gather of flipped and kept rows together (its index stays in cache)
CHUNK = 4096


def gather(
    nodes: np.ndarray,
    columns: np.ndarray,
    flipped: np.ndarray | None,
    swap: tuple[int, ...] = VERTEX_SWAP,
    out: np.ndarray | None = None,
    choice: np.ndarray | None = None,
) -> np.ndarray:
    """``nodes[:, columns]`` as ``(r, c, w, ...)``, with columns ``swap`` exchanged where
    ``flipped``.

    ``nodes (r, p, ...)``: the value of every table node on each of ``r``
    cells; ``columns (c, w)``: node numbers (children, or edge codes), ``w = 3``
    for triangles, 4 for tetrahedra: the cell size is read from the table.
    ``swap``: the pair of columns exchanged, or a permutation of all ``w``.
    When some rows are flipped and some not, each chunk of rows is gathered
    with one ``np.take`` from the flattened nodes, through an index that picks
    each row's table (as it is, or with the ``swap`` columns exchanged) from a
    two-row table: one pass, instead of a gather through each table and a merge.
    With ``choice (r,)``, ``columns (T, c, w)`` holds ``T`` tables of as many
    children and row ``i`` goes through table ``choice[i]``: the same pass, the
    index picked from ``2 T`` rows.
    ``out``, when given, is ``(r, c * w, ...)`` or any array of that size and layout.
    """
    r, p, tail = len(nodes), nodes.shape[1], nodes.shape[2:]
    tables = columns if choice is not None else columns[None]
    c, w = tables.shape[1:]
    shape = (r, w * c) + tail
    out = np.empty(shape, nodes.dtype) if out is None else out.reshape(shape)
    cols = tables.reshape(len(tables), -1)
    n_flip = 0 if flipped is None else int(np.count_nonzero(flipped))
    if 0 < n_flip:
        if len(swap) == 2:  # a pair of columns exchanged
            i, j = swap
            mirrored = tables.copy()
            mirrored[:, :, [i, j]] = tables[:, :, [j, i]]
        else:  # a permutation of all the columns (a tetrahedron's six edges)
            mirrored = tables[:, :, list(swap)]
        mcols = mirrored.reshape(len(tables), -1)
    if choice is None and (n_flip == 0 or n_flip == r):  # mode="clip": the indices are
        np.take(nodes, (cols if n_flip == 0 else mcols)[0], axis=1, out=out, mode="clip")
        return out.reshape((r, c, w) + tail)  # valid, and "raise" buffers
    # row 2 k: table k kept, row 2 k + 1: table k flipped
    both = np.stack([cols, mcols if n_flip else cols], axis=1).reshape(2 * len(cols), -1)
    both = both.astype(np.intp)
    flat = nodes.reshape((r * p,) + tail)
    n = min(CHUNK, r)
    base = np.arange(0, n * p, p, dtype=np.intp)[:, None]
    index = np.empty((n, w * c), np.intp)
    pick = np.empty(n, np.intp)
    for a in range(0, r, CHUNK):  # a loop over chunks of rows, not over triangles
        b = min(a + CHUNK, r)
        at, pk = index[: b - a], pick[: b - a]
        if choice is None:
            pk[:] = np.asarray(flipped[a:b], dtype=bool)  # type: ignore[index]
        else:
            np.multiply(choice[a:b], 2, out=pk)
            if flipped is not None:
                pk += np.asarray(flipped[a:b], dtype=bool)
        np.take(both, pk, axis=0, out=at, mode="clip")
        at += base[: b - a]  # index of each value in the chunk: its row's first node, plus
        np.take(flat[a * p : b * p], at, axis=0, out=out[a:b], mode="clip")  # the column
    return out.reshape((r, c, w) + tail)


#: one row of three int64 as a single item, for fast row scatters
def _row_view(a: np.ndarray) -> np.ndarray:
    return a.reshape(len(a), -1).view(np.dtype((np.void, a[0].nbytes))).ravel()


def groups(choice: np.ndarray | None, n_tables: int) -> list[tuple[int, np.ndarray | slice]]:
    """``(table, rows)`` for every table in use; ``rows`` is ``slice(None)`` when one
    table serves every row. A loop over tables, never over triangles."""
    if choice is None or n_tables == 1:
        return [(0, slice(None))]
    used = np.flatnonzero(np.bincount(choice, minlength=n_tables))
    if len(used) == 1:
        return [(int(used[0]), slice(None))]
    return [(int(k), np.flatnonzero(choice == k)) for k in used]


def child_starts(choice: np.ndarray | None, n_children: Sequence[int], m: int) -> np.ndarray:
    """First output row of each of ``m`` triangles: the children of each are contiguous."""
    if choice is None or len(set(n_children)) == 1:
        return np.arange(m, dtype=np.int64) * n_children[0]
    counts = np.asarray(n_children, dtype=np.int64)[choice]
    return np.cumsum(counts) - counts


def apply_tables(
    choice: np.ndarray | None,
    columns: Sequence[np.ndarray],
    flipped: np.ndarray,
    nodes: Callable[[int, np.ndarray | slice], np.ndarray],
    out: np.ndarray,
    swap: tuple[int, ...] = VERTEX_SWAP,
    start: np.ndarray | None = None,
    expected: int | None = None,
    uniform: bool = False,
    workers: int = 1,
) -> int:
    """Write the children of every triangle into ``out (N, 3, ...)``, in triangle order.

    ``choice (m,)``: the table of each triangle (``None``: table 0 for all);
    ``columns[k] (c_k, 3)``: what table ``k`` gathers (its children, or its
    child edges); ``nodes(k, rows)``: the node values ``(r, p_k, ...)`` of
    table ``k`` on those rows; ``start``: first output row of each triangle
    (by default from :func:`child_starts`). The rows written are counted:
    ``expected`` of them (default: every row of ``out``) or ``RuntimeError``,
    never a row left as it was allocated. Returns the count.
    ``uniform``: the node values do not depend on the table (``nodes(k, rows)`` is
    ``nodes(0, all)[rows]``); when every table has as many children, all rows then
    go through their tables in one pass (:func:`gather` with ``choice``), with the
    same result; with ``workers > 1``, on that many threads, each gathering a
    contiguous block of rows into its own rows of ``out`` (the same result).
    """
    m = len(flipped)
    n_children = [len(c) for c in columns]
    if (uniform and choice is not None and len(set(n_children)) == 1 and start is None
            and len(out) == m * n_children[0]):  # fmt: skip
        vals, tables, c = nodes(0, slice(None)), np.stack(columns), n_children[0]
        pick = np.asarray(choice, dtype=np.intp)

        def block(r: slice) -> None:
            gather(vals[r], tables, flipped[r], swap, out=out[r.start * c : r.stop * c],
                   choice=pick[r])  # fmt: skip

        run(block, blocks(m, workers), workers)
        return _counted(len(out), out, expected)
    written = 0
    for k, rows in groups(choice, len(columns)):
        c = n_children[k]
        vals = nodes(k, rows)
        if isinstance(rows, slice) and start is None and len(out) == m * c:
            gather(vals, columns[k], flipped, swap, out=out)
            written += m * c
            continue
        if start is None:
            start = child_starts(choice, n_children, m)
        kids = gather(vals, columns[k], flipped[rows], swap)
        at = (start[rows, None] + np.arange(c)).ravel()
        if out.dtype.kind in "iu" and out.flags.c_contiguous:  # rows as single items
            flat = np.ascontiguousarray(kids.reshape((-1,) + out.shape[1:]))
            _row_view(out)[at] = _row_view(flat)
        else:
            out[at] = kids.reshape((-1,) + out.shape[1:])
        written += len(at)
    return _counted(written, out, expected)


def _counted(written: int, out: np.ndarray, expected: int | None) -> int:
    want = len(out) if expected is None else expected
    if written != want:
        raise RuntimeError(f"internal error: {written} of {want} output rows written")
    return written
