"""Adaptive tetrahedral meshes: a bisection forest (:doc:`/design/tetrahedra`).

:class:`AdaptiveTetMesh` is what :class:`tripart.AdaptiveMesh` builds for a
:class:`~tripart.TetMesh`. Every tetrahedron ever made is a node of a forest
(parent, two children, level, input tetrahedron), the leaves are the mesh:

* :meth:`~AdaptiveTetMesh.refine` bisects the marked leaves at their longest
  edges (the global edge order of :func:`tripart.refinement.tets.edge_order`)
  and then every leaf with a hanging point, round after round, until the mesh
  conforms: the rounds of :func:`tripart.refinement.tet_rounds.bisect_rounds`,
  shared with :func:`tripart.refine_local`. A midpoint made once keeps its
  point id for ever, so refining again after coarsening gives the same points.
* :meth:`~AdaptiveTetMesh.coarsen` undoes the bisections at the midpoints
  ``M`` that can be removed everywhere: every leaf with the corner ``M`` is a
  child of a bisection at ``M`` whose two children are leaves and both marked
  (the newest point is taken out, the children merged back into their parent).
  The merged mesh conforms: its faces through the old edge are the merged faces
  of both sides. Coarsening everything again and again gives back the input,
  points and tetrahedra, exactly.

The leaves are kept in the forest's depth-first order (children in the place of
their parent), so the input order comes back. Tagged faces are a forest of
their own, cut with their tetrahedra and merged back with them.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import scipy.sparse as sp

from ...core.edges import sort_values
from ...core.tetmesh import TetMesh, tet_face_keys
from ...core.threads import default_workers
from ..local import marked_mask
from ..local_tets import _check_faces
from ..tet_lookup import BASE, _Midpoints, _tet_edge_keys
from ..tet_rounds import bisect_rounds
from ..tets import _check_children
from .hierarchy import AdaptiveMesh, Marked
from .onto_tets import TetMover
from .stats import StepStats
from .tet_nodes import _merge, _Nodes
from .tets_closure import closure_rounds

__all__ = ["TET_ADAPTIVE_FAMILIES", "AdaptiveTetMesh", "wants_tets"]

#: the families of :class:`AdaptiveTetMesh`: LE bisection, 8T-LE with the skeleton closure
TET_ADAPTIVE_FAMILIES = ("bisect", "8t-le")


def wants_tets(cls: type, mesh: object) -> bool:
    """Whether ``AdaptiveMesh(mesh)`` (``cls`` itself, not a subclass) gets tetrahedra."""
    tets = isinstance(mesh, TetMesh) or type(mesh).__name__.startswith("MeshTet")
    return cls is AdaptiveMesh and tets


def _most_on_a_face(mesh: TetMesh) -> int:
    """The largest number of tetrahedra on one face: by one sort of the faces' keys
    ``(lo n + mid) n + hi``, without numbering the faces (``tet_faces``, used where the
    mesh has numbered them or the keys would not fit in an int64)."""
    n = np.int64(max(mesh.n_points, 1))
    if "_faces" in mesh.__dict__ or (int(n) ** 3).bit_length() > 63:
        return int(np.bincount(mesh.tet_faces.ravel(), minlength=mesh.n_faces).max(initial=0))
    keys = tet_face_keys(mesh.tets, mesh.n_points)
    keys = sort_values(keys, default_workers(len(keys)))  # on two threads when big
    cuts = np.flatnonzero(keys[1:] != keys[:-1]) + 1
    return int(np.diff(np.concatenate([[0], cuts, [len(keys)]])).max(initial=0))


class AdaptiveTetMesh(AdaptiveMesh):
    """A bisection forest over a tetrahedral ``mesh``: refine, coarsen, transfer P1 fields.

    Built by :class:`tripart.AdaptiveMesh` for a :class:`~tripart.TetMesh` (or a
    ``skfem.MeshTet``). After every :meth:`refine` and :meth:`coarsen`:
    :attr:`mesh` is the conforming leaf mesh (point data interpolated at the
    midpoints, cell data inherited from the input tetrahedron, the tagged faces
    cut and merged back with their ``face_data``); :attr:`transfer` maps P1
    values on the previous mesh to it (midpoints: half of each end of their edge,
    every row summing to exactly 1; on coarsening, injection); :attr:`level`,
    :attr:`parent`, :attr:`root` and :attr:`node` describe its tetrahedra.
    Errors leave the hierarchy as it was; ``history`` lists the
    :class:`~tripart.refinement.adaptive.stats.StepStats` of every step (its
    "triangles" are tetrahedra, ``waves`` the rounds of bisection).

    Parameters
    ----------
    mesh : TetMesh or skfem.MeshTet
        The input: conforming, at most two tetrahedra per face.
    family : {"bisect", "8t-le"}, default ``"bisect"``
        ``"bisect"``: longest-edge bisection of the marked tetrahedra (Rivara's
        LE-local propagation). ``"8t-le"``: 8T-LE of the marked tetrahedra, kept
        conforming by the skeleton closure
        (:mod:`~tripart.refinement.adaptive.tets_closure`); its children are
        bisection-forest nodes too, so coarsening, transfer and levels are the same.
    geometry : callable or dict, optional
        The true geometry (:mod:`tripart.geometry`): after each round of a step,
        the new midpoints on the tagged ``faces`` move onto it, before the next
        round bisects; a move that would leave a tetrahedron not positive refuses
        the step (:mod:`~tripart.refinement.adaptive.onto_tets`,
        :doc:`/guide/geometry`). The transfer gives a moved midpoint half of each
        end of its edge, as any other.

    Raises
    ------
    ValueError
        For another family, a face with three or more tetrahedra, a tagged face
        that is not a face of the tetrahedra, or a ``geometry`` for a mesh
        without faces.
    TypeError
        For a ``mesh`` that is not a :class:`~tripart.TetMesh` (or ``skfem.MeshTet``).

    Examples
    --------
    >>> import numpy as np, tripart
    >>> cube = tripart.TetMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1], [0, 1, 0]],
    ...                        [[0, 1, 2, 3], [0, 2, 4, 3]])
    >>> h = tripart.AdaptiveMesh(cube)
    >>> h.refine([1]).n_triangles_out, h.level.tolist()
    (4, [1, 1, 1, 1])
    >>> while h.coarsen(np.ones(h.n_tets, bool)).n_regular:
    ...     pass
    >>> np.array_equal(h.mesh.tets, cube.tets), h.mesh.n_points
    (True, 5)
    """

    def __init__(self, mesh: TetMesh, family: str = "bisect", geometry: object = None):
        if family not in TET_ADAPTIVE_FAMILIES:
            raise ValueError(
                f"unknown family {family!r} for an adaptive tetrahedral mesh; use one of: "
                f"{', '.join(TET_ADAPTIVE_FAMILIES)}"
            )
        if type(mesh).__module__.startswith("skfem."):
            from ...io.skfem_mesh import from_skfem

            mesh = from_skfem(mesh)  # type: ignore[assignment]
        if not isinstance(mesh, TetMesh):
            raise TypeError(f"an AdaptiveTetMesh needs a TetMesh, not {type(mesh).__name__}")
        most = _most_on_a_face(mesh)
        if most > 2:
            raise ValueError(
                f"a face has {most} tetrahedra: an adaptive mesh needs a "
                "manifold input (at most two tetrahedra per face)"
            )
        _check_faces(mesh)
        self._onto = None if geometry is None else TetMover(mesh, geometry)
        self.family = family
        self.input = mesh  # type: ignore[assignment]  # (the 2-D class: a TriMesh)
        self._input: TetMesh = mesh
        self._n0 = mesh.n_points
        self._points = np.asarray(mesh.points, dtype=np.float64)
        self._data = {}
        for key, val in mesh.point_data.items():
            if np.issubdtype(val.dtype, np.inexact):
                self._data[key] = np.asarray(val)
            else:
                warnings.warn(f"point data {key!r} is not floating point ({val.dtype}), so it "
                              "cannot be interpolated to new points; it is dropped",
                              stacklevel=3)  # fmt: skip
        self._tets, self._faces = _Nodes(mesh.tets), _Nodes(mesh.faces)
        self._rows = np.arange(mesh.n_tets, dtype=np.int64)  # leaf nodes, depth-first
        self._frows = np.arange(len(mesh.faces), dtype=np.int64)
        self._mids = _Midpoints()
        self._pedge = np.full((self._n0, 2), -1, dtype=np.int64)  # a midpoint's edge
        self._used = self._used_points(self._rows)
        self._mesh: TetMesh | None = mesh  # type: ignore[assignment]
        self._transfer: sp.csr_matrix | None = None
        #: the arguments of the last refine's transfer, until :attr:`transfer` makes it
        self._pending: tuple[np.ndarray, np.ndarray, np.ndarray, int] | None = None
        self.history: list[StepStats] = []

    # -- the current mesh --------------------------------------------------------------
    def _used_points(self, rows: np.ndarray) -> np.ndarray:
        used = np.zeros(len(self._points), dtype=bool)
        used[: self._n0] = True
        used[self._tets.cells[rows].ravel()] = True
        return used

    @property
    def mesh(self) -> TetMesh:  # type: ignore[override]
        """The current leaf mesh, a :class:`~tripart.TetMesh` of ``m`` tetrahedra."""
        if self._mesh is None:
            self._mesh = self._build(self._rows, self._frows, self._used)
        return self._mesh

    def _build(self, rows: np.ndarray, frows: np.ndarray, used: np.ndarray) -> TetMesh:
        m, local = self._input, np.cumsum(used) - 1
        take = lambda data, rows: {k: np.take(v, rows, axis=0) for k, v in data.items()}
        return TetMesh(
            self._points[used], local[self._tets.cells[rows]],
            {k: v[used] for k, v in self._data.items()},
            take(m.cell_data, self._tets.root[rows]),
            local[self._faces.cells[frows]].reshape(-1, 3),
            take(m.face_data, self._faces.root[frows]), m.field_data, validate=False,
        )  # fmt: skip

    @property
    def n_tets(self) -> int:
        """Number of leaves ``m`` (tetrahedra of :attr:`mesh`)."""
        return len(self._rows)

    n_triangles = n_tets  # the 2-D name, for code written for both

    @property
    def level(self) -> np.ndarray:
        """Bisections from its input tetrahedron to each leaf, ``(m,)``."""
        return self._tets.level[self._rows].copy()

    @property
    def parent(self) -> np.ndarray:
        """Forest node each leaf was cut from, ``(m,)`` (``-1`` for an input tetrahedron)."""
        return self._tets.parent[self._rows].copy()

    @property
    def node(self) -> np.ndarray:
        """Forest node of each leaf, ``(m,)`` (input tetrahedron ``i`` is node ``i``)."""
        return self._rows.copy()

    @property
    def root(self) -> np.ndarray:
        """Input tetrahedron that each leaf lies in, ``(m,)``."""
        return self._tets.root[self._rows].copy()

    @property
    def regular(self) -> np.ndarray:
        """``(m,)`` bool, all true: bisection has no closure cells."""
        return np.ones(len(self._rows), dtype=bool)

    @property
    def max_level(self) -> int:
        """The largest :attr:`level` (0 before any refinement)."""
        return int(self._tets.level[self._rows].max(initial=0))

    @property
    def transfer(self) -> sp.csr_matrix:
        """P1 values on the previous mesh -> on the current mesh, sparse ``(n_now, n_before)``."""
        if self._pending is not None:  # the last refine's, made on first use
            self._transfer = self._refine_transfer(*self._pending)
            self._pending = None
        if self._transfer is None:
            n = self.mesh.n_points
            self._transfer = sp.identity(n, format="csr")
        return self._transfer

    # -- refine and coarsen --------------------------------------------------------------
    def refine(self, marked: Marked) -> StepStats:
        """Bisect the marked tetrahedra of :attr:`mesh`, and as many others as conformity needs.

        Parameters
        ----------
        marked : array_like or callable
            A boolean mask ``(m,)``, tetrahedron indices, or a function of the
            centroids ``(m, 3)`` returning a mask.

        Returns
        -------
        StepStats
            What the step did (``n_regular``: bisections, ``n_closure``: those
            beyond the marked tetrahedra, ``waves``: rounds).

        Raises
        ------
        ValueError
            For bad marks (as :func:`tripart.refine_local`), nothing marked, a
            child too flat for double precision, or a move onto the geometry that
            would leave a tetrahedron not positive; the hierarchy is left as it was.
        """
        mask = marked_mask(self.mesh, marked, allow_empty=False)
        tets, faces = self._tets, self._faces.copy()  # (tets: given their new nodes last)
        mids = self._mids.copy()
        state: dict[str, Any] = {"frows": self._frows}

        def on_faces(fstep, fcells):
            fc = np.bincount(fstep, minlength=len(state["frows"]))
            f = np.flatnonzero(fc == 2)
            fstart = np.cumsum(fc) - fc
            fkid = np.sort(np.concatenate([fstart[f], fstart[f] + 1]))
            frows = state["frows"][fstep]
            frows[fkid] = faces.split(state["frows"], f, fcells[fkid], None)
            state["frows"] = frows

        onto = self._onto  # geometry=: the new face points moved after each round
        move = onto and onto.hook(mids, tets.root[self._rows], faces.root[self._frows])
        rounds_of = closure_rounds if self.family == "8t-le" else bisect_rounds
        res = rounds_of(
            self._points, tets.cells[self._rows], mask, mids,
            faces.cells[self._frows].reshape(-1, 3), self._data, on_faces, move,
        )  # fmt: skip
        points, data, rounds = res.points, res.point_data, res.n_rounds
        _check_children(TetMesh(points, res.tets, validate=False), tets.root[self._rows][res.parent],
                        "le", rounds, workers=default_workers(len(res.tets)))  # fmt: skip
        rows, n_bisected = res.record(tets, self._rows)
        new = mids.find(mids.keys)  # every midpoint; the new ones past the old points
        pedge = np.concatenate([self._pedge, np.full((len(points) - len(self._pedge), 2), -1)])
        pedge[new] = np.stack(np.divmod(mids.keys, BASE), axis=1)
        before = self._used
        self._points, self._data, self._pedge, self._mids = points, data, pedge, mids
        self._tets, self._faces, self._rows, self._frows = tets, faces, rows, state["frows"]
        self._used = self._used_points(rows)
        self._transfer, self._pending = None, (before, self._used, pedge, len(points))
        n_marked = int(mask.sum())
        return self._record("refine", n_marked, n_bisected, n_bisected - n_marked, len(mask),
                            before, rounds)  # fmt: skip

    def _refine_transfer(self, before: np.ndarray, now: np.ndarray, pedge: np.ndarray | None = None,
                         n: int | None = None) -> sp.csr_matrix:  # fmt: skip
        """Each point of the new mesh from those of the old: old points kept, a midpoint
        half of each end of its edge (composed down to old points, in halves: exact).
        ``pedge, n``: the midpoints' edges and the point count of the step (default: now's);
        a refine keeps them, each refine's ``pedge`` a new array, so the transfer
        made later is the step's."""
        pedge = self._pedge if pedge is None else pedge
        n = len(self._points) if n is None else n
        col = np.cumsum(before) - 1
        known = np.zeros(n, dtype=bool)
        known[: len(before)] = before
        need = now & ~known
        while True:  # the ends of the needed points that are not old points are needed too
            ends = pedge[need].ravel()
            more = np.zeros(n, dtype=bool)
            more[ends[ends >= 0]] = True
            more &= ~known & ~need
            if not more.any():
                break
            need |= more
        k = np.flatnonzero(known)
        w = sp.csr_matrix((np.ones(len(k)), (k, col[k])), shape=(n, int(before.sum())))
        while need.any():
            ready = np.flatnonzero(need & known[np.maximum(pedge[:, 0], 0)]
                                   & known[np.maximum(pedge[:, 1], 0)])  # fmt: skip
            if len(ready) == 0:  # pragma: no cover
                raise AssertionError("a new point is on no edge of known points")
            a, b = pedge[ready, 0], pedge[ready, 1]
            block = ((w[a] + w[b]) * 0.5).tocoo()
            w = w + sp.csr_matrix((block.data, (ready[block.row], block.col)), shape=w.shape)
            known[ready], need[ready] = True, False
        return w[np.flatnonzero(now)].tocsr()

    def coarsen(self, marked: Marked) -> StepStats:
        """Undo the bisections whose midpoint can be removed everywhere.

        A bisection at the midpoint ``M`` of an edge is undone when every
        tetrahedron of the mesh with the corner ``M`` is one of two marked leaf
        children of a bisection at ``M`` (the newest point goes). One step takes
        out one layer of midpoints; coarsening everything again and again gives
        back the input mesh exactly.

        Parameters
        ----------
        marked : array_like or callable
            A boolean mask ``(m,)``, tetrahedron indices, or a function of the
            centroids ``(m, 3)`` returning a mask.

        Returns
        -------
        StepStats
            What the step did (``n_regular``: bisections undone, ``n_closure``:
            those that qualified by their marks but whose midpoint stays).

        Raises
        ------
        ValueError
            For bad marks or nothing marked; the hierarchy is left as it was.
        """
        mask = marked_mask(self.mesh, marked, allow_empty=False)
        t, rows = self._tets, self._rows
        par = t.parent[rows]
        inside = mask & (par >= 0)
        both = np.bincount(par[inside], minlength=len(t.parent)) == 2
        cand = np.flatnonzero(both)
        ok = (par >= 0) & both[np.maximum(par, 0)]  # leaves of a candidate pair
        is_mid = np.zeros(len(self._points), dtype=bool)
        is_mid[t.mid[cand]] = True
        corners = t.cells[rows]
        own = np.where(ok, t.mid[np.maximum(par, 0)], -1)
        other = is_mid[corners] & (corners != own[:, None])  # M a corner, not as the newest
        blocked = np.zeros(len(self._points), dtype=bool)
        blocked[corners[other]] = True
        go = np.zeros(len(t.parent), dtype=bool)
        go[cand[~blocked[t.mid[cand]]]] = True
        hit = np.asarray((par >= 0) & go[np.maximum(par, 0)])
        before = self._used
        new_rows = _merge(rows, t, hit)
        gone = np.zeros(len(self._points), dtype=bool)
        gone[t.mid[go]] = True
        fhit = np.asarray(gone[self._faces.cells[self._frows]].any(axis=1))
        self._frows = _merge(self._frows, self._faces, fhit)
        self._rows = new_rows
        self._used = self._used_points(new_rows)
        col = np.cumsum(before) - 1
        keep = col[np.flatnonzero(self._used)]
        self._transfer = sp.csr_matrix(
            (np.ones(len(keep)), (np.arange(len(keep)), keep)), shape=(len(keep), int(before.sum()))
        )
        self._pending = None
        n_go = int(go.sum())
        return self._record("coarsen", int(mask.sum()), n_go, len(cand) - n_go, len(rows),
                            before, 1)  # fmt: skip

    def _record(self, kind, n_marked, n_reg, n_closure, m_before, before, waves) -> StepStats:
        self._mesh = None
        stats = StepStats(kind, n_marked, n_reg, n_closure, 0, m_before, len(self._rows),
                          int(before.sum()), int(self._used.sum()), waves, "tets")  # fmt: skip
        self.history.append(stats)
        return stats

    # -- levels, for multigrid -----------------------------------------------------------
    def _level_rows(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The leaves of level ``k``: the bisections below level ``k`` (leaves deeper
        merged back, deepest first), closed again by the forest's own children of every
        leaf with a hanging point; their faces, and the points they use."""
        if int(k) != k or k < 0:
            raise ValueError(f"a level must be a whole number >= 0, got {k!r}")
        t, f, rows, frows = self._tets, self._faces, self._rows, self._frows
        while (top := int(t.level[rows].max(initial=0))) > k:
            rows = _merge(rows, t, t.level[rows] == top)
        while True:
            used = self._used_points(rows)
            found = self._mids.find(_tet_edge_keys(t.cells[rows]))
            hang = ((found >= 0) & used[np.maximum(found, 0)]).any(axis=1)
            if not hang.any():
                break
            kid = t.kid0[rows[hang]]
            assert (kid >= 0).all(), "a hanging point on a leaf of the forest"
            counts = 1 + hang.astype(np.int64)
            start = np.cumsum(counts) - counts
            rows = np.repeat(rows, counts)
            rows[start[hang]], rows[start[hang] + 1] = kid, kid + 1
        while (bad := ~used[f.cells[frows]].all(axis=1)).any():
            top = int(f.level[frows[bad]].max())
            frows = _merge(frows, f, bad & (f.level[frows] == top))
        return rows, frows, used

    def level_mesh(self, k: int) -> TetMesh:  # type: ignore[override]
        """The conforming mesh of the bisections below level ``k``, closed again.

        Parameters
        ----------
        k : int
            Level, ``>= 0`` (0: the input mesh; ``k >= max_level``: the current mesh).

        Returns
        -------
        TetMesh
            The mesh of that level (the closure may keep leaves deeper than ``k``).

        Raises
        ------
        ValueError
            If ``k`` is not a whole number ``>= 0``.
        """
        return self._build(*self._level_rows(k))

    def _prolong(self, coarse: int, fine: int) -> sp.csr_matrix:
        """:meth:`prolongation` (the 2-D method checks the levels): the transfer between
        the level meshes, nested."""
        return self._refine_transfer(self._level_rows(coarse)[2], self._level_rows(fine)[2])

    def min_angle_bound(self, cap: int | None = None) -> float:
        """Not defined on tetrahedra (``NotImplementedError``)."""
        raise NotImplementedError("min_angle_bound is for triangle meshes")

    def __repr__(self) -> str:
        return (f"AdaptiveMesh({self.family}, {self.n_tets} tetrahedra, max level "
                f"{self.max_level}, {len(self.history)} steps)")  # fmt: skip
