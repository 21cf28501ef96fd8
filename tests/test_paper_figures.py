"""The paper's figures that tripart redraws: the facts their captions state."""

from __future__ import annotations

import numpy as np
from tripart.paper import figures as pf
from tripart.examples import example
from tripart.paper.report import stretched_delaunay
from tripart.shapes import in_half_diagram


def _apexes(n, seed=0):
    rng = np.random.default_rng(seed)
    p = rng.random((4 * n, 2)) * [0.5, 0.86]
    return p[in_half_diagram(p) & (p[:, 1] > 0.02)][:n]


def test_construction_splits_by_the_shorter_diagonal():
    _, facts = pf.construction(_apexes(1)[0])
    d = facts["diagonals"]
    assert d["P2 R1"] <= d["P1 Q2"]
    for ab in _apexes(200):  # canonical labelling: P2-R1 is always the shorter one
        pts = pf._points(ab)
        assert np.linalg.norm(pts["P2"] - pts["R1"]) <= np.linalg.norm(pts["P1"] - pts["Q2"])


def test_7t_le_induces_3t_le():
    for ab in _apexes(3):
        _, facts = pf.induced(ab)
        assert facts["children_match"] and facts["similarity_gap"] < 1e-12


def test_child_areas_are_one_and_two_ninths():
    rng = np.random.default_rng(3)
    check = pf.child_area_check(rng.random((200, 3, 2)))
    assert check["triangles"] == 200 and check["max_deviation"] < 1e-9


def test_7t_le_and_7t_d_coincide_on_the_delaunay_mesh_only():
    _, facts = pf.coincidence(40, {"delaunay": example("delaunay").xyz[:, :, :2],
                                   "stretched": stretched_delaunay().xyz[:, :, :2]})  # fmt: skip
    assert facts["delaunay"]["share_same"] == 1.0
    assert facts["stretched"]["share_same"] < 0.9
    assert 0 < facts["share_of_H_same"] < 1


def test_chain_length_grows_as_the_apex_flattens():
    _, facts = pf.chain_vs_height(heights=np.logspace(-6, -0.5, 8))
    f = facts["7t-le a = 0.1"]
    assert f["b"][0] < f["b"][1] and f["distinct"][0] > 2 * f["distinct"][1]
    g = facts["4t-le a = b/sqrt(3)"]
    assert g["distinct"][0] > 100


def test_trajectory_and_angle_figures_count_the_chains():
    tests = [("t", np.array([0.1, 0.05]))]
    _, traj = pf.trajectories(tests)
    _, ang = pf.angle_evolution(tests[0][1])
    _, tri = pf.test_triangles(tests[0][1])
    assert traj["t 4t-le"] == tri["4t-le"] == ang["4t-le"]["iterations"]
    assert traj["t 7t-le"] == tri["7t-le"] == ang["7t-le"]["iterations"]
    _, it = pf.iterated([np.array([0.1, 0.12])], levels=2)
    assert it["panels"][0]["classes"] >= 2


def test_fig8_constructions_give_tn1():
    from tripart.paper import constructions as pc

    def cross(u, v):
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]

    ab = _apexes(300, seed=3)
    p = pc.labelled(ab)
    bc, ac, ab_ = (np.linalg.norm(p[u] - p[v], axis=1) for u, v in ("BC", "AC", "AB"))
    assert np.all(bc <= ac) and np.all(ac <= ab_)
    assert pc.check_fig8(ab) == {"doubled": 1.0, "bisected": 1.0}
    built = pc.tn1_constructions(ab)
    # the doubled triangle has twice t0's area, the bisected half has half of it
    area0 = np.abs(cross(p["B"] - p["A"], p["C"] - p["A"])) / 2
    for k, f in (("doubled", 2.0), ("bisected", 0.5)):
        t = built[k]
        area = np.abs(cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])) / 2
        assert np.allclose(area, f * area0)
    _, facts = pc.fig8(ab[0])
    assert max(facts["apex_gap"].values()) < 1e-12


