"""Figures of partitions, meshes and the shape analysis (matplotlib is imported only here).

Every function takes ``ax=None`` (or ``fig=None`` for multi-panel figures) and returns the
Axes (or Figure) it drew on, so callers can compose figures; only :func:`save_figure` saves.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.checks import check_mesh
from ..partitions import Scheme, get_scheme, partition
from .plot_base import _axes, _figure, integer_ticks, new_figure, place_labels, save_figure
from .shapes.apex import B_MAX, DiagramGrid, apex, half_diagram_grid, triangle
from .shapes.chains import Chain, Sweep
from .shapes.classes import unique_classes
from .shapes.regions import (
    HYBRID_ZONES,
    RR_RADIUS,
    TN1_VERTICES,
    hybrid_zone,
    rr_mask,
    tn1_smallest_vertex,
)

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..core.mesh import TriMesh

#: one colour per scheme in overlaid figures
SCHEME_COLORS = {"4t-le": "tab:blue", "7t-le": "tab:red"}
_SWEEP_LABELS = {
    "distinct": "number of dissimilar triangles",
    "best_cycle_min_angle": "best minimum angle in the terminal cycle (°)",
    "worst_cycle_min_angle": "worst minimum angle in the terminal cycle (°)",
}


def draw_partition(
    scheme: str | Scheme,
    triangle: np.ndarray,
    ax: Axes | None = None,
    *,
    cmap: str = "Pastel1",
    linewidth: float = 1.0,
    title: str | None = None,
    numbers: bool = True,
) -> Axes:
    """The children of one 2-D triangle under ``scheme``, numbered, filled by similarity class.

    Parameters
    ----------
    scheme : str
        A scheme of the registry (``ValueError`` as in :func:`tripart.partition`).
    triangle : array_like, shape ``(3, 2)``
        The triangle.
    ax : matplotlib.axes.Axes, optional
        Where to draw; default a new pyplot figure.
    cmap, linewidth, title, numbers : optional
        Colour map of the classes (``"Pastel1"``), width of the edges (1.0), title
        (default: the scheme, the numbers of children and classes), number the children
        (True).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on.
    """
    from matplotlib.collections import PolyCollection

    s = get_scheme(scheme, dim=2)
    tri = np.asarray(triangle, dtype=float)
    kids = partition(s, tri)[..., :2]
    _, cls = unique_classes(apex(kids))
    ax = _axes(ax)
    coll = PolyCollection(
        kids,  # type: ignore[arg-type]  # stubs: no (n, 3, 2) array, which the docs allow
        array=cls, cmap=cmap, edgecolors="k", linewidths=linewidth,
    )  # fmt: skip
    coll.set_clim(-0.5, 8.5)
    ax.add_collection(coll)
    for k, c in enumerate(kids if numbers else []):
        ax.annotate(str(k), c.mean(axis=0), ha="center", va="center", fontsize=8)
    ax.set_aspect("equal")
    ax.autoscale_view()
    n_cls = cls.max() + 1
    ax.set_title(
        title or f"{s.name}: {len(kids)} children, {n_cls} similarity classes"
    )
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    return ax


def draw_mesh(
    mesh: TriMesh,
    ax: Axes | None = None,
    *,
    values: np.ndarray | None = None,
    cmap: str = "viridis",
    label: str = "",
    colorbar: bool = True,
    edgecolor: str = "k",
    linewidth: float = 0.4,
    title: str | None = None,
) -> Axes:
    """The triangles of a mesh (x, y of its points), optionally filled by ``values``.

    Parameters
    ----------
    mesh : TriMesh
        The mesh, ``m`` triangles (a 3-D mesh is drawn by its x and y).
    ax : matplotlib.axes.Axes, optional
        Where to draw; default a new pyplot figure.
    values : array_like, shape ``(m,)``, optional
        One value per triangle, shown in colour.
    cmap, label, colorbar, edgecolor, linewidth, title : optional
        Colour map of ``values`` (``"viridis"``), label of the colour bar (``""``), draw it
        (True), colour (``"k"``) and width (0.4) of the edges, title (default: the count).

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on.
    """
    from matplotlib.collections import PolyCollection

    check_mesh(mesh)
    xy = np.asarray(mesh.points)[np.asarray(mesh.triangles)][..., :2]
    ax = _axes(ax)
    coll = PolyCollection(
        xy, edgecolors=edgecolor, linewidths=linewidth,
        facecolors="none" if values is None else None,
    )  # fmt: skip
    if values is not None:
        coll.set_array(np.asarray(values, dtype=float))
        coll.set_cmap(cmap)
    ax.add_collection(coll)
    if values is not None and colorbar:
        ax.figure.colorbar(coll, ax=ax, label=label)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(title or f"{len(xy)} triangles")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    return ax


def draw_diagram(ax: Axes, full: bool = True, **line_style) -> Axes:
    """The outline of the half-diagram H (and its mirror image when ``full``).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    full : bool, default True
        The full diagram ``0 <= a <= 1`` (H and its mirror image in ``a = 1/2``); else H.
    **line_style
        Go to ``Axes.plot`` (default black, width 1).

    Returns
    -------
    matplotlib.axes.Axes
        ``ax``.
    """
    style: dict[str, Any] = {"color": "k", "linewidth": 1.0} | line_style
    a = np.linspace(0, 0.5, 200)
    arc = np.sqrt(np.clip(1 - (a - 1) ** 2, 0, None))
    ax.plot(a, arc, **style)
    if full:
        ax.plot(1 - a, arc, **style)
        ax.plot([0, 1], [0, 0], **style)
        dotted: dict[str, Any] = {**style, "linestyle": ":", "linewidth": 0.8}
        ax.plot([0.5, 0.5], [0, B_MAX], **dotted)
    else:
        ax.plot([0, 0.5, 0.5], [0, 0, B_MAX], **style)
    ax.set_aspect("equal")
    ax.set_xlabel("a")
    ax.set_ylabel("b")
    return ax


def _full_image(grid: DiagramGrid, values: np.ndarray) -> np.ndarray:
    img = grid.image(values)
    return np.concatenate([img, img[:, ::-1]], axis=1)  # mirror in a = 1/2


def plot_sweep(
    sweeps: Sequence[Sweep],
    quantity: str = "distinct",
    fig: Figure | None = None,
) -> Figure:
    """Colour maps of ``quantity`` over the full diagram, one panel per sweep, one colour scale.

    Parameters
    ----------
    sweeps : sequence of Sweep
        Sweeps that carry their grid, as those of :func:`tripart.shapes.sweep` do
        (``ValueError`` for one of :func:`tripart.shapes.sweep_chains`, without).
    quantity : str, default ``"distinct"``
        ``"distinct"`` (log colour scale) or ``"best_cycle_min_angle"`` /
        ``"worst_cycle_min_angle"`` (degrees); ``ValueError`` otherwise.
    fig : matplotlib.figure.Figure, optional
        Where to draw; default a new pyplot figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.
    """
    from matplotlib.colors import BoundaryNorm, Normalize

    if quantity not in _SWEEP_LABELS:
        raise ValueError(f"quantity must be one of {', '.join(_SWEEP_LABELS)}, got {quantity!r}")
    if any(getattr(s, "grid", None) is None for s in sweeps):
        raise ValueError("plot_sweep needs sweeps made by tripart.shapes.sweep (they carry "
                         "their grid); sweep_chains of arbitrary apexes has none")  # fmt: skip
    fig = _figure(fig, (5.5 * len(sweeps) + 1.5, 4.4))
    axs = fig.subplots(1, len(sweeps), squeeze=False)[0]
    vals = [np.asarray(getattr(s, quantity), dtype=float) for s in sweeps]
    lo = min(v.min() for v in vals)
    hi = max(v.max() for v in vals)
    if quantity == "distinct":  # one colour per count up to 12, then wider bins
        edges = _count_bins(int(lo), int(hi))
        norm: Normalize = BoundaryNorm(edges, 256)
        cmap = "turbo"
    else:
        norm, cmap = Normalize(lo, hi), "viridis"
    for ax, s, v in zip(axs, sweeps, vals, strict=True):
        if s.grid is None:
            raise ValueError("plot_sweep draws sweeps over the diagram grid (shapes.sweep), "
                             "not sweeps of chosen apexes")
        im = ax.imshow(
            _full_image(s.grid, v), origin="lower", extent=(0, 1, 0, B_MAX), norm=norm,
            cmap=cmap, interpolation="nearest",
        )  # fmt: skip
        draw_diagram(ax)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, B_MAX)
        ax.set_title(
            f"{s.scheme.upper()}: {len(s)} apexes in H, up to {int(s.distinct.max())} dissimilar"
        )
    cb = fig.colorbar(im, ax=list(axs), label=_SWEEP_LABELS[quantity], shrink=0.9)
    if quantity == "distinct":
        mids = 0.5 * (edges[:-1] + edges[1:])
        cb.set_ticks(mids)
        cb.set_ticklabels(
            [f"{int(a + 0.5)}" if b - a == 1 else f"{int(a + 0.5)}-{int(b - 0.5)}"
             for a, b in itertools.pairwise(edges)]
        )  # fmt: skip
        cb.ax.minorticks_off()
    fig.suptitle(f"Chains over the geometric diagram ({_SWEEP_LABELS[quantity]})")
    return fig


def _count_bins(lo: int, hi: int) -> np.ndarray:
    """Bin edges for chain lengths: single counts up to 12, then 13-20, 21-50, 51-200, ..."""
    edges = [x + 0.5 for x in range(lo - 1, min(hi, 12) + 1)]
    for top in (20, 50, 200, 1000, 10**9):
        if edges[-1] >= hi:
            break
        edges.append(min(top, hi) + 0.5)
    return np.array(edges, dtype=float)


def plot_chain(chains: Sequence[Chain], ax: Axes | None = None, triangles: bool = True) -> Axes:
    """Chains in the diagram (apexes joined and numbered), one colour per scheme, repeats circled.

    Parameters
    ----------
    chains : sequence of Chain
        The chains, e.g. of one class under 4T-LE and 7T-LE.
    ax : matplotlib.axes.Axes, optional
        Where to draw; default a new pyplot figure.
    triangles : bool, default True
        Draw every class as the triangle ``(0,0), (1,0), apex``.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on.
    """
    ax = _axes(ax, (7, 5))
    draw_diagram(ax, full=True, color="0.4", linewidth=0.8)
    labels = []
    for side, ch in enumerate(chains):
        color = SCHEME_COLORS.get(ch.scheme, None)
        p = ch.apexes
        if triangles:
            for t in triangle(p[: ch.distinct]):
                ax.fill(t[:, 0], t[:, 1], facecolor="none", edgecolor=color, alpha=0.25, lw=0.6)
        label = f"{ch.scheme.upper()}: {ch.distinct} dissimilar"
        ls = "-" if side % 2 == 0 else "--"
        ax.plot(p[:, 0], p[:, 1], "o" + ls, color=color, ms=4, lw=1.3, label=label)
        ax.plot(*p[ch.cycle_start], "o", ms=11, mfc="none", mec=color, mew=1.5)
        # the schemes start on opposite sides
        labels += [(q, str(k), color, side % 2) for k, q in enumerate(p[: ch.distinct])]
    ax.plot([], [], "o", ms=11, mfc="none", mec="k", label="first repeated class")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, B_MAX)
    ax.legend(loc="upper right", fontsize=8)
    # no label on another, on a marker or on the legend; one with no room is left out
    # (the table lists every iteration)
    place_labels(ax, labels, [(ch.apexes, 4) for ch in chains]
                 + [(ch.apexes[ch.cycle_start], 11) for ch in chains])  # fmt: skip
    g0 = chains[0].angles_deg[0]
    ax.set_title(f"Chain of new classes from ({g0[0]:.3f}°, {g0[1]:.3f}°, {g0[2]:.3f}°)")
    return ax


def plot_chain_angles(chains: Sequence[Chain], ax: Axes | None = None) -> Axes:
    """Smallest and largest angle of each class of the chains, per iteration.

    Parameters
    ----------
    chains : sequence of Chain
        The chains.
    ax : matplotlib.axes.Axes, optional
        Where to draw; default a new pyplot figure.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on, angles in degrees.
    """
    ax = _axes(ax, (6, 4))
    for side, ch in enumerate(chains):
        color = SCHEME_COLORS.get(ch.scheme, None)
        ang = ch.angles_deg
        it = np.arange(len(ang))
        ls = "-" if side % 2 == 0 else "--"  # schemes differ by dash, not only by colour
        ax.plot(it, ang[:, 0], "s" + ls, color=color, ms=4, label=f"{ch.scheme.upper()} largest")
        ax.plot(it, ang[:, 2], "o" + ls, color=color, ms=4, mfc="none",
                label=f"{ch.scheme.upper()} smallest")  # fmt: skip
    ax.set_xlabel("iteration")
    integer_ticks(ax.xaxis)
    ax.set_ylabel("angle (°)")
    ax.set_ylim(0, 180)
    ax.axhline(60, color="0.7", lw=0.8, zorder=0)
    ax.legend(fontsize=8)
    ax.set_title("Smallest and largest angle per iteration")
    return ax


def plot_chains(chains: Sequence[Chain], fig: Figure | None = None) -> Figure:
    """The chain figure of ``tripart chain --plot``: diagram and angles side by side.

    Parameters
    ----------
    chains : sequence of Chain
        The chains.
    fig : matplotlib.figure.Figure, optional
        Where to draw; default a new pyplot figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure, with :func:`plot_chain` and :func:`plot_chain_angles`.
    """
    fig = _figure(fig, (13, 4.8))
    ax1, ax2 = fig.subplots(1, 2)
    plot_chain(chains, ax1)
    plot_chain_angles(chains, ax2)
    return fig


def plot_regions(resolution: int = 300, fig: Figure | None = None) -> Figure:
    """The regions of H, classified from the actual partitions on a grid; exact boundaries drawn.

    Parameters
    ----------
    resolution : int, default 300
        Cells per axis of the grid (:func:`tripart.shapes.half_diagram_grid`;
        ``ValueError`` unless a positive integer).
    fig : matplotlib.figure.Figure, optional
        Where to draw; default a new pyplot figure.

    Returns
    -------
    matplotlib.figure.Figure
        Three panels: R_R and R_N, the zones of tn1's smallest angle, the hybrid's zones.
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    grid = half_diagram_grid(resolution)
    p = grid.points
    panels = [
        ("R_R (t1 of 4T-LE better) and R_N (tn1 of 7T-LE better)",
         np.where(rr_mask(p), 0, 1), ["R_R: 4T-LE's t1 better", "R_N: 7T-LE's tn1 better"],
         ["#9ecae1", "#fcbba1"]),
        ("Vertex of tn1 = P1 P2 R1 with the smallest angle", tn1_smallest_vertex(p),
         [f"smallest at {v} ({m})" for v, m in zip(TN1_VERTICES, ("~M", "~B", "~C"), strict=True)],
         ["#c7e9c0", "#fdd0a2", "#dadaeb"]),
        ("Hybrid rule: partition used", hybrid_zone(p), list(HYBRID_ZONES),
         ["#9ecae1", "#fcbba1", "#d9d9d9"]),
    ]  # fmt: skip
    fig = _figure(fig, (14, 6.2))
    axs = fig.subplots(1, 3)
    a = np.linspace(0, 0.5, 300)
    for ax, (title, zone, names, colors) in zip(axs, panels, strict=True):
        ax.imshow(
            grid.image(zone), origin="lower", extent=(0, 0.5, 0, B_MAX), interpolation="nearest",
            cmap=ListedColormap(colors), vmin=-0.5, vmax=len(colors) - 0.5,
        )  # fmt: skip
        draw_diagram(ax, full=False)
        ax.legend(
            handles=[Patch(facecolor=c, edgecolor="k", label=n) for c, n in zip(colors, names)],
            loc="upper center", bbox_to_anchor=(0.5, -0.12), fontsize=8,
        )  # fmt: skip
        ax.set_title(title, fontsize=10)
        ax.set_xlim(0, 0.5)
        ax.set_ylim(0, B_MAX)
    rr = np.sqrt(np.clip(RR_RADIUS**2 - (a - 1) ** 2, 0, None))
    obtuse = np.sqrt(np.clip(0.25 - (a - 0.5) ** 2, 0, None))
    for ax in (axs[0], axs[2]):
        ax.plot(a[rr > 0], rr[rr > 0], "k--", lw=1, label="arc r = 1/sqrt(2) about (1,0)")
    axs[2].plot(a, obtuse, "k:", lw=1)
    left = (a >= 0.125) & (a <= 0.25)  # |BC| = 1/2 inside H
    axs[1].plot(a[left], np.sqrt(0.25 - a[left] ** 2), "k--", lw=0.8)
    axs[1].plot(a[a >= 0.25], obtuse[a >= 0.25], "k--", lw=0.8)
    axs[1].plot([0.25, 0.25], [0, np.sqrt(3) / 4], "k--", lw=0.8)
    fig.suptitle(f"Regions of the half-diagram H (from the partitions, {resolution}^2 grid)")
    return fig


__all__ = [
    "SCHEME_COLORS",
    "draw_diagram",
    "draw_mesh",
    "draw_partition",
    "new_figure",
    "plot_chain",
    "plot_chain_angles",
    "plot_chains",
    "plot_regions",
    "plot_sweep",
    "save_figure",
]
