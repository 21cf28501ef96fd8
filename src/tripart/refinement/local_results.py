"""What :func:`~tripart.refine_local` returns: the mesh, its parent map, and the statistics
of each round (:class:`LocalRefineStats`, :class:`LocalRefineResult`)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from ..core.mesh import TriMesh


@dataclass(frozen=True)
class LocalRefineStats:
    """What one local refinement (or a sum of rounds) did.

    Two statistics add up (``a + b``) to the totals of consecutive rounds;
    ``str(stats)`` is :meth:`format`.

    Parameters
    ----------
    n_marked : int
        Distinct marked triangles.
    n_closure : int
        Triangles refined only to keep the mesh conforming.
    n_new_points : int
        Points added.
    n_triangles_in : int
        Triangles of the input mesh.
    n_triangles_out : int
        Triangles of the output mesh.
    closure_rounds : int
        Sweeps of the longest-edge propagation.
    cells : str, default ``"triangles"``
        What the cells are, for :meth:`format` (``"tets"`` for a
        :class:`~tripart.TetMesh`, whose counts are in the ``n_triangles_*``
        fields); not part of :meth:`as_dict`.

    Examples
    --------
    >>> import tripart
    >>> stats = tripart.refine_local(tripart.examples.example("pentagon"), [0]).stats
    >>> stats.n_marked, stats.n_refined, stats.n_triangles_in
    (1, 5, 12)
    """

    n_marked: int
    n_closure: int
    n_new_points: int
    n_triangles_in: int
    n_triangles_out: int
    closure_rounds: int
    cells: str = field(default="triangles", compare=False, repr=False)

    @property
    def n_refined(self) -> int:
        """Triangles that were cut: marked plus closure."""
        return self.n_marked + self.n_closure

    def __add__(self, other: LocalRefineStats) -> LocalRefineStats:
        """Totals of two consecutive rounds (triangles in of the first, out of the second)."""
        return LocalRefineStats(
            self.n_marked + other.n_marked,
            self.n_closure + other.n_closure,
            self.n_new_points + other.n_new_points,
            self.n_triangles_in,
            other.n_triangles_out,
            self.closure_rounds + other.closure_rounds,
            self.cells,
        )

    def as_dict(self) -> dict:
        """The statistics as a dictionary, with ``n_refined``.

        Returns
        -------
        dict
            Every field by name, and ``n_refined``.
        """
        out = {**asdict(self), "n_refined": self.n_refined}
        del out["cells"]
        return out

    def format(self) -> str:
        """One line for humans.

        Returns
        -------
        str
            Marked, closure (and its rounds), new points, triangles in and out.
        """
        return (
            f"marked {self.n_marked}, closure {self.n_closure} "
            f"({self.closure_rounds} rounds), new points {self.n_new_points}, "
            f"{self.cells} {self.n_triangles_in} -> {self.n_triangles_out}"
        )

    def __str__(self) -> str:
        return self.format()


@dataclass(frozen=True, eq=False)
class LocalRefineResult:
    """A locally refined mesh, its parent map into the input mesh, and statistics.

    Parameters
    ----------
    mesh : TriMesh
        The refined mesh, ``k`` triangles.
    parent : numpy.ndarray of int, shape ``(k,)``
        ``parent[i]`` is the input triangle that output triangle ``i`` lies in.
    family : str
        ``"trisect"`` or ``"bisect"``.
    stats : LocalRefineStats
        The statistics, summed over the rounds.
    split_edges : numpy.ndarray of int, shape ``(s,)``
        Ids (into the input mesh's ``edges``) of the edges that were split (one
        round only; empty for several rounds).
    history : tuple of LocalRefineStats
        The statistics of each round.
    """

    mesh: TriMesh
    parent: np.ndarray
    family: str
    stats: LocalRefineStats
    split_edges: np.ndarray
    history: tuple[LocalRefineStats, ...]
