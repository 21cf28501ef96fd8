"""The adaptive hierarchy never gives wrong numbers: P1 transfer exact on the flat and
offset triangles tripart accepts, a failed step leaves the hierarchy exactly as it was,
and the angle bound is certified in bounded work or refused.

The oracle is exact arithmetic: every point of the forest is, in rationals, the point
``k / n_div`` of the way along the edge it was made on (``Forest.ev``, ``Forest.epts``:
the structure, not the floats), from the input's floats. Transfers are checked against
those exact points, conformity by exact areas and exact boundary collinearity, the angle
bound against the exact leaves' angles.
"""

from __future__ import annotations

import tracemalloc
from fractions import Fraction
from math import lcm

import numpy as np
import pytest
from meshes import assert_conforming, random_delaunay
from test_robust import flat_triangle

from tripart import AdaptiveMesh, TriMesh
from tripart.core.geometry import angles

FAMILIES = ("trisect", "bisect")
#: degrees: the bound holds up to the class tolerance
TOL = 1e-6
#: transfer of a linear field: error / largest coordinate (three weights, each within
#: 2**-54 of its exact fraction)
REL = 1e-15


# -- the exact oracle --------------------------------------------------------------------
def exact_points(h: AdaptiveMesh) -> list[tuple[Fraction, ...]]:
    """Every forest point in rationals, from the input's floats and the edges' splits."""
    f = h._forest
    pts = [tuple(Fraction(x) for x in p) for p in h.input.points.tolist()]
    pts += [None] * (len(f.points) - len(pts))
    n = f.n_div
    split = np.flatnonzero(f.epts >= 0)
    for e in split[np.argsort(f.epts[split])].tolist():  # in the order the points were made
        lo, hi = (int(v) for v in f.ev[e])
        for j in range(n - 1):
            k = j + 1
            pts[int(f.epts[e]) + j] = tuple((a * (n - k) + b * k) / n
                                            for a, b in zip(pts[lo], pts[hi], strict=True))  # fmt: skip
    return pts


