"""The tetrahedral study: quality level after level on a good and a poor Gmsh mesh.

Two meshes are made with the ``gmsh`` package (:func:`study_meshes`): Gmsh's
default tetrahedral mesh of the unit cube (good), and of a thin slab
``1 x 1 x 0.05`` meshed with a target size eight times its thickness, so
that every tetrahedron is flat (poor). Each is refined

* globally by ``8t-le`` and by ``8t-red``, level after level (as one call
  ``tripart.refine(mesh, scheme, levels=L)`` numbers them), and
* locally by longest-edge bisection (:func:`tripart.refine_local`, Rivara's
  LE-local with its conforming propagation), round after round, marking the
  tetrahedra with a vertex within :data:`RADIUS` of the corner ``(0, 0, 0)``
  (:func:`corner_marks`): the region at the corner is bisected once per round,
  and the propagation grades the mesh around it. Three bisection rounds halve the sizes about as one
  8-child level does, so the figures draw round ``r`` at level ``r / 3``.

Each step is summarised by :func:`tripart.quality.tet_summary`: tetrahedra,
mean and minimum mean ratio ``eta``, minimum and maximum dihedral angle.
Whether LE bisection or 8T-LE keeps 3-D shapes non-degenerate is open; these
are measurements on these two meshes, not bounds.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..analysis.tet_quality import tet_summary
from ..core.checks import check_count
from ..core.tetmesh import TetMesh
from ..io.atomic import write_text_atomic
from ..refinement.local_tets import refine_local_tets
from ..refinement.tets import refine_tets_once
from .run import csv_text

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "GLOBAL_SCHEMES", "LOCAL", "TetStudyResult", "gmsh_box", "plot_tet_study", "run_tet_study",
    "study_meshes", "write_tet_study",
]  # fmt: skip

#: the global schemes of the study
GLOBAL_SCHEMES = ("8t-le", "8t-red")
#: the name of the local refinement in the study's rows
LOCAL = "le-local"
#: the corner towards which the local refinement grades the mesh
CORNER = (0.0, 0.0, 0.0)
#: tetrahedra with a vertex this close to the corner are marked, every round
RADIUS = 0.2
#: Gmsh target sizes of the good (cube) and the poor (slab) mesh
GOOD_SIZE, POOR_SIZE = 0.25, 0.4
#: the slab's thickness
SLAB = 0.05
#: default budget: no level with more tetrahedra than this
DEFAULT_MAX_TETS = 2_000_000


def gmsh_box(size: tuple[float, float, float], h: float) -> TetMesh:
    """Gmsh's default tetrahedral mesh (Delaunay, one thread) of the box ``[0, sx] x [0, sy]
    x [0, sz]`` with target size ``h`` (``Mesh.MeshSizeMin`` and ``Max``).

    Parameters
    ----------
    size : tuple of float
        The box's edge lengths ``(sx, sy, sz)``.
    h : float
        The target size of the elements.

    Returns
    -------
    TetMesh
        The tetrahedra, with their boundary triangles as ``faces``.

    Raises
    ------
    ImportError
        When the ``gmsh`` package is not installed.
    """
    try:
        import gmsh
    except ImportError as exc:  # pragma: no cover - gmsh is installed with the test extra
        raise ImportError("the tetrahedral study makes its meshes with the gmsh package: "
                          "pip install gmsh (or tripart[gmsh])") from exc  # fmt: skip
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.option.setNumber("General.NumThreads", 1)
        gmsh.model.add("box")
        gmsh.model.occ.addBox(0, 0, 0, *size)
        gmsh.model.occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMin", h)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.model.mesh.generate(3)
        tags, xyz, _ = gmsh.model.mesh.getNodes()
        _, nodes = gmsh.model.mesh.getElementsByType(4)
    finally:
        gmsh.finalize()
    index = np.zeros(int(tags.max()) + 1, dtype=np.int64)
    index[tags.astype(np.int64)] = np.arange(len(tags))
    tets = index[np.asarray(nodes, dtype=np.int64)].reshape(-1, 4)
    with warnings.catch_warnings():  # Gmsh's orientation is its own: turned, silently
        warnings.simplefilter("ignore")
        mesh = TetMesh(xyz.reshape(-1, 3), tets)
    return TetMesh(mesh.points, mesh.tets, faces=mesh.boundary_faces)


def study_meshes(
    good: float = GOOD_SIZE, poor: float = POOR_SIZE
) -> dict[str, tuple[TetMesh, str]]:
    """The study's two meshes, each with how it was made.

    Parameters
    ----------
    good : float, default ``GOOD_SIZE``
        Gmsh's target size on the unit cube.
    poor : float, default ``POOR_SIZE``
        Gmsh's target size on the slab ``1 x 1 x SLAB``.

    Returns
    -------
    dict
        ``{"cube": (mesh, how), "slab": (mesh, how)}``.
    """
    return {
        "cube": (gmsh_box((1.0, 1.0, 1.0), good),
                 f"gmsh default tet mesh of the unit cube, size {good:g}"),
        "slab": (gmsh_box((1.0, 1.0, SLAB), poor),
                 f"gmsh default tet mesh of the slab 1 x 1 x {SLAB:g}, size {poor:g}"),
    }  # fmt: skip


@dataclass(frozen=True)
class TetStudyResult:
    """The rows of the study (one per mesh, scheme and level or round) and its notes.

    Parameters
    ----------
    meshes : dict of str to str
        Each mesh's name and how it was made.
    rows : list of dict
        ``mesh, scheme, level, tets, mean_eta, min_eta, min_dihedral,
        max_dihedral, min_eta_refined, min_dihedral_refined`` (the last two
        over the tetrahedra inside refined input tetrahedra, None when there
        are none); for :data:`LOCAL` the ``level`` is the round.
    notes : list of str
        Where a scheme stopped early, and why.
    """

    meshes: dict[str, str]
    rows: list[dict]
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        """The JSON layout.

        Returns
        -------
        dict
            ``meshes`` (how each was made), ``rows`` and ``notes``.
        """
        return {"meshes": dict(self.meshes), "rows": list(self.rows), "notes": list(self.notes)}

    def to_csv(self) -> str:
        """The rows as CSV text.

        Returns
        -------
        str
            A header line, then one line per row, floats to 6 significant digits.
        """
        return csv_text(self.rows)

    def format_table(self) -> str:
        """A readable table.

        Returns
        -------
        str
            The meshes, then one line per row, then the notes.
        """
        head = (f"{'mesh':<7}{'scheme':<10}{'level':>6}{'tets':>10}{'mean eta':>10}"
                f"{'min eta':>9}{'min dih':>9}{'max dih':>9}{'refined: min eta':>18}"
                f"{'min dih':>9}")  # fmt: skip
        opt = lambda v, f: format(v, f) if v is not None else "-"
        lines = [f"mesh {k}: {v}" for k, v in self.meshes.items()]
        how = (f"({LOCAL}: level = round of bisection; marked: the tets with a vertex "
               f"within {RADIUS:g} of the corner {CORNER})")  # fmt: skip
        lines += [how, head, "-" * len(head)]
        for r in self.rows:
            lines.append(
                f"{r['mesh']:<7}{r['scheme']:<10}{r['level']:>6}{r['tets']:>10}"
                f"{r['mean_eta']:>10.4f}{r['min_eta']:>9.4f}{r['min_dihedral']:>9.3f}"
                f"{r['max_dihedral']:>9.3f}{opt(r['min_eta_refined'], '.4f'):>18}"
                f"{opt(r['min_dihedral_refined'], '.3f'):>9}"
            )
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def _row(mesh_name: str, scheme: str, level: int, mesh: TetMesh, new: np.ndarray) -> dict:
    """The row of one step; ``new`` marks the tets that lie in a refined input tet (the
    ``*_refined`` columns are over those only, None when there are none)."""
    x = mesh.xyz
    s = tet_summary(x)
    eta, dih = (s.min_eta, s.min_dihedral) if new.all() else (None, None)
    if new.any() and not new.all():
        part = tet_summary(x[new])
        eta, dih = part.min_eta, part.min_dihedral
    return {"mesh": mesh_name, "scheme": scheme, "level": level, "tets": s.tets,
            "mean_eta": s.mean_eta, "min_eta": s.min_eta, "min_dihedral": s.min_dihedral,
            "max_dihedral": s.max_dihedral, "min_eta_refined": eta,
            "min_dihedral_refined": dih}  # fmt: skip


def corner_marks(mesh: TetMesh, corner=CORNER, radius: float = RADIUS) -> np.ndarray:
    """The tetrahedra with a vertex within ``radius`` of ``corner`` (a boolean mask).

    Parameters
    ----------
    mesh : TetMesh
        The mesh.
    corner : sequence of float, default ``CORNER``
        The point.
    radius : float, default ``RADIUS``
        The distance.

    Returns
    -------
    numpy.ndarray of bool, shape ``(m,)``
        Whether each tetrahedron has a vertex that close to ``corner``.
    """
    near = np.linalg.norm(mesh.points - np.asarray(corner, dtype=float), axis=1) <= radius
    return near[mesh.tets].any(axis=1)


def _local(mesh: TetMesh) -> tuple[TetMesh, np.ndarray]:
    """One round of the study's local refinement: the tets near the corner, bisected."""
    r = refine_local_tets(mesh, corner_marks(mesh))
    assert isinstance(r.mesh, TetMesh)  # the result type is annotated TriMesh
    return r.mesh, r.parent


