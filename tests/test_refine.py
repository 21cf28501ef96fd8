"""Global refinement (SPEC section 4): every conforming scheme on every test mesh.

Counts, area, orientation, conformity, parent map, determinism, and the data
carried over (point data interpolated, cell data inherited, lines split with
their tags), at levels 1 and 2; then soup mode and the refusals.
"""

from __future__ import annotations

import functools
import re

import numpy as np
import pytest
from meshes import (
    SPEC_CHILDREN,
    assert_conforming,
    barycentric,
    euler_characteristic,
    named_meshes,
    normals,
    same_orientation,
    spec_choice,
    with_boundary_lines,
)

from tripart import CONFORMING
from tripart.partitions import TRI_SCHEMES as SCHEMES  # the triangle schemes: SCHEMES.of_dim(2)
from tripart import TriMesh
from tripart.refinement import uniform as global_refinement
from tripart import refine
from tripart.core.geometry import areas
from tripart.refinement.uniform import predicted_triangles

MESHES = named_meshes()
LEVELS = (1, 2)
CASES = [(s, m) for s in CONFORMING for m in MESHES]
IDS = [f"{s}-{m}" for s, m in CASES]


def linear(points: np.ndarray) -> np.ndarray:
    """A P1 field: 0.5 + 2x - 3y (+ 0.25z)."""
    g = np.array([2.0, -3.0, 0.25])[: points.shape[1]]
    return 0.5 + points @ g


def decorated(name: str) -> TriMesh:
    """The test mesh with a linear scalar and vector field, cell data and tagged lines."""
    m = with_boundary_lines(MESHES[name], interior=2)
    pts = m.points
    return TriMesh(
        pts, m.triangles,
        {"f": linear(pts), "grad": np.c_[linear(pts), -linear(pts)]},
        {"id": np.arange(m.n_triangles), "w": np.c_[np.arange(m.n_triangles) * 0.5, m.areas]},
        m.lines, m.line_data,
    )  # fmt: skip


@functools.cache
def refined(scheme: str, mesh: str, levels: int):
    return refine(decorated(mesh), scheme, levels=levels)


def expected_counts(scheme: str, mesh: TriMesh) -> tuple[np.ndarray, np.ndarray]:
    """Children per triangle by the SPEC, and where a zone boundary makes it ambiguous."""
    base, near = spec_choice(scheme, mesh.xyz)
    return np.array([SPEC_CHILDREN[b] for b in base]), near


def check_counts(scheme: str, mesh: TriMesh, parent: np.ndarray) -> None:
    want, near = expected_counts(scheme, mesh)
    got = np.bincount(parent, minlength=mesh.n_triangles)
    allowed = {t.n_children for t in SCHEMES[scheme].tables}
    assert (got[~near] == want[~near]).all()
    assert np.isin(got[near], list(allowed)).all()


@pytest.mark.parametrize("scheme, mesh", CASES, ids=IDS)
def test_triangle_counts(scheme: str, mesh: str) -> None:
    r1, r2 = refined(scheme, mesh, 1), refined(scheme, mesh, 2)
    check_counts(scheme, decorated(mesh), r1.parent)
    step = refine(r1.mesh, scheme)  # level 2 is level 1 applied twice
    check_counts(scheme, r1.mesh, step.parent)
    np.testing.assert_array_equal(r2.mesh.triangles, step.mesh.triangles)
    np.testing.assert_array_equal(r2.mesh.points, step.mesh.points)
    np.testing.assert_array_equal(r2.parent, r1.parent[step.parent])
    assert r2.mesh.n_triangles <= predicted_triangles(MESHES[mesh], scheme, 2)
    assert (r1.scheme, r1.levels, r2.levels) == (scheme, 1, 2)


