"""Sections of the report on the partitions and shapes: gallery, chains, sweeps,
regions and the refinement study (each names the paper item it reproduces)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .document import Document
from ..io.atomic import write_text_atomic
from ..partitions import CONFORMING, TRI_SCHEMES, partition
from ..analysis.plot import integer_ticks, save_figure
from ..analysis.shapes import MAPS, Sweep, apex, apex_angles, chain, closure, regions, sweep
from ..analysis.shapes.classes import unique_classes
from ..study.run import run_study
from ..study.report import REPORT_DPI, _pct, study_captions, write_study

#: the gallery's triangles
GALLERY = {"obtuse": [[0, 0], [1, 0], [0.32, 0.3]], "acute": [[0, 0], [1, 0], [0.42, 0.72]]}
#: chain tables show at most this many iterations (all are in chains.csv)
CHAIN_ROWS = 25
#: the class closure is computed up to this many classes
CLOSURE_CAP = 2000
#: where the paper shows each partition (others are tripart's extensions)
PAPER_ITEM = {"le": "Fig. 1(a)", "4t-le": "Fig. 1(b)", "3t-le": "Fig. 2", "3t-se": "Fig. 2",
              "7t-le": "Figs. 5, 6(a)", "7t-d": "Fig. 6(b)", "4t-similar": "Fig. 14(a)",
              "9t-similar": "Fig. 14(b)", "hybrid-paper": "Fig. 15"}  # fmt: skip
#: the paper's names of the zones of tn1's smallest angle (Fig. 12), by tn1 vertex
PAPER_REGION = {"P1": "II", "P2": "III", "R1": "I"}
#: the study meshes the paper has, and the paper's figure of each study figure
PAPER_MESHES = ("delaunay", "pentagon")
STUDY_FIGURE_ITEM = {"mean-eta": "As the paper's Fig. 21, on tripart's mesh. ",
                     "classes": "As the paper's Fig. 22, on tripart's mesh. ",
                     "meshes": "As the paper's Fig. 20 (tripart's mesh), refined once. ",
                     "eta-histograms": "tripart's extension. ", "": "tripart's extension. "}
#: sweep figures: file name -> quantity
SWEEP_FIGURES = {
    "sweep": "distinct",
    "sweep-worst-angle": "worst_cycle_min_angle",
    "sweep-best-angle": "best_cycle_min_angle",
}


def _n(count: int, word: str) -> str:
    """``"1 class"``, ``"3 classes"``."""
    plural = word + ("es" if word.endswith("s") else "s")
    return f"{count} {word if count == 1 else plural}"


def _angles(p: np.ndarray) -> str:
    g, b, a = apex_angles(np.asarray(p, dtype=float))
    return f"({g:.2f}°, {b:.2f}°, {a:.2f}°)"


def gallery(doc: Document, out: Path, data: dict) -> None:
    from ..analysis.plot import draw_partition, new_figure

    doc.h2("Partitions (the paper's Figs. 1, 2, 6 and 14, and tripart's extensions)", "gallery")
    doc.p(
        f"Every partition in the registry ({len(TRI_SCHEMES)} schemes), drawn on one obtuse and "
        "one acute triangle. Children are numbered in table order and filled by similarity "
        "class: children with the same colour are similar. The paper draws LE and 4T-LE "
        "(Fig. 1), the 3T partitions (Fig. 2), 7T-LE against 7T-D (Fig. 6) and the "
        "self-similar partitions (Fig. 14); its best-partition rule (Fig. 15) is "
        "`hybrid-paper`. Extensions of tripart, not in the paper: the trisection patterns "
        "`3t-trisect`, `5t-trisect-se`, `5t-trisect-me` (for conforming local 7T-LE "
        "refinement) and the conforming hybrids `hybrid-bisect` and `hybrid-trisect`."
    )
    rows = {name: [name, PAPER_ITEM.get(name, "extension"),
                   "yes" if s.conforming else "soup only"] for name, s in TRI_SCHEMES.items()}
    for kind, verts in GALLERY.items():
        tri = np.array(verts, dtype=float)
        aspect = np.ptp(tri[:, 1]) / np.ptp(tri[:, 0])
        fig = new_figure((15, 3 * (2.6 * aspect + 0.45) + 0.5))
        axs = fig.subplots(3, 5).ravel()
        counts = {}
        for ax, name in zip(axs, TRI_SCHEMES, strict=False):
            kids = partition(name, tri)
            k = len(unique_classes(apex(kids))[0])
            counts[name] = (len(kids), k)
            draw_partition(name, tri, ax, title=f"{name}: {len(kids)} children, {_n(k, 'class')}")
            ax.title.set_fontsize(10)
            ax.set_axis_off()
        for ax in axs[len(TRI_SCHEMES) :]:
            ax.set_axis_off()
        fig.suptitle(f"Every partition on the {kind} triangle {_angles(apex(tri))}")
        save_figure(fig, out / f"gallery-{kind}.png", dpi=REPORT_DPI)
        for name, (c, k) in counts.items():
            rows[name] += [str(c), str(k)]
        data[kind] = {"vertices": verts, "children": counts}
        most = max(counts, key=lambda n: counts[n][1])
        doc.figure(
            f"gallery-{kind}.png",
            f"As the paper's Figs. 1, 2, 6 and 14, with tripart's extensions: the {kind} "
            f"triangle with angles {_angles(apex(tri))} (largest, middle, smallest) "
            f"cut by every partition. `7t-le` makes {counts['7t-le'][0]} children in "
            f"{_n(counts['7t-le'][1], 'similarity class')}, `4t-le` {counts['4t-le'][0]} in "
            f"{counts['4t-le'][1]}; the most classes, {counts[most][1]}, come from `{most}`.",
        )
    doc.table(
        ["scheme", "in the paper", "conforming", "obtuse: children", "classes",
         "acute: children", "classes"],
        list(rows.values()),
    )


def chains(doc: Document, out: Path, settings, data: list) -> None:
    from ..analysis.plot import new_figure, plot_chains

    doc.h2("Chains of dissimilar triangles (Tables 1-2, Figs. 4, 16)", "chains")
    doc.p(
        "The chain of a triangle t0 under 4T-LE (new class t1) or 7T-LE (new class tn1) is "
        "t0, N(t0), N(N(t0)), ... up to the first class that repeats an earlier one (within "
        "1e-9 in the diagram); its length is the number of dissimilar triangles, as in the "
        "paper's Tables 1-2 (Section 4.1). Extensions of tripart: the class closure, every "
        f"class among all descendants (capped at {CLOSURE_CAP}), and the best and worst "
        "minimum angle of the terminal cycle."
    )
    summary, csv_rows = [], ["triangle,scheme,iteration,gamma,beta,alpha,in_cycle"]
    for i, (label, p) in enumerate(settings.triangles, start=1):
        chains = {s: chain(p, s) for s in MAPS}
        closures = {s: closure(p, s, cap=CLOSURE_CAP) for s in MAPS}
        doc.h3(f"Triangle {i}: {label} {_angles(p)}", f"chain-{i}")
        fig = plot_chains(list(chains.values()), fig=new_figure((13, 4.8)))
        integer_ticks(fig.axes[1].xaxis)
        zoomed = zoom_crowded(fig.axes[0], list(chains.values()))
        save_figure(fig, out / f"chain-{i}.png", dpi=REPORT_DPI)
        facts = []
        for s, ch in chains.items():
            cl = closures[s]
            size = f"{cl.size}" if cl.complete else f"more than {cl.cap}"
            facts.append(
                f"`{s}` gives {_n(ch.distinct, 'dissimilar triangle')}, then repeats class "
                f"{ch.cycle_start}; the smallest angle in its terminal cycle is "
                f"{ch.worst_cycle_min_angle:.2f}° (best class {ch.best_cycle_min_angle:.2f}°), "
                f"and its class closure has {size} class{'es' * (size != '1')}"
            )
            summary.append([str(i), s, str(ch.distinct), str(ch.cycle_start),
                            f"{ch.worst_cycle_min_angle:.2f}", f"{ch.best_cycle_min_angle:.2f}",
                            size])  # fmt: skip
            for k, (g, b, a) in enumerate(ch.angles_deg):
                in_cycle = int(ch.cycle_start <= k < ch.distinct)
                csv_rows.append(f"{i},{s},{k},{g:.10g},{b:.10g},{a:.10g},{in_cycle}")
        doc.figure(
            f"chain-{i}.png",
            f"Chains of {label}, drawn as the paper's Figs. 18 (left) and 4, 16 (right). "
            + "; ".join(facts) + ". Left: every class drawn as the "
            "triangle (0,0), (1,0), apex in the diagram, apexes joined in order, the first "
            "repeated class circled"
            + (f"; the inset magnifies the crowded {zoomed.upper()} chain, its iterations "
               "numbered where the numbers fit" if zoomed else "")
            + ". Right: the smallest and largest angle per iteration.",
        )
        n = max(len(ch.apexes) for ch in chains.values())
        rows = []
        for k in range(min(n, CHAIN_ROWS)):
            row = [str(k)]
            for ch in chains.values():
                if k < len(ch.apexes):
                    mark = f" (= {ch.cycle_start})" if k == ch.distinct else ""
                    row += [f"{x:.3f}" for x in ch.angles_deg[k]]
                    row[-1] += mark
                else:
                    row += ["", "", ""]
            rows.append(row)
        head = ["iteration"] + [f"{s} {x}" for s in chains for x in ("gamma", "beta", "alpha")]
        doc.table(head, rows)
        if n > CHAIN_ROWS:
            doc.p(f"First {CHAIN_ROWS} of {n} iterations; all are in `chains.csv`.")
        data.append(
            {"label": label, "apex": [float(x) for x in p],
             "chains": {s: {**ch.as_dict(), "closure": closures[s].size,
                            "closure_complete": closures[s].complete}
                        for s, ch in chains.items()}}
        )  # fmt: skip
    doc.h3("Summary of the chains", "chain-summary")
    doc.table(
        ["triangle", "scheme", "dissimilar", "cycle from", "worst min angle in cycle (°)",
         "best (°)", "closure classes"],
        summary,
    )  # fmt: skip
    write_text_atomic(out / "chains.csv", "\n".join(csv_rows) + "\n")


def zoom_crowded(ax, chains, span: float = 0.15, shown: int = 6) -> str | None:
    """An inset of ``ax`` magnifying the chain (of at least ``shown`` classes) whose
    apexes fit in the smallest box, if that box is under ``span``; its scheme, or None."""
    from ..analysis.plot import SCHEME_COLORS

    crowded = [(float(np.ptp(ch.apexes[: ch.distinct], axis=0).max()), i)
               for i, ch in enumerate(chains) if ch.distinct >= shown]  # fmt: skip
    crowded = [c for c in crowded if c[0] < span]
    if not crowded:
        return None
    ch = chains[min(crowded)[1]]
    p = ch.apexes[: ch.distinct]
    lo, hi = p.min(axis=0), p.max(axis=0)
    pad = 0.12 * max(float(np.ptp(p, axis=0).max()), 1e-6)
    ins = ax.inset_axes((0.6, 0.3, 0.38, 0.38))
    color = SCHEME_COLORS.get(ch.scheme)
    ins.plot(p[:, 0], p[:, 1], "o-", color=color, ms=3, lw=1)
    frac = (p - lo + pad) / (hi - lo + 2 * pad)  # positions in the inset, 0..1
    placed: list[np.ndarray] = []
    for k in range(len(p)):  # a number too close to one already placed is left out
        if any(np.abs(frac[k] - q).max() < 0.07 for q in placed):
            continue
        placed.append(frac[k])
        ins.annotate(str(k), p[k], xytext=(4, 3), textcoords="offset points", fontsize=7,
                     color=color)  # fmt: skip
    ins.set_xlim(lo[0] - pad, hi[0] + pad)
    ins.set_ylim(lo[1] - pad, hi[1] + pad)
    ins.tick_params(labelsize=6)
    ax.indicate_inset_zoom(ins, edgecolor="0.4")
    return ch.scheme


def _histogram_bins(values: np.ndarray) -> dict[str, float]:
    edges = [(k, k) for k in range(1, 13)] + [(13, 20), (21, 50), (51, 200), (201, 10**9)]
    out = {}
    for lo, hi in edges:
        share = float(np.mean((values >= lo) & (values <= hi)))
        name = str(lo) if lo == hi else (f"{lo}-{hi}" if hi < 10**9 else f"over {lo - 1}")
        out[name] = share
    return out


def sweeps(doc: Document, out: Path, settings, data: dict) -> dict[str, Sweep]:
    from ..analysis.plot import new_figure, plot_sweep

    res = settings.resolution
    sweeps = {s: sweep(s, res) for s in MAPS}
    s4, s7 = sweeps["4t-le"], sweeps["7t-le"]
    n = len(s7)
    doc.h2("Sweeps over the geometric diagram (Fig. 19)", "sweeps")
    doc.p(
        f"The chains of all {n:,} centres of a {res} x {res} grid over H's bounding box "
        "that lie in H, for 4T-LE and 7T-LE. The maps show the full diagram (H and its mirror "
        "image in a = 1/2), both schemes on one colour scale: the paper's Fig. 19 (its "
        "experiment of Section 4.1). The maps of the best and worst terminal-cycle angle are "
        "tripart's extension."
    )
    long4 = s4.distinct > 12
    b_long = float(s4.apexes[long4, 1].max()) if long4.any() else float("nan")
    caps = {
        "sweep": (
            f"Number of dissimilar triangles. 7T-LE needs at most {s7.distinct.max()} (mean "
            f"{s7.distinct.mean():.2f}); 4T-LE up to {s4.distinct.max()} (mean "
            f"{s4.distinct.mean():.2f})"
            + (f", and all its chains longer than 12 start from apexes with b < {b_long:.3f}, "
               "near the flat edge." if long4.any() else ".")
        ),
        "sweep-worst-angle": (
            "Worst (smallest) minimum angle among the classes of the terminal cycle. Over all "
            f"apexes it is at least {s7.worst_cycle_min_angle.min():.2f}° for 7T-LE, while for "
            f"4T-LE it falls to {s4.worst_cycle_min_angle.min():.2f}°."
        ),
        "sweep-best-angle": (
            "Best (largest) minimum angle among the classes of the terminal cycle: at least "
            f"{s7.best_cycle_min_angle.min():.2f}° for 7T-LE and "
            f"{s4.best_cycle_min_angle.min():.2f}° for 4T-LE over all apexes."
        ),
    }  # fmt: skip
    for name, quantity in SWEEP_FIGURES.items():
        fig = plot_sweep(list(sweeps.values()), quantity, fig=new_figure((13, 4.6)))
        save_figure(fig, out / f"{name}.png", dpi=REPORT_DPI)
        where = "The paper's Fig. 19. " if name == "sweep" else "tripart's extension. "
        doc.figure(f"{name}.png", where + caps[name])

    def stats(sw) -> list[str]:
        d, w = sw.distinct, sw.worst_cycle_min_angle
        return [f"{d.mean():.3f}", f"{np.median(d):.0f}", f"{d.max()}", _pct(np.mean(d <= 3)),
                f"{w.min():.3f}", f"{np.median(w):.3f}", f"{sw.best_cycle_min_angle.min():.3f}"]  # fmt: skip

    labels = ["mean dissimilar", "median dissimilar", "max dissimilar", "share with <= 3",
              "min worst-cycle min angle (°)", "median worst-cycle min angle (°)",
              "min best-cycle min angle (°)"]  # fmt: skip
    cols = [stats(s4), stats(s7)]
    doc.table(["over the sweep", "4t-le", "7t-le"], [[lab, a, b] for lab, a, b in
                                                     zip(labels, *cols, strict=True)])  # fmt: skip
    h4, h7 = _histogram_bins(s4.distinct), _histogram_bins(s7.distinct)
    doc.table(
        ["dissimilar triangles", "4t-le share of apexes", "7t-le share of apexes"],
        [[k, _pct(h4[k]), _pct(h7[k])] for k in h4 if h4[k] or h7[k]],
    )
    cols_csv = ["a", "b"] + [f"{q}_{s}" for s in sweeps for q in
                             ("distinct", "cycle_start", "worst_cycle_min_angle",
                              "best_cycle_min_angle")]  # fmt: skip
    table = np.column_stack([s7.apexes] + [np.column_stack(
        [sw.distinct, sw.cycle_start, sw.worst_cycle_min_angle, sw.best_cycle_min_angle])
        for sw in sweeps.values()])  # fmt: skip
    lines = [",".join(cols_csv)] + [",".join(f"{x:.6g}" for x in row) for row in table]
    write_text_atomic(out / "sweep.csv", "\n".join(lines) + "\n")
    data.update({s: {**sw.as_dict(), "resolution": res} for s, sw in sweeps.items()})
    return sweeps


def regions_section(doc: Document, out: Path, settings) -> dict:
    from ..analysis.plot import new_figure, plot_regions

    reg = regions(settings.samples, settings.seed)
    d = reg.as_dict()
    ex, mc, se = reg.exact, reg.mc, reg.se
    doc.h2("Regions of the diagram (Figs. 12, 13, 15)", "regions")
    fig = plot_regions(max(settings.resolution, 100), fig=new_figure((14, 6.2)))
    save_figure(fig, out / "regions.png", dpi=REPORT_DPI)
    z = abs(mc["R_R"] - ex["R_R"]) / se["R_R"] if se["R_R"] > 0 else 0.0
    zones = d["tn1_smallest_angle_share_exact"]
    hyb = d["hybrid_zone_share"]
    doc.figure(
        "regions.png",
        f"Left: R_R, where 4T-LE's t1 has the larger minimum angle, covers "
        f"{_pct(d['rr_fraction'])} of H: exact area pi/16 - 1/8 = {ex['R_R']:.5f}; the Monte "
        f"Carlo estimate from {settings.samples:,} samples classified by the actual partitions "
        f"is {mc['R_R']:.5f} +- {se['R_R']:.5f} ({z:.1f} standard errors from the exact value). "
        "Its boundary is the arc of radius 1/sqrt(2) about (1, 0) (dashed) (the paper's Fig. "
        "13). Middle (Fig. 12): the vertex of tn1 = P1 P2 R1 with the smallest angle: "
        + ", ".join(f"{v} (region {PAPER_REGION[v]}) on {_pct(zones[v])}" for v in zones)
        + " of H. Right (Fig. 15): the hybrid rule's zones: "
        + ", ".join(f"{k} on {_pct(v)}" for k, v in hyb.items())
        + " of H.",
    )
    rows = [["area of H", f"{ex['H']:.6f}", f"{mc['H']:.6f}", f"{se['H']:.6f}"]]
    for key in ("R_R", "R_N"):
        rows.append([f"area of {key}", f"{ex[key]:.6f}", f"{mc[key]:.6f}", f"{se[key]:.6f}"])
    rows.append(["R_R / H", f"{d['rr_fraction']:.4f}", f"{d['rr_fraction_mc']:.4f}", ""])
    for v, share in d["tn1_smallest_angle_share"].items():
        rows.append([f"tn1 smallest angle at {v} (region {PAPER_REGION[v]}) / H",
                     f"{zones[v]:.4f}", f"{share:.4f}", ""])
    for k, share in hyb.items():
        rows.append([f"hybrid zone {k} / H", f"{share:.4f}",
                     f"{mc['hybrid:' + k] / mc['H']:.4f}", ""])  # fmt: skip
    doc.table(["quantity", "exact", "Monte Carlo", "standard error"], rows)
    write_text_atomic(out / "regions.json", json.dumps(d, indent=2, default=float))
    return d


def _close(a, b) -> bool:
    """Two summaries agree, floats to 1e-9 relative (children come in another order)."""
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, float):
        return bool(np.isclose(a, b, rtol=1e-9, atol=1e-12))
    return a == b


def one_class(result) -> str | None:
    """The class holding all of the area at every level of every scheme, if there is one."""
    shares = [r.class_area for rows in result.levels.values() for r in rows]
    for k in "ABC":
        if all(c[k] >= 1 - 1e-12 for c in shares):
            return k
    return None


def study(doc: Document, out: Path, settings, name: str, mesh, intro: str, data: dict):
    result = run_study(
        mesh, CONFORMING, settings.levels, mesh_name=name, max_triangles=settings.max_triangles,
    )  # fmt: skip
    only = one_class(result)
    write_study(result, out, skip=("classes",) if only else ())
    caps = study_captions(result)
    base = result.levels[CONFORMING[0]][0]
    doc.h3(f"The {name} mesh", f"study-{name}")
    e7, e4 = result.finest("7t-le"), result.finest("4t-le")
    same = [_close(a.as_dict(), b.as_dict()) for a, b in
            zip(result.levels["7t-le"], result.levels["7t-d"], strict=False)]  # fmt: skip
    agree = (
        f"`7t-le` and `7t-d` give identical statistics at all {len(same)} levels"
        if all(same) else
        f"`7t-le` and `7t-d` differ from level {same.index(False)} on (mean eta "
        f"{e7[1].mean_eta:.4f} against {result.finest('7t-d')[1].mean_eta:.4f} at level "
        f"{e7[0]})"
    )  # fmt: skip
    doc.p(
        f"{intro} Initial mesh: {base.format()}. `7t-le` takes the mean eta from "
        f"{base.mean_eta:.2f} to {e7[1].mean_eta:.2f} in {_n(e7[0], 'level')}, `4t-le` to "
        f"{e4[1].mean_eta:.2f} in {e4[0]}; {agree}. Data: `{name}-study.csv`, "
        f"`{name}-study.json`."
    )
    rows = [[r["scheme"], str(r["level"]), f"{r['triangles']:,}", f"{r['mean_eta']:.4f}",
             f"{r['min_eta']:.4f}", f"{r['min_angle']:.2f}", _pct(r["class_A"]),
             _pct(r["class_B"]), _pct(r["class_C"])] for r in result.rows()]  # fmt: skip
    doc.table(
        ["scheme", "level", "triangles", "mean eta", "min eta", "min angle (°)", "A", "B", "C"],
        rows,
    )
    for note in result.notes:
        doc.p(f"Note: {note}.")
    for fig in ("mean-eta", "classes", "eta-histograms", "meshes"):
        if fig == "classes" and only:
            doc.p(
                f"Class shares: every level of every scheme has 100% of the {name} mesh's "
                f"area in class {only}, so no bar chart is drawn."
            )
            continue
        doc.figure(f"{name}-{fig}.png", STUDY_FIGURE_ITEM[fig if name in PAPER_MESHES else ""]
                   + caps[fig])  # fmt: skip
    data[name] = {**result.as_dict(), "7t-le_equals_7t-d": bool(all(same))}
    return result
