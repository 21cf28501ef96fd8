"""Figures of the paper that tripart redraws (Figs. 3, 4/16, 5, 7, 11, 17, 18) and two
of its own: chain length against apex height, and where 7T-LE and 7T-D coincide.

Each function returns ``(figure, facts)``: the facts are the numbers the caption
states, computed while drawing. matplotlib is imported only through :mod:`.plot`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..core.geometry import areas, canonical_vertices, squared_edge_lengths
from ..core.mesh import TriMesh
from ..partitions import TRI_SCHEMES, T7_LE, partition
from ..analysis.plot import draw_diagram, new_figure
from ..refinement.uniform import refine
from ..analysis.shapes import B_MAX, MAPS, apex, apex_angles, canonical_triangle, chain, triangle
from ..analysis.shapes.chains import sweep_chains
from ..analysis.shapes.classes import unique_classes

#: line style per scheme: the schemes differ by dash and marker, not by colour alone
STYLE = {"4t-le": dict(ls="-", marker="o", color="tab:blue"),
         "7t-le": dict(ls="--", marker="s", color="tab:red")}  # fmt: skip
_SEG = dict(color="k", lw=1.2)


def _points(ab: np.ndarray, table=T7_LE) -> dict[str, np.ndarray]:
    """Named points of ``table`` on the canonical triangle of apex ``ab``."""
    abc = canonical_triangle(np.asarray(ab, dtype=float))
    return {n: w @ abc for n, w in zip(table.names, table.weights, strict=True)}


def _label(ax, pts: dict, names, corners=("A", "B", "C")) -> None:
    """Name the points ``names`` of ``pts``, each pushed away from the centre of the
    triangle ``corners``."""
    centre = np.mean([pts[c] for c in corners], axis=0)
    for n in names:
        d = pts[n] - centre
        d = 0.045 * d / (np.linalg.norm(d) or 1)
        ax.annotate(n, pts[n] + d, ha="center", va="center", fontsize=9,
                    annotation_clip=False)  # a label beyond the triangle is still drawn


def construction(ab) -> tuple[object, dict]:
    """Fig. 5: 7T-LE in three steps on the triangle of apex ``ab``."""
    pts = _points(ab)
    fig = new_figure((13, 13 / 3 * _aspect(pts) + 0.9))
    axs = fig.subplots(1, 3)
    steps = [
        [("P1", "R2"), ("P2", "Q1"), ("Q2", "R1")],
        [("P1", "R1"), ("P2", "Q2")],
        [("P2", "R1")],
    ]
    titles = ["(a) trisect the edges, cut off the corners",
              "(b) join P1, P2 to the opposite corner's base",
              "(c) split P1 P2 Q2 R1 by its shorter diagonal"]  # fmt: skip
    diag = {"P2 R1": np.linalg.norm(pts["P2"] - pts["R1"]),
            "P1 Q2": np.linalg.norm(pts["P1"] - pts["Q2"])}  # fmt: skip
    for k, ax in enumerate(axs):
        tri = np.array([pts["A"], pts["B"], pts["C"], pts["A"]])
        ax.plot(tri[:, 0], tri[:, 1], **_SEG)
        for s in range(k + 1):
            for p, q in steps[s]:
                ax.plot(*np.array([pts[p], pts[q]]).T, color="k" if s == k else "0.55",
                        lw=1.6 if s == k else 1.0)  # fmt: skip
        if k == 2:
            ax.plot(*np.array([pts["P1"], pts["Q2"]]).T, color="0.6", ls=":", lw=1)
        _label(ax, pts, T7_LE.names)
        ax.set_title(titles[k], fontsize=10, pad=14)
        ax.margins(0.04, 0.12)  # room for the labels outside the triangle
        ax.set_aspect("equal")
        ax.set_axis_off()
    g = apex_angles(np.asarray(ab))
    fig.suptitle(f"7T-LE of the triangle ({g[0]:.1f}°, {g[1]:.1f}°, {g[2]:.1f}°), step by step")
    return fig, {"diagonals": diag}


def _aspect(pts: dict) -> float:
    """Height over width of the triangle ``pts["A"], pts["B"], pts["C"]``, plus room for
    the labels: a figure of flat triangles gets a flat figure, not empty space."""
    t = np.array([pts["A"], pts["B"], pts["C"]])
    w, h = np.ptp(t, axis=0)
    return float((h + 0.15 * w) / (1.1 * w))


def child_area_check(xyz: np.ndarray) -> dict:
    """Areas of the 7T-LE children over the parent for triangles ``xyz (m, 3, 2)``, by
    child role (corners, t1 pair, tn1 pair), and the largest deviation from 1/9, 2/9."""
    kids, parent = TRI_SCHEMES["7t-le"].apply(np.asarray(xyz, dtype=float))
    frac = (areas(kids) / areas(np.asarray(xyz, dtype=float))[parent]).reshape(len(xyz), 7)
    want = np.array([1, 1, 1, 1, 1, 2, 2]) / 9  # table order: corners, t1 x 2, tn1 x 2
    return {"triangles": len(xyz), "max_deviation": float(np.abs(frac - want).max()),
            "fractions_first": frac[0].tolist()}  # fmt: skip


def _draw_classes(ax, kids: np.ndarray, cmap: str = "Pastel1") -> int:
    from matplotlib.collections import PolyCollection

    _, cls = unique_classes(apex(kids))
    coll = PolyCollection(
        kids[..., :2],  # type: ignore[arg-type]  # stubs: no (n, 3, 2) array, which the docs allow
        array=cls % 9, cmap=cmap, edgecolors="k", linewidths=0.5,
    )  # fmt: skip
    coll.set_clim(-0.5, 8.5)
    ax.add_collection(coll)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_axis_off()
    return int(cls.max() + 1)


def iterated(apexes: list, levels: int = 3) -> tuple[object, dict]:
    """Fig. 3: 4T-LE applied ``levels`` times to single triangles, filled by class."""
    # as tall as the tallest triangle needs: flat triangles get a flat figure
    tall = max(float(np.ptp(t[:, 1]) / np.ptp(t[:, 0]))
               for t in (triangle(np.asarray(ab, dtype=float)) for ab in apexes))  # fmt: skip
    fig = new_figure((6.2 * len(apexes), 5.6 * tall + 0.9))
    axs = fig.subplots(1, len(apexes))
    facts = []
    for ax, ab in zip(np.atleast_1d(axs), apexes, strict=True):
        tri = triangle(np.asarray(ab, dtype=float))
        mesh = refine(TriMesh(tri, np.array([[0, 1, 2]])), "4t-le", levels).mesh
        n = _draw_classes(ax, mesh.xyz)
        ch = chain(np.asarray(ab, dtype=float), "4t-le")
        facts.append({"apex": [float(x) for x in ab], "classes": n, "distinct": ch.distinct})
        ax.set_title(f"apex ({ab[0]:.2f}, {ab[1]:.2f}): {n} classes after {levels} levels; "
                     f"chain of {ch.distinct} new classes", fontsize=9)  # fmt: skip
    fig.suptitle("4T-LE applied again and again to one triangle (colour: similarity class)")
    return fig, {"panels": facts, "levels": levels}


def induced(ab) -> tuple[object, dict]:
    """Fig. 7: the 7T-LE of ABC contains the 3T-LE of A P2 R1, which is similar to ABC."""
    pts = _points(ab)
    kids = partition("7t-le", np.array([pts["A"], pts["B"], pts["C"]]))
    sub = np.array([pts["A"], pts["P2"], pts["R1"]])
    t3 = partition("3t-le", sub)
    inside = [k for k in kids if all(_in_triangle(v, sub) for v in k)]
    match = _same_sets(np.array(inside), t3)
    abc = np.array([[pts["A"], pts["B"], pts["C"]]])
    sim = float(np.abs(apex(sub[None])[0] - apex(abc)[0]).max())
    fig = new_figure((12, 6 * _aspect(pts) + 0.9))
    ax1, ax2 = fig.subplots(1, 2)
    _draw_classes(ax1, kids)
    ax1.plot(*np.vstack([sub, sub[:1]]).T, color="tab:red", lw=2.5)
    _label(ax1, pts, ("A", "B", "C", "P1", "P2", "R1", "R2"))
    ax1.margins(0.04, 0.12)  # room for the labels outside the triangle
    ax1.autoscale_view()
    ax1.set_title("(a) 7T-LE of ABC; red: A P2 R1 (its diagonal P2 R1 is the red side)",
                  fontsize=9, pad=14)  # fmt: skip
    _draw_classes(ax2, t3)
    _label(ax2, pts, ("A", "P2", "R1"), corners=("A", "P2", "R1"))
    ax2.set_xlim(ax1.get_xlim())  # at the place and scale of (a), to compare
    ax2.set_ylim(ax1.get_ylim())
    ax2.set_title("(b) 3T-LE of A P2 R1, computed on its own", fontsize=9, pad=14)
    fig.suptitle("7T-LE induces 3T-LE on the triangle A P2 R1 similar to ABC")
    return fig, {"children_match": bool(match), "similarity_gap": sim}


def _in_triangle(v: np.ndarray, tri: np.ndarray, tol: float = 1e-12) -> bool:
    def cross(u, w):
        return u[0] * w[1] - u[1] * w[0]

    d = [cross(tri[(i + 1) % 3] - tri[i], v - tri[i]) for i in range(3)]
    return all(x >= -tol for x in d) or all(x <= tol for x in d)


def _same_sets(a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape != b.shape:
        return False
    def key(k):
        return np.sort(np.sort(np.round(k, 10), axis=1).reshape(len(k), -1), axis=0)

    return bool(np.allclose(key(a), key(b)))


def in_diagram(ab, scheme: str = "3t-le") -> tuple[object, dict]:
    """Fig. 11: a partition drawn in the diagram: the triangle (0,0), (1,0), apex, its
    children, and each child's class as a point of the diagram."""
    tri = triangle(np.asarray(ab, dtype=float))
    kids = partition(scheme, tri)
    kid_apex = apex(kids)
    fig = new_figure((11, 4.8))
    ax = fig.add_subplot()
    draw_diagram(ax, full=True, color="0.4", linewidth=0.8)
    for k in kids:
        ax.fill(k[:, 0], k[:, 1], facecolor="none", edgecolor="k", lw=1.2)
    ax.plot(*np.asarray(ab), "k*", ms=12, label="apex of the triangle")
    for i, q in enumerate(kid_apex):
        ax.plot(*q, "o", color=f"C{i}", ms=8,
                label=f"child {i}: class apex ({q[0]:.3f}, {q[1]:.3f})")  # fmt: skip
    ax.set_xlim(0, 1)
    ax.set_ylim(0, B_MAX)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1))  # off the arcs
    ax.set_title(f"{scheme.upper()} of a triangle, and its children's classes in the diagram")
    return fig, {"apex": [float(x) for x in ab], "children": kid_apex.tolist()}


