"""Figures and files of the refinement study: CSV, JSON and PNG into one folder.

matplotlib is imported only inside the functions here and in :mod:`tripart.analysis.plot`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..io.atomic import write_text_atomic
from ..analysis.plot import draw_mesh, integer_ticks, new_figure, save_figure
from ..analysis.quality import eta
from ..partitions import get_scheme
from ..refinement.uniform import refine_once
from .run import StudyResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: initial meshes with more triangles than this are drawn in full once, then in a detail
DETAIL_LIMIT = 200
#: about this many initial triangles fall in the detail window
DETAIL_TRIANGLES = 40
DETAIL_NOTE = "Only the blue window is shown after refinement, with the initial edges thick. "
#: resolution of the report's figures
REPORT_DPI = 110
CLASS_COLORS = {"A": "#4daf4a", "B": "#ff9f1c", "C": "#e41a1c"}
#: line styles per scheme, in order: lines that coincide stay visible (nested markers)
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
_DASHES = ("-", "--", "-.", ":")


def _mean_eta_figure(result: StudyResult) -> Figure:
    fig = new_figure((7.5, 4.5))
    plot_mean_eta(result, fig.add_subplot())
    return fig


def plot_mean_eta(result: StudyResult, ax: Axes | None = None) -> Axes:
    """Mean eta against refinement level, one line per scheme."""
    if ax is None:
        ax = new_figure((7.5, 4.5)).add_subplot()
    n = len(result.levels)
    for i, (scheme, rows) in enumerate(result.levels.items()):
        ax.plot(
            range(len(rows)), [r.mean_eta for r in rows], label=scheme,
            marker=_MARKERS[i % len(_MARKERS)], ls=_DASHES[i % len(_DASHES)],
            ms=12 - 7 * i / max(n - 1, 1), mfc="none", mew=1.4, lw=1.4,
        )  # fmt: skip
    ax.set_xlabel("refinement level")
    ax.set_ylabel("mean eta (1 = equilateral)")
    ax.set_title(f"{result.mesh_name}: mean quality per level")
    integer_ticks(ax.xaxis)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return ax


def plot_class_shares(result: StudyResult, fig: Figure | None = None) -> Figure:
    """Area share of quality classes A, B, C as stacked bars, per scheme and level."""
    fig = fig or new_figure((max(6.5, 1.3 * len(result.levels) + 2), 4.5))
    ax = fig.add_subplot()
    x, labels, starts = 0.0, [], []
    ticks = []
    for scheme, rows in result.levels.items():
        starts.append(x)
        for level, r in enumerate(rows):
            bottom = 0.0
            for k in "ABC":
                share = r.class_area[k]
                ax.bar(x, share, bottom=bottom, width=0.8, color=CLASS_COLORS[k],
                       edgecolor="white", linewidth=0.5)  # fmt: skip
                bottom += share
            ticks.append(x)
            labels.append(str(level))
            x += 1
        x += 1
    ax.set_xticks(ticks, labels, fontsize=7)
    for scheme, s in zip(result.levels, starts):
        n = len(result.levels[scheme])
        ax.text(s + (n - 1) / 2, 1.02, scheme, ha="center", va="bottom", fontsize=8,
                rotation=20)  # fmt: skip
    ax.set_ylim(0, 1.15)
    ax.set_ylabel("share of the area")
    ax.set_xlabel("refinement level, grouped by scheme")
    handles = [
        ax.bar(0, 0, color=CLASS_COLORS[k], label=f"class {k}") for k in "ABC"
    ]  # fmt: skip
    ax.legend(handles=handles, labels=["A: eta > 0.6", "B: 0.3 < eta <= 0.6", "C: eta <= 0.3"],
              loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)  # fmt: skip
    ax.set_title(f"{result.mesh_name}: area share of the quality classes", pad=28)
    return fig


def plot_eta_histograms(result: StudyResult, fig: Figure | None = None) -> Figure:
    """Histogram of eta over the triangles of the finest level of each scheme (share of
    the triangles per bin, so that levels of different sizes compare)."""
    names = list(result.finest_eta)
    cols = min(4, len(names))
    rows = -(-len(names) // cols)
    fig = fig or new_figure((3.2 * cols, 2.6 * rows + 0.4))
    bins = np.linspace(0, 1, 41)
    axs = fig.subplots(rows, cols, squeeze=False, sharex=True, sharey=True).ravel()
    for ax, scheme in zip(axs, names):
        e = result.finest_eta[scheme]
        ax.hist(e, bins=bins, weights=np.full(len(e), 1 / len(e)), color="tab:blue")
        for edge in (0.3, 0.6):
            ax.axvline(edge, color="0.5", lw=0.8, ls=":")
        level, row = result.finest(scheme)
        ax.set_title(f"{scheme}, level {level} ({row.triangles:,} triangles)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axs[len(names) :]:
        ax.set_axis_off()
    fig.supxlabel("eta (dotted: class limits 0.3 and 0.6)", fontsize=9)
    fig.supylabel("share of the triangles", fontsize=9)
    fig.suptitle(f"{result.mesh_name}: eta at the finest level")
    return fig


def _detail_window(mesh) -> tuple[float, float, float, float] | None:
    """A square window around the middle of a big mesh holding about DETAIL_TRIANGLES of
    its triangles, or None for a small mesh (drawn whole)."""
    if mesh.n_triangles <= DETAIL_LIMIT:
        return None
    lo, hi = mesh.points[:, :2].min(axis=0), mesh.points[:, :2].max(axis=0)
    half = 0.5 * float(np.sqrt((hi - lo).prod() * DETAIL_TRIANGLES / mesh.n_triangles))
    cx, cy = 0.5 * (lo + hi)
    return (cx - half, cx + half, cy - half, cy + half)


def _clip(mesh, window):
    """The triangles ``(k, 3)`` of ``mesh`` with a vertex in ``window`` (all if it is None)."""
    if window is None:
        return mesh.triangles
    x0, x1, y0, y1 = window
    p = mesh.points[:, :2]
    inside = (p[:, 0] > x0) & (p[:, 0] < x1) & (p[:, 1] > y0) & (p[:, 1] < y1)
    return mesh.triangles[inside[mesh.triangles].any(axis=1)]


def plot_meshes(result: StudyResult, fig: Figure | None = None) -> Figure:
    """The initial mesh and the mesh after one level of each scheme, coloured by eta.

    A big initial mesh (more than DETAIL_LIMIT triangles) is drawn whole in the first
    panel with a window marked, and the refined meshes only inside that window, with the
    initial edges drawn thick, so that the children of each triangle can be seen."""
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Rectangle

    from ..core.mesh import TriMesh

    window = _detail_window(result.initial)
    panels = [("initial", result.initial)]
    panels += [(s, refine_once(result.initial, get_scheme(s, dim=2)).mesh) for s in result.levels]
    cols = min(4, len(panels))
    rows = -(-len(panels) // cols)
    fig = fig or new_figure((3.6 * cols, 3.4 * rows + 0.3))
    for i, (name, mesh) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, i + 1)
        shown = mesh if i == 0 else TriMesh(mesh.points, _clip(mesh, window), validate=False)
        draw_mesh(
            shown, ax, values=eta(shown.xyz), cmap="RdYlGn", colorbar=False,
            linewidth=0.3 if i == 0 and window is not None else 0.5, edgecolor="k",
            title=f"{name}: {mesh.n_triangles:,} triangles" + (" (detail)" if i and window else ""),
        )  # fmt: skip
        ax.collections[-1].set_clim(0, 1)
        if window is not None and i == 0:
            x0, x1, y0, y1 = window
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="b", lw=1.5))
        elif window is not None:
            coarse = result.initial.xyz[..., :2]  # the axis limits clip it to the window
            ax.add_collection(
                PolyCollection(
                    coarse,  # type: ignore[arg-type]  # stubs: no (n, 3, 2) array, which the docs allow
                    facecolors="none", edgecolors="k", linewidths=1.4,
                )
            )
            ax.set_xlim(window[0], window[1])
            ax.set_ylim(window[2], window[3])
        ax.set_title(ax.get_title(), fontsize=9)
        ax.set_axis_off()
    fig.colorbar(fig.axes[0].collections[0], ax=fig.axes, label="eta", shrink=0.8)
    what = "one level of each scheme" + (", in the blue window" if window else "")
    fig.suptitle(f"{result.mesh_name}: initial mesh and {what}; colour: eta")
    return fig


def write_study(
    result: StudyResult,
    outdir: str | os.PathLike,
    prefix: str = "",
    progress: Callable[[str], None] | None = None,
    skip: tuple[str, ...] = (),
) -> list[Path]:
    """Write the study's CSV table, JSON and figures into ``outdir``; returns the files.

    Files: ``{prefix}-study.csv``, ``-study.json`` and the figures ``-mean-eta.png``,
    ``-classes.png``, ``-eta-histograms.png``, ``-meshes.png`` (``prefix`` defaults to
    the mesh name), each written atomically, except the figures named in ``skip``.
    ``progress(name)`` is called after each.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    stem = prefix or result.mesh_name
    files = [
        write_text_atomic(out / f"{stem}-study.csv", result.to_csv()),
        write_text_atomic(out / f"{stem}-study.json", json.dumps(result.as_dict(), indent=2)),
    ]
    figures = {
        "mean-eta": lambda: _mean_eta_figure(result),
        "classes": lambda: plot_class_shares(result),
        "eta-histograms": lambda: plot_eta_histograms(result),
        "meshes": lambda: plot_meshes(result),
    }
    for name, make in figures.items():
        if name in skip:
            continue
        files.append(save_figure(make(), out / f"{stem}-{name}.png", dpi=REPORT_DPI))
        if progress is not None:
            progress(name)
    return files


