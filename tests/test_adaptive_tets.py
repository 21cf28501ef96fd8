"""Adaptive tetrahedral meshes (``tripart.AdaptiveMesh`` on a ``TetMesh``: the bisection
forest), checked after every refine and coarsen by the oracles of ``test_tets_local``
(faces by sorted vertex triples, hanging points by geometry) and by volumes,
orientation, exact P1 transfer, carried data, and coarsening back to the input."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from test_tets_local import EDGES, check_conforming, delaunay, det6, kuhn_cube

import tripart
from tripart.refinement.adaptive.tets import AdaptiveTetMesh


def linear(x: np.ndarray) -> np.ndarray:
    return x @ np.array([1.0, -2.0, 0.5]) + 3.0


def check_step(h, inp: tripart.TetMesh, before: tripart.TetMesh) -> None:
    out = h.mesh
    check_conforming(inp, out)
    v = det6(out.xyz)
    assert (v > 0).all()  # orientation
    # the leaves of each input tet fill it: volumes add up (rounding relative to l^3)
    per = np.bincount(h.root, weights=v, minlength=inp.n_tets)
    xi = inp.xyz
    size = ((xi[:, EDGES[:, 1]] - xi[:, EDGES[:, 0]]) ** 2).sum(axis=2).max(axis=1) ** 1.5
    assert (np.abs(per - det6(xi)) <= 1e-12 * size).all()
    # P1 transfer: exact for linear fields, rows summing to exactly 1
    t = h.transfer
    assert isinstance(t, sp.csr_matrix) and t.shape == (out.n_points, before.n_points)
    np.testing.assert_allclose(t @ linear(before.points), linear(out.points), atol=1e-12)
    assert (np.asarray(t.sum(axis=1)).ravel() == 1.0).all()
    assert (t.data > 0).all()
    # data: point data interpolated, cell data from the input tet, faces in tagged faces
    np.testing.assert_allclose(out.point_data["f"], linear(out.points), atol=1e-12)
    np.testing.assert_array_equal(out.cell_data["c"], inp.cell_data["c"][h.root])
    src = inp.faces[out.face_data["tag"] - 100]
    a, b, c = (inp.points[src[:, i]] for i in range(3))
    n = np.cross(b - a, c - a)
    for k in range(3):
        q = out.points[out.faces[:, k]]
        assert np.abs(np.einsum("fd,fd->f", q - a, n)).max() < 1e-12
    # the forest: a leaf's level is its depth, its parent one level up, same root
    assert (h.level >= 0).all() and h.level.shape == (out.n_tets,)
    inner = h.parent >= 0
    assert (h.level[~inner] == 0).all() and (h.level[inner] > 0).all()


def coarsen_all(h, inp: tripart.TetMesh) -> int:
    steps = 0
    while True:
        before = h.mesh
        s = h.coarsen(np.ones(h.n_tets, bool))
        check_step(h, inp, before)
        steps += 1
        if s.n_regular == 0:
            break
        assert steps < 200
    m = h.mesh
    for x, y in ((m.points, inp.points), (m.tets, inp.tets), (m.faces, inp.faces)):
        np.testing.assert_array_equal(x, y)
        assert x.dtype == y.dtype
    np.testing.assert_array_equal(m.face_data["tag"], inp.face_data["tag"])
    np.testing.assert_array_equal(m.point_data["f"], inp.point_data["f"])
    return steps


def test_dispatch_and_families():
    mesh = kuhn_cube(1)
    h = tripart.AdaptiveMesh(mesh)
    assert isinstance(h, AdaptiveTetMesh) and isinstance(h, tripart.AdaptiveMesh)
    assert h.family == "bisect" and h.n_tets == 6 and h.max_level == 0
    assert tripart.AdaptiveMesh(mesh, family="8t-le").family == "8t-le"
    with pytest.raises(ValueError, match="unknown family"):
        tripart.AdaptiveMesh(mesh, family="trisect")
    with pytest.raises(ValueError, match="no tet is marked"):
        h.refine([])
    assert type(tripart.AdaptiveMesh(tripart.examples.example("pentagon"))) is tripart.AdaptiveMesh


@pytest.mark.parametrize("seed", [0, 1])
def test_delaunay_refine_coarsen(seed):
    inp = delaunay(seed, 25)
    h = tripart.AdaptiveMesh(inp)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        before = h.mesh
        marked = rng.random(h.n_tets) < 0.15
        s = h.refine(marked)
        check_step(h, inp, before)
        assert s.n_regular >= marked.sum() and s.n_triangles_out == h.n_tets
    assert h.max_level >= 2
    before = h.mesh  # a partial coarsening conforms as well
    h.coarsen(rng.random(h.n_tets) < 0.7)
    check_step(h, inp, before)
    coarsen_all(h, inp)


@pytest.mark.parametrize("k", [1, 2])
def test_kuhn_cube_ties_and_dyadic_volumes(k):
    inp = kuhn_cube(k)
    h = tripart.AdaptiveMesh(inp)
    for marks in ([0], lambda c: c[:, 0] + c[:, 1] < 0.6, np.arange(3)):
        before = h.mesh
        h.refine(marks)
        check_step(h, inp, before)
        s = 2 ** (h.max_level + 1) * k  # dyadic coordinates: volumes as integers, exact
        xi = np.rint(h.mesh.xyz * s).astype(np.int64)
        assert np.array_equal(xi, h.mesh.xyz * s)
        d = xi[:, 1:] - xi[:, :1]
        vol = (d[:, 0] * np.cross(d[:, 1], d[:, 2])).sum(axis=1)
        assert vol.sum() == 6 * s**3 and (vol > 0).all()
    coarsen_all(h, inp)


def test_refine_again_after_coarsening_gives_the_same_mesh():
    inp = delaunay(3, 30)
    h = tripart.AdaptiveMesh(inp)
    h.refine([0, 5])
    first = h.mesh
    coarsen_all(h, inp)
    h.refine([0, 5])
    np.testing.assert_array_equal(h.mesh.points, first.points)
    np.testing.assert_array_equal(h.mesh.tets, first.tets)


def test_coarsen_keeps_a_midpoint_that_an_unmarked_tet_has():
    inp = kuhn_cube(1)
    h = tripart.AdaptiveMesh(inp)
    h.refine([0])
    m = h.mesh
    keep = int(np.flatnonzero((m.tets >= inp.n_points).any(axis=1))[0])
    marked = np.ones(m.n_tets, bool)
    marked[keep] = False
    h.coarsen(marked)
    check_step(h, inp, m)
    kept = np.sort(m.xyz[keep], axis=0)  # the unmarked tet is still a leaf, by geometry
    assert any(np.array_equal(np.sort(x, axis=0), kept) for x in h.mesh.xyz)


def test_skfem_input_and_repr():
    skfem = pytest.importorskip("skfem")
    h = tripart.AdaptiveMesh(skfem.MeshTet())
    h.refine([0])
    assert "tetrahedra" in repr(h) and h.mesh.n_tets > 5
    with pytest.raises(NotImplementedError):
        h.min_angle_bound()
    with pytest.raises(ValueError, match="whole number"):
        h.level_mesh(-1)


@pytest.mark.parametrize("k", [1, 2])
def test_level_meshes_conform_and_prolongation_is_exact(k):
    inp = delaunay(6, 25) if k == 1 else kuhn_cube(2)
    h = tripart.AdaptiveMesh(inp)
    rng = np.random.default_rng(k)
    for _ in range(3):
        h.refine(rng.random(h.n_tets) < 0.2)
    levels = [h.level_mesh(j) for j in range(h.max_level + 1)]
    for x, y in ((levels[0].tets, inp.tets), (levels[0].points, inp.points),
                 (levels[-1].tets, h.mesh.tets), (levels[-1].faces, h.mesh.faces)):  # fmt: skip
        np.testing.assert_array_equal(x, y)
    for j, (c, f) in enumerate(pairwise(levels)):
        check_conforming(inp, f)
        p = h.prolongation(j)
        assert p.shape == (f.n_points, c.n_points) and f.n_tets >= c.n_tets
        np.testing.assert_allclose(p @ linear(c.points), linear(f.points), atol=1e-12)
        assert (np.asarray(p.sum(axis=1)).ravel() == 1.0).all()
        kept = np.isin(f.points.view("f8,f8,f8"), c.points.view("f8,f8,f8")).ravel()
        assert kept.sum() == c.n_points  # nested: the coarse points are fine points


@settings(max_examples=6, deadline=None)
@given(st.integers(0, 10**6), st.lists(st.booleans(), min_size=2, max_size=4))
def test_random_mark_sequences(seed, kinds):
    inp = delaunay(seed % 7, 12)
    h = tripart.AdaptiveMesh(inp)
    rng = np.random.default_rng(seed)
    for refine in kinds:
        before = h.mesh
        marked = rng.random(h.n_tets) < 0.2
        marked[rng.integers(h.n_tets)] = True
        (h.refine if refine or h.max_level == 0 else h.coarsen)(marked)
        check_step(h, inp, before)
    coarsen_all(h, inp)


def test_a_first_step_is_refine_local():
    inp = delaunay(5, 30)
    marked = np.random.default_rng(5).random(inp.n_tets) < 0.2
    h = tripart.AdaptiveMesh(inp)
    h.refine(marked)
    r = tripart.refine_local(inp, marked)
    for a, b in ((h.mesh.points, r.mesh.points), (h.mesh.tets, r.mesh.tets),
                 (h.mesh.faces, r.mesh.faces), (h.root, r.parent)):  # fmt: skip
        np.testing.assert_array_equal(a, b)


def test_step_stats_speak_of_tets():
    import tripart

    cube = tripart.TetMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1], [0, 1, 0]],
                           [[0, 1, 2, 3], [0, 2, 4, 3]])  # fmt: skip
    text = tripart.AdaptiveMesh(cube).refine([1]).format()
    assert "tets 2 -> 4" in text and "points 5 -> 6" in text
    assert "triangle" not in text and "regularly" not in text


def test_the_transfer_is_of_the_last_step_when_read_late():
    """The refine transfer is made on first use: read after a later refine, it is that
    later step's (rows of the mesh now, columns of the mesh before it), exact for a
    linear field and with rows summing to 1; read between, the same matrix."""
    m = delaunay(3, 60)
    a, b = AdaptiveTetMesh(m), AdaptiveTetMesh(m)
    for h in (a, b):
        h.refine(np.arange(h.n_tets) % 3 == 0)
    before = a.mesh.points.copy()
    a.transfer  # read between the steps (b's is never read)
    for h in (a, b):
        h.refine(np.arange(h.n_tets) % 4 == 0)
    for h in (a, b):
        t = h.transfer
        assert t.shape == (h.mesh.n_points, len(before))
        f = before @ [1.0, -2.0, 0.5] + 3
        assert np.allclose(t @ f, h.mesh.points @ [1.0, -2.0, 0.5] + 3, rtol=0, atol=1e-12)
        assert np.array_equal(np.asarray(t.sum(axis=1)).ravel(), np.ones(h.mesh.n_points))
    assert (a.transfer != b.transfer).nnz == 0
