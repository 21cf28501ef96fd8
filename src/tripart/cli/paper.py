"""``tripart paper``: the whole analysis as one report (Markdown, HTML, CSV, JSON, PNG)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..paper.report import PaperSettings, paper_steps, parse_triangle, write_paper
from ._common import DEFAULT_MAX_TRIANGLES, check_folder, positive_int, whole_number
from ._progress import Phases
from .study import budget

#: (resolution, samples, levels) by default and with --quick
DEFAULTS = (300, 1_000_000, 3)
QUICK = (60, 20_000, 2)
#: what --quick also lowers: the grids of the grid-dependence table, the FE dofs cap
QUICK_EXTRA = {"grid_resolutions": (30, 60, 120), "fem_max_dofs": 5_000,
               "complexity_levels": 2, "complexity_rounds": 3}  # fmt: skip

DESCRIPTION = f"""\
Reproduce the paper (Marquez, Moreno-Gonzalez, Plaza, Suarez, FEAD 44 (2008)
748-758) and write a report into DIR: report.md, a self-contained report.html
(figures embedded), report.json, the figures as PNG files and the data as CSV
and JSON. Sections: the paper's Tables 1-2 side by side with the computed
rows and their rounding ranges; every partition; the paper's figures redrawn;
chains of dissimilar triangles; the sweeps over the geometric diagram; the
regions R_R and R_N; the paper's claims qualified and its slips flagged; the
refinement study on three meshes; the cost of 7T-LE and 7T-D per triangle,
measured; P1 finite-element errors per scheme. Every number is computed in the
run or quoted from the paper with its location.
A rerun removes the files of the last run that it no longer writes.
On stderr: one line per step with its seconds as it ends, and on a terminal
a bar that shows the seconds of the running step.

Defaults: --resolution {DEFAULTS[0]}, --samples {DEFAULTS[1]}, --levels {DEFAULTS[2]}
(about one minute on 2 cores); --quick: {QUICK[0]}, {QUICK[1]}, {QUICK[2]}, and
smaller grid-dependence, cost and finite-element runs.
Default chain triangles: the paper's four test triangles.
"""


def triangle_type(text: str):
    """argparse type of ``--triangle G,B,A``."""
    try:
        return parse_triangle(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "paper", help="run the whole analysis and write a report (Markdown + HTML)",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="folder for the report")
    p.add_argument(
        "--triangle", type=triangle_type, action="append", metavar="G,B,A",
        help="a chain triangle by its three angles in degrees, e.g. 120,40,20; repeat it for "
        "more; replaces the default triangles",
    )  # fmt: skip
    p.add_argument(
        "--resolution", type=positive_int, metavar="N",
        help="sweep grid cells per axis (and of the regions map)",
    )  # fmt: skip
    p.add_argument("--samples", type=positive_int, metavar="N", help="Monte-Carlo samples")
    p.add_argument("--levels", type=whole_number, metavar="L", help="levels of the study")
    p.add_argument(
        "--quick", action="store_true", help="smaller settings, for a quicker first look"
    )
    p.add_argument(
        "--draft", action="store_true",
        help="figures as drafts (low resolution, not laid out), for a quicker check; the "
        "numbers are the same",
    )  # fmt: skip
    p.add_argument("--seed", type=whole_number, default=0, help="Monte-Carlo seed (default 0)")
    p.add_argument(
        "--max-triangles", type=positive_int, default=DEFAULT_MAX_TRIANGLES, metavar="N",
        help="size budget of the study: no level above N triangles (default: %(default)s)",
    )  # fmt: skip
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (keys: html, markdown, files) instead")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_folder(args.output)
    resolution, samples, levels = QUICK if args.quick else DEFAULTS
    kwargs: dict[str, Any] = dict(QUICK_EXTRA) if args.quick else {}
    if args.triangle:
        kwargs["triangles"] = tuple(args.triangle)
    settings = PaperSettings(
        resolution=args.resolution or resolution,
        samples=args.samples or samples,
        levels=levels if args.levels is None else args.levels,
        seed=args.seed,
        max_triangles=budget(args.max_triangles, 2),
        draft=args.draft,
        **kwargs,
    )
    steps = paper_steps(settings)
    phases = Phases("paper", total=len(steps), quiet=getattr(args, "quiet", False))
    running = iter(steps)

    def step(name: str) -> None:  # called as each step ends: end its phase, begin the next
        phases.end(f"step {len(phases.times) + 1}/{len(steps)}")
        following = next(running, None)
        if following is not None:
            phases.start(following)

    try:
        phases.start(next(running))
        files = write_paper(args.output, settings, progress=step)
    finally:
        phases.close()
    html, md = files[1], files[0]
    if args.json:
        print(json.dumps({"html": str(html), "markdown": str(md), "files": list(map(str, files))}))
        return 0
    print(f"wrote: {html} and {md}, with {len(files) - 2} figures and data files beside them")
    return 0