def trajectories(tests: list[tuple[str, np.ndarray]]) -> tuple[object, dict]:
    """Fig. 18: each test's chain in the diagram, 4T-LE solid, 7T-LE dashed."""
    fig = new_figure((12, 2.2 * len(tests) + 1.5))
    axs = fig.subplots(-(-len(tests) // 2), 2, squeeze=False).ravel()
    facts = {}
    for ax, (name, ab) in zip(axs, tests, strict=False):
        draw_diagram(ax, full=True, color="0.5", linewidth=0.7)
        for s, st in STYLE.items():
            ch = chain(ab, s)
            p = ch.apexes[: ch.distinct]
            ax.plot(p[:, 0], p[:, 1], ms=3.5, lw=1.3, label=f"{s.upper()}: {ch.distinct}", **st)
            ax.plot(*ch.apexes[[ch.distinct - 1, ch.distinct]].T, color=st["color"], lw=0.7,
                    ls=":")  # the step back to the repeated class  # fmt: skip
            ax.plot(*ch.apexes[ch.cycle_start], "o", ms=10, mfc="none", mec=st["color"])
            facts[f"{name} {s}"] = ch.distinct
        ax.set_xlim(0, 1)
        ax.set_ylim(0, B_MAX)
        ax.legend(fontsize=8, loc="upper right", title="dissimilar", title_fontsize=8)
        ax.set_title(name, fontsize=10)
    for ax in axs[len(tests):]:
        ax.set_axis_off()
    fig.suptitle("Chains of the test triangles in the diagram (4T-LE solid, 7T-LE dashed)")
    return fig, facts


def test_triangles(ab) -> tuple[object, dict]:
    """Fig. 17: every dissimilar triangle of one test, drawn on the shared longest edge."""
    fig = new_figure((12, 3.6))
    axs = fig.subplots(1, 2)
    facts = {}
    for ax, (s, st) in zip(axs, STYLE.items(), strict=True):
        ch = chain(ab, s)
        for k, t in enumerate(triangle(ch.apexes[: ch.distinct])):
            ax.fill(t[:, 0], t[:, 1], facecolor="none", edgecolor=st["color"], ls=st["ls"],
                    lw=0.6 + 1.2 * k / max(ch.distinct - 1, 1))  # fmt: skip
        top = float(ch.apexes[:, 1].max() * 1.1)
        # flat chains are stretched upwards (and say so), so that no panel is a sliver
        stretch = max(1.0, float(np.floor(0.3 / top))) if top > 0 else 1.0
        ax.set_xlim(0, 1)
        ax.set_ylim(0, top)
        ax.set_aspect(stretch)
        ax.set_title(f"{s.upper()}: {ch.distinct} dissimilar triangles (later ones thicker)"
                     + (f"; heights x {stretch:g}" if stretch > 1 else ""), fontsize=10)
        facts[f"{s} stretch"] = stretch  # fmt: skip
        facts[s] = ch.distinct
    return fig, facts


def angle_evolution(ab) -> tuple[object, dict]:
    """Figs. 4 and 16: smallest and largest angle of each new triangle, per iteration;
    smallest solid with circles, largest dashed with squares, one panel per scheme."""
    fig = new_figure((12, 3.8))
    axs = fig.subplots(1, 2, sharey=True)
    facts = {}
    for ax, s, fig_no in zip(axs, ("4t-le", "7t-le"), (4, 16), strict=True):
        ang = chain(ab, s).angles_deg
        it = np.arange(len(ang))
        ax.plot(it, ang[:, 2], "o-", color="k", ms=4, label="smallest angle")
        ax.plot(it, ang[:, 0], "s--", color="0.45", ms=4, label="largest angle")
        ax.axhline(60, color="0.8", lw=0.8, zorder=0)
        ax.set_xlabel("iteration n")
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.set_title(f"{s.upper()} (the paper's Fig. {fig_no})", fontsize=10)
        ax.legend(fontsize=8)
        facts[s] = {"max_smallest": float(ang[:, 2].max()), "iterations": len(ang) - 1}
    axs[0].set_ylabel("angle (°)")
    axs[0].set_ylim(0, 180)
    return fig, facts


def chain_vs_height(a: float = 0.1, heights: np.ndarray | None = None) -> tuple[object, dict]:
    """Chain length against apex height ``b`` (log scale) at ``a`` fixed and along the grid's
    corner diagonal ``a = b / sqrt(3)``, for both schemes."""
    b = np.logspace(-7, np.log10(0.45), 40) if heights is None else np.asarray(heights)
    fig = new_figure((8, 4.6))
    ax = fig.add_subplot()
    facts = {}
    for s, st in STYLE.items():
        floor = 1e-4 if s == "4t-le" else 1e-7  # the class tolerance bounds a flat map step
        bs = b[b >= floor]
        paths = ((f"a = {a:g}", st["ls"], np.column_stack([0 * bs + a, bs])),
                 ("a = b/sqrt(3)", ":", np.column_stack([bs / np.sqrt(3), bs])))
        for path, ls, pts in paths:
            d = sweep_chains(pts, s).distinct
            ax.plot(bs, d, ls=ls, marker=st["marker"], ms=3, color=st["color"],
                    label=f"{s.upper()}, {path}")  # fmt: skip
            small = bs < 1e-2  # slope per decade of b over the flat end
            per_decade = float(-np.polyfit(np.log10(bs[small]), d[small], 1)[0])
            facts[f"{s} {path}"] = {"b": bs[[0, -1]].tolist(), "distinct": d[[0, -1]].tolist(),
                                    "per_decade": per_decade}  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("apex height b (log scale)")
    ax.set_ylabel("dissimilar triangles (log scale)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Chain length against the apex height b")
    return fig, facts


def coincidence(resolution: int, meshes: dict[str, np.ndarray]) -> tuple[object, dict]:
    """Where 7T-LE and 7T-D give the same children: the 7T-D selector keeps 7T-LE's table
    (index 0) exactly when no interior edge of 7T-LE fails the Delaunay test. Over a
    grid of H, with the class apexes of the triangles of ``meshes`` ({name: xyz})."""
    from matplotlib.colors import ListedColormap

    from ..analysis.shapes import half_diagram_grid

    grid = half_diagram_grid(resolution)
    d7 = TRI_SCHEMES["7t-d"]
    same = d7.select(squared_edge_lengths(canonical_triangle(grid.points))) == 0
    fig = new_figure((8.5, 5.2))
    ax = fig.add_subplot()
    ax.imshow(grid.image(same.astype(float)), origin="lower", extent=(0, 0.5, 0, B_MAX),
              cmap=ListedColormap(["#fcbba1", "#c7e9c0"]), vmin=0, vmax=1,
              interpolation="nearest")  # fmt: skip
    draw_diagram(ax, full=False)
    facts: dict[str, Any] = {"share_of_H_same": float(same.mean()),
             "differ_b_max": float(grid.points[~same, 1].max()) if (~same).any() else 0.0}
    for (name, xyz), m in zip(meshes.items(), "ox^", strict=False):
        p = apex(xyz)
        abc, _ = canonical_vertices(xyz)
        eq = d7.select(squared_edge_lengths(abc)) == 0
        ax.plot(p[:, 0], p[:, 1], m, ms=3, mfc="none", label=f"{name}: {eq.mean():.0%} same")
        facts[name] = {"triangles": len(xyz), "share_same": float(eq.mean())}
    ax.set_xlim(0, 0.5)
    ax.set_ylim(0, B_MAX)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1))
    ax.set_title("green: 7T-LE = 7T-D; red: the Delaunay flips change 7T-LE", fontsize=10)
    return fig, facts


__all__ = ["angle_evolution", "chain_vs_height", "child_area_check", "coincidence",
           "construction", "in_diagram", "induced", "iterated", "test_triangles",
           "trajectories", "MAPS"]  # fmt: skip
