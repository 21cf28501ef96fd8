"""The verdicts on the paper's qualitative claims: each read off numbers computed
another way here (chains, explicit refinement), and each verdict follows its data."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from tripart.core.geometry import angles
from tripart.analysis.shapes import apex_angles, chain
from tripart.paper import complexity as pc
from tripart.paper import verdicts as pv
from tripart.paper.fem import concordance
from tripart.paper.report import DEFAULT_TRIANGLES
from tripart.paper.tables import side_by_side
from tripart.partitions import partition


@pytest.fixture(scope="module")
def tables():
    return side_by_side()


def _mins(p, s):
    ch = chain(p, s)
    return apex_angles(ch.apexes[: ch.distinct])[:, 2]


def test_row_wise_comparison_matches_the_chains(tables):
    rw = pv.row_wise(tables)
    fails, rows = [], 0
    for test, (_, p) in enumerate(DEFAULT_TRIANGLES, start=1):
        m4, m7 = _mins(p, "4t-le"), _mins(p, "7t-le")
        n = min(len(m4), len(m7))
        rows += n - 1
        fails += [(test, k) for k in range(1, n) if m4[k] > m7[k]]
    assert rw["rows"] == rows
    assert [(f["test"], f["row"]) for f in rw["fails"]] == fails


def test_last_triangles_are_the_cycle_ends_of_the_chains(tables):
    for row in pv.last_triangles(tables, tests=(1, 2, 3, 4)):
        p = DEFAULT_TRIANGLES[row["test"] - 1][1]
        for s in ("4t-le", "7t-le"):
            ch = chain(p, s)
            assert row[s]["best"] == pytest.approx(ch.best_cycle_min_angle, abs=1e-6)
            assert row[s]["worst"] == pytest.approx(ch.worst_cycle_min_angle, abs=1e-6)
            assert row[s]["last"] == pytest.approx(_mins(p, s)[-1], abs=1e-6)


def test_half_angle_closure_bounds_an_explicit_refinement():
    label, p = DEFAULT_TRIANGLES[3]
    (h,) = pv.half_angle([(label, p)])
    tri = np.array([[0.0, 0.0], [1.0, 0.0], p])
    kids = tri[None]
    for _ in range(3):
        kids = partition("4t-le", kids).reshape(-1, 3, 2)
    smallest = angles(kids).min()
    assert h["alpha0"] == pytest.approx(angles(tri[None]).min())
    assert h["closure_min"] <= smallest + 1e-9  # the closure holds every class made
    assert smallest >= h["alpha0"] / 2


def test_concordance_lists_the_pairs_against():
    eta = {"a": 0.9, "b": 0.8, "c": 0.7, "d": 0.7}
    err = {"a": 1.0, "b": 2.0, "c": 1.5, "d": 9.0}
    c = concordance(eta, err)
    assert c["pairs"] == 5  # c-d have equal eta
    assert c["against"] == [("c", "b")]
    assert c["agree"] == 4


def _result(eta: dict, c: dict, a: dict):
    levels = {s: [SimpleNamespace(mean_eta=e, class_area={"A": x, "B": 1 - x - y, "C": y})
                  for e, x, y in zip(eta[s], a[s], c[s], strict=True)] for s in eta}
    return SimpleNamespace(levels=levels)


#: a cost section's data on synthetic times: 7T-LE flat, 7T-D three times dearer, flat
_N = [8526, 59682, 417774]
_T = {s: [[f * x * 1e-7 for x in _N]] * 3 for s, f in (("7t-le", 1), ("7t-d", 3),
                                                       (pc.FLIPS, 0.3), (pc.THREAD, 0.3))}
COST = {"triangles": _N, "seconds": _T, "summary": pc.summary({"triangles": _N, "seconds": _T})}
COST.update(dict(zip(("verdict", "why"), pc.verdict(COST["summary"]), strict=True)))


def test_study_verdicts_follow_the_data():
    same = {"7t-le": [0.9, 0.8], "7t-d": [0.9, 0.8], "4t-le": [0.9, 0.7]}
    zero = {s: [0.0, 0.0] for s in same}
    good = _result(same, zero, {s: [1.0, 1.0] for s in same})
    eta = {"7t-le": [0.3, 0.5, 0.6], "7t-d": [0.3, 0.52, 0.61], "4t-le": [0.3, 0.4, 0.45]}
    c = {"7t-le": [0.8, 0.5, 0.6], "7t-d": [0.8, 0.4, 0.3], "4t-le": [0.8, 0.7, 0.6]}
    a = {"7t-le": [0.0, 0.1, 0.2], "7t-d": [0.0, 0.1, 0.25], "4t-le": [0.0, 0.0, 0.0]}
    got = {v["claim"]: v["verdict"] for v in pv.study_claims(
        {"delaunay": good, "pentagon": _result(eta, c, a)}, COST)}  # fmt: skip
    assert got["7T-LE and 7T-D are equivalent on the good mesh"] == "holds"
    assert got["on the poor mesh 7T-LE is a little worse than 7T-D"] == "holds"
    monotone = [k for k in got if k.startswith("on the poor mesh the area share of class C")]
    assert got[monotone[0]] == "holds in part"  # 7T-LE's class C rises at level 2
    eta["7t-d"][1] = 0.45  # 7T-D below 7T-LE at level 1
    got = {v["claim"]: v["verdict"] for v in pv.study_claims(
        {"delaunay": good, "pentagon": _result(eta, c, a)}, COST)}  # fmt: skip
    assert got["on the poor mesh 7T-LE is a little worse than 7T-D"] == "does not hold"
    assert all(v in pv.VERDICTS for v in got.values())
    assert got["7T-LE costs O(N), 7T-D O(N log N)"] == "holds in part" == COST["verdict"]


def test_shape_claims_on_a_small_sweep(tables):
    from tripart.analysis.shapes import sweep

    sweeps = {s: sweep(s, 12) for s in ("4t-le", "7t-le")}
    thirty = {"angle": 30.0, "class_apex": [0.25, 0.433]}
    items = pv.shape_claims(tables, sweeps, DEFAULT_TRIANGLES, {"rr_fraction": 0.23}, thirty)
    got = {i["claim"]: i for i in items}
    assert all(i["verdict"] in pv.VERDICTS for i in items)
    kids = got["7T-LE makes three children similar to t0 and two similar to 4T-LE's t1"]
    assert kids["verdict"] == "holds"
    # the acute apexes, counted from the angles of the canonical triangles
    ab = sweeps["7t-le"].apexes
    tri = np.stack([np.zeros_like(ab), np.tile([1.0, 0.0], (len(ab), 1)), ab], axis=1)
    acute = int((angles(tri).max(axis=1) < 90).sum())
    sim = got["on acute triangles the self-similar partitions are better than the longest-edge "
              "ones"]
    assert f"on the {acute:,} acute apexes" in sim["evidence"]
    rn = got[f"7T-LE's new class has the larger smallest angle in {pv.PRINTED:.0%} of the cases"]
    assert rn["verdict"] == "holds in part" and "77%" in rn["evidence"]
