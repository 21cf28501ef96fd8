"""Every qualitative claim of the paper, with the verdict this run's numbers give.

Each check returns ``{"claim", "where", "verdict", "evidence"}``: the claim in
tripart's words with its location in the paper, one of :data:`VERDICTS`, and the
computed numbers the verdict rests on. Nothing here is asserted: a verdict is
read off the chains, sweeps, closures and study levels of the run.
"""

from __future__ import annotations

import numpy as np

from . import constructions as pc
from .document import Document
from ..analysis.shapes import MAPS, apex, closure, triangle
from ..analysis.shapes.apex import max_angle, min_angle
from ..analysis.shapes.classes import same_class
from ..core.geometry import angles
from ..partitions import partition
from .tables import PRINTED_AREAS
from ..study.report import _pct

VERDICTS = ("holds", "holds in part", "does not hold", "not checked")
#: the closure of a test triangle is searched up to this many classes
CAP = 2000
#: the share of the cases where the paper says 7T-LE is better (Section 3.2)
PRINTED = float(PRINTED_AREAS["share"])


#: the parts of a terminal chain compared for the "last triangles" claim
KIND = {"last": "the last new row", "best": "the best class of the cycle",
        "worst": "the worst class of the cycle"}  # fmt: skip


def _v(claim: str, where: str, verdict: str, evidence: str) -> dict:
    assert verdict in VERDICTS
    return {"claim": claim, "where": where, "verdict": verdict, "evidence": evidence}


def _min(sb) -> np.ndarray:
    """Smallest angle of each distinct row of a side-by-side table (degrees)."""
    return np.asarray(sb.computed, float)[: sb.distinct, 2]


def row_wise(tables) -> dict:
    """Section 4.1: row n of 7T-LE against row n of 4T-LE (smallest angle), rows 1 on,
    while both chains still give new classes; the rows where 4T-LE's is larger."""
    by = {(sb.test, sb.scheme): sb for sb in tables}
    rows, fails = 0, []
    for test in sorted({t for t, _ in by}):
        m4, m7 = _min(by[test, "4t-le"]), _min(by[test, "7t-le"])
        for n in range(1, min(len(m4), len(m7))):
            rows += 1
            if m4[n] > m7[n]:
                fails.append({"test": test, "row": n, "4t-le": float(m4[n]),
                              "7t-le": float(m7[n])})  # fmt: skip
    return {"rows": rows, "fails": fails}


def last_triangles(tables, tests=(2, 3)) -> list[dict]:
    """Section 4.1: for each test, the smallest angle of the last new row, and of the best
    and the worst class of the terminal cycle, under 4T-LE and 7T-LE."""
    by = {(sb.test, sb.scheme): sb for sb in tables}
    out = []
    for test in tests:
        row = {"test": test}
        for s in ("4t-le", "7t-le"):
            sb = by[test, s]
            m = _min(sb)
            cyc = m[sb.cycle_start :]
            row[s] = {"last": float(m[-1]), "best": float(cyc.max()), "worst": float(cyc.min())}
        out.append(row)
    return out


def half_angle(triangles) -> list[dict]:
    """Introduction and Section 2.1: 4T-LE never makes an angle below half the smallest
    angle of t0; the smallest angle over the class closure of each triangle."""
    out = []
    for label, p in triangles:
        c = closure(p, "4t-le", cap=CAP)
        a0 = float(min_angle(np.asarray(p, float)))
        out.append({"label": label, "alpha0": a0, "closure_min": float(c.angles_deg[:, 2].min()),
                    "classes": c.size, "complete": c.complete})  # fmt: skip
    return out


def _fmt_rows(fails: list[dict]) -> str:
    return "; ".join(f"test {f['test']} row {f['row']} ({f['4t-le']:.2f}° for 4T-LE against "
                     f"{f['7t-le']:.2f}° for 7T-LE)" for f in fails)  # fmt: skip


