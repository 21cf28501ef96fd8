"""Figures: each function draws on the Axes or Figure it is given and returns it."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from tripart import TriMesh
from tripart.analysis import plot
from tripart.shapes import apex, chain, sweep, sweep_chains


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_draw_partition_and_mesh():
    _fig, (ax1, ax2) = plt.subplots(1, 2)
    assert plot.draw_partition("7t-le", [[0, 0], [1, 0], [0.3, 0.25]], ax=ax1) is ax1
    assert len(ax1.collections[0].get_paths()) == 7
    assert "3 similarity classes" in ax1.get_title()
    mesh = TriMesh(np.array([[0, 0], [1, 0], [0, 1], [1, 1.0]]), np.array([[0, 1, 3], [0, 3, 2]]))
    assert plot.draw_mesh(mesh, ax=ax2, values=[0.5, 0.9], label="eta") is ax2
    assert len(ax2.collections[0].get_paths()) == 2
    assert plot.draw_mesh(mesh).get_title() == "2 triangles"  # ax=None makes its own


def test_chain_figures():
    p = apex(np.array([[0, 0], [1, 0], [0.1, 0.05]]))
    chains = [chain(p, "4t-le"), chain(p, "7t-le")]
    ax = plot.plot_chain(chains)
    labels = ax.get_legend_handles_labels()[1]
    assert "4T-LE: 8 dissimilar" in labels and "7T-LE: 6 dissimilar" in labels
    ax = plot.plot_chain_angles(chains)
    assert ax.get_xlabel() == "iteration" and len(ax.get_lines()) >= 4
    fig = plot.plot_chains(chains)
    assert len(fig.axes) == 2


def test_sweep_figure_shares_one_colour_scale():
    sweeps = [sweep(s, resolution=20) for s in ("4t-le", "7t-le")]
    fig = plot.plot_sweep(sweeps)
    images = [ax.images[0] for ax in fig.axes if ax.images]
    assert len(images) == 2 and images[0].norm is images[1].norm
    full = images[0].get_array()
    np.testing.assert_array_equal(np.ma.getdata(full), np.ma.getdata(full)[:, ::-1])  # mirrored
    assert plot.plot_sweep(sweeps, "worst_cycle_min_angle").axes
    with pytest.raises(ValueError, match="carry their grid"):
        plot.plot_sweep([sweep_chains([[0.25, 0.3]], "7t-le")])
    with pytest.raises(ValueError, match="quantity"):
        plot.plot_sweep(sweeps, "nope")


def test_regions_figure_and_atomic_save(tmp_path):
    fig = plot.plot_regions(resolution=30, fig=plot.new_figure((12, 5)))
    assert len([ax for ax in fig.axes if ax.images]) == 3
    out = plot.save_figure(fig, tmp_path / "regions.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    plot.save_figure(fig, tmp_path / "regions.svg")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["regions.png", "regions.svg"]
    with pytest.raises(OSError):
        plot.save_figure(fig, tmp_path / "missing" / "x.png")


@pytest.mark.parametrize("abc", [[0.1, 0.05], [0.3, 0.01], [0.45, 0.6], [0.02, 0.3]])
def test_chain_labels_do_not_overlap(abc):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    p = apex(np.array([[0, 0], [1, 0], abc]))
    chains = [chain(p, "4t-le"), chain(p, "7t-le")]
    fig = plot.plot_chains(chains, fig=plot.new_figure((13, 4.8)))
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    ax = fig.axes[0]
    (placer,) = [a for a in ax.artists if hasattr(a, "texts")]
    boxes = [t.get_window_extent(renderer) for t in placer.texts]
    assert len(boxes) >= 3
    assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])
    legend, frame = ax.get_legend().get_window_extent(renderer), ax.get_window_extent(renderer)
    assert not any(b.overlaps(legend) for b in boxes)
    assert all(frame.x0 <= b.x0 and b.x1 <= frame.x1 and frame.y0 <= b.y0 and b.y1 <= frame.y1
               for b in boxes)  # fmt: skip
    # every label is an iteration number of its chain, each at most once per chain
    names = {}
    for t in placer.texts:
        names.setdefault(t.get_color(), []).append(int(t.get_text()))
    for ks in names.values():
        assert len(ks) == len(set(ks)) and max(ks) < max(c.distinct for c in chains)


def test_draft_figures_are_small_and_unlaid_and_the_switch_is_restored(tmp_path):
    import matplotlib.image as mpimg

    from tripart.analysis.plot_base import DRAFT_DPI, draft_figures

    def saved(name):
        fig = plot.new_figure((4, 3))
        fig.add_subplot().plot([0, 1], [0, 1])
        return fig, mpimg.imread(plot.save_figure(fig, tmp_path / name, dpi=100))

    fig, full = saved("full.png")
    assert full.shape[:2] == (300, 400) and fig.get_layout_engine() is not None
    with draft_figures():
        fig, draft = saved("draft.png")
        with draft_figures(False):
            assert saved("inner.png")[1].shape[:2] == (300, 400)
        assert saved("again.png")[1].shape[:2] == (3 * DRAFT_DPI, 4 * DRAFT_DPI)
    assert draft.shape[:2] == (3 * DRAFT_DPI, 4 * DRAFT_DPI)
    assert type(fig.get_layout_engine()).__name__ == "PlaceHolderLayoutEngine"  # "none"
    assert saved("after.png")[1].shape[:2] == (300, 400)
