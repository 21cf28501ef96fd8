"""What every figure of :mod:`tripart.plot` starts and ends with: axes and figures made
without pyplot's global state where it can be avoided, integer ticks, atomic saving, point labels that do not overlap."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..io.atomic import atomic_path

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.axis import Axis
    from matplotlib.figure import Figure


def _axes(ax: Axes | None, figsize: tuple[float, float] = (6, 5)) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    return plt.figure(figsize=figsize).add_subplot()


def _figure(fig: Figure | None, figsize: tuple[float, float]) -> Figure:
    if fig is not None:
        return fig
    import matplotlib.pyplot as plt

    return plt.figure(figsize=figsize, layout="constrained")


def new_figure(figsize: tuple[float, float] = (8, 5)) -> Figure:
    """A figure outside pyplot (no GUI backend, nothing kept alive), for saving only.

    Parameters
    ----------
    figsize : tuple of float, default ``(8, 5)``
        Width and height in inches.

    Returns
    -------
    matplotlib.figure.Figure
        An empty figure with the constrained layout.
    """
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def integer_ticks(axis: Axis) -> None:
    """Ticks of ``axis`` at whole numbers only (its default locator, kept, told so)."""
    from matplotlib.ticker import MaxNLocator

    locator = axis.get_major_locator()
    if isinstance(locator, MaxNLocator):  # the default AutoLocator is one
        locator.set_params(integer=True)


#: resolution of every figure saved inside :func:`draft_figures`
DRAFT_DPI = 30
_draft = [False]


@contextlib.contextmanager
def draft_figures(on: bool = True) -> Iterator[None]:
    """Inside, :func:`save_figure` writes drafts: at :data:`DRAFT_DPI`, without the layout
    engine (one drawing pass instead of two; texts may overlap or be cut). Every artist
    is still drawn, so a figure that fails to draw still fails. For quick checking runs."""
    before = _draft[0]
    _draft[0] = on
    try:
        yield
    finally:
        _draft[0] = before


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` atomically (a temporary file in the same folder, then a rename).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or os.PathLike
        The output file; the format comes from the suffix (``.png``, ``.pdf``, ...).
    dpi : int, default 120
        Resolution of raster formats (at most :data:`DRAFT_DPI` inside
        :func:`draft_figures`).

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = Path(path)
    if _draft[0]:
        fig.set_layout_engine("none")
        dpi = min(dpi, DRAFT_DPI)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".").lower() or "png", dpi=dpi)
    return path


#: where a point's label may go, in points from the point, with its alignment: the four
#: diagonals, then right, left, above and below; then the same farther out (past a ring)
_NEAR = (((4, 3), "left", "bottom"), ((-4, -3), "right", "top"),
         ((4, -3), "left", "top"), ((-4, 3), "right", "bottom"),
         ((6, 0), "left", "center"), ((-6, 0), "right", "center"),
         ((0, 6), "center", "bottom"), ((0, -6), "center", "top"))  # fmt: skip
_AROUND = _NEAR + tuple(((2 * x, 2 * y), ha, va) for (x, y), ha, va in _NEAR)


def place_labels(ax: Axes, labels: list[tuple], avoid: list[tuple[np.ndarray, float]]):
    """Label points so that no label overlaps another, a marker, the legend or an inset.

    ``labels`` holds ``(xy, text, color, first)``: the label goes to the first free
    place of :data:`_AROUND`, near places first, starting at index ``first``; a label with no free place is
    left out. ``avoid`` holds ``(points, size)``: markers at those data coordinates,
    ``size`` points across. The places are chosen each time the figure is drawn, from
    the boxes of that drawing, so whatever is added later and the layout are taken into
    account. Returns the artist added to ``ax``; its ``texts`` are the labels of the
    last drawing.
    """
    from matplotlib.artist import Artist
    from matplotlib.text import Annotation
    from matplotlib.transforms import Bbox

    class PointLabels(Artist):
        def __init__(self):
            super().__init__()
            self.texts: list[Annotation] = []
            self.set_zorder(5)

        def draw(self, renderer):
            fig = ax.get_figure()
            taken = []
            for points, size in avoid:
                half = size * fig.dpi / 72 / 2 + 1
                xy = ax.transData.transform(np.asarray(points, float).reshape(-1, 2))
                taken += [Bbox.from_extents(x - half, y - half, x + half, y + half) for x, y in xy]
            legend = ax.get_legend()
            taken += [a.get_window_extent(renderer) for a in
                      ([legend] if legend is not None else []) + list(ax.child_axes)]
            frame, self.texts = ax.get_window_extent(renderer), []
            for xy, text, color, first in labels:
                order = _NEAR[first:] + _NEAR[:first]
                for off, ha, va in order + _AROUND[len(_NEAR):]:
                    t = Annotation(text, xy, xytext=off, textcoords="offset points",
                                   color=color, fontsize=8, ha=ha, va=va)  # fmt: skip
                    t.set_figure(fig)
                    t.axes = ax
                    box = t.get_window_extent(renderer)
                    inside = frame.contains(box.x0, box.y0) and frame.contains(box.x1, box.y1)
                    if inside and not any(box.overlaps(o) for o in taken):
                        taken.append(box)
                        self.texts.append(t)
                        t.draw(renderer)
                        break

    placer = PointLabels()
    placer.set_in_layout(False)
    ax.add_artist(placer)
    return placer