@pytest.mark.parametrize("levels", LEVELS)
@pytest.mark.parametrize("scheme, mesh", CASES, ids=IDS)
def test_area_orientation_parent_map(scheme: str, mesh: str, levels: int) -> None:
    m, r = MESHES[mesh], refined(scheme, mesh, levels)
    kids, par = r.mesh.xyz, m.xyz[r.parent]
    a = areas(kids)
    assert np.isclose(a.sum(), m.areas.sum(), rtol=1e-12, atol=0)
    per = np.bincount(r.parent, weights=a, minlength=m.n_triangles)
    np.testing.assert_allclose(per, m.areas, rtol=1e-12, atol=0)
    assert same_orientation(kids, par).all(), "a child reverses its parent's orientation"
    if m.dim == 2:
        assert (np.sign(normals(kids)) == np.sign(normals(par))).all()
    lam, off = barycentric(kids, np.broadcast_to(par[:, None], kids.shape[:2] + par.shape[1:]))
    assert lam.min() >= -1e-9 and off.max() <= 1e-9, "a child is not inside its parent"
    assert (a > 1e-6 * m.areas[r.parent]).all(), "a flat child"
    TriMesh(r.mesh.points, r.mesh.triangles)  # a valid mesh by the strict checks


@pytest.mark.parametrize("levels", LEVELS)
@pytest.mark.parametrize("scheme, mesh", CASES, ids=IDS)
def test_conforming(scheme: str, mesh: str, levels: int) -> None:
    m, out = MESHES[mesh], refined(scheme, mesh, levels).mesh
    assert_conforming(out, m)
    assert euler_characteristic(out) == euler_characteristic(m)
    if mesh == "icosphere":
        assert euler_characteristic(out) == 2 and len(out.boundary_edges) == 0


@pytest.mark.parametrize("scheme, mesh", CASES, ids=IDS)
def test_each_triangle_gets_the_scheme(scheme: str, mesh: str) -> None:
    """Where a triangle has no exact tie in its edge lengths the global and the local
    labelling agree, so its children are those of the single-triangle partition."""
    m, r = MESHES[mesh], refined(scheme, mesh, 1)
    kids, parent = SCHEMES[scheme].apply(m.xyz)
    np.testing.assert_array_equal(parent, r.parent)
    sq = np.sort(m.edge_squared_lengths[m.triangle_edges], axis=1)
    tie_free = ((np.diff(sq, axis=1) > 0).all(axis=1))[parent]
    got = r.mesh.xyz
    np.testing.assert_allclose(got[tie_free], kids[tie_free], rtol=0, atol=1e-14)


@pytest.mark.parametrize("scheme, mesh", CASES, ids=IDS)
def test_deterministic(scheme: str, mesh: str) -> None:
    """A fresh run gives what the run the other tests checked gave."""
    a, b = refined(scheme, mesh, 2), refine(decorated(mesh), scheme, levels=2)
    for x, y in [(a.mesh.points, b.mesh.points), (a.mesh.triangles, b.mesh.triangles),
                 (a.parent, b.parent), (a.mesh.lines, b.mesh.lines)]:  # fmt: skip
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("levels", LEVELS)
@pytest.mark.parametrize("scheme, mesh", CASES, ids=IDS)
def test_data_carried(scheme: str, mesh: str, levels: int) -> None:
    src, r = decorated(mesh), refined(scheme, mesh, levels)
    out = r.mesh
    f = linear(out.points)
    tol = 1e-12 * np.abs(f).max()
    np.testing.assert_allclose(out.point_data["f"], f, rtol=0, atol=tol)
    np.testing.assert_allclose(out.point_data["grad"], np.c_[f, -f], rtol=0, atol=tol)
    np.testing.assert_array_equal(out.cell_data["id"], r.parent)
    np.testing.assert_array_equal(out.cell_data["w"], src.cell_data["w"][r.parent])
    check_lines(src, out, SCHEMES[scheme].edge_division ** levels)


def check_lines(src: TriMesh, out: TriMesh, parts: int) -> None:
    """Each line is cut into ``parts`` segments that keep its tag, lie on it in its
    direction, are edges of the refined mesh, and chain from its start to its end."""
    assert len(out.lines) == len(src.lines) * parts
    orig = out.line_data["orig"]
    np.testing.assert_array_equal(out.line_data["tag"], src.line_data["tag"][orig])
    np.testing.assert_array_equal(np.bincount(orig), np.full(len(src.lines), parts))
    p0, p1 = src.points[src.lines[orig, 0]], src.points[src.lines[orig, 1]]
    d = p1 - p0
    q0, q1 = out.points[out.lines[:, 0]], out.points[out.lines[:, 1]]
    s0, s1 = [((q - p0) * d).sum(-1) / (d * d).sum(-1) for q in (q0, q1)]
    for q, s in ((q0, s0), (q1, s1)):
        off = np.linalg.norm(q - p0 - s[:, None] * d, axis=1)
        assert off.max() <= 1e-12 * np.abs(src.points).max(), "a segment leaves its line"
    assert (s1 > s0).all(), "a segment runs against its line"
    assert (s0 >= -1e-12).all() and (s1 <= 1 + 1e-12).all()
    n = out.n_points
    ekeys = out.edges[:, 0] * n + out.edges[:, 1]
    lkeys = out.lines.min(axis=1) * n + out.lines.max(axis=1)
    assert np.isin(lkeys, ekeys).all(), "a segment is not an edge of the refined mesh"
    order = np.lexsort((s0, orig))
    seg = out.lines[order].reshape(len(src.lines), parts, 2)
    np.testing.assert_array_equal(seg[:, :-1, 1], seg[:, 1:, 0])  # consecutive segments meet
    np.testing.assert_array_equal(seg[:, 0, 0], src.lines[:, 0])
    np.testing.assert_array_equal(seg[:, -1, 1], src.lines[:, 1])


