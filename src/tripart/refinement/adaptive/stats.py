"""What one :meth:`~tripart.AdaptiveMesh.refine` or :meth:`~tripart.AdaptiveMesh.coarsen`
step did: :class:`StepStats`."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StepStats:
    """What one :meth:`AdaptiveMesh.refine` or :meth:`AdaptiveMesh.coarsen` did.

    Parameters
    ----------
    kind : {"refine", "coarsen"}
        The step.
    n_marked : int
        Marked triangles.
    n_regular : int
        Nodes refined regularly (``refine``) or whose children went (``coarsen``).
    n_closure : int
        Refinements that only conformity needed (``refine``), or nodes that
        qualified but stayed refined for conformity (``coarsen``).
    n_green : int
        Closure triangles in the new mesh.
    n_triangles_in, n_triangles_out, n_points_in, n_points_out : int
        Triangles and points before and after.
    waves : int
        Sweeps of the closure.
    cells : {"triangles", "tets"}, default ``"triangles"``
        What the mesh is made of (the words of :meth:`format`; the counts named
        ``triangles`` count tetrahedra on a tetrahedral mesh).
    """

    kind: str
    n_marked: int
    n_regular: int
    n_closure: int
    n_green: int
    n_triangles_in: int
    n_triangles_out: int
    n_points_in: int
    n_points_out: int
    waves: int
    cells: str = "triangles"

    def format(self) -> str:
        """One line for humans.

        Returns
        -------
        str
            What was marked and refined (or coarsened), and the counts before and after.
        """
        tets = self.cells == "tets"
        cells, how = ("tets", "") if tets else ("triangles", " regularly")
        if self.kind == "refine":
            what = f"refined {self.n_regular}{how} ({self.n_closure} for conformity"
        else:
            what = f"coarsened {self.n_regular} ({self.n_closure} kept for conformity"
        closure = "" if tets and self.n_green == 0 else f"{self.n_green} closure {cells}, "
        return (
            f"marked {self.n_marked}, {what}, {self.waves} waves), {closure}points "
            f"{self.n_points_in} -> {self.n_points_out}, {cells} {self.n_triangles_in} -> "
            f"{self.n_triangles_out}"
        )

    def __str__(self) -> str:
        return self.format()
