"""The paper (``tripart paper``): the paper's analysis reproduced, cited and checked.

:func:`write_paper` runs every analysis of :doc:`/design/shapes` and
:doc:`/design/quality` at the given settings, compares it with the paper it
reproduces (Márquez, Moreno-González, Plaza, Suárez, FEAD 44 (2008) 748-758), and
writes, into one folder: ``report.md``;
``report.html``, self-contained (embedded CSS and figures, no scripts);
``report.json`` with the numbers; the figures as PNG files; and CSV and JSON files of
the data. Every text is generated from the numbers of the run that writes it, or
quotes the paper with its location.

**Files.** Everything is first written into a hidden staging folder inside the
output folder and moved into place only when the whole report is complete: a
failure part way (a full disk, Ctrl-C) leaves the folder as it was, and removes it
if this run created it. A rerun removes the files the previous run wrote
(``report.json``'s ``"files"``) that this one no longer writes.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from . import claims as report_claims
from . import complexity as report_complexity
from . import fem as report_fem
from . import printed as report_paper
from . import shapes as report_shapes
from . import verdicts as report_verdicts
from .document import Document, referenced_files
from ..io.atomic import write_text_atomic
from ..examples import example
from ..study.fem import DEFAULT_MAX_DOFS
from ..core.mesh import TriMesh
from .tables import paper_data, side_by_side, printed_apex
from ..analysis.plot_base import draft_figures
from ..analysis.shapes import apex_from_angles, exact_areas
from ..study.run import DEFAULT_MAX_TRIANGLES

__all__ = [
    "DEFAULT_TRIANGLES",
    "PaperSettings",
    "parse_triangle",
    "referenced_files",
    "write_paper",
]


def _tests() -> tuple[tuple[str, np.ndarray], ...]:
    out = []
    for t in paper_data()["tests"]:
        angles = ", ".join(t["input_angles"])
        out.append((f"the paper's test {t['test']} (Table {t['table']}: {angles})",
                    printed_apex(t["input_angles"])))  # fmt: skip
    return tuple(out)


#: the default chain triangles: the paper's four test triangles, (label, apex)
DEFAULT_TRIANGLES: tuple[tuple[str, np.ndarray], ...] = _tests()
#: the study meshes: name -> (how to build it, the sentence that introduces it)
STUDY_MESHES = ("delaunay", "pentagon", "stretched")
#: x-stretch of the Delaunay mesh that makes the study mesh where 7T-LE and 7T-D differ
STRETCH = 4.0


def stretched_delaunay() -> TriMesh:
    """The Delaunay study mesh with x multiplied by :data:`STRETCH`: flat triangles."""
    m = example("delaunay")
    return TriMesh(m.points * [STRETCH, 1.0], m.triangles)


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
    """What :func:`write_paper` computes; the defaults take about one minute on 2 cores."""

    triangles: tuple[tuple[str, np.ndarray], ...] = field(default_factory=lambda: DEFAULT_TRIANGLES)
    resolution: int = 300
    samples: int = 1_000_000
    levels: int = 3
    seed: int = 0
    max_triangles: int = DEFAULT_MAX_TRIANGLES
    #: grids of the grid-dependence table
    grid_resolutions: tuple[int, ...] = (100, 200, 300, 500, 1000)
    #: degrees of freedom cap of the finite-element section
    fem_max_dofs: int = DEFAULT_MAX_DOFS
    #: levels and rounds of the cost measurement (at least 2 levels for a slope)
    complexity_levels: int = 3
    complexity_rounds: int = 5
    #: figures as drafts (low resolution, no layout engine): for quick checks; no number
    #: changes
    draft: bool = False

    def as_dict(self) -> dict:
        return {
            "triangles": [{"label": n, "apex": [float(x) for x in p]} for n, p in self.triangles],
            "resolution": self.resolution,
            "samples": self.samples,
            "levels": self.levels,
            "seed": self.seed,
            "max_triangles": self.max_triangles,
            "grid_resolutions": list(self.grid_resolutions),
            "fem_max_dofs": self.fem_max_dofs,
            "complexity_levels": self.complexity_levels,
            "complexity_rounds": self.complexity_rounds,
            "draft": self.draft,
        }


def paper_steps(settings: PaperSettings) -> list[str]:
    """The steps of :func:`write_paper`, in order (for a progress bar)."""
    return ["tables", "gallery", "figures", "chains", "sweeps", "regions", "claims",
            *STUDY_MESHES, "cost", "fem", "report"]  # fmt: skip


#: the paper shows its two meshes (Fig. 20) but gives neither their data nor the values
#: of Figs. 21-22: tripart's meshes stand in for them, so the comparison is qualitative
_STAND_IN = (
    "The paper gives no data of its meshes and no values of Figs. 21-22, so the comparison "
    "with the paper is qualitative: [the verdicts](#verdicts) say which of its claims hold "
    "here."
)
_INTROS = {
    "delaunay": (
        "tripart's good-quality mesh, standing in for the paper's Delaunay mesh (Fig. 20(a), "
        "Fig. 21(a)), which is not published: a 40-gon inscribed in the unit circle meshed "
        "by Shewchuk's Triangle (switches `pq30a0.004` of `scripts/make_study_meshes.py`: "
        "every angle at least 30°, every area at most 0.004), shipped as "
        "`tripart/data/delaunay.npz`. " + _STAND_IN
    ),
    "pentagon": (
        "tripart's poor-quality mesh, standing in for the paper's pentagonal mesh (Fig. "
        "20(b), Figs. 21(b) and 22), which is not published: a regular pentagon whose three "
        "sides away from one vertex are cut into equal parts, every boundary point "
        "joined to that vertex (a fan of thin triangles, `tripart.examples.pentagon`). "
        + _STAND_IN
    ),
    "stretched": (
        f"tripart's extension: the Delaunay mesh stretched {STRETCH:g} times along x, so that "
        "its triangles are flat and 7T-LE and 7T-D part."
    ),
}


def _build(doc: Document, out: Path, settings: PaperSettings, done) -> dict:
    """Run every section into ``out``; returns the JSON data."""
    data: dict = {"reference": report_paper.CITATION, "settings": settings.as_dict(),
                  "gallery": {}, "chains": [], "sweeps": {}}  # fmt: skip
    report_paper.introduction(doc)
    tables = side_by_side()
    report_paper.tables_section(doc, tables, data)
    done("tables")
    report_shapes.gallery(doc, out, data["gallery"])
    done("gallery")
    report_claims.figures_section(doc, out, DEFAULT_TRIANGLES, data)
    done("figures")
    report_shapes.chains(doc, out, settings, data["chains"])
    done("chains")
    sweeps = report_shapes.sweeps(doc, out, settings, data["sweeps"])
    done("sweeps")
    data["regions"] = report_shapes.regions_section(doc, out, settings)
    done("regions")
    meshes = {"delaunay": example("delaunay"), "pentagon": example("pentagon"),
              "stretched": stretched_delaunay()}  # fmt: skip
    report_claims.claims_section(doc, out, settings, sweeps,
                                 {k: m.xyz[:, :, :2] for k, m in meshes.items()}, data)  # fmt: skip
    done("claims")
    report_paper.slips_section(doc, tables, exact_areas(), data)
    doc.h2("The refinement study (Figs. 20-22)", "study")
    doc.p(
        f"Each conforming global scheme applied {settings.levels} times to each study mesh; "
        "per level the number of triangles, mean and minimum eta, minimum angle and the "
        "share of the area in the paper's classes A (eta > 0.6), B (0.3 < eta <= 0.6) and "
        "C (eta <= 0.3) (Section 4.2). The paper compares 4T-LE, 7T-LE and 7T-D; the other "
        "schemes are tripart's extension."
    )
    data["study"] = {}
    results = {}
    for name in STUDY_MESHES:
        results[name] = report_shapes.study(doc, out, settings, name, meshes[name],
                                            _INTROS[name], data["study"])  # fmt: skip
        done(name)
    report_complexity.cost_section(doc, out, meshes["stretched"], "the stretched Delaunay mesh",
                                   settings, data)  # fmt: skip
    done("cost")
    report_fem.fem_section(doc, out, settings, data)
    done("fem")
    items = report_verdicts.shape_claims(tables, sweeps, DEFAULT_TRIANGLES, data["regions"],
                                         data["claims"]["thirty_degrees"])  # fmt: skip
    items += report_verdicts.study_claims(results, data["cost"])
    report_verdicts.verdicts_section(doc, items, data)
    return data


def write_paper(
    outdir: str | os.PathLike,
    settings: PaperSettings | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Run the whole analysis and write the report into ``outdir``; returns the files.

    ``progress(step)`` is called after each step of :func:`paper_steps`. On any
    failure nothing of this run is left behind (see the module docs).
    """
    settings = settings or PaperSettings()
    out = Path(outdir)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    stage = out / ".paper-unused"
    try:
        stage = Path(tempfile.mkdtemp(prefix=".paper-", dir=out))
        with draft_figures(settings.draft):
            names = _write_all(stage, settings, progress or (lambda step: None))
        old = _previous_files(out)
        for name in names:
            os.replace(stage / name, out / name)
        for name in sorted(old - set(names)):
            with contextlib.suppress(FileNotFoundError):
                (out / name).unlink()
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    shutil.rmtree(stage, ignore_errors=True)
    return [out / n for n in names]


