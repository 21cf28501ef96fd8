"""The paper (``tripart paper``): the whole 7T-LE analysis written as one report.

:func:`write_paper` runs every analysis of SPEC sections 2-4 at the given settings
and writes, into one folder: ``report.md``; ``report.html``, self-contained (embedded
CSS, no scripts, figures as the PNG files beside it, tables inline); ``report.json``
with the numbers; and CSV and JSON files of the data. Every text is generated from
the numbers of the run that writes it. All files are written atomically. The
report is a :class:`tripart._document.Document`: headings, paragraphs, figures,
tables and links, rendered to Markdown and to HTML.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from ._document import Document, referenced_files
from ._files import write_text_atomic
from .examples import example
from .partitions import CONFORMING, SCHEMES, partition
from .plot import save_figure
from .shapes import MAPS, apex, apex_angles, apex_from_angles, chain, closure, regions, sweep
from .shapes.classes import unique_classes
from .study import DEFAULT_MAX_TRIANGLES, run_study
from .study_report import REPORT_DPI, _pct, study_captions, write_study

__all__ = [
    "DEFAULT_TRIANGLES",
    "PaperSettings",
    "parse_triangle",
    "referenced_files",
    "write_paper",
]

#: the default chain triangles: (label, vertices)
DEFAULT_TRIANGLES: tuple[tuple[str, list[list[float]]], ...] = (
    ("the reference triangle (0,0), (1,0), (0.1,0.05)", [[0, 0], [1, 0], [0.1, 0.05]]),
    ("an obtuse triangle", [[0, 0], [1, 0], [0.35, 0.22]]),
    ("the right triangle 90-60-30", [[0, 0], [1, 0], [0.25, np.sqrt(3) / 4]]),
    ("an acute triangle", [[0, 0], [1, 0], [0.42, 0.66]]),
)
#: the gallery's triangles
GALLERY = {"obtuse": [[0, 0], [1, 0], [0.32, 0.3]], "acute": [[0, 0], [1, 0], [0.42, 0.72]]}
#: chain tables show at most this many iterations (all are in chains.csv)
CHAIN_ROWS = 25
#: the class closure is computed up to this many classes
CLOSURE_CAP = 2000
#: sweep figures: file name -> quantity
SWEEP_FIGURES = {
    "sweep": "distinct",
    "sweep-worst-angle": "worst_cycle_min_angle",
    "sweep-best-angle": "best_cycle_min_angle",
}
STUDY_MESHES = ("delaunay", "pentagon")


def _n(count: int, word: str) -> str:
    """``"1 class"``, ``"3 classes"``."""
    plural = word + ("es" if word.endswith("s") else "s")
    return f"{count} {word if count == 1 else plural}"


def _angles(p: np.ndarray) -> str:
    g, b, a = np.degrees(apex_angles(np.asarray(p, dtype=float)))
    return f"({g:.2f}°, {b:.2f}°, {a:.2f}°)"


def parse_triangle(text: str) -> tuple[str, np.ndarray]:
    """``"G,B,A"`` (three angles in degrees) -> ``(label, apex)``; ``ValueError`` if bad."""
    parts = [x.strip() for x in text.split(",")]
    try:
        values = [float(x) for x in parts]
    except ValueError:
        raise ValueError(f"expected three angles G,B,A in degrees, got {text!r}") from None
    if len(values) != 3:
        raise ValueError(f"expected three angles G,B,A in degrees, got {text!r}")
    p = apex_from_angles(values)
    return f"the triangle with angles {text}", p


@dataclass(frozen=True)
class PaperSettings:
    """What :func:`write_paper` computes; the defaults take about a minute on 2 cores."""

    triangles: tuple[tuple[str, np.ndarray], ...] = field(
        default_factory=lambda: tuple((n, apex(np.array(v))) for n, v in DEFAULT_TRIANGLES)
    )
    resolution: int = 300
    samples: int = 1_000_000
    levels: int = 3
    seed: int = 0
    max_triangles: int = DEFAULT_MAX_TRIANGLES

    def as_dict(self) -> dict:
        return {
            "triangles": [{"label": n, "apex": [float(x) for x in p]} for n, p in self.triangles],
            "resolution": self.resolution,
            "samples": self.samples,
            "levels": self.levels,
            "seed": self.seed,
            "max_triangles": self.max_triangles,
        }


def paper_steps(settings: PaperSettings) -> list[str]:
    """The steps of :func:`write_paper`, in order (for a progress bar)."""
    return ["gallery", "chains", "sweeps", "regions", *STUDY_MESHES, "report"]


def _gallery(doc: Document, out: Path, data: dict) -> None:
    from .plot import draw_partition, new_figure

    doc.h2("Partitions", "gallery")
    doc.p(
        f"Every partition in the registry ({len(SCHEMES)} schemes), drawn on one obtuse and "
        "one acute triangle. Children are numbered in table order and filled by similarity "
        "class: children with the same colour are similar."
    )
    rows = {name: [name, "yes" if s.conforming else "soup only"] for name, s in SCHEMES.items()}
    for kind, verts in GALLERY.items():
        tri = np.array(verts, dtype=float)
        aspect = np.ptp(tri[:, 1]) / np.ptp(tri[:, 0])
        fig = new_figure((15, 3 * (2.6 * aspect + 0.45) + 0.5))
        axs = fig.subplots(3, 5).ravel()
        counts = {}
        for ax, name in zip(axs, SCHEMES, strict=False):
            kids = partition(name, tri)
            k = len(unique_classes(apex(kids))[0])
            counts[name] = (len(kids), k)
            draw_partition(name, tri, ax, title=f"{name}: {len(kids)} children, {_n(k, 'class')}")
            ax.title.set_fontsize(10)
            ax.set_axis_off()
        for ax in axs[len(SCHEMES) :]:
            ax.set_axis_off()
        fig.suptitle(f"Every partition on the {kind} triangle {_angles(apex(tri))}")
        save_figure(fig, out / f"gallery-{kind}.png", dpi=REPORT_DPI)
        for name, (c, k) in counts.items():
            rows[name] += [str(c), str(k)]
        data[kind] = {"vertices": verts, "children": counts}
        most = max(counts, key=lambda n: counts[n][1])
        doc.figure(
            f"gallery-{kind}.png",
            f"The {kind} triangle with angles {_angles(apex(tri))} (largest, middle, smallest) "
            f"cut by every partition. `7t-le` makes {counts['7t-le'][0]} children in "
            f"{_n(counts['7t-le'][1], 'similarity class')}, `4t-le` {counts['4t-le'][0]} in "
            f"{counts['4t-le'][1]}; the most classes, {counts[most][1]}, come from `{most}`.",
        )
    doc.table(
        ["scheme", "conforming", "obtuse: children", "classes", "acute: children", "classes"],
        list(rows.values()),
    )


def _chains(doc: Document, out: Path, settings: PaperSettings, data: list) -> None:
    from .plot import new_figure, plot_chains

    doc.h2("Chains of dissimilar triangles", "chains")
    doc.p(
        "The chain of a triangle t0 under 4T-LE (new class t1) or 7T-LE (new class tn1) is "
        "t0, N(t0), N(N(t0)), ... up to the first class that repeats an earlier one (within "
        "1e-9 in the diagram); its length is the number of dissimilar triangles. The class "
        f"closure counts every class among all descendants (capped at {CLOSURE_CAP})."
    )
    summary, csv_rows = [], ["triangle,scheme,iteration,gamma,beta,alpha,in_cycle"]
    for i, (label, p) in enumerate(settings.triangles, start=1):
        chains = {s: chain(p, s) for s in MAPS}
        closures = {s: closure(p, s, cap=CLOSURE_CAP) for s in MAPS}
        doc.h3(f"Triangle {i}: {label} {_angles(p)}", f"chain-{i}")
        fig = plot_chains(list(chains.values()), fig=new_figure((13, 4.8)))
        fig.axes[1].xaxis.get_major_locator().set_params(integer=True)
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
            f"Chains of {label}. " + "; ".join(facts) + ". Left: every class drawn as the "
            "triangle (0,0), (1,0), apex in the diagram, apexes joined in order, the first "
            "repeated class circled. Right: the smallest and largest angle per iteration.",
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


def _histogram_bins(values: np.ndarray) -> dict[str, float]:
    edges = [(k, k) for k in range(1, 13)] + [(13, 20), (21, 50), (51, 200), (201, 10**9)]
    out = {}
    for lo, hi in edges:
        share = float(np.mean((values >= lo) & (values <= hi)))
        name = str(lo) if lo == hi else (f"{lo}-{hi}" if hi < 10**9 else f"over {lo - 1}")
        out[name] = share
    return out


def _sweeps(doc: Document, out: Path, settings: PaperSettings, data: dict) -> None:
    from .plot import new_figure, plot_sweep

    res = settings.resolution
    sweeps = {s: sweep(s, res) for s in MAPS}
    s4, s7 = sweeps["4t-le"][1], sweeps["7t-le"][1]
    n = len(s7)
    doc.h2("Sweeps over the geometric diagram", "sweeps")
    doc.p(
        f"The chains of all {n:,} centres of a {res} x {res} grid over H's bounding box "
        "that lie in H, for 4T-LE and 7T-LE. The maps show the full diagram (H and its mirror "
        "image in a = 1/2), both schemes on one colour scale."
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
        doc.figure(f"{name}.png", caps[name])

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
        for _, sw in sweeps.values()])  # fmt: skip
    lines = [",".join(cols_csv)] + [",".join(f"{x:.6g}" for x in row) for row in table]
    write_text_atomic(out / "sweep.csv", "\n".join(lines) + "\n")
    data.update({s: {**sw.as_dict(), "resolution": res} for s, (_, sw) in sweeps.items()})


def _regions(doc: Document, out: Path, settings: PaperSettings) -> dict:
    from .plot import new_figure, plot_regions

    reg = regions(settings.samples, settings.seed)
    d = reg.as_dict()
    ex, mc, se = reg.exact, reg.mc, reg.se
    doc.h2("Regions of the diagram", "regions")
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
        "Its boundary is the arc of radius 1/sqrt(2) about (1, 0) (dashed). Middle: the "
        "vertex of tn1 = P1 P2 R1 with the smallest angle: "
        + ", ".join(f"{v} on {_pct(zones[v])}" for v in zones)
        + " of H. Right: the hybrid rule's zones: "
        + ", ".join(f"{k} on {_pct(v)}" for k, v in hyb.items())
        + " of H.",
    )
    rows = [["area of H", f"{ex['H']:.6f}", f"{mc['H']:.6f}", f"{se['H']:.6f}"]]
    for key in ("R_R", "R_N"):
        rows.append([f"area of {key}", f"{ex[key]:.6f}", f"{mc[key]:.6f}", f"{se[key]:.6f}"])
    rows.append(["R_R / H", f"{d['rr_fraction']:.4f}", f"{d['rr_fraction_mc']:.4f}", ""])
    for v, share in d["tn1_smallest_angle_share"].items():
        rows.append([f"tn1 smallest angle at {v} / H", f"{zones[v]:.4f}", f"{share:.4f}", ""])
    for k, share in hyb.items():
        rows.append([f"hybrid zone {k} / H", f"{share:.4f}",
                     f"{mc['hybrid:' + k] / mc['H']:.4f}", ""])  # fmt: skip
    doc.table(["quantity", "exact", "Monte Carlo", "standard error"], rows)
    write_text_atomic(out / "regions.json", json.dumps(d, indent=2, default=float))
    return d


def _study(doc: Document, out: Path, settings: PaperSettings, name: str, data: dict) -> None:
    result = run_study(
        example(name), CONFORMING, settings.levels, mesh_name=name,
        max_triangles=settings.max_triangles,
    )  # fmt: skip
    write_study(result, out)
    caps = study_captions(result)
    base = result.levels[CONFORMING[0]][0]
    doc.h3(f"The {name} mesh", f"study-{name}")
    e7, e4 = result.finest("7t-le"), result.finest("4t-le")
    doc.p(
        f"Initial mesh: {base.format()}. `7t-le` takes the mean eta from {base.mean_eta:.2f} "
        f"to {e7[1].mean_eta:.2f} in {_n(e7[0], 'level')}, `4t-le` to {e4[1].mean_eta:.2f} in "
        f"{e4[0]}. Data: `{name}-study.csv`, `{name}-study.json`."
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
        doc.figure(f"{name}-{fig}.png", caps[fig])
    data[name] = result.as_dict()


def write_paper(
    outdir: str | os.PathLike,
    settings: PaperSettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Run the whole analysis and write the report into ``outdir``; returns the files.

    ``progress(step)`` is called after each step of :func:`paper_steps`.
    """
    settings = settings or PaperSettings()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    done = progress or (lambda step: None)
    data: dict = {"settings": settings.as_dict(), "gallery": {}, "chains": [], "sweeps": {}}
    doc = Document("tripart: 7T-LE and its peers, the whole analysis")
    intro = doc.placeholder()
    doc.contents()
    _gallery(doc, out, data["gallery"])
    done("gallery")
    _chains(doc, out, settings, data["chains"])
    done("chains")
    _sweeps(doc, out, settings, data["sweeps"])
    done("sweeps")
    data["regions"] = _regions(doc, out, settings)
    done("regions")
    doc.h2("The refinement study", "study")
    doc.p(
        f"Each conforming global scheme ({', '.join(f'`{s}`' for s in CONFORMING)}) applied "
        f"{settings.levels} times to a good Delaunay mesh and to a poor mesh of a pentagon; per "
        "level the number of triangles, mean and minimum eta, minimum angle and the share of "
        "the area in the classes A (eta > 0.6), B (0.3 < eta <= 0.6) and C (eta <= 0.3)."
    )
    data["study"] = {}
    for name in STUDY_MESHES:
        _study(doc, out, settings, name, data["study"])
        done(name)
    seconds = time.perf_counter() - start
    data["seconds"] = seconds
    write_text_atomic(out / "report.json", json.dumps(data, indent=2, default=_json_default))
    files = ["report.json", "chains.csv", "sweep.csv", "regions.json"]
    files += [f"{m}-study.{x}" for m in STUDY_MESHES for x in ("csv", "json")]
    doc.h2("Data files", "data")
    doc.links([(f, f) for f in files])
    doc.fill(
        intro,
        f"Generated by tripart {__version__} in {seconds:.0f} s: chains of "
        f"{len(settings.triangles)} triangles, sweeps on a {settings.resolution} x "
        f"{settings.resolution} grid, {settings.samples:,} Monte-Carlo samples, "
        f"{settings.levels} refinement levels. Rerun with `tripart paper -o DIR`.",
    )
    written = [
        write_text_atomic(out / "report.md", doc.markdown()),
        write_text_atomic(out / "report.html", doc.html()),
    ]
    for path in written:
        missing = [f for f in referenced_files(path.read_text()) if not (out / f).is_file()]
        if missing:
            raise RuntimeError(f"{path.name} refers to missing files: {', '.join(missing)}")
    done("report")
    return written + sorted(p for p in out.iterdir() if p.suffix in (".png", ".csv", ".json"))


def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