def test_diagram1_stops_at_the_first_non_obtuse_class():
    from tripart.paper import constructions as pc
    from tripart.shapes import apex_angles, chain

    label_p = [("x", ab) for ab in _apexes(5, seed=4)]
    for (_, ab), d in zip(label_p, pc.diagram1(label_p), strict=True):
        ch = chain(ab, "4t-le")
        gamma = apex_angles(ch.apexes[: ch.distinct])[:, 0]
        assert np.all(gamma[: d["steps"]] > 90)
        assert d["steps"] == ch.distinct - 1 or gamma[d["steps"]] <= 90


def test_construction_labels_every_point_inside_the_figure():
    fig, _ = pf.construction(_apexes(1, seed=5)[0])
    fig.canvas.draw()
    box = fig.bbox
    for ax in fig.axes:
        texts = {t.get_text(): t for t in ax.texts}
        assert {"A", "B", "C", "P1", "P2", "Q1", "Q2", "R1", "R2"} <= set(texts)
        for t in texts.values():  # drawn, and inside the figure
            ext = t.get_window_extent()
            assert t.get_visible() and box.x0 <= ext.x0 and ext.x1 <= box.x1
            assert box.y0 <= ext.y0 and ext.y1 <= box.y1


def test_flat_chains_are_stretched_and_say_so():
    fig, facts = pf.test_triangles(np.array([0.3, 0.01]))
    for ax, s in zip(fig.axes, ("4t-le", "7t-le"), strict=True):
        shown = ax.get_ylim()[1] * float(ax.get_aspect())  # height on screen / width
        assert shown >= 0.15  # no sliver
        assert (facts[f"{s} stretch"] > 1) == ("heights x" in ax.get_title())


def test_a_crowded_chain_gets_an_inset_whose_numbers_do_not_overlap():
    from tripart.analysis.plot import new_figure, plot_chains
    from tripart.paper.report import DEFAULT_TRIANGLES
    from tripart.paper.shapes import zoom_crowded
    from tripart.shapes import chain

    chains = [chain(DEFAULT_TRIANGLES[0][1], s) for s in ("4t-le", "7t-le")]
    spans = [np.ptp(c.apexes[: c.distinct], axis=0).max() for c in chains]
    fig = plot_chains(chains, fig=new_figure((13, 4.8)))
    got = zoom_crowded(fig.axes[0], chains)
    assert got == (chains[int(np.argmin(spans))].scheme if min(spans) < 0.15 else None)
    if got:
        fig.canvas.draw()
        (ins,) = fig.axes[0].child_axes
        boxes = [t.get_window_extent() for t in ins.texts]
        assert len(boxes) >= 2
        assert not any(a.overlaps(b) for i, a in enumerate(boxes) for b in boxes[i + 1 :])
    spread = [chain(DEFAULT_TRIANGLES[1][1], s) for s in ("4t-le", "7t-le")]
    fig = plot_chains(spread, fig=new_figure((13, 4.8)))
    assert zoom_crowded(fig.axes[0], spread, span=1e-9) is None


def test_induced_names_the_corners_in_both_panels_at_one_scale():
    fig, _ = pf.induced(_apexes(1, seed=2)[0])
    fig.canvas.draw()
    ax1, ax2 = fig.axes
    assert {t.get_text() for t in ax2.texts} == {"A", "P2", "R1"}  # the caption's names
    assert {"A", "B", "C", "P1", "P2", "R1", "R2"} <= {t.get_text() for t in ax1.texts}
    assert ax2.get_xlim() == ax1.get_xlim() and ax2.get_ylim() == ax1.get_ylim()
    box = fig.bbox
    for t in ax1.texts + ax2.texts:
        ext = t.get_window_extent()
        assert box.x0 <= ext.x0 and ext.x1 <= box.x1 and box.y0 <= ext.y0 and ext.y1 <= box.y1


def test_iterated_triangles_fill_the_figure_height():
    from tripart.paper.claims import FIG3_APEXES

    for apexes in ([np.array(p) for p in FIG3_APEXES], [np.array([0.3, 0.05])]):
        fig, _ = pf.iterated(apexes)
        fig.draw_without_rendering()  # lays out and applies the equal aspect
        # the drawn triangles (equal aspect): above and below the tallest, less than an
        # inch is left, the room of the titles
        tallest = max(ax.get_position().height for ax in fig.axes)
        assert fig.get_size_inches()[1] * (1 - tallest) < 1.0