def _previous_files(out: Path) -> set[str]:
    """Plain file names the last report in ``out`` wrote (from its ``report.json``)."""
    try:
        files = json.loads((out / "report.json").read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    return {f for f in files if isinstance(f, str) and f == Path(f).name and f}


def _write_all(stage: Path, settings: PaperSettings, done) -> list[str]:
    start = time.perf_counter()
    doc = Document("The seven-triangle longest-edge partition: the paper, reproduced by tripart")
    intro = doc.placeholder()
    doc.contents()
    data = _build(doc, stage, settings, done)
    data["seconds"] = time.perf_counter() - start
    files = sorted(p.name for p in stage.iterdir() if p.is_file())
    names = ["report.md", "report.html", "report.json", *files]
    data["files"] = names
    data_files = [f for f in files if f.endswith((".csv", ".json"))]
    doc.h2("Data files", "data")
    doc.p(
        "The numbers of this report, as data: `report.json` holds every section's numbers, "
        "and the CSV and JSON files below hold the tables. They are written beside "
        "`report.html` and `report.md` in the same folder, and the links below are relative "
        "to it: copy the whole folder to keep them working (the figures are embedded in "
        "the HTML page, the data files are not)."
    )
    doc.links([(f, f) for f in ["report.json", *data_files]])
    doc.fill(
        intro,
        f"Reproduces {report_paper.CITATION}. "
        f"Generated by tripart {__version__} in {data['seconds']:.0f} s: the paper's Tables "
        f"1-2, chains of {len(settings.triangles)} triangles, sweeps on a "
        f"{settings.resolution} x {settings.resolution} grid, {settings.samples:,} "
        f"Monte-Carlo samples, {settings.levels} refinement levels, finite elements up to "
        f"{settings.fem_max_dofs:,} degrees of freedom. Rerun with `tripart paper -o DIR`."
        + (" The figures are drafts (`--draft`): low resolution, not laid out."
           if settings.draft else ""),
    )
    write_text_atomic(stage / "report.json", json.dumps(data, indent=2, default=_json_default))
    write_text_atomic(stage / "report.md", doc.markdown())
    write_text_atomic(stage / "report.html", doc.html(embed=stage))
    for name in ("report.md", "report.html"):
        text = (stage / name).read_text(encoding="utf-8")
        missing = [f for f in referenced_files(text) if not (stage / f).is_file()]
        if missing:
            raise RuntimeError(f"{name} refers to missing files: {', '.join(missing)}")
    done("report")
    return names


def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