def test_lines_that_are_not_edges_are_kept_with_a_warning() -> None:
    m = MESHES["structured/"]
    mesh = TriMesh(m.points, m.triangles, lines=[[0, 2], [0, 1]], line_data={"tag": [7, 8]})
    with pytest.warns(UserWarning, match="not edges"):
        out = refine(mesh, "4t-le").mesh
    assert [0, 2] in out.lines.tolist() and 7 in out.line_data["tag"].tolist()
    assert len(out.lines) == 3


def test_integer_point_data_is_dropped_with_a_warning() -> None:
    m = MESHES["fan"]
    mesh = TriMesh(m.points, m.triangles, point_data={"k": np.arange(m.n_points)})
    with pytest.warns(UserWarning, match="'k'"):
        out = refine(mesh, "7t-le").mesh
    assert "k" not in out.point_data


# ----------------------------------------------------------------------------
# soup mode, refusals, arguments
# ----------------------------------------------------------------------------
SOUP_MESHES = ("delaunay2-mixed", "icosphere", "right-isosceles/")
#: every scheme in soup mode, and the conforming ones in conforming mode too
MODES = [(s, soup) for s in SCHEMES for soup in (False, True) if soup or SCHEMES[s].conforming]
MODE_IDS = [f"{s}-{'soup' if soup else 'conforming'}" for s, soup in MODES]


@pytest.mark.parametrize("mesh", SOUP_MESHES)
@pytest.mark.parametrize("scheme", list(SCHEMES))
def test_soup_accepts_every_scheme(scheme: str, mesh: str) -> None:
    m = decorated(mesh)
    with pytest.warns(UserWarning, match="line cells are dropped"):
        r = refine(m, scheme, levels=2, soup=True)
    with pytest.warns(UserWarning):
        r1 = refine(m, scheme, soup=True)
    check_counts(scheme, m, r1.parent)
    kids, par = r.mesh.xyz, m.xyz[r.parent]
    np.testing.assert_allclose(
        np.bincount(r.parent, weights=areas(kids), minlength=len(m)), m.areas, rtol=1e-12
    )
    assert same_orientation(kids, par).all()
    lam, off = barycentric(kids, np.broadcast_to(par[:, None], kids.shape[:2] + par.shape[1:]))
    assert lam.min() >= -1e-9 and off.max() <= 1e-9
    f = linear(r.mesh.points)
    np.testing.assert_allclose(r.mesh.point_data["f"], f, rtol=0, atol=1e-12 * np.abs(f).max())
    np.testing.assert_array_equal(r.mesh.cell_data["id"], r.parent)
    # soup: every new point belongs to the children of one triangle only
    t = r1.mesh.triangles
    pairs = np.unique(np.c_[t.ravel(), np.repeat(r1.parent, 3)], axis=0)
    new = pairs[pairs[:, 0] >= m.n_points, 0]
    assert len(new) == len(np.unique(new))


@pytest.mark.parametrize("scheme", [s for s in SCHEMES if s not in CONFORMING])
def test_conforming_mode_refuses_non_conforming_schemes(scheme: str) -> None:
    with pytest.raises(ValueError, match=re.escape(repr(scheme))) as err:
        refine(MESHES["fan"], scheme)
    msg = str(err.value)
    assert "hanging nodes" in msg and "soup" in msg
    if scheme == "hybrid-paper":
        assert "bisection" in msg and "trisection" in msg


