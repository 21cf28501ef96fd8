"""Refinement in blocks of input triangles, each refined on its own (issue 13; see
:doc:`/design/refinement`).

The input triangles are ordered along a Morton (Z-order) curve of their
centroids and cut into ``B`` contiguous runs of that order, so each block is
compact. The input's edges are numbered once, for the whole mesh. A block is
then a small mesh of its own (its triangles, their edges, their points, in the
order of their global ids) and is refined ``L`` levels by the very engine of
:func:`tripart.refine`: its new points, edges and triangles come out in the
block's own numbering, which is a monotone image of the global one (edge
points by edge, then each triangle's own points, then segments by edge and
inner edges by triangle), so the global id of every entity follows by the
formulas of :doc:`/design/refinement` from the global counts of the level:

* edge point ``k`` of edge ``e``: ``N + (n - 1) e + (k - 1)``;
* own point ``j`` of triangle ``t``: ``N + (n - 1) E + o t + j``;
* segment ``k`` of edge ``e``: ``n e + k``; inner edge ``j`` of ``t``: ``n E + q t + j``;
* child ``j`` of triangle ``t``: ``c t + j``.

Labelling ties are broken by comparing vertex ids, and a monotone
renumbering keeps every comparison, so each block labels, splits and
interpolates its triangles exactly as the whole mesh would: coordinates, data
and ids are bitwise identical to :func:`tripart.refine`'s. When the tables of
a scheme have different numbers of children, own points or inner edges
(``hybrid-trisect``), the first ids of a triangle are prefix sums over all the
triangles before it: a counting pass (:func:`count_block`, the block refined
``L - 1`` levels, about a seventh of the work) finds how many of each every
input triangle's descendants make at each level; their prefix sums over the
input triangles give each block the offset of each of its input triangles.

Line cells (boundary lines with their tags) go with the block of the
triangle that owns their edge, the first triangle on it, so each is in one
block only. A block splits its lines as :func:`tripart.refine` does (segments
of a line in place, in the line's direction); line ``i`` of the input becomes
``n**L`` segments whose global rows are ``F_i .. F_i + n**L - 1``, ``F_i`` the
segments of the lines before it (a line that is not an edge of the triangles
stays one line in memory; it belongs to no triangle, so the blocks drop it,
with a warning). Every block checks its children as the whole-mesh
refinement does (:func:`tripart.core.robust.check_refined`), and a refusal names
the input triangle by its row in the input.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from ...core.checks import check_count
from ...core.mesh import TriMesh
from ...partitions import Scheme, get_scheme
from ...core.robust import check_refined
from ..uniform import refine_once
from ..labelling import label

__all__ = ["Block", "BlockPlan", "morton_order", "plan_blocks"]


def morton_order(points: np.ndarray) -> np.ndarray:
    """Indices that sort ``points (m, d)`` along a Morton (Z-order) curve.

    Coordinates are scaled to an integer grid of ``2**(63 // d)`` cells a side
    (bounding box of the points) and their bits interleaved into one key.
    """
    pts = np.asarray(points, dtype=np.float64)
    m, d = pts.shape
    if m == 0:
        return np.arange(0)
    bits = 63 // d
    lo, span = pts.min(axis=0), np.ptp(pts, axis=0)
    span[span == 0] = 1.0
    grid = ((pts - lo) / span * ((1 << bits) - 1)).astype(np.uint64)
    key = np.zeros(m, dtype=np.uint64)
    for b in range(bits - 1, -1, -1):  # a loop over bits, never over points
        for j in range(d):
            key <<= np.uint64(1)
            key |= (grid[:, j] >> np.uint64(b)) & np.uint64(1)
    return np.argsort(key, kind="stable")


@dataclass(frozen=True, eq=False)
class Block:
    """One block, refined: a piece of the output in its own numbering.

    ``mesh``: the refined block (points, triangles, lines, data carried as
    :func:`tripart.refine` carries them); ``global_id (n,)``: the global point
    id of every point; ``parent (k,)``: the input triangle of every triangle;
    ``triangle_ids (k,)``: each triangle's row in the whole refined mesh;
    ``line_ids``: each line's row in the lines of the whole refined mesh;
    ``line_parent``: the input line each line lies in.
    """

    index: int
    mesh: TriMesh
    global_id: np.ndarray
    parent: np.ndarray
    triangle_ids: np.ndarray
    line_ids: np.ndarray = field(default_factory=lambda: np.arange(0))
    line_parent: np.ndarray = field(default_factory=lambda: np.arange(0))


@dataclass(frozen=True, eq=False)
class BlockPlan:
    """Everything a block needs to refine itself with global ids, and nothing more.

    ``rows``: the input triangles of every block (sorted); ``counts``: the
    global ``(points, edges)`` before each level; ``lines``: the input lines
    of every block (sorted), ``line_first``: the first output row of every
    input line's segments. Small (the size of the input), picklable: a block
    is a task on any machine that has this.
    """

    scheme: Scheme
    levels: int
    rows: tuple[np.ndarray, ...]
    counts: tuple[tuple[int, int], ...]
    n_output_triangles: int
    n_output_points: int
    #: mixed child counts only: ``(levels, m, 3)`` kids, own points and inner edges made
    #: at each level by each input triangle's descendants, and their prefix sums
    made: np.ndarray | None = None
    first: np.ndarray | None = None
    lines: tuple[np.ndarray, ...] = ()
    line_first: np.ndarray | None = None
    n_output_lines: int = 0

    @property
    def n_blocks(self) -> int:
        return len(self.rows)


def _per_table(s: Scheme) -> np.ndarray:
    """``(tables, 3)``: children, own points and inner edges of every table."""
    return np.array([(t.n_children, len(t.interior_nodes), t.n_inner) for t in s.tables],
                    dtype=np.int64)  # fmt: skip


def _uniform(s: Scheme) -> tuple[int, int, int] | None:
    """``(children, own points, inner edges)`` per triangle when every table has the same."""
    per = {(int(row[0]), int(row[1]), int(row[2])) for row in _per_table(s)}
    return per.pop() if len(per) == 1 else None


def count_block(sub: TriMesh, s: Scheme, levels: int) -> np.ndarray:
    """``(levels, m, 3)``: the kids, own points and inner edges that the descendants of
    each of the ``m`` triangles of ``sub`` make at each level (their tables are chosen
    from their shapes, which do not depend on ids)."""
    per = _per_table(s)
    m = sub.n_triangles
    out = np.zeros((levels, m, 3), dtype=np.int64)
    parent = np.arange(m)
    for level in range(levels):
        sq = label(sub).sq
        assert sq is not None  # label() measures the lengths by default
        choice = s.select(sq)
        for col in range(3):
            out[level, :, col] = np.bincount(parent, weights=per[choice, col], minlength=m)
        if level < levels - 1:
            step = refine_once(sub, s, topology=level < levels - 2)
            sub, parent = step.mesh, np.take(parent, step.parent)
    return out


def plan_blocks(mesh: TriMesh, scheme: str | Scheme, levels: int, blocks: int) -> BlockPlan:
    """Cut ``mesh`` into ``blocks`` compact blocks along the Morton order of the centroids
    and compute the global counts of every level (numbering the input's edges once).

    Raises ``TypeError`` for ``blocks`` or ``levels`` that are not numbers,
    ``ValueError`` for ``blocks < 1``, a negative ``levels``, or a
    scheme that cannot refine conformingly or in blocks.
    """
    s = get_scheme(scheme, dim=2)
    blocks = check_count(blocks, "blocks", 1)
    levels = check_count(levels, "levels", 0)
    if not s.conforming:
        raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    uniform = _uniform(s)
    n_div = s.edge_division
    m = mesh.n_triangles
    order = morton_order(mesh.points[mesh.triangles].mean(axis=1))
    rows = tuple(np.sort(r) for r in np.array_split(order, min(int(blocks), max(m, 1))))
    made = first = None
    if uniform is None:  # the counting pass, block by block
        made = np.zeros((int(levels), m, 3), dtype=np.int64)
        for r in rows:
            made[:, r] = count_block(block_mesh(mesh, r)[0], s, int(levels))
        first = np.cumsum(made, axis=1) - made
    counts, n, e, t = [], mesh.n_points, len(mesh.edges), m
    for level in range(int(levels)):
        counts.append((n, e))
        if uniform is None:
            assert made is not None  # the counting pass ran
            kids, own, inner = (int(x) for x in made[level].sum(axis=0))
            n, e, t = n + (n_div - 1) * e + own, n_div * e + inner, kids
        else:
            c, own, inner = uniform
            n, e, t = n + (n_div - 1) * e + own * t, n_div * e + inner * t, c * t
    lines, line_first, n_lines = _line_plan(mesh, rows, n_div ** int(levels))
    return BlockPlan(s, int(levels), rows, tuple(counts), t, n, made, first,
                     lines, line_first, n_lines)  # fmt: skip


def line_owners(mesh: TriMesh) -> np.ndarray:
    """``(k,)``: the triangle that owns every line, the first on its edge (``-1``: a line
    that is not an edge of the triangles)."""
    eid = mesh.line_edges
    te = mesh.triangle_edges.ravel()
    order = np.argsort(te, kind="stable")  # triangle after triangle on every edge
    first_at = np.searchsorted(te[order], np.arange(len(mesh.edges)))
    owner = order[first_at.clip(max=max(len(te) - 1, 0))] // 3
    return np.where(eid >= 0, owner[np.where(eid >= 0, eid, 0)], -1)


def _line_plan(mesh: TriMesh, rows: tuple[np.ndarray, ...], per_line: int):
    """The lines of every block, the first output row of every line, and their number."""
    k = len(mesh.lines)
    if k == 0:
        return tuple(np.arange(0) for _ in rows), np.arange(0), 0
    owner = line_owners(mesh)
    lost = owner < 0
    if lost.any():
        warnings.warn(
            f"{int(lost.sum())} line cells are not edges of the triangles (first: line "
            f"{int(np.flatnonzero(lost)[0])}); they belong to no block and are not written",
            stacklevel=3,
        )
    counts = np.where(lost, 1, per_line)
    first = np.cumsum(counts) - counts
    block_of = np.empty(mesh.n_triangles, dtype=np.int64)
    for i, r in enumerate(rows):  # a loop over blocks
        block_of[r] = i
    owned = np.flatnonzero(~lost)
    by_block = block_of[owner[owned]]
    order = np.argsort(by_block, kind="stable")
    cuts = np.searchsorted(by_block[order], np.arange(len(rows) + 1))
    lines = tuple(owned[order[a:z]] for a, z in zip(cuts[:-1], cuts[1:]))
    return lines, first, int(counts.sum())


def block_mesh(
    mesh: TriMesh, rows: np.ndarray, lines: np.ndarray | None = None
) -> tuple[TriMesh, np.ndarray, np.ndarray]:
    """The sub-mesh of triangles ``rows`` and lines ``lines`` (rows of ``mesh.lines`` on
    edges of these triangles) in its own numbering (monotone in the global ids), with the
    global ids of its points and of its edges. Floating point data is kept."""
    tri = mesh.triangles[rows]
    tedges = mesh.triangle_edges[rows]
    pid, local_tri = np.unique(tri, return_inverse=True)
    eid, local_te = np.unique(tedges, return_inverse=True)
    local_edges = np.searchsorted(pid, mesh.edges[eid])
    pdata = {k: v[pid] for k, v in mesh.point_data.items() if np.issubdtype(v.dtype, np.inexact)}
    cdata = {k: np.take(v, rows, axis=0) for k, v in mesh.cell_data.items()}
    lines = np.arange(0) if lines is None else lines
    local_lines = np.searchsorted(pid, mesh.lines[lines])
    line_edges = np.searchsorted(eid, mesh.line_edges[lines])
    ldata = {k: np.take(v, lines, axis=0) for k, v in mesh.line_data.items()}
    sub = TriMesh._trusted(
        mesh.points[pid], local_tri.reshape(-1, 3), pdata, cdata, local_lines, ldata,
        mesh.field_data, topology=(local_edges, local_te.reshape(-1, 3)), line_edges=line_edges,
    )  # fmt: skip
    return sub, pid.astype(np.int64, copy=False), eid.astype(np.int64, copy=False)


def refine_block(
    sub: TriMesh, pid: np.ndarray, eid: np.ndarray, rows: np.ndarray, plan: BlockPlan,
    index: int = 0, workers: int = 1, made: np.ndarray | None = None,
    first: np.ndarray | None = None, line_first: np.ndarray | None = None,
    line_rows: np.ndarray | None = None,
) -> Block:  # fmt: skip
    """Refine one block ``plan.levels`` times; see the module docstring for the ids.

    ``made``, ``first``: this block's rows of ``plan.made`` and ``plan.first`` (taken
    from the plan when not given; a task can carry just these, see :func:`light`);
    ``line_first``, ``line_rows``: the first output row and the input row of each of the
    block's lines (``sub.lines``).
    Every level's children are checked as :func:`tripart.refine_levels` checks them: a
    ``ValueError`` names the input triangle of a flat or inverted child.
    """
    s = plan.scheme
    uniform = _uniform(s)
    if uniform is None and made is None:
        assert plan.made is not None and plan.first is not None  # a plan with its counts
        made, first = plan.made[:, rows], plan.first[:, rows]
    n_div = s.edge_division
    tid = rows.astype(np.int64)
    parent, source = np.arange(len(rows)), sub
    line_first = np.arange(len(sub.lines)) if line_first is None else line_first
    line_ids = (np.asarray(line_first, dtype=np.int64)[:, None]
                + np.arange(n_div ** plan.levels)).ravel()  # fmt: skip
    line_rows = np.arange(len(sub.lines)) if line_rows is None else line_rows
    line_parent = np.repeat(np.asarray(line_rows, dtype=np.int64), n_div**plan.levels)
    for level, (n, e) in enumerate(plan.counts):
        last = level == plan.levels - 1
        step = refine_once(sub, s, workers=workers, topology=not last)
        try:
            check_refined(sub, step.mesh, step.parent, root=parent, level=level + 1,
                          source=source)  # fmt: skip
        except ValueError as exc:
            raise ValueError(_global_names(str(exc), rows, tid, pid)) from None
        sub = step.mesh
        parent = np.take(parent, step.parent)
        if uniform is not None:  # first ids by formula
            c, own, inner = uniform
            own_ids = (own * tid[:, None] + np.arange(own)).ravel()
            inner_ids = (inner * tid[:, None] + np.arange(inner)).ravel()
            tid = (c * tid[:, None] + np.arange(c)).ravel()
        else:  # local prefix sums, shifted by each input triangle's global offset
            assert made is not None and first is not None
            mk, fk = made[level], first[level]
            shift = fk - (np.cumsum(mk, axis=0) - mk)
            tid, own_ids, inner_ids = (
                np.arange(mk[:, k].sum()) + np.repeat(shift[:, k], mk[:, k]) for k in range(3)
            )
        pid = np.concatenate([pid, (n + (n_div - 1) * eid[:, None] + np.arange(n_div - 1)).ravel(),
                              n + (n_div - 1) * e + own_ids])  # fmt: skip
        if not last:
            eid = np.concatenate([(n_div * eid[:, None] + np.arange(n_div)).ravel(),
                                  n_div * e + inner_ids])  # fmt: skip
    if len(pid) != sub.n_points or len(tid) != sub.n_triangles or len(line_ids) != len(
        sub.lines
    ):  # pragma: no cover
        raise RuntimeError("internal error: block ids do not match the refined block")
    return Block(index, sub, pid, np.take(rows, parent), tid, line_ids, line_parent)


def _global_names(message: str, rows: np.ndarray, tid: np.ndarray, pid: np.ndarray) -> str:
    """A refusal of :func:`~tripart.core.robust.check_refined` on a block, with the block's
    triangle and point numbers turned into the whole mesh's (the message
    :func:`tripart.refine` gives)."""
    pattern = r"input triangle (\d+)(?: \(via triangle (\d+) \[(\d+), (\d+), (\d+)\])?"

    def named(m: re.Match) -> str:
        text = f"input triangle {int(rows[int(m[1])])}"
        if m[2] is not None:
            verts = ", ".join(str(int(pid[int(v)])) for v in m.groups()[2:])
            text += f" (via triangle {int(tid[int(m[2])])} [{verts}]"
        return text

    return re.sub(pattern, named, message, count=1)


def light(plan: BlockPlan) -> BlockPlan:
    """``plan`` without the per-triangle arrays (for tasks that carry their own rows)."""
    return replace(plan, rows=(), made=None, first=None, lines=(), line_first=None)


def block_lines(plan: BlockPlan, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Block ``i``'s input lines and the first output row of each."""
    if not plan.lines:
        return np.arange(0), np.arange(0)
    lines = plan.lines[i]
    assert plan.line_first is not None  # a plan with its lines
    return lines, plan.line_first[lines]


def block_counts(plan: BlockPlan, i: int) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Block ``i``'s rows of ``plan.made`` and ``plan.first`` (``None`` for uniform schemes)."""
    if plan.made is None:
        return None, None
    rows = plan.rows[i]
    assert plan.first is not None  # made with first
    return plan.made[:, rows], plan.first[:, rows]


def iter_blocks(mesh: TriMesh, plan: BlockPlan, workers: int = 1):
    """Yield every :class:`Block` of ``plan`` in turn (one in memory at a time)."""
    dropped = [k for k, v in mesh.point_data.items() if not np.issubdtype(v.dtype, np.inexact)]
    for key in dropped:
        warnings.warn(
            f"point data {key!r} is not floating point ({mesh.point_data[key].dtype}), so it "
            "cannot be interpolated to the new points; it is dropped",
            stacklevel=2,
        )
    for i, rows in enumerate(plan.rows):
        lines, line_first = block_lines(plan, i)
        sub, pid, eid = block_mesh(mesh, rows, lines)
        yield refine_block(sub, pid, eid, rows, plan, i, workers, *block_counts(plan, i),
                           line_first, lines)  # fmt: skip