def _steps(name: str, scheme: str, mesh: TetMesh, count: int, grow: tuple[int, str],
           step: Callable[[TetMesh], tuple[TetMesh, np.ndarray]], max_tets: int, rows: list,
           notes: list,
           tick: Callable) -> None:  # fmt: skip
    """Rows of ``mesh`` and of ``count`` steps after it; a note where the budget stops it
    (a step multiplies the tetrahedra by at most ``grow[0]``; ``grow[1]`` names it)."""
    current, root = mesh, np.arange(mesh.n_tets)
    rows.append(_row(name, scheme, 0, current, np.zeros(mesh.n_tets, dtype=bool)))
    for k in range(1, count + 1):
        size = grow[0] * current.n_tets
        if size > max_tets:
            notes.append(f"{name} {scheme}: stopped before {grow[1]} {k}: up to {size:,} "
                         f"tets, over the budget of {max_tets:,}")  # fmt: skip
            break
        current, parent = step(current)
        root = root[parent]
        new = (np.bincount(root, minlength=mesh.n_tets) > 1)[root]
        rows.append(_row(name, scheme, k, current, new))
        tick(name, scheme, k)


def run_tet_study(
    levels: int = 3,
    rounds: int | None = None,
    meshes: dict[str, tuple[TetMesh, str]] | None = None,
    max_tets: int = DEFAULT_MAX_TETS,
    progress: Callable[[str, str, int], None] | None = None,
) -> TetStudyResult:
    """Refine each mesh by ``8t-le`` and ``8t-red`` ``levels`` times, and locally towards the
    corner for ``rounds`` rounds, summarising every step (see the module docstring).

    Parameters
    ----------
    levels : int, default 3
        Global levels after level 0.
    rounds : int or None, default None
        Rounds of local bisection; ``None`` is ``3 * levels``.
    meshes : dict or None, default None
        ``{name: (TetMesh, how it was made)}``; ``None`` makes :func:`study_meshes`.
    max_tets : int, default ``DEFAULT_MAX_TETS``
        No level or round that could have more tetrahedra is computed (a note
        says so).
    progress : callable or None, default None
        Called as ``progress(mesh, scheme, step)`` after every step.

    Returns
    -------
    TetStudyResult
        The rows and notes.

    Raises
    ------
    ValueError
        For ``levels``, ``rounds`` or ``max_tets`` that are not whole numbers in range.
    """
    levels = check_count(levels, "levels", 0)
    rounds = 3 * levels if rounds is None else check_count(rounds, "rounds", 0)
    max_tets = check_count(max_tets, "max_tets", 1)
    meshes = study_meshes() if meshes is None else meshes
    rows: list[dict] = []
    notes: list[str] = []
    tick = progress or (lambda *_: None)
    for name, (mesh, _) in meshes.items():
        for scheme in GLOBAL_SCHEMES:  # each level as one call refine(levels=L) makes it
            once = lambda m, s=scheme: refine_tets_once(m, s, topology=True)
            _steps(name, scheme, mesh, levels, (8, "level"), once, max_tets, rows, notes, tick)
        _steps(name, LOCAL, mesh, rounds, (2, "round"), _local, max_tets, rows, notes, tick)
    return TetStudyResult({k: v[1] for k, v in meshes.items()}, rows, notes)