def test_levels_zero_is_the_input() -> None:
    m = decorated("fan")
    r = refine(m, "7t-le", levels=0)
    np.testing.assert_array_equal(r.mesh.triangles, m.triangles)
    np.testing.assert_array_equal(r.parent, np.arange(m.n_triangles))


@pytest.mark.parametrize("levels", [-1, 1.5, "2"])
def test_bad_levels(levels: object) -> None:
    with pytest.raises((ValueError, TypeError), match="levels"):
        refine(MESHES["fan"], "7t-le", levels=levels)


def test_unknown_scheme_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="unknown scheme 'nope'.*7t-le"):
        refine(MESHES["fan"], "nope")


def test_trimesh_refined_is_refine() -> None:
    m = MESHES["delaunay1"]
    got = m.refined("9t-similar", levels=2).triangles
    np.testing.assert_array_equal(got, refine(m, "9t-similar", levels=2).mesh.triangles)


@pytest.mark.parametrize("scheme, mesh", CASES, ids=IDS)
def test_independent_of_vertex_rotation(scheme: str, mesh: str) -> None:
    """Ties are broken by the edges' global ids, not by local positions: rotating the
    vertex order of the triangles gives the same points and the same children."""
    m = MESHES[mesh]
    shift = np.arange(m.n_triangles) % 3
    rot = np.take_along_axis(m.triangles, (np.arange(3) + shift[:, None]) % 3, axis=1)
    a, b = refined(scheme, mesh, 2), refine(TriMesh(m.points, rot), scheme, levels=2)
    np.testing.assert_array_equal(a.mesh.points, b.mesh.points)
    np.testing.assert_array_equal(a.parent, b.parent)

    def keys(t: np.ndarray) -> np.ndarray:
        r = np.argmin(t, axis=1)[:, None]
        t = np.take_along_axis(t, (np.arange(3) + r) % 3, axis=1)
        return t[np.lexsort(t.T[::-1])]

    np.testing.assert_array_equal(keys(a.mesh.triangles), keys(b.mesh.triangles))


@pytest.mark.filterwarnings("ignore:soup mode does not share edge points")
@pytest.mark.parametrize("scheme, soup", MODES, ids=MODE_IDS)
def test_threads_do_not_change_the_result(scheme: str, soup: bool) -> None:
    """Blocks on threads number points and children exactly as one block does."""
    m = decorated("delaunay0")
    one = refine(m, scheme, levels=2, soup=soup, workers=1)
    for workers in (2, 3, 7):
        many = refine(m, scheme, levels=2, soup=soup, workers=workers)
        np.testing.assert_array_equal(many.mesh.triangles, one.mesh.triangles)
        np.testing.assert_array_equal(many.mesh.points, one.mesh.points)
        np.testing.assert_array_equal(many.parent, one.parent)
        for key in one.mesh.point_data:
            np.testing.assert_array_equal(many.mesh.point_data[key], one.mesh.point_data[key])


@pytest.mark.filterwarnings("ignore:soup mode does not share edge points")
@pytest.mark.parametrize("scheme, soup", MODES, ids=MODE_IDS)
def test_int32_indices_are_the_int64_ones(scheme: str, soup: bool, monkeypatch) -> None:
    """Index arrays are int32 when every id fits, and hold what the int64 path gives (the
    int64 path forced by a tiny limit), at every level, topology included."""
    m = decorated("delaunay0")
    small = refine(m, scheme, levels=2, soup=soup)
    assert small.mesh.triangles.dtype == np.int32 and small.parent.dtype == np.int32
    monkeypatch.setattr(global_refinement, "INT32_MAX", 1)
    wide = refine(m, scheme, levels=2, soup=soup)
    assert wide.mesh.triangles.dtype == np.int64 and wide.parent.dtype == np.int64
    np.testing.assert_array_equal(wide.mesh.triangles, small.mesh.triangles)
    np.testing.assert_array_equal(wide.parent, small.parent)
    assert wide.mesh.points.tobytes() == small.mesh.points.tobytes()
    np.testing.assert_array_equal(wide.mesh.edges, small.mesh.edges)
    np.testing.assert_array_equal(wide.mesh.triangle_edges, small.mesh.triangle_edges)
    np.testing.assert_array_equal(wide.mesh.lines, small.mesh.lines)
    for key in small.mesh.point_data:
        assert wide.mesh.point_data[key].tobytes() == small.mesh.point_data[key].tobytes()