def shape_claims(tables, sweeps, triangles, regions: dict, thirty: dict) -> list[dict]:
    """The claims of Sections 1-4.1 and 5 about single triangles."""
    out = []
    ab = sweeps["7t-le"].apexes
    a0 = min_angle(ab)
    for s, name, where in (("4t-le", "t1 (4T-LE's new class)", "Section 3"),
                           ("7t-le", "tn1 (7T-LE's new class)", "Section 1")):  # fmt: skip
        share = float(np.mean(min_angle(MAPS[s](ab)) > a0))
        out.append(_v(f"{name} is in general better shaped than t0", where,
                      "holds" if share > 0.5 else "does not hold",
                      f"its smallest angle is larger than t0's at {_pct(share)} of the "
                      f"{len(ab):,} apexes of the sweep grid"))  # fmt: skip
    kids = apex(partition("7t-le", triangle(ab)).reshape(-1, 3, 2)).reshape(len(ab), -1, 2)
    like_t0 = same_class(kids, ab[:, None, :]).sum(axis=1)
    like_t1 = same_class(kids, MAPS["4t-le"](ab)[:, None, :]).sum(axis=1)
    share = float(np.mean((like_t0 == 3) & (like_t1 == 2)))
    out.append(_v("7T-LE makes three children similar to t0 and two similar to 4T-LE's t1",
                  "Section 3", "holds" if share == 1 else "holds in part" if share
                  else "does not hold",
                  f"7T-LE's children against t0 and 4T-LE's t1 (read off the 4T-LE table): "
                  f"exactly 3 and 2 at {_pct(share)} of the sweep's apexes"))  # fmt: skip
    acute = ab[max_angle(ab) < 90]
    better = {}
    for sim, le in (("4t-similar", "4t-le"), ("9t-similar", "7t-le")):
        worst = {n: angles(partition(n, triangle(acute))).min(axis=(-1, -2)) for n in (sim, le)}
        better[f"{sim} over {le}"] = (float(np.mean(worst[sim] > worst[le] + 1e-9)),
                                      float(np.mean(worst[sim] < worst[le] - 1e-9)))
    ok = all(lo == 0 for _, lo in better.values())
    out.append(_v("on acute triangles the self-similar partitions are better than the "
                  "longest-edge ones", "Section 3.2, Fig. 14",
                  "holds" if ok and all(hi > 0.5 for hi, _ in better.values())
                  else "holds in part" if ok else "does not hold",
                  f"smallest angle over the children, on the {len(acute):,} acute apexes of "
                  "the sweep: " + "; ".join(f"{k} larger at {_pct(hi)}, smaller at {_pct(lo)}"
                                            for k, (hi, lo) in better.items())))  # fmt: skip
    gens = [np.bincount(closure(p, "4t-le", cap=CAP).generation) for _, p in triangles]
    ok = all(g.max() <= 1 for g in gens)
    out.append(_v("each 4T-LE iteration makes at most one new dissimilar triangle (quoted "
                  "from its ref. [19])", "Section 2", "holds" if ok else "does not hold",
                  "new classes per generation of the 4T-LE class closure of each test "
                  "triangle: at most " + ", ".join(str(int(g.max())) for g in gens)))
    fig8 = pc.check_fig8(ab)
    out.append(_v("a triangle similar to tn1 comes from doubling t0's shortest edge, or from "
                  "the half of t0's longest-edge bisection that is acute at the midpoint",
                  "Section 3, Fig. 8", "holds" if min(fig8.values()) == 1 else "holds in part"
                  if max(fig8.values()) > 0 else "does not hold",
                  "share of the sweep's apexes where the construction gives 7T-LE's tn1 class: "
                  + ", ".join(f"{k} {_pct(v)}" for k, v in fig8.items())))  # fmt: skip
    d1 = pc.diagram1(triangles)
    rising = [d["alpha_rises"] and d["gamma_falls"] for d in d1]
    out.append(_v("iterated 4T-LE gives ever better triangles (smallest angle up, largest "
                  "down) until one is non-obtuse", "Section 2, Diagram 1",
                  "holds" if all(rising) else "holds in part" if any(rising) else "does not hold",
                  "along the 4T-LE chain of each test triangle up to its first non-obtuse "
                  "class: " + "; ".join(
                      f"test {i}: {d['steps']} steps, smallest angle "
                      f"{'rises' if d['alpha_rises'] else 'does not always rise'}, largest "
                      f"{'falls' if d['gamma_falls'] else 'does not always fall'}"
                      for i, d in enumerate(d1, start=1))))  # fmt: skip
    half = half_angle(triangles)
    bad = [h for h in half if h["closure_min"] < h["alpha0"] / 2 - 1e-9]
    out.append(_v("4T-LE never makes an angle below half the smallest angle of t0 (quoted "
                  "from its refs. [16, 17])", "Section 1", "does not hold" if bad else "holds",
                  "smallest angle over the 4T-LE class closure against half of t0's: "
                  + "; ".join(f"{h['closure_min']:.3f}° against {h['alpha0'] / 2:.3f}° "
                              f"({h['classes']} classes{'' if h['complete'] else ', capped'})"
                              for h in half) + " (tests 1 to 4)"))  # fmt: skip
    rn = 1 - regions["rr_fraction"]
    out.append(_v(f"7T-LE's new class has the larger smallest angle in {PRINTED:.0%} of the cases",
                  "Section 3.2",
                  "holds" if abs(rn - PRINTED) < 0.005 else "holds in part" if rn > 0.5
                  else "does not hold",
                  f"R_N is {_pct(rn)} of H (exact areas): 7T-LE's is larger "
                  + ("in most cases" if rn > 0.5 else "in few cases")
                  + f", not in {PRINTED:.0%} (see the slips)" * bool(abs(rn - PRINTED) >= 0.005)))
    rw = row_wise(tables)
    out.append(_v("row by row, 7T-LE's new triangles are better shaped than 4T-LE's",
                  "Section 4.1, Tables 1-2", "holds in part" if rw["fails"] else "holds",
                  f"larger smallest angle for 7T-LE at {rw['rows'] - len(rw['fails'])} of "
                  f"{rw['rows']} rows (row 1 on, while both chains give new classes)"
                  + (f"; not at {_fmt_rows(rw['fails'])}" if rw["fails"] else "")))  # fmt: skip
    last = last_triangles(tables)
    kinds = {k: all(r["4t-le"][k] > r["7t-le"][k] for r in last)
             for k in ("last", "best", "worst")}  # fmt: skip
    held = [k for k, ok in kinds.items() if ok]
    out.append(_v("in tests 2 and 3, 4T-LE's last (acute) triangles have a larger smallest "
                  "angle than 7T-LE's", "Section 4.1",
                  "holds" if len(held) == 3 else "holds in part" if held else "does not hold",
                  "smallest angle, 4T-LE against 7T-LE: "
                  + "; ".join(f"test {r['test']}: last new row {r['4t-le']['last']:.2f}° / "
                              f"{r['7t-le']['last']:.2f}°, best class of the cycle "
                              f"{r['4t-le']['best']:.2f}° / {r['7t-le']['best']:.2f}°, worst "
                              f"{r['4t-le']['worst']:.2f}° / {r['7t-le']['worst']:.2f}°"
                              for r in last)
                  + (f"; it holds only for {', '.join(KIND[k] for k in held)}"
                     if held and len(held) < 3 else "")))  # fmt: skip
    best = {s: sweeps[s].best_cycle_min_angle for s in ("4t-le", "7t-le")}
    spread = {s: (float(v.min()), float(v.max())) for s, v in best.items()}
    out.append(_v("the largest smallest angle of 7T-LE's last triangles hardly depends on t0; "
                  "4T-LE's does", "Section 4.1",
                  "holds" if np.ptp(best["7t-le"]) < np.ptp(best["4t-le"]) else "does not hold",
                  "best class of the terminal cycle over the sweep: "
                  + ", ".join(f"{s} {lo:.2f}°-{hi:.2f}°" for s, (lo, hi) in spread.items())))
    w7, w4 = sweeps["7t-le"].worst_cycle_min_angle, sweeps["4t-le"].worst_cycle_min_angle
    at = abs(thirty["class_apex"][0] - 0.25) < 1e-6
    out.append(_v("7T-LE's smallest angles in the terminal cycles have a lower bound of 30°, "
                  "independent of t0, reached at x = 1/4", "Sections 4.1, 5",
                  "holds" if w7.min() >= 30 - 1e-6 else "does not hold",
                  f"smallest over the sweep {w7.min():.4f}° (4T-LE: {w4.min():.4f}°), from a "
                  f"class with apex ({thirty['class_apex'][0]:.4f}, "
                  f"{thirty['class_apex'][1]:.4f})" + (", x = 1/4" if at else ", not x = 1/4")
                  + "; a grid shows it, it does not prove it"))
    out.append(_v("every triangle gives finitely many dissimilar triangles (Lemma 4)",
                  "Sections 3, 5", "holds",
                  f"every chain of the sweep ends: at most {sweeps['7t-le'].distinct.max()} "
                  f"(7T-LE) and {sweeps['4t-le'].distinct.max()} (4T-LE) classes on this grid, "
                  "but with no bound over all triangles (see the grid table)"))  # fmt: skip
    return out


