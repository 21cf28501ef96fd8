"""The paper's cost claim, measured: time per output triangle of 7T-LE and 7T-D.

The paper (Section 4.2) calls 7T-LE linear in N and 7T-D O(N log N). tripart builds
7T-D from 7T-LE's table by Lawson flips among the triangulations of each triangle's
nine points (:mod:`tripart.partitions.delaunay7`). :func:`measure` times one level of
each scheme on the same input meshes (one mesh refined 0, 1, ... times by 7T-LE), in
rounds, and the flip pass alone, and counts the flips (counts do not vary from run to
run, times do). :func:`trend` turns the times into a conclusion by a stated rule:
the slope of log(time per triangle) against log N, set against the slope that
N log N would give over the same N.
"""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .document import Document
from ..core.mesh import TriMesh
from ..partitions import get_scheme
from ..partitions.registry import _D7
from ..refinement.labelling import label
from ..refinement.uniform import refine_once

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: the schemes timed, and the flip pass of 7T-D alone
SCHEMES = ("7t-le", "7t-d")
FLIPS = "7t-d flip pass"
#: the flip pass timed on the calling thread's clock alone (numpy's BLAS may use others)
THREAD = "flip pass, this thread"
SERIES = (*SCHEMES, FLIPS, THREAD)
#: the slope is fitted over the largest sizes, where fixed costs per call weigh least
FIT_LEVELS = 3
#: each timing is the least of repeated calls that add up to this many seconds
MIN_TOTAL = 0.02
#: a trend is settled when at least this share of the rounds' slopes falls in its class
AGREE = 2 / 3
#: the classes of a slope s, against the slope r that N log N would give
CLASSES = {
    "falls": "falls as N grows",
    "flat": "stays flat",
    "log": "grows about as log N would make it grow",
    "faster": "grows faster than log N would make it grow",
    "unsettled": "is not settled by this run",
}
#: what each class says of the cost
MEANING = {
    "falls": "no sign of more than linear cost (as fixed costs per call would make it)",
    "flat": "linear in practice",
    "log": "consistent with N log N over these sizes",
    "faster": "more than N log N over these sizes",
    "unsettled": "the rounds' slopes fall in different classes",
}


def inputs(mesh: TriMesh, levels: int) -> list[TriMesh]:
    """``mesh`` refined 0, 1, ..., ``levels - 1`` times by 7T-LE: the inputs per level."""
    out = [mesh]
    for _ in range(levels - 1):
        out.append(refine_once(out[-1], get_scheme("7t-le", dim=2), workers=1).mesh)
    return out


def best(fn: Callable[[], object], clock: Callable[[], float], total: float = MIN_TOTAL) -> float:
    """The least of ``clock`` seconds over calls of ``fn``, repeated until they add up to
    ``total`` (once at least): the estimate least disturbed by other work."""
    times: list[float] = []
    while not times or sum(times) < total:
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return min(times)


def measure(
    mesh: TriMesh,
    levels: int,
    rounds: int,
    clock: Callable[[], float] = time.process_time,
    thread_clock: Callable[[], float] = time.thread_time,
    min_total: float = MIN_TOTAL,
) -> dict:
    """Seconds of ``clock`` per call, ``(rounds, levels)`` per scheme, with the counts.

    Level k refines input k-1 (:func:`inputs`) once, on one worker thread, timed by
    :func:`best` (calls adding up to ``min_total`` seconds); the schemes alternate their order from round to round. ``"flips"`` holds, per
    level, the triangles flipped in each Lawson sweep.
    """
    ins = inputs(mesh, levels)
    sq = [np.asarray(label(m, workers=1).sq) for m in ins]
    times = {s: np.zeros((rounds, levels)) for s in SERIES}
    for s in SCHEMES:  # warm up: the first call of a scheme pays one-time costs
        refine_once(ins[0], get_scheme(s, dim=2), workers=1)
    for r in range(rounds):
        for k, m in enumerate(ins):
            for s in SCHEMES if r % 2 == 0 else SCHEMES[::-1]:
                call = partial(refine_once, m, get_scheme(s, dim=2), workers=1)
                times[s][r, k] = best(call, clock, min_total)
            times[FLIPS][r, k] = best(partial(_D7.select, sq[k]), clock, min_total)
            times[THREAD][r, k] = best(partial(_D7.select, sq[k]), thread_clock, min_total)
    flips = []
    for x in sq:
        sweeps: list[int] = []
        _D7.select(x, flips=sweeps)
        flips.append(sweeps)
    n = np.array([7 * m.n_triangles for m in ins])
    return {"inputs": [m.n_triangles for m in ins], "triangles": n.tolist(), "rounds": rounds,
            "seconds": {s: t.tolist() for s, t in times.items()}, "flips": flips}  # fmt: skip