def test_workers_must_be_positive() -> None:
    with pytest.raises(ValueError, match="workers must be at least 1"):
        refine(decorated("fan"), "7t-le", workers=0)


def test_labelling_on_threads_is_the_same() -> None:
    from tripart.refinement.uniform import label

    m = MESHES["delaunay0"]
    one = label(m)
    for workers, rows in ((2, slice(None)), (3, slice(2, m.n_triangles - 1))):
        many, ref = label(m, rows, workers=workers), label(m, rows)
        for name in ("abc", "edges", "sq", "flipped"):
            np.testing.assert_array_equal(getattr(many, name), getattr(ref, name))
    np.testing.assert_array_equal(label(m, workers=2).abc, one.abc)


@pytest.mark.parametrize("name", ["delaunay0", "fan"])
def test_labelling_codes_expand_to_the_labelling(name: str) -> None:
    """One case byte per triangle (kept by global refinement of one-table schemes)
    expands to the labelling itself, for any block of rows, on any threads."""
    from tripart.refinement.labelling import Codes, label

    m = MESHES[name]
    ref = label(m)
    for workers, dtype in ((1, np.int64), (3, np.int32)):
        codes = Codes(m, workers=workers, dtype=dtype)
        for rows in (slice(0, m.n_triangles), slice(1, max(m.n_triangles - 1, 1))):
            abc, edges, flipped = codes.rows(rows)
            assert abc.dtype == dtype and edges.dtype == dtype
            np.testing.assert_array_equal(abc, ref.abc[rows])
            np.testing.assert_array_equal(edges, ref.edges[rows])
            np.testing.assert_array_equal(flipped, ref.flipped[rows])


@pytest.mark.parametrize("name", ["delaunay0", "fan"])
def test_labelling_codes_give_the_corners_alone(name: str, monkeypatch) -> None:
    """:meth:`Codes.corners` (the own points' corners) is the labelling's ``abc`` for any
    rows, a slice (with a step, backwards) or an index array, across pieces."""
    import tripart.refinement.labelling as lb

    m = MESHES[name]
    ref = lb.label(m).abc
    n = m.n_triangles
    rng = np.random.default_rng(2)
    picks = [slice(None), slice(1, n - 1), slice(n - 1, None, -2), slice(2, 2),
             np.sort(rng.choice(n, n // 2, replace=False)), rng.permutation(n)]  # fmt: skip
    for piece in (lb.PIECE, 3):
        monkeypatch.setattr(lb, "PIECE", piece)
        for dtype in (np.int64, np.int32):
            codes = lb.Codes(m, dtype=dtype)
            for rows in picks:
                got = codes.corners(rows)
                assert got.dtype == dtype
                np.testing.assert_array_equal(got, ref[rows])


@pytest.mark.filterwarnings("ignore:soup mode does not share edge points")
@pytest.mark.parametrize("scheme, soup", MODES, ids=MODE_IDS)
def test_int32_is_chosen_only_when_every_id_fits(scheme: str, soup: bool, monkeypatch) -> None:
    """With the int32 limit one below the largest id a level writes (a point, an edge, or
    a parent), the index arrays are int64: the bound never undercounts. For one table it
    is exact: with the limit two above, they are int32."""
    for m in (decorated("delaunay0"), MESHES["icosphere"]):
        r = refine(m, scheme, soup=soup)
        ids = [r.mesh.n_points - 1, m.n_triangles - 1]
        if not soup:
            ids.append(len(r.mesh.edges) - 1)  # the carried edge ids
        largest = max(ids)
        assert largest == max(int(r.mesh.triangles.max()), int(r.parent.max()),
                              int(r.mesh.triangle_edges.max()) if not soup else 0)  # fmt: skip
        monkeypatch.setattr(global_refinement, "INT32_MAX", largest - 1)
        wide = refine(m, scheme, soup=soup)
        assert wide.mesh.triangles.dtype == wide.parent.dtype == np.int64
        if not soup:
            assert wide.mesh.edges.dtype == wide.mesh.triangle_edges.dtype == np.int64
        if len(SCHEMES[scheme].tables) == 1:
            monkeypatch.setattr(global_refinement, "INT32_MAX", largest + 2)
            assert refine(m, scheme, soup=soup).mesh.triangles.dtype == np.int32
