"""Adaptive meshes: a refinement forest with the red-green rule (:doc:`/design/local`).

:class:`AdaptiveMesh` keeps every triangle that regular refinement (``7t-le``
for ``family="trisect"``, ``4t-le`` for ``"bisect"``) ever made, so it can
refine, coarsen, and map P1 fields between meshes. Triangles cut by a partial
pattern to keep the mesh conforming (the *closure* triangles) are never cut
again: when one is marked, or must be split, the triangle it came from is
refined regularly instead. So every leaf is a regular descendant of an input
triangle, cut at most once by a partial pattern, and the smallest angle can
never fall below :meth:`AdaptiveMesh.min_angle_bound`, a number computed from
the input triangles' shape classes (see :mod:`tripart.refinement.adaptive.bound`).

``refine_local`` (:mod:`tripart.refinement.local`) stays the one-shot form without a
hierarchy; over several rounds it lets trisection degenerate, this does not.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from .closure import (
    Leaves, State, close, expand_lines, leaf_topology, leaves, line_edges, reset_split,
)  # fmt: skip
from .forest import ID, Forest, family_patterns, take_rows, unique_ids
from .onto import Mover
from ...core.robust import _columns, _safe_parents, check_refined
from ..local import marked_mask
from ...core.checks import check_mesh
from ...core.mesh import TriMesh
from .stats import StepStats

if TYPE_CHECKING:
    import scipy.sparse as sp

#: a boolean mask (m,), triangle indices, or a function of the centroids (m, d) -> mask (m,)
Marked = np.ndarray | Sequence[int] | Sequence[bool] | Callable[[np.ndarray], np.ndarray]


class AdaptiveMesh:
    """A refinement hierarchy over ``mesh``: refine, coarsen, transfer P1 fields.

    After every :meth:`refine` and :meth:`coarsen`: :attr:`mesh` is the leaf
    mesh (point data interpolated on refine and restricted on coarsen, cell
    data inherited from the input triangle, lines cut and merged back);
    :attr:`transfer` maps P1 values on the previous mesh to it; the arrays
    :attr:`level`, :attr:`parent`, :attr:`root`, :attr:`regular` describe its
    triangles. Closure (green) triangles are never cut again, so the smallest
    angle stays above :meth:`min_angle_bound` (the red-green rule; see
    :doc:`/design/local`). A child that would
    be flat or inverted in exact arithmetic (an input triangle too flat to
    refine at double precision) is refused with a one-line ``ValueError``
    naming the input triangle, as global and local refinement refuse it.
    Errors leave the hierarchy as it was. ``history`` lists the
    :class:`StepStats` of every step.

    Parameters
    ----------
    mesh : TriMesh or skfem.MeshTri
        The input mesh: conforming, at most two triangles per edge; a scikit-fem
        mesh is converted by :func:`tripart.io.from_skfem` (its boundaries as lines).
        A ``TetMesh`` gives a :class:`~tripart.refinement.adaptive.tets.AdaptiveTetMesh`.
    family : {"trisect", "bisect"}, default ``"trisect"``
        ``"trisect"`` (thirds: regular ``7t-le``, closure ``3t-trisect``,
        ``5t-trisect-se``, ``5t-trisect-me``) or ``"bisect"`` (halves:
        ``4t-le``; ``le``, ``3t-se``, ``3t-le``).
    geometry : callable or dict, optional
        The true geometry (:mod:`tripart.geometry`): new edge points on the lines
        (on a 3-D surface, all; of tetrahedra, those on its faces) move onto it as
        they are made; a step whose move would invert a child is refused
        (:mod:`~tripart.refinement.adaptive.onto`, :doc:`/guide/geometry`).

    Raises
    ------
    ValueError
        For an unknown family, a ``mesh`` that is not a :class:`TriMesh`, an
        edge with three or more triangles, or a ``geometry`` for a 2-D mesh
        without lines.

    Warns
    -----
    UserWarning
        For non-float point data (dropped) and lines off the edges (kept unsplit).

    Examples
    --------
    >>> import numpy as np, tripart
    >>> sq = tripart.TriMesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]])
    >>> h = tripart.AdaptiveMesh(sq, family="bisect")
    >>> h.refine([0]).n_triangles_out, h.regular.tolist()
    (6, [True, True, True, True, False, False])
    >>> h.coarsen(np.ones(6, bool)).n_triangles_out
    2
    >>> np.array_equal(h.mesh.triangles, sq.triangles)
    True
    """

    def __new__(cls, mesh: object = None, family: str = "trisect", geometry: object = None):
        """An :class:`~.tets.AdaptiveTetMesh` for tetrahedra, else this class."""
        from . import tets  # (it imports this module)
        return super().__new__(tets.AdaptiveTetMesh if tets.wants_tets(cls, mesh) else cls)

    def __init__(self, mesh: TriMesh, family: str = "trisect", geometry: object = None):
        family_patterns(family)  # checks the name
        if type(mesh).__module__.startswith("skfem."):
            from ...io.skfem_mesh import from_skfem

            mesh = from_skfem(mesh)  # type: ignore[assignment]
        check_mesh(mesh)
        counts = np.bincount(mesh.triangle_edges.ravel(), minlength=len(mesh.edges))
        if len(counts) and counts.max() > 2:
            e = int(np.argmax(counts))
            raise ValueError(
                f"edge {mesh.edges[e].tolist()} has {int(counts[e])} triangles: "
                "an adaptive mesh needs a manifold input (at most two triangles per edge)"
            )
        self.family = family
        self.input = mesh
        data = {}
        for key, val in mesh.point_data.items():
            if np.issubdtype(val.dtype, np.inexact):
                data[key] = np.asarray(val)
            else:
                warnings.warn(
                    f"point data {key!r} is not floating point ({val.dtype}), so it cannot be "
                    "interpolated to new points; it is dropped",
                    stacklevel=2,
                )
        self._forest = Forest(mesh.points, mesh.triangles, mesh.edges, mesh.triangle_edges,
                              data, family)  # fmt: skip
        self._m0, self._n0 = mesh.n_triangles, mesh.n_points
        self._state = State.initial(self._forest, self._m0)
        self._lines = line_edges(mesh)
        self._mover = None if geometry is None else Mover(mesh, self._forest, geometry, self._lines[0])
        self._forest.on_split = self._mover
        m0, n0 = self._m0, self._n0  # the input itself: every triangle a regular leaf
        self._leaves = Leaves(
            np.arange(m0, dtype=ID), np.full(m0, -1, np.int8), mesh.triangles, None, n0,
            self._state.active.copy(), self._state.esplit.copy(),
        )  # fmt: skip
        self._prev = self._leaves
        self._mesh: TriMesh | None = mesh
        self._transfer: sp.csr_matrix | None = None
        self._screened = np.zeros(0, dtype=np.int8)  # per node: 0 not yet, 1 safe, 2 not
        self.history: list[StepStats] = []
        self._bounds: dict[int, float] = {}  # min_angle_bound by cap: the input's, fixed

    # -- the current mesh --------------------------------------------------------------
    @property
    def mesh(self) -> TriMesh:
        """The current leaf mesh, a :class:`TriMesh` of ``m`` triangles."""
        if self._mesh is None:
            self._mesh = self._leaf_mesh(self._leaves, self._state.esplit)
        return self._mesh

    @property
    def n_triangles(self) -> int:
        """Number of leaves ``m`` (triangles of :attr:`mesh`)."""
        return len(self._leaves.node)

    @property
    def level(self) -> np.ndarray:
        """Refinements from its input triangle to each leaf, ``(m,)`` (a closure triangle: +1)."""
        lv = self._leaves
        return np.take(self._forest.level, lv.node).astype(np.int64) + (lv.green >= 0)

    @property
    def parent(self) -> np.ndarray:
        """Forest node each leaf was cut from, ``(m,)`` (``-1`` for an input triangle left whole).

        Input triangle ``i`` is node ``i``; closure triangles name the node they cut.
        """
        lv = self._leaves
        return np.where(lv.green >= 0, lv.node, np.take(self._forest.parent, lv.node)).astype(
            np.int64
        )

    @property
    def node(self) -> np.ndarray:
        """Forest node of each leaf, ``(m,)`` (for closure triangles: the node they cut)."""
        return self._leaves.node.astype(np.int64)

    @property
    def root(self) -> np.ndarray:
        """Input triangle that each leaf lies in, ``(m,)``."""
        return np.take(self._forest.root, self._leaves.node).astype(np.int64)

    @property
    def regular(self) -> np.ndarray:
        """``(m,)`` bool: true for regular leaves, false for closure (green) triangles."""
        return self._leaves.green < 0

    @property
    def max_level(self) -> int:
        """The largest :attr:`level` of a regular leaf (0 before any refinement)."""
        lv = self._leaves
        return int(self._forest.level[lv.node].max(initial=0))

    @property
    def transfer(self) -> sp.csr_matrix:
        """P1 values on the previous mesh -> on the current mesh, sparse ``(n_now, n_before)``."""
        if self._transfer is None:
            from .transfer import p1_transfer

            self._transfer = p1_transfer(self._forest, self._prev, self._leaves)
        return self._transfer

    # -- refine and coarsen --------------------------------------------------------------
    def refine(self, marked: Marked) -> StepStats:
        """Refine the marked triangles of :attr:`mesh` (and what conformity needs).

        A marked regular leaf is refined regularly; a marked closure triangle has
        the node it cut refined regularly instead (the red-green rule).

        Parameters
        ----------
        marked : array_like or callable
            A boolean mask ``(m,)``, triangle indices, or a function of the
            centroids ``(m, d)`` returning a mask.

        Returns
        -------
        StepStats
            What the step did.

        Raises
        ------
        ValueError
            For bad marks (as :func:`tripart.refine_local`), nothing marked, a
            child too flat for double precision, or a move onto the geometry that
            would invert a child; the hierarchy is left as it was.
        """
        mask = marked_mask(self.mesh, marked, allow_empty=False)
        return self._step(lambda: self._refine(mask))

    def _refine(self, mask: np.ndarray) -> StepStats:
        st = self._state.copy(self._forest)
        hosts = unique_ids(self._leaves.node[mask], self._forest.n_nodes)
        waves, n_reg = close(self._forest, st, to_refine=hosts)
        return self._commit("refine", st, int(mask.sum()), n_reg, n_reg - len(hosts), waves)

    def coarsen(self, marked: Marked) -> StepStats:
        """Undo the refinement of every node whose leaves are all marked.

        A node qualifies when its children are leaves (or closure-cut leaves)
        and every triangle of the mesh inside it is marked. The closure is then
        redone from scratch; a node it needs refined for conformity stays refined.
        Coarsening everything again and again gives back the input mesh exactly.

        Parameters
        ----------
        marked : array_like or callable
            A boolean mask ``(m,)``, triangle indices, or a function of the
            centroids ``(m, d)`` returning a mask.

        Returns
        -------
        StepStats
            What the step did.

        Raises
        ------
        ValueError
            For bad marks or nothing marked; the hierarchy is left as it was.
        """
        mask = marked_mask(self.mesh, marked, allow_empty=False)
        return self._step(lambda: self._coarsen(mask))

    def _coarsen(self, mask: np.ndarray) -> StepStats:
        f, st = self._forest, self._state.copy(self._forest)
        lv = self._leaves
        par = f.parent[lv.node]
        inside = par >= 0
        n_nodes = f.n_nodes
        total = np.bincount(par[inside], minlength=n_nodes)
        hit = np.bincount(par[inside], weights=mask[inside], minlength=n_nodes)
        cand = np.flatnonzero((total > 0) & (hit == total))
        c = f.regular.n_children
        kids = f.kid0[cand][:, None] + np.arange(c)
        cand = cand[~st.refined[kids].any(axis=1)]
        st.refined[cand] = False
        st.active[(f.kid0[cand][:, None] + np.arange(c)).ravel()] = False
        waves, n_again = close(f, st, split=reset_split(f, st))
        n = min(f.n_nodes, len(self._state.refined))
        n_undone = int(np.count_nonzero(self._state.refined[:n] & ~st.refined[:n]))
        return self._commit("coarsen", st, int(mask.sum()), n_undone, n_again, waves)

    def _step(self, work: Callable[[], StepStats]) -> StepStats:
        """Run a refine or coarsen: on any exception, the forest's growth and the screen
        are undone, so the hierarchy is exactly as before (its state, leaves, mesh and
        history change only in :meth:`_commit`, after every check)."""
        mark, screened = self._forest.checkpoint(), self._screened.copy()
        self._first_node = mark[0]
        try:
            return work()
        except BaseException:
            self._forest.rollback(mark)
            self._screened = screened
            raise

    def _commit(self, kind, st, n_marked, n_reg, n_closure, waves) -> StepStats:
        before = self._leaves
        n_pts_before = before.n_used
        lv = leaves(self._forest, st, self._m0, self._n0, prev=(before, self._state))
        if self._mover is not None:  # moved points first: the message names them
            self._mover.check(self._first_node, lv)
        self._check_children(st, lv)  # raises before anything changes
        self._state, self._prev, self._leaves = st, before, lv
        self._mesh = self._transfer = None
        stats = StepStats(
            kind, n_marked, n_reg, n_closure, int(np.count_nonzero(self._leaves.green >= 0)),
            len(before.node), len(self._leaves.node), n_pts_before, self._leaves.n_used, waves,
        )  # fmt: skip
        self.history.append(stats)
        return stats

    def _check_children(self, st: State, lv: Leaves) -> None:
        """Refuse children that are flat or inverted in exact arithmetic, as global and
        local refinement do (:func:`tripart.core.robust.check_refined`), naming the input
        triangle. Looked at: the children of nodes refined in this step and the closure
        triangles of the leaves; in 2-D only those of nodes that the screen
        (:func:`tripart.core.robust._safe_parents`, once per node) cannot clear."""
        f = self._forest
        n = f.n_nodes
        old = self._state.refined
        k = min(len(old), n)
        fresh = st.refined[:n].copy()
        fresh[:k] &= ~old[:k]
        nodes = np.concatenate([np.flatnonzero(fresh), lv.cut])
        if self.input.dim == 2 and self._mover is None:  # (moved points: no screen)
            if len(self._screened) < n:
                pad = np.zeros(max(n, 2 * len(self._screened)) - len(self._screened), np.int8)
                self._screened = np.concatenate([self._screened, pad])
            todo = nodes[np.take(self._screened, nodes) == 0]
            ok = np.empty(len(todo), dtype=bool)
            step = 1 << 15  # blocks of rows small enough for the cache
            for a in range(0, len(todo), step):  # each block's corners as columns of its own
                xyz = np.take(f.points, take_rows(f.tri, todo[a : a + step]), axis=0)
                pts = _columns(xyz.reshape(-1, 2))
                ok[a : a + step] = _safe_parents(pts, np.arange(len(pts[0])).reshape(-1, 3))
            self._screened[todo] = np.where(ok, 1, 2)
            nodes = nodes[np.take(self._screened, nodes) == 2]
        if nodes.size == 0:
            return
        c = f.regular.n_children
        reg = nodes[np.take(st.refined, nodes)]
        kids = (np.take(f.kid0, reg)[:, None] + np.arange(c)).ravel()
        pos = np.full(n, -1, dtype=np.int64)
        pos[nodes] = np.arange(len(nodes))
        green = np.flatnonzero((lv.green >= 0) & (np.take(pos, lv.node) >= 0))
        after = np.concatenate([take_rows(f.tri, kids), np.take(lv.gid, take_rows(lv.tri, green))])
        parent = np.concatenate([np.repeat(pos[reg], c), np.take(pos, lv.node[green])])
        before = SimpleNamespace(points=f.points, triangles=take_rows(f.tri, nodes))
        check_refined(before, SimpleNamespace(points=f.points, triangles=after), parent,
                      root=np.take(f.root, nodes),
                      source=self.input if self._mover is None else None)  # fmt: skip

    # -- levels, for multigrid -----------------------------------------------------------
    def _level_leaves(self, k: int) -> Leaves:
        if int(k) != k or k < 0:
            raise ValueError(f"a level must be a whole number >= 0, got {k!r}")
        if k > self.max_level:
            return self._leaves
        f, st = self._forest, self._state.copy(self._forest)
        n = f.n_nodes
        st.refined[:n][f.level >= k] = False
        st.active[:n][f.level > k] = False
        close(f, st, split=reset_split(f, st))
        return leaves(f, st, self._m0, self._n0)

    def level_mesh(self, k: int) -> TriMesh:
        """The conforming mesh of the regular refinements below level ``k``, closed again.

        Parameters
        ----------
        k : int
            Level, ``>= 0`` (0: the input mesh; ``k > max_level``: the current mesh).

        Returns
        -------
        TriMesh
            The mesh of that level.

        Raises
        ------
        ValueError
            If ``k`` is not a whole number ``>= 0``.
        """
        lv = self._level_leaves(k)
        return self._leaf_mesh(lv, lv.esplit)

    def prolongation(self, coarse: int, fine: int | None = None) -> sp.csr_matrix:
        """P1 prolongation from :meth:`level_mesh` ``coarse`` to ``fine``, exact for linear fields.

        Parameters
        ----------
        coarse : int
            The coarse level, ``>= 0``.
        fine : int, optional
            The fine level, ``>= coarse``; default ``coarse + 1``.

        Returns
        -------
        scipy.sparse.csr_matrix, shape ``(n_fine, n_coarse)``
            Values at the points of the coarse level mesh to those of the fine one.

        Raises
        ------
        ValueError
            If a level is not a whole number ``>= 0`` or ``fine < coarse``.

        Examples
        --------
        >>> import tripart
        >>> h = tripart.AdaptiveMesh(tripart.examples.example("pentagon"))
        >>> _ = h.refine([0])
        >>> h.prolongation(0).shape == (h.level_mesh(1).n_points, h.level_mesh(0).n_points)
        True
        """
        fine = coarse + 1 if fine is None else fine
        if int(fine) != fine or fine < coarse:
            raise ValueError(f"the fine level must be >= the coarse level {coarse}, got {fine!r}")
        return self._prolong(int(coarse), int(fine))

    def _prolong(self, coarse: int, fine: int) -> sp.csr_matrix:
        from .transfer import p1_transfer
        return p1_transfer(self._forest, self._level_leaves(coarse), self._level_leaves(fine))

    def min_angle_bound(self, cap: int | None = None) -> float:
        """A smallest angle that no leaf of this hierarchy goes below.

        The bound holds for the leaves as the tables make them in exact arithmetic;
        the rounding of the mesh's points can move an angle slightly (see
        :mod:`tripart.refinement.adaptive.bound`).

        Parameters
        ----------
        cap : int, optional
            The most shape classes the input's class closure may reach (default
            :data:`~tripart.refinement.adaptive.bound.CAP`).

        Returns
        -------
        float
            Degrees, from the input triangles' shape classes.

        Raises
        ------
        ValueError
            In one line, when no bound can be certified: the class closure passes
            ``cap`` classes, or a class is too flat (nearly flat input).
        """
        from .bound import CAP, min_angle_bound

        cap = CAP if cap is None else cap
        if cap not in self._bounds:
            self._bounds[cap] = min_angle_bound(self.input, self.family, cap)
        return self._bounds[cap]

    # -- building meshes -----------------------------------------------------------------
    def _leaf_mesh(self, lv: Leaves, esplit: np.ndarray) -> TriMesh:
        f = self._forest
        m = self.input
        root = np.take(f.root, lv.node) if m.cell_data else np.arange(0)  # (unused then)
        edge, start = self._lines
        lines, line_data = m.lines, dict(m.line_data)
        if len(edge):
            e, a, src = expand_lines(f, esplit, edge, start)
            on = e >= 0
            ev = f.ev[np.where(on, e, 0)]
            b = np.where(ev[:, 0] == a, ev[:, 1], ev[:, 0])
            seg = np.where(on[:, None], np.stack([a, b], axis=1), m.lines[src])
            lines = lv.local[seg]
            line_data = {k: np.take(v, src, axis=0) for k, v in m.line_data.items()}
        if lv.every_point:  # the forest's first rows, never written again: no copy

            def pick(v: np.ndarray) -> np.ndarray:
                return v[: lv.n_points]
        else:

            def pick(v: np.ndarray) -> np.ndarray:
                return take_rows(v, lv.gid)

        return TriMesh._trusted(
            pick(f.points), lv.tri,  # the leaves' own array: no copy
            {k: pick(v) for k, v in f.point_data.items()},
            {k: np.take(v, root, axis=0) for k, v in m.cell_data.items()},
            lines, line_data, m.field_data,
            topology=lambda: leaf_topology(f, lv),  # carried from the forest: no sort
        )  # fmt: skip

    def __repr__(self) -> str:
        return (
            f"AdaptiveMesh({self.family}, {self.n_triangles} triangles, max level "
            f"{self.max_level}, {len(self.history)} steps)"
        )