def _eta(result, scheme: str) -> np.ndarray:
    return np.array([r.mean_eta for r in result.levels[scheme]])


def _area(result, scheme: str, k: str) -> np.ndarray:
    return np.array([r.class_area[k] for r in result.levels[scheme]])


def study_claims(results: dict, cost: dict) -> list[dict]:
    """The claims of Section 4.2 and 5 on the two study meshes, and the measured cost
    (``data["cost"]`` of :func:`tripart.paper.complexity.cost_section`)."""
    good, poor = results["delaunay"], results["pentagon"]
    out = []
    gap = float(np.abs(_eta(good, "7t-le") - _eta(good, "7t-d")).max())
    out.append(_v("7T-LE and 7T-D are equivalent on the good mesh", "Section 4.2, Fig. 21(a)",
                  "holds" if gap < 1e-12 else "does not hold",
                  f"largest difference of mean eta over the levels on tripart's good mesh: "
                  f"{gap:.1e}"))  # fmt: skip
    d = (_eta(poor, "7t-d") - _eta(poor, "7t-le"))[1:]
    lead = (_eta(poor, "7t-le") - _eta(poor, "4t-le"))[1:]
    ok = len(d) > 0 and bool(np.all(d >= 0) and np.all(d < lead))
    out.append(_v("on the poor mesh 7T-LE is a little worse than 7T-D", "Section 4.2, Fig. 21(b)",
                  "holds" if ok else "does not hold",
                  "7T-D minus 7T-LE mean eta per level: "
                  + ", ".join(f"{x:+.4f}" for x in d)
                  + " (7T-LE minus 4T-LE: " + ", ".join(f"{x:+.4f}" for x in lead) + ")"))
    lead = {n: (_eta(r, "7t-le") - _eta(r, "4t-le"))[1:] for n, r in results.items()
            if n in ("delaunay", "pentagon")}  # fmt: skip
    ok = all(len(v) and np.all(v > 0) for v in lead.values())
    out.append(_v("on both meshes 7T-LE's quality evolves much better than 4T-LE's (checked: "
                  "a higher mean eta at every level; how much is 'much' is not judged)",
                  "Section 4.2, Fig. 21", "holds" if ok else "does not hold",
                  "7T-LE minus 4T-LE mean eta per level: "
                  + "; ".join(f"{n} " + ", ".join(f"{x:+.4f}" for x in v)
                              for n, v in lead.items())))  # fmt: skip
    c = {s: _area(poor, s, "C") for s in ("7t-le", "7t-d", "4t-le")}
    falls = {s: bool(len(v) > 1 and np.all(np.diff(v) <= 1e-12) and v[-1] < v[0])
             for s, v in c.items()}  # fmt: skip
    out.append(_v("on the poor mesh the area share of class C falls monotonically with the "
                  "level", "Section 4.2, Fig. 22",
                  "holds" if all(falls.values()) else "holds in part" if any(falls.values())
                  else "does not hold",
                  "class C share per level: "
                  + "; ".join(f"{s} " + ", ".join(_pct(x) for x in v) for s, v in c.items())))
    a = {s: _area(poor, s, "A")[-1] for s in ("7t-le", "7t-d", "4t-le")}
    ok = abs(a["7t-le"] - a["7t-d"]) < abs(a["7t-le"] - a["4t-le"]) and a["7t-le"] > a["4t-le"]
    out.append(_v("in class shares 7T-LE behaves like 7T-D and much better than 4T-LE",
                  "Section 4.2, Fig. 22", "holds" if ok else "does not hold",
                  "class A share at the finest level on the poor mesh: "
                  + ", ".join(f"{s} {_pct(x)}" for s, x in a.items())))  # fmt: skip
    grows = {n: _area(r, "7t-le", "A") for n, r in results.items()
             if n in ("delaunay", "pentagon")}  # fmt: skip
    ok = all(np.all(np.diff(v) >= -1e-12) for v in grows.values())
    out.append(_v("under 7T-LE the good elements' share tends to grow and the bad ones' to "
                  "fall, most of all from poor triangles", "Section 5",
                  "holds" if ok and falls["7t-le"] else "does not hold",
                  "7T-LE class A share per level: "
                  + "; ".join(f"{n} " + ", ".join(_pct(x) for x in v)
                              for n, v in grows.items())))  # fmt: skip
    s = cost["summary"]
    out.append(_v("7T-LE costs O(N), 7T-D O(N log N)", "Section 4.2", cost["verdict"],
                  f"[measured](#cost) in this run, CPU time per output triangle at N = "
                  f"{cost['triangles'][0]:,} to {cost['triangles'][-1]:,}: slopes of log time "
                  f"per triangle against log N {s['7t-le']['trend']['slope']:+.3f} (7T-LE) "
                  f"and {s['7t-d']['trend']['slope']:+.3f} (7T-D), against "
                  f"{s['7t-d']['trend']['log_n_slope']:.3f} for N log N; {cost['why']}"))
    out.append(_v("other quality measures give similar patterns", "Section 4.2",
                  "not checked", "quoted from the paper's refs. [22, 23]; only eta is computed"))
    return out


def verdicts_section(doc: Document, items: list[dict], data: dict) -> None:
    """The table of every qualitative claim with its verdict."""
    doc.h2("Every qualitative claim of the paper, with its verdict", "verdicts")
    counts = {v: sum(i["verdict"] == v for i in items) for v in VERDICTS}
    doc.p(
        "Each claim in tripart's words, where the paper makes it, the verdict of this run "
        "and the numbers it rests on (all computed in this run). The study meshes are "
        "tripart's, not the paper's, and the paper prints no values for Figs. 21-22, so the "
        "study verdicts compare the qualitative pattern only. "
        + ", ".join(f"{n} {v}" for v, n in counts.items() if n) + "."
    )
    doc.table(["claim", "in the paper", "verdict", "evidence"],
              [[i["claim"], i["where"], f"**{i['verdict']}**", i["evidence"]]
               for i in items])  # fmt: skip
    data["verdicts"] = items