def plot_tet_study(result: TetStudyResult) -> Figure:
    """Minimum ``eta`` and minimum dihedral angle per level: a column per mesh, a line per
    scheme (:data:`LOCAL` round ``r`` drawn at level ``r / 3``; also over the refined
    tetrahedra only, since its untouched ones keep the input's minimum).

    Parameters
    ----------
    result : TetStudyResult
        The study.

    Returns
    -------
    matplotlib.figure.Figure
        Two rows of panels (min eta, min dihedral angle), one column per mesh.
    """
    from ..analysis.plot_base import new_figure

    names = list(result.meshes)
    fig = new_figure(figsize=(4.2 * len(names), 6.4))
    axes = fig.subplots(2, len(names), squeeze=False)
    styles = {"8t-le": ("o", "-", ""), "8t-red": ("s", "--", ""), LOCAL: ("^", ":", ""),
              f"{LOCAL}, refined tets": ("v", "-.", "_refined")}  # fmt: skip
    for j, name in enumerate(names):
        panels = (("min_eta", "min eta"), ("min_dihedral", "min dihedral angle (deg)"))
        for i, (key, label) in enumerate(panels):
            ax = axes[i][j]
            for label_, (marker, dash, part) in styles.items():
                scheme = label_.split(",")[0]
                rs = [r for r in result.rows if r["mesh"] == name and r["scheme"] == scheme
                      and r[key + part] is not None]  # fmt: skip
                x = [r["level"] / (3 if scheme == LOCAL else 1) for r in rs]
                ax.plot(x, [r[key + part] for r in rs], marker=marker, linestyle=dash,
                        label=label_)  # fmt: skip
            values = [r[k] for r in result.rows if r["mesh"] == name
                      for k in (key, key + "_refined") if r[k] is not None]  # fmt: skip
            ax.set_ylim(0, 1.1 * max(values))
            ax.set_xlabel("level (le-local: round / 3)")
            ax.set_ylabel(label)
            ax.set_title(name)
            ax.grid(alpha=0.3)
    axes[0][0].legend()
    return fig


def write_tet_study(result: TetStudyResult, outdir: str | os.PathLike) -> list[Path]:
    """Write ``tets-study.csv``, ``tets-study.json`` and the figure ``tets-quality.png``.

    Parameters
    ----------
    result : TetStudyResult
        The study.
    outdir : str or os.PathLike
        The folder (made if missing); each file is written atomically.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from ..analysis.plot_base import save_figure

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    return [
        write_text_atomic(out / "tets-study.csv", result.to_csv()),
        write_text_atomic(out / "tets-study.json", json.dumps(result.as_dict(), indent=2)),
        save_figure(plot_tet_study(result), out / "tets-quality.png", dpi=110),
    ]