def fitted_slope(n, y) -> float:
    """Least-squares slope of log ``y`` against log ``n``."""
    return float(np.polyfit(np.log(np.asarray(n, float)), np.log(np.asarray(y, float)), 1)[0])


def log_n_slope(n) -> float:
    """The slope :func:`fitted_slope` gives for a time per triangle proportional to log N."""
    return fitted_slope(n, np.log(np.asarray(n, float)))


def classify(s: float, r: float) -> str:
    """``"falls"`` below -r/2, ``"flat"`` to r/2, ``"log"`` to 3r/2, else ``"faster"``:
    the nearest of the slopes 0 (linear cost) and r (N log N), or beyond them."""
    return "falls" if s < -r / 2 else "flat" if s <= r / 2 else "log" if s <= 1.5 * r else \
        "faster"  # fmt: skip


def trend(n, per_triangle) -> dict:
    """The rule: ``per_triangle`` is ``(rounds, levels)``; fit over the last
    :data:`FIT_LEVELS` levels. The slope of the rounds' medians is classified
    (:func:`classify`); the class stands when at least :data:`AGREE` of the rounds'
    own slopes fall in it, else the trend is ``"unsettled"``."""
    n = np.asarray(n, float)[-FIT_LEVELS:]
    y = np.asarray(per_triangle, float)[:, -FIT_LEVELS:]
    r = log_n_slope(n)
    slope = fitted_slope(n, np.median(y, axis=0))
    rounds = [fitted_slope(n, row) for row in y]
    cls = classify(slope, r)
    agree = sum(classify(s, r) == cls for s in rounds) / len(rounds)
    return {"slope": slope, "round_slopes": rounds, "log_n_slope": r,
            "class": cls if agree >= AGREE else "unsettled", "agree": agree}  # fmt: skip


def summary(m: dict) -> dict:
    """Per scheme: median and range of the time per triangle, and its :func:`trend`."""
    n = np.array(m["triangles"], float)
    out = {}
    for s, t in m["seconds"].items():
        per = np.asarray(t) / n
        out[s] = {"median": np.median(per, axis=0).tolist(), "min": per.min(axis=0).tolist(),
                  "max": per.max(axis=0).tolist(), "trend": trend(n, per)}  # fmt: skip
    ratio = np.asarray(m["seconds"]["7t-d"]) / np.asarray(m["seconds"]["7t-le"])
    out["ratio"] = {"median": np.median(ratio, axis=0).tolist(),
                    "min": ratio.min(axis=0).tolist(), "max": ratio.max(axis=0).tolist()}
    return out


def verdict(s: dict) -> tuple[str, str]:
    """The verdict on the paper's claim from :func:`summary`, and why."""
    le, d = s["7t-le"]["trend"]["class"], s["7t-d"]["trend"]["class"]
    cheaper = min(s["ratio"]["median"]) > 1
    linear = ("falls", "flat")
    if "unsettled" in (le, d):
        return "not checked", "the rounds do not settle the trend"
    if le in linear and d == "log" and cheaper:
        return "holds", "7T-LE is linear and cheaper, 7T-D grows about as N log N"
    if le in linear and d in linear and cheaper:
        return "holds in part", ("7T-LE is linear and cheaper than 7T-D at every level, but "
                                 "tripart's 7T-D (local flips) is linear too: its time per "
                                 "triangle " + CLASSES[d])  # fmt: skip
    return "does not hold", (f"7T-LE's time per triangle {CLASSES[le]}, 7T-D's {CLASSES[d]}; "
                             f"7T-D takes {min(s['ratio']['median']):.2f} to "
                             f"{max(s['ratio']['median']):.2f} times 7T-LE's time")