def _pct(x: float) -> str:
    """A share as a percentage; shares near but not at 0 or 1 keep two decimals."""
    if 0 < x < 5e-5:
        return "<0.01%"
    return f"{100 * x:.2f}%" if 0 < x < 0.01 or 0.99 < x < 1 else f"{100 * x:.0f}%"


def _listing(values: dict[str, str]) -> str:
    """``"10% (`7t-d`), 86% (`4t-similar`, `9t-similar`)"``: schemes grouped by value, in
    the order given; ``"0% under every scheme"`` when all agree."""
    groups: dict[str, list[str]] = {}
    for scheme, v in values.items():
        groups.setdefault(v, []).append(f"`{scheme}`")
    if len(groups) == 1 and len(values) > 1:
        return f"{next(iter(groups))} under every scheme"
    return ", ".join(f"{v} ({', '.join(g)})" for v, g in groups.items())


def study_captions(result: StudyResult) -> dict[str, str]:
    """One short text per figure of :func:`write_study` (keys as in its file names),
    stating facts of this result: numbers come from the data, nothing is hard-coded."""
    base = result.levels[next(iter(result.levels))][0]
    name = result.mesh_name
    finest = {s: result.finest(s) for s in result.levels}
    ranked = sorted(finest, key=lambda s: -finest[s][1].mean_eta)
    flat = [s for s in ranked if all(abs(r.mean_eta - base.mean_eta) < 1e-9
                                     for r in result.levels[s])]  # fmt: skip
    moved = [s for s in ranked if s not in flat]

    def change(s: str) -> str:
        level, row = finest[s]
        verb = "raises" if row.mean_eta > base.mean_eta else "lowers"
        return f"`{s}` {verb} it to {row.mean_eta:.2f} in {level} level{'s' * (level != 1)}"

    text = f"Mean eta per level on the {name} mesh ({base.triangles:,} triangles, mean eta "
    text += f"{base.mean_eta:.2f} at level 0). "
    if moved:
        text += "; ".join(change(s) for s in moved) + ". "
    if flat:
        text += ", ".join(f"`{s}`" for s in flat) + (
            " keep it exactly, as every child is similar to its parent."
            if set(flat) <= {"4t-similar", "9t-similar"} else " keep it unchanged."
        )  # fmt: skip
    mean_eta = text.strip()

    classes = (
        f"Share of the {name} mesh's area in each quality class. At level 0: A "
        f"{_pct(base.class_area['A'])}, B {_pct(base.class_area['B'])}, C "
        f"{_pct(base.class_area['C'])}. At the finest level, class C holds "
        + _listing({s: _pct(finest[s][1].class_area["C"]) for s in ranked})
        + "; class A "
        + _listing({s: _pct(finest[s][1].class_area["A"]) for s in ranked})
        + "."
    )
    poor = {s: float(np.mean(result.finest_eta[s] <= 0.3)) for s in ranked}
    hist = (
        f"Distribution of eta over the triangles of the finest level of each scheme on the "
        f"{name} mesh (bars: share of that level's triangles). Triangles with eta <= 0.3: "
        + _listing({s: _pct(poor[s]) for s in ranked})
        + ". Smallest eta: "
        + _listing({s: f"{finest[s][1].min_eta:.3f}" for s in ranked})
        + "."
    )
    first = {s: rows[1].triangles for s, rows in result.levels.items() if len(rows) > 1}
    window = _detail_window(result.initial)
    meshes = (
        f"The {name} mesh ({base.triangles:,} triangles) and one level of each scheme, "
        "every triangle coloured by its eta (red poor, green good; one scale from 0 to 1). "
        + (DETAIL_NOTE if window else "")
        + "Triangles after one level: "
        + _listing({s: f"{n:,}" for s, n in first.items()})
        + "."
    )
    return {"mean-eta": mean_eta, "classes": classes, "eta-histograms": hist, "meshes": meshes}