def mesh_exact(h: AdaptiveMesh, pts=None) -> tuple[np.ndarray, int]:
    """The exact points of the current mesh, in its numbering, as whole numbers over one
    denominator: ``(X (n, d) of Python ints, D)``, the points ``X / D``."""
    pts = exact_points(h) if pts is None else pts
    mine = [pts[g] for g in h._leaves.gid.tolist()]
    d = lcm(*(x.denominator for p in mine for x in p))
    return np.array([[x.numerator * (d // x.denominator) for x in p] for p in mine], object), d


def as_float(ex) -> np.ndarray:
    x, d = ex
    return np.array([[v / d for v in row] for row in x.tolist()])  # one rounding each


def exact_angles(ex, tri: np.ndarray) -> np.ndarray:
    """Angles (degrees) of triangles ``tri`` of exact points: differences taken exactly,
    then rounded once (each triangle as accurate as near the origin)."""
    x, d = ex
    xyz = x[tri] - x[tri[:, :1]]
    return angles(np.array([[[v / d for v in p] for p in t] for t in xyz.tolist()]))


def assert_bound_holds(h: AdaptiveMesh, ex, bound: float) -> None:
    """The exact leaves are at or above the bound; the mesh's own (rounded) leaves within
    the rounding the bound's module states: a point of a level-``L`` leaf is within
    ``4 L u X`` of the exact one (``u = 2**-53``, ``X`` the largest coordinate; each split
    adds at most ``4 u X``), which turns an angle by at most ``4 delta / h`` radians (``h``
    the leaf's shortest edge); one more level for the angles' own rounding."""
    exact = exact_angles(ex, h.mesh.triangles)
    assert exact.min() >= bound - TOL
    xyz = h.mesh.xyz
    h_min = np.linalg.norm(xyz - np.roll(xyz, 1, axis=1), axis=2).min(axis=1)
    delta = 4 * (h.level + 1) * 2.0**-53 * np.abs(h.mesh.points).max()
    slack = np.degrees(4 * delta / h_min)
    assert (np.abs(angles(xyz) - exact).max(axis=1) <= slack).all()


def cross2(x, tri) -> np.ndarray:
    """Twice the signed areas of ``tri`` (2-D points ``x``, whole numbers), exactly."""
    a, b, c = x[tri[:, 0]], x[tri[:, 1]], x[tri[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def assert_exactly_conforming(h: AdaptiveMesh, ex) -> None:
    """2-D, in exact arithmetic: every leaf has its input triangle's orientation, the
    leaves of each input triangle fill its area exactly, every edge has one or two
    leaves and an edge with one lies on a boundary edge of the input."""
    m, inp = h.mesh, h.input
    x, d = ex
    ipts = np.array([[int(Fraction(v) * d) for v in p] for p in inp.points.tolist()], object)
    assert all(Fraction(v) * d == w for p, q in zip(inp.points.tolist(), ipts.tolist(),
               strict=True) for v, w in zip(p, q, strict=True))  # fmt: skip
    area, total = cross2(x, m.triangles), cross2(ipts, inp.triangles)
    got = [0] * inp.n_triangles
    for r, a in zip(h.root.tolist(), area.tolist(), strict=True):
        assert a * total[r] > 0, "a leaf is flat or inverted in exact arithmetic"
        got[r] += a
    assert got == total.tolist(), "the leaves do not fill their input triangles"
    use = np.bincount(m.triangle_edges.ravel(), minlength=len(m.edges))
    assert use.min() >= 1 and use.max() <= 2
    ob = inp.edges[inp.boundary_edges]
    a0, dd = inp.points[ob[:, 0]], inp.points[ob[:, 1]] - inp.points[ob[:, 0]]
    for e in m.edges[use == 1].tolist():
        mid = m.points[e].mean(axis=0)  # the input edges nearest first, each checked exactly
        t = np.clip(((mid - a0) * dd).sum(1) / (dd * dd).sum(1), 0, 1)
        near = np.argsort(np.linalg.norm(a0 + t[:, None] * dd - mid, axis=1))
        assert any(on_segment(x[e[0]], x[e[1]], ipts[a], ipts[b])
                   for a, b in ob[near].tolist()), f"edge {e} has one leaf, off the boundary"  # fmt: skip


def on_segment(p, q, a, b) -> bool:
    """Whether ``p`` and ``q`` lie on the segment ``a b``, exactly."""
    d = (b[0] - a[0], b[1] - a[1])
    for x in (p, q):
        w = (x[0] - a[0], x[1] - a[1])
        if d[0] * w[1] - d[1] * w[0] != 0:
            return False
        if not 0 <= d[0] * w[0] + d[1] * w[1] <= d[0] * d[0] + d[1] * d[1]:
            return False
    return True


def assert_exact_transfer(t, prev_exact, now_exact) -> None:
    """Rows of ``t`` sum to exactly 1.0, weights in [0, 1], at most three a row, and
    linear fields (the coordinates) are carried to within ``REL`` of the exact points."""
    assert t.shape == (len(now_exact[0]), len(prev_exact[0]))
    assert np.isfinite(t.data).all() and t.data.min() > 0 and t.data.max() <= 1
    assert (np.asarray(t.sum(axis=1)).ravel() == 1.0).all()
    assert (t @ np.ones(t.shape[1]) == 1.0).all()
    assert (t.getnnz(axis=1) <= 3).all()
    x0, x1 = as_float(prev_exact), as_float(now_exact)
    scale = max(np.abs(x0).max(), np.abs(x1).max())
    assert np.abs(t @ x0 - x1).max() <= REL * scale


# -- snapshots: every array of a hierarchy -----------------------------------------------
def snapshot(h: AdaptiveMesh, levels: bool = True) -> dict:
    """Everything a step may change, public and internal, as copies (``levels``: the level
    meshes too, which are made from the rest)."""
    out = {f"level_mesh{k}": (h.level_mesh(k).points.copy(), h.level_mesh(k).triangles.copy())
           for k in range(h.max_level + 2) if levels}  # fmt: skip
    m = h.mesh
    out.update(points=m.points.copy(), triangles=m.triangles.copy(), lines=m.lines.copy(),
               level=h.level, parent=h.parent, root=h.root, regular=h.regular, node=h.node,
               history=list(h.history), repr=repr(h))  # fmt: skip
    out.update({f"pd_{k}": v.copy() for k, v in m.point_data.items()})
    t = h.transfer
    out.update(t_data=t.data.copy(), t_indices=t.indices.copy(), t_indptr=t.indptr.copy())
    f = h._forest
    out["sizes"] = (f.n_nodes, f.n_edges, len(f.points))
    for store in (f._nodes, f._edges, f._points):
        for k in store._a:
            out[f"forest_{k}"] = getattr(store, k).copy()
    s = h._state
    for k in ("refined", "active", "esplit", "eflag"):
        out[f"state_{k}"] = getattr(s, k).copy()
    out["screened"] = h._screened.copy()
    return out


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k, x in a.items():
        y = b[k]
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and np.array_equal(x, y), k
        elif isinstance(x, tuple) and x and isinstance(x[0], np.ndarray):
            assert all(np.array_equal(p, q) for p, q in zip(x, y, strict=True)), k
        else:
            assert x == y, k


# -- item 1: transfer on nearly flat triangles ---------------------------------------------
ISSUE_FLAT = [[0, 0], [1000, 0], [586.3, 1e-5], [410.4, -1e-5]]


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("offset", [0.0, 1e4])
def test_transfer_is_exact_on_the_nearly_flat_pair(family, offset):
    """Was 724.2 (trisect) and 293 (bisect) off, with weights down to -1 (NaN at 1e4)."""
    m = TriMesh(np.array(ISSUE_FLAT) + offset, [[0, 1, 2], [1, 0, 3]])
    h = AdaptiveMesh(m, family)
    h.refine([0])
    t = h.transfer
    scale = np.abs(h.mesh.points).max()
    assert np.abs(t @ m.points - h.mesh.points).max() <= REL * scale
    assert_exact_transfer(t, mesh_exact(AdaptiveMesh(m, family)), mesh_exact(h))


@pytest.mark.parametrize("family", FAMILIES)
def test_transfer_is_exact_on_random_delaunay_meshes(family):
    """Was 4.3e-10 and 8e-12 where 1e-15 is expected."""
    for seed in range(3):
        h = AdaptiveMesh(random_delaunay(seed, n_inner=20), family)
        rng = np.random.default_rng(seed)
        for _ in range(3):
            prev = mesh_exact(h)
            h.refine(rng.random(h.n_triangles) < 0.3)
            assert_exact_transfer(h.transfer, prev, mesh_exact(h))
        pts = exact_points(h)
        p = h.prolongation(0, h.max_level + 1)
        assert_exact_transfer(p, mesh_exact(AdaptiveMesh(h.input, family)), mesh_exact(h, pts))


# -- item 2: a refused step leaves the hierarchy as it was ----------------------------------
ISSUE_ONE = [[1e4, 1e4], [10000.001, 1e4], [10000.00012106562, 10000.000000000027]]


def test_a_refused_refine_leaves_every_array_as_it_was():
    """Bisect, four refinements of everything, the fifth refused: coarsen() raised a
    broadcast error and level_mesh(1) an IndexError afterwards."""
    mesh = TriMesh(ISSUE_ONE, [[0, 1, 2]])
    h = AdaptiveMesh(mesh, "bisect")
    for _ in range(4):
        h.refine(np.ones(h.n_triangles, bool))
    before = snapshot(h)
    with pytest.raises(ValueError, match="too flat to refine at double precision"):
        h.refine(np.ones(h.n_triangles, bool))
    assert_same(before, snapshot(h))
    assert h.level_mesh(1).n_triangles == 4
    while h.n_triangles > 1:
        h.coarsen(np.ones(h.n_triangles, bool))
    assert np.array_equal(h.mesh.triangles, mesh.triangles)
    assert np.array_equal(h.mesh.points, mesh.points)


class Boom(Exception):
    pass


@pytest.mark.parametrize("where", ["make_children", "ensure_split", "leaves", "check"])
@pytest.mark.parametrize("method", ["refine", "coarsen"])
def test_an_exception_anywhere_in_a_step_changes_nothing(monkeypatch, where, method):
    """A failure half way through growing the forest, making the leaves or checking them."""
    from tripart.refinement.adaptive import forest, hierarchy

    h = AdaptiveMesh(random_delaunay(2, n_inner=10), "trisect")
    rng = np.random.default_rng(1)
    for _ in range(3):
        h.refine(rng.random(h.n_triangles) < 0.3)
    before = snapshot(h)
    calls = []

    def fail_after(real):
        def wrapped(*args, **kwargs):
            real(*args, **kwargs)  # the work is done, then it fails
            calls.append(1)
            raise Boom

        return wrapped

    if where == "check":
        monkeypatch.setattr(
            AdaptiveMesh, "_check_children", fail_after(AdaptiveMesh._check_children)
        )
    elif where == "leaves":
        monkeypatch.setattr(hierarchy, "leaves", fail_after(hierarchy.leaves))
    else:
        monkeypatch.setattr(forest.Forest, where, fail_after(getattr(forest.Forest, where)))
    # coarsen everything but a corner: the closure may need nodes it does not have
    marks = (
        np.ones(h.n_triangles, bool) if method == "refine" else h.mesh.xyz.mean(axis=1)[:, 0] > 0.2
    )
    try:
        getattr(h, method)(marks)
    except Boom:
        pass
    monkeypatch.undo()
    if calls:
        assert_same(before, snapshot(h))
    else:  # the step did not reach that point (coarsening makes no children): it went through
        assert where in ("make_children", "ensure_split") and method == "coarsen"
    h.refine([0])
    assert_conforming(h.mesh, h.input)


# -- item 6: the angle bound, certified in bounded work -------------------------------------
def test_the_bound_on_a_flat_triangle_is_refused_in_bounded_work():
    """Was 231 s and 1.0 GB (trisect); now a one-line refusal."""
    mesh = TriMesh([[1e4, 1e4], [10000.001, 1e4], [10000.000211670229, 10000.000000000002]],
                   [[0, 1, 2]])  # fmt: skip
    h = AdaptiveMesh(mesh, "trisect")
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match="no angle bound can be certified") as err:
            h.min_angle_bound()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "\n" not in str(err.value)
    assert peak < 200e6
    with pytest.raises(ValueError, match="passed 50 classes"):
        AdaptiveMesh(random_delaunay(0), "trisect").min_angle_bound(cap=50)
    with pytest.raises(ValueError, match="cap must be a positive whole number"):
        h.min_angle_bound(cap=0)


def test_the_bound_holds_on_the_exact_leaves_of_a_mesh_1e8_wide_at_1e4():
    """Was broken (2.324 against 2.562 degrees): the mesh's points are rounded there, its
    exact leaves are what the bound is stated for."""
    base = random_delaunay(2, n_inner=8)
    mesh = TriMesh(base.points * 1e-8 + 1e4, base.triangles)
    for family in FAMILIES:
        h = AdaptiveMesh(mesh, family)
        bound = h.min_angle_bound()
        rng = np.random.default_rng(2)
        for k in range(6):
            h.refine(
                rng.random(h.n_triangles) < 0.2 if k % 2 else [int(rng.integers(h.n_triangles))]
            )
            assert_bound_holds(h, mesh_exact(h), bound)


# -- the fuzz: refine/coarsen sequences, bad marks, flat and offset meshes ------------------
def fuzz_mesh(rng: np.random.Generator) -> TriMesh:
    kind = rng.integers(3)
    if kind == 0:  # a nearly flat triangle and a fat one on its longest edge
        p = flat_triangle(rng).points
        apex = (p[0] + p[1]) / 2 + np.array([[0, -1], [1, 0]]) @ (p[1] - p[0])
        return TriMesh(np.vstack([p, apex]), [[0, 1, 2], [1, 0, 3]])
    if kind == 1:  # the issue's pair, moved and scaled
        s, off = 10 ** rng.uniform(-3, 1), rng.uniform(-1e4, 1e4, 2) * rng.integers(2)
        return TriMesh(np.array(ISSUE_FLAT) * s + off, [[0, 1, 2], [1, 0, 3]])
    base = random_delaunay(int(rng.integers(1 << 30)), n_inner=3, n_side=1)
    s, off = 10 ** rng.uniform(-8, 0), rng.uniform(-1e4, 1e4, 2) * rng.integers(2)
    return TriMesh(base.points * s + off, base.triangles)


def bad_marks(rng: np.random.Generator, m: int):
    return [
        ([m + int(rng.integers(5))], "out of range"),
        ([-m - 1 - int(rng.integers(5))], "out of range"),
        ([], "no triangle is marked"),
        (np.zeros(m, bool), "no triangle is marked"),
        (np.array([0.0, 1.0]), "dtype float64"),
        (np.ones(m + 1, bool), "shape"),
        (np.zeros((1, 1), int), "1-D"),
    ][int(rng.integers(7))]


def run_sequence(seed: int, steps: int = 4) -> dict:
    rng = np.random.default_rng(seed)
    mesh = fuzz_mesh(rng)
    family = FAMILIES[seed % 2]
    h = AdaptiveMesh(mesh, family)
    out = {"steps": 0, "refused": 0, "bad": 0, "bound": 0}
    try:
        bound = h.min_angle_bound(cap=5000)  # flat input refused soon
        out["bound"] = 1
    except ValueError as exc:
        assert "no angle bound can be certified" in str(exc) and "\n" not in str(exc)
        bound = None
    prev_exact = mesh_exact(h)
    for _ in range(steps):
        m = h.n_triangles
        r = rng.random()
        if r < 0.15:
            marks, message = bad_marks(rng, m)
            before = snapshot(h)
            with pytest.raises(ValueError, match=message) as err:
                (h.refine if rng.random() < 0.5 else h.coarsen)(marks)
            assert "\n" not in str(err.value)
            assert_same(before, snapshot(h))
            out["bad"] += 1
            continue
        if r < 0.35 and h.history:
            method, marks = h.coarsen, rng.random(m) < 0.7
        elif r < 0.5 and not h.regular.all():
            method, marks = h.refine, ~h.regular & (np.cumsum(~h.regular) <= 2)  # closure
        else:
            method, marks = h.refine, rng.random(m) < 0.4
            marks[rng.integers(m)] = True
        before = snapshot(h, levels=False)
        try:
            method(marks)
        except ValueError as exc:
            assert "too flat to refine at double precision" in str(exc)
            assert_same(before, snapshot(h, levels=False))
            out["refused"] += 1
            continue
        now = exact_points(h)
        now_exact = mesh_exact(h, now)
        assert_exact_transfer(h.transfer, prev_exact, now_exact)
        assert_exactly_conforming(h, now_exact)
        if bound is not None:
            assert_bound_holds(h, now_exact, bound)
        prev_exact = now_exact
        out["steps"] += 1
    for _ in range(h.max_level + 2):  # coarsening everything gives the input back
        h.coarsen(np.ones(h.n_triangles, bool))
    assert np.array_equal(h.mesh.triangles, mesh.triangles)
    assert np.array_equal(h.mesh.points, mesh.points)
    return out


@pytest.mark.parametrize("first", range(0, 100, 50))
def test_fuzz_refine_and_coarsen_sequences(first):
    """100 seeded sequences (in two tests) on flat, offset and small meshes, both
    families. (Seeds 100-199 ran clean too, 2026-12-20; they were dropped for the
    suite's time: every 50 seeds still see each outcome at least four times.)"""
    total: dict[str, int] = {}
    for seed in range(first, first + 50):
        for k, v in run_sequence(seed).items():
            total[k] = total.get(k, 0) + v
    # every outcome is exercised: steps, refusals, bad marks, certified bounds
    assert all(total[k] > 2 for k in ("steps", "refused", "bad", "bound")), total


@pytest.mark.parametrize("wrong", ["sum", "weights"])
def test_the_exact_oracle_sees_a_wrong_transfer(monkeypatch, wrong):
    """The fuzz's checks fail on a transfer off by a few units in the last place, or with
    a row's weights on the wrong points (sums still 1.0)."""
    from tripart.refinement.adaptive import transfer

    real = transfer.p1_transfer

    def off(*args):
        t = real(*args).copy()
        if wrong == "sum":
            t.data[t.data < 1] *= 1 + 2**-50
        else:  # the first two weights of every row with two or three swapped
            at = t.indptr[np.flatnonzero(np.diff(t.indptr) >= 2)][:, None] + np.arange(2)
            t.data[at] = t.data[at[:, ::-1]]
        return t

    monkeypatch.setattr(transfer, "p1_transfer", off)
    h = AdaptiveMesh(random_delaunay(0, n_inner=5), "trisect")
    prev = mesh_exact(h)
    h.refine([0, 1])
    with pytest.raises(AssertionError):
        assert_exact_transfer(h.transfer, prev, mesh_exact(h))