def _plot(m: dict, s: dict) -> Figure:
    from matplotlib.ticker import FuncFormatter

    from ..analysis.plot import new_figure

    fig = new_figure((7.5, 4.6))
    ax = fig.add_subplot()
    n = np.array(m["triangles"], float)
    for name, marker in zip(SERIES, ("o", "s", "^", "v"), strict=True):
        v = s[name]
        med = 1e6 * np.array(v["median"])
        err = [med - 1e6 * np.array(v["min"]), 1e6 * np.array(v["max"]) - med]
        ax.errorbar(n, med, yerr=err, marker=marker, mfc="none", capsize=3, lw=1.3,
                    label=f"{name}: slope {v['trend']['slope']:+.3f}")  # fmt: skip
    ref = 1e6 * s["7t-d"]["median"][0] * np.log(n) / np.log(n[0])
    ax.plot(n, ref, "k:", lw=1, label="proportional to log N (through 7t-d's first point)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
    # of the minor ticks only 2 and 5 times a power of ten are labelled
    ax.yaxis.set_minor_formatter(FuncFormatter(
        lambda y, _: f"{y:g}" if y > 0 and round(y / 10 ** np.floor(np.log10(y))) in (2, 5)
        else ""))  # fmt: skip
    ax.set_xlabel("output triangles N")
    ax.set_ylabel("CPU time per output triangle (µs)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("One level of refinement: median and range over the rounds", fontsize=10)
    return fig


def micro_range(v: dict, k: int) -> str:
    """Level ``k`` of a :func:`summary` entry in microseconds: ``median [min-max]``."""
    return f"{1e6 * v['median'][k]:.3f} [{1e6 * v['min'][k]:.3f}-{1e6 * v['max'][k]:.3f}]"


def plain_range(v: dict, k: int) -> str:
    """Level ``k`` of a ratio of :func:`summary`: ``median [min-max]``."""
    return f"{v['median'][k]:.2f} [{v['min'][k]:.2f}-{v['max'][k]:.2f}]"


def cost_section(doc: Document, out: Path, mesh: TriMesh, name: str, settings,
                 data: dict) -> None:  # fmt: skip
    """Time 7T-LE and 7T-D per level and state what the numbers support."""
    from ..analysis.plot import save_figure
    from ..study.report import REPORT_DPI

    m = measure(mesh, settings.complexity_levels, settings.complexity_rounds)
    s = summary(m)
    v, why = verdict(s)
    n = m["triangles"]
    doc.h2("The cost of 7T-LE and 7T-D (Section 4.2), measured", "cost")
    doc.p(
        "The paper calls 7T-LE linear in the number of triangles N and 7T-D O(N log N) "
        "(Section 4.2, quoting its ref. [10] for Delaunay triangulation). tripart builds "
        "7T-D from 7T-LE's table by Lawson flips among the triangulations of each "
        "triangle's nine points, all triangles at once. Measured here: one level of each "
        f"scheme on the same inputs, {name} refined 0 to {len(n) - 1} times by 7T-LE "
        f"({', '.join(f'{x:,}' for x in m['inputs'])} triangles in, "
        f"{', '.join(f'{x:,}' for x in n)} out), and the flip pass alone. Times are CPU "
        f"seconds of this process (`time.process_time`), one worker thread, each the "
        f"least of calls repeated until they add up to {MIN_TOTAL:g} s, {m['rounds']} "
        "rounds with the schemes' order alternating, on "
        f"{platform.machine() or 'an unknown machine'} ({os.cpu_count()} cores, "
        f"{platform.system()}), in this run: they vary from run to run and with the "
        "machine's load, so the numbers below are this run's, not constants."
    )
    doc.figure("cost.png",
               "CPU time per output triangle against N (log axes), median and range over "
               f"{m['rounds']} rounds; the dotted line is a time per triangle proportional to "
               "log N (a cost of N log N) through 7T-D's first point.")  # fmt: skip
    save_figure(_plot(m, s), out / "cost.png", dpi=REPORT_DPI)
    doc.table(["N", *(f"{x} (µs per triangle)" for x in SERIES),
               "7t-d / 7t-le", "flips per input triangle, per sweep"],
              [[f"{x:,}", *(micro_range(s[k], i) for k in SERIES),
                plain_range(s["ratio"], i),
                ", ".join(f"{f / m['inputs'][i]:.3f}" for f in m["flips"][i])]
               for i, x in enumerate(n)])  # fmt: skip
    r = s["7t-le"]["trend"]["log_n_slope"]
    fit = f"{len(n[-FIT_LEVELS:])} largest sizes"
    doc.p(
        f"The rule (`tripart.paper.complexity.trend`): over the {fit}, the slope of log "
        "(median time per triangle) against log N, set against the slope a cost "
        f"proportional to N log N would give over the same N ({r:.3f}): below {-r / 2:.3f} "
        f"the time per triangle falls, up to {r / 2:.3f} it is flat, up to {1.5 * r:.3f} "
        f"it grows as log N, beyond that faster; the class stands when at least "
        f"{AGREE:.0%} of the rounds' own slopes fall in it. "
        + " ".join(f"{k}: slope {s[k]['trend']['slope']:+.3f} (rounds "
                   f"{min(s[k]['trend']['round_slopes']):+.3f} to "
                   f"{max(s[k]['trend']['round_slopes']):+.3f}); its time per triangle "
                   f"{CLASSES[s[k]['trend']['class']]}: {MEANING[s[k]['trend']['class']]}."
                   for k in SERIES)
    )
    ratio = np.array(s[FLIPS]["median"]) / np.array(s[THREAD]["median"])
    shared = [i for i, x in enumerate(ratio) if x > 1.5]
    if shared:
        doc.p(
            "The flip pass's CPU time counted over the whole process is "
            + ", ".join(f"{ratio[i]:.1f}" for i in shared) + " times its calling thread's "
            f"at N = {', '.join(f'{n[i]:,}' for i in shared)}: other threads of the "
            "process worked or waited during it (numpy's BLAS library may run the "
            "incircle tests' matrix products on several threads above some size). The "
            "calling thread's time is the pass's own work; the process's time is what it "
            "costs the machine."
        )
    per = [sum(f) / i for f, i in zip(m["flips"], m["inputs"], strict=True)]
    sweeps = [sum(x > 0 for x in f) for f in m["flips"]]
    bounded = bool(np.all(np.diff(per) <= 0)) and len(set(sweeps)) == 1
    doc.p(
        f"The flip pass makes {', '.join(map(str, sweeps))} sweeps that flip (per level), "
        "and flips " + ", ".join(f"{x:.3f}" for x in per) + " times per input triangle: "
        + ("the same number of sweeps at every level and no more flips per triangle as N "
           "grows: the flips are a bounded amount of work per triangle, whatever the "
           "timings show (each sweep also sorts the triangles' states, `np.unique`, "
           "the one step of the pass that is not linear in N). " if bounded else
           "the flips per triangle are not seen to stay bounded over these levels. ")
        + "The O(N log N) of the paper is the cost of a Delaunay triangulation of a point "
        "set; 7T-D as tripart builds it is a choice made per triangle. Verdict on the "
        f"claim: **{v}** ({why})."
    )
    data["cost"] = {**m, "summary": s, "verdict": v, "why": why,
                    "machine": {"machine": platform.machine(), "system": platform.system(),
                                "cpus": os.cpu_count()}}  # fmt: skip
