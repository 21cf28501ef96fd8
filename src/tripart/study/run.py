"""The refinement study (:doc:`/design/quality`): quality level after level, scheme by scheme.

Starting from one mesh, each global scheme is applied level after level; for
every level the number of triangles, mean and minimum ``eta``, minimum angle
and the area share of the quality classes A, B, C are recorded (the same
numbers :func:`tripart.quality.summary` reports on the refined mesh). A level
whose predicted size exceeds the budget is not computed: the study stops that
scheme there and says so in its notes.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from ..core.checks import check_count
from ..core.mesh import TriMesh
from ..partitions import CONFORMING, Scheme, get_scheme
from ..analysis.quality import Summary, eta, summary
from ..refinement.uniform import predicted_triangles, refine_once

#: default size budget: no level with more triangles than this is computed
DEFAULT_MAX_TRIANGLES = 2_000_000


@dataclass(frozen=True)
class StudyResult:
    """Per scheme, the quality summary of levels ``0 .. L`` (fewer if the budget stopped it).

    ``finest_eta`` holds, per scheme, the ``eta`` of every triangle of the finest
    level computed (for histograms; the meshes themselves are not kept);
    ``notes`` says where and why a scheme stopped early.
    """

    mesh_name: str
    initial: TriMesh
    levels: dict[str, list[Summary]]
    finest_eta: dict[str, np.ndarray]
    notes: list[str] = field(default_factory=list)

    def finest(self, scheme: str) -> tuple[int, Summary]:
        """The finest level computed for ``scheme`` and its summary."""
        rows = self.levels[scheme]
        return len(rows) - 1, rows[-1]

    def as_dict(self) -> dict:
        """The JSON layout: ``mesh``, ``schemes -> {scheme: [{level, triangles, ...}]}``, notes."""
        return {
            "mesh": self.mesh_name,
            "schemes": {
                s: [{"level": i, **row.as_dict()} for i, row in enumerate(rows)]
                for s, rows in self.levels.items()
            },
            "notes": list(self.notes),
        }

    def rows(self) -> list[dict]:
        """Flat rows, one per scheme and level, for tables and CSV."""
        out = []
        for s, rows in self.levels.items():
            for i, r in enumerate(rows):
                out.append(
                    {
                        "scheme": s,
                        "level": i,
                        "triangles": r.triangles,
                        "mean_eta": r.mean_eta,
                        "min_eta": r.min_eta,
                        "min_angle": r.min_angle,
                        "max_angle": r.max_angle,
                        "class_A": r.class_area["A"],
                        "class_B": r.class_area["B"],
                        "class_C": r.class_area["C"],
                    }
                )
        return out

    def to_csv(self) -> str:
        """The rows as CSV text (a header line, floats to 6 significant digits)."""
        return csv_text(self.rows())

    def format_table(self) -> str:
        """A readable table: scheme, level, triangles, eta, angles, class shares."""
        head = (
            f"{'scheme':<15}{'level':>6}{'triangles':>11}{'mean eta':>10}{'min eta':>9}"
            f"{'min angle':>11}{'A %':>7}{'B %':>7}{'C %':>7}"
        )
        lines = [f"mesh: {self.mesh_name}", head, "-" * len(head)]
        for r in self.rows():
            lines.append(
                f"{r['scheme']:<15}{r['level']:>6}{r['triangles']:>11}{r['mean_eta']:>10.4f}"
                f"{r['min_eta']:>9.4f}{r['min_angle']:>11.3f}{100 * r['class_A']:>7.1f}"
                f"{100 * r['class_B']:>7.1f}{100 * r['class_C']:>7.1f}"
            )
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def csv_text(rows: list[dict]) -> str:
    """Rows (dicts with the same keys, at least one) as CSV text: a header line, floats to 6
    significant digits."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def run_study(
    mesh: TriMesh,
    schemes: Iterable[str | Scheme] | None = None,
    levels: int = 3,
    *,
    mesh_name: str = "mesh",
    max_triangles: int = DEFAULT_MAX_TRIANGLES,
    progress: Callable[[str, int], None] | None = None,
) -> StudyResult:
    """Apply each conforming scheme ``levels`` times to ``mesh`` and summarise every level.

    ``schemes`` defaults to every conforming global scheme (:data:`tripart.CONFORMING`);
    an unknown or non-conforming one raises ``ValueError`` with the reason, before
    any work. A level whose predicted size exceeds ``max_triangles`` is not computed:
    that scheme stops there, with a note. ``progress(scheme, level)`` is called once
    for each of the ``len(schemes) * levels`` steps, computed or skipped, so a
    progress bar of that many steps ends full.
    """
    resolved = [get_scheme(n, dim=2) for n in (CONFORMING if schemes is None else schemes)]
    names = [s.name for s in resolved]
    if not names:
        raise ValueError("no schemes given")
    if len(set(names)) != len(names):
        raise ValueError(f"schemes repeated: {', '.join(names)}")
    for s in resolved:
        if not s.conforming:
            raise ValueError(f"scheme {s.name!r} cannot refine a mesh conformingly: {s.refusal}")
    levels = check_count(levels, "levels", 0)
    max_triangles = check_count(max_triangles, "max_triangles", 1)
    base = summary(mesh)
    base_eta = eta(mesh.xyz)
    table: dict[str, list[Summary]] = {}
    finest: dict[str, np.ndarray] = {}
    notes: list[str] = []
    for s in resolved:
        name = s.name
        current, rows, current_eta = mesh, [base], base_eta
        for level in range(1, int(levels) + 1):
            size = predicted_triangles(current, s, 1)
            if size > max_triangles:
                notes.append(
                    f"{name}: stopped before level {level}: it would have up to {size:,} "
                    f"triangles, over the budget of {max_triangles:,}"
                )
                if progress is not None:
                    for skipped in range(level, int(levels) + 1):
                        progress(name, skipped)
                break
            current = refine_once(current, s).mesh
            current_eta = eta(current.xyz)
            rows.append(summary(current))
            if progress is not None:
                progress(name, level)
        table[name] = rows
        finest[name] = current_eta
        del current
    return StudyResult(mesh_name, mesh, table, finest, notes)
