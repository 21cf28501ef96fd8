"""Local refinement of tetrahedral meshes by longest-edge bisection (``tripart.refine_local``
on a ``TetMesh``), checked by oracles written here: faces counted by sorted vertex
triples, hanging points found by geometry, volumes, orientation, containment, P1 data."""

from __future__ import annotations

from itertools import permutations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import Delaunay, cKDTree

import tripart

FACES = np.array([[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]])
EDGES = np.array([[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]])


def det6(x: np.ndarray) -> np.ndarray:
    """Six times the signed volume of tetrahedra ``(m, 4, 3)``."""
    d = x[:, 1:] - x[:, :1]
    return np.linalg.det(d)


def oriented(points, tets) -> np.ndarray:
    tets = np.array(tets)
    neg = det6(np.asarray(points, float)[tets]) < 0
    tets[np.ix_(neg, [2, 3])] = tets[np.ix_(neg, [3, 2])]
    return tets


def with_boundary(points, tets) -> tripart.TetMesh:
    """A mesh whose faces are its boundary triangles, tagged by their row, with a linear
    point field and a cell tag."""
    points = np.asarray(points, float)
    tets = oriented(points, tets)
    f = tets[:, FACES].reshape(-1, 3)
    key = np.sort(f, axis=1)
    _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    bnd = f[first[counts == 1]]
    lin = points @ np.array([1.0, -2.0, 0.5]) + 3.0
    return tripart.TetMesh(
        points, tets, point_data={"f": lin}, cell_data={"c": np.arange(len(tets)) * 10},
        faces=bnd, face_data={"tag": np.arange(len(bnd)) + 100},
    )  # fmt: skip


def delaunay(seed: int, n: int = 50) -> tripart.TetMesh:
    p = np.random.default_rng(seed).random((n, 3))
    return with_boundary(p, Delaunay(p).simplices)


def kuhn_cube(k: int) -> tripart.TetMesh:
    """The Freudenthal (Kuhn) mesh of the unit cube: ``k^3`` cubes, six tets each."""
    g = np.stack(np.meshgrid(*[np.arange(k + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = lambda c: (c[..., 0] * (k + 1) + c[..., 1]) * (k + 1) + c[..., 2]
    corners = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3)
    tets = []
    for perm in permutations(range(3)):
        v = [corners]
        for axis in perm:
            v.append(v[-1] + np.eye(3, dtype=int)[axis])
        tets.append(np.stack([idx(x) for x in v], axis=1))
    return with_boundary(g / k, np.concatenate(tets))


REGULAR = with_boundary([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], [[0, 1, 2, 3]])


def check_conforming(inp: tripart.TetMesh, out: tripart.TetMesh, tiles: bool = True) -> None:
    """Every inner face in exactly two tets; the faces of one tet are exactly the output's
    tracked faces (the children of the input boundary); no point inside an edge. With
    ``tiles`` the output boundary has the input's area (false: points moved onto a
    geometry)."""
    f = np.sort(out.tets[:, FACES].reshape(-1, 3), axis=1)
    uniq, counts = np.unique(f, axis=0, return_counts=True)
    assert counts.max() <= 2
    boundary = uniq[counts == 1]
    tracked = np.unique(np.sort(out.faces, axis=1), axis=0)
    assert len(tracked) == len(out.faces)  # no face twice
    np.testing.assert_array_equal(boundary, tracked)
    # area: the output boundary tiles the input boundary
    area = lambda p, t: np.linalg.norm(
        np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]]), axis=1).sum()  # fmt: skip
    assert not tiles or np.isclose(area(out.points, out.faces), area(inp.points, inp.faces),
                                   rtol=1e-12)  # fmt: skip
    # no hanging point: no point strictly inside an edge (by geometry: every point in the
    # ball around the edge, found by a k-d tree, measured)
    e = np.unique(np.sort(out.tets[:, EDGES].reshape(-1, 2), axis=1), axis=0)
    p = out.points
    x0, x1 = p[e[:, 0]], p[e[:, 1]]
    length = np.linalg.norm(x1 - x0, axis=1)
    found = cKDTree(p).query_ball_point((x0 + x1) / 2, 0.5 * length * (1 + 1e-6))
    edge = np.repeat(np.arange(len(e)), [len(f) for f in found])
    pt = np.concatenate([np.asarray(f, dtype=np.int64) for f in found])
    x0, d = x0[edge], (x1 - x0)[edge]
    t = np.einsum("ed,ed->e", p[pt] - x0, d) / np.einsum("ed,ed->e", d, d)
    dist = np.linalg.norm(p[pt] - (x0 + t[:, None] * d), axis=1) / length[edge]
    inside = (t > 1e-9) & (t < 1 - 1e-9) & (dist < 1e-9)
    assert not inside.any(), "a point lies inside an edge"


def check_result(inp: tripart.TetMesh, r) -> None:
    out = r.mesh
    check_conforming(inp, out)
    x = out.xyz
    v = det6(x)
    assert (v > 0).all()  # orientation kept
    # volumes: children of each input tet add up to it
    per = np.bincount(r.parent, weights=v, minlength=inp.n_tets)
    xi = inp.xyz
    size = ((xi[:, EDGES[:, 1]] - xi[:, EDGES[:, 0]]) ** 2).sum(axis=2).max(axis=1) ** 1.5
    assert (np.abs(per - det6(xi)) <= 1e-12 * size).all()  # rounding: relative to l^3
    # containment: every child's centroid inside its parent (barycentric coordinates)
    par = inp.xyz[r.parent]
    c = x.mean(axis=1)
    basis = np.swapaxes(par[:, 1:] - par[:, :1], 1, 2)
    lam = np.linalg.solve(basis, (c - par[:, 0])[..., None])[..., 0]
    bary = np.concatenate([1 - lam.sum(axis=1, keepdims=True), lam], axis=1)
    assert bary.min() > 1e-9
    # P1 data exact, cell data inherited, face tags: each face inside its tagged input face
    lin = out.points @ np.array([1.0, -2.0, 0.5]) + 3.0
    np.testing.assert_allclose(out.point_data["f"], lin, atol=1e-12)
    np.testing.assert_array_equal(out.cell_data["c"], inp.cell_data["c"][r.parent])
    src = inp.faces[out.face_data["tag"] - 100]
    a, b, cc = (inp.points[src[:, i]] for i in range(3))
    n = np.cross(b - a, cc - a)
    for k in range(3):  # every vertex of the child in the plane and inside the parent face
        q = out.points[out.faces[:, k]]
        assert np.abs(np.einsum("fd,fd->f", q - a, n)).max() < 1e-12
        for u, w in ((a, b), (b, cc), (cc, a)):
            assert (np.einsum("fd,fd->f", np.cross(w - u, q - u), n) > -1e-12).all()
    # the parent map: children of each input tet contiguous, in input order
    assert (np.diff(r.parent) >= 0).all()
    assert r.parent.shape == (out.n_tets,)


def check_longest_bisected(inp: tripart.TetMesh, out: tripart.TetMesh, marked) -> None:
    """The midpoint of (one of the) longest edges of every marked tet is an output point."""
    x = inp.xyz[marked]
    l2 = ((x[:, EDGES[:, 1]] - x[:, EDGES[:, 0]]) ** 2).sum(axis=2)
    mids = (x[:, EDGES[:, 0]] + x[:, EDGES[:, 1]]) / 2
    d = np.linalg.norm(mids[:, :, None] - out.points[None, None], axis=3).min(axis=2)
    longest = l2 >= l2.max(axis=1, keepdims=True) * (1 - 1e-12)
    assert (np.where(longest, d, np.inf).min(axis=1) < 1e-12).all()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_delaunay_random_marks(seed):
    mesh = delaunay(seed)
    marked = np.random.default_rng(seed + 10).random(mesh.n_tets) < 0.1
    r = tripart.refine_local(mesh, marked)
    check_result(mesh, r)
    check_longest_bisected(mesh, r.mesh, marked)
    assert r.stats.n_marked == marked.sum()
    assert r.stats.n_refined == np.count_nonzero(np.bincount(r.parent) > 1)
    assert r.stats.n_triangles_out == r.mesh.n_tets and r.stats.cells == "tets"
    assert r.family == "bisect"


@pytest.mark.parametrize("k", [1, 2])
def test_kuhn_cube_ties(k):
    mesh = kuhn_cube(k)
    for marked in ([0], [mesh.n_tets - 1, 3], np.ones(mesh.n_tets, bool)):
        r = tripart.refine_local(mesh, marked)
        check_result(mesh, r)
        # dyadic coordinates: exact volumes as integers
        s = 2 ** (r.stats.closure_rounds + 2) * k
        xi = np.rint(r.mesh.xyz * s).astype(np.int64)
        assert np.array_equal(xi, r.mesh.xyz * s)
        d = xi[:, 1:] - xi[:, :1]
        v = (d[:, 0] * np.cross(d[:, 1], d[:, 2])).sum(axis=1)
        assert v.sum() == s**3 * 6 and (v > 0).all()


def test_regular_tet_one_bisection():
    r = tripart.refine_local(REGULAR, [0])
    assert r.mesh.n_tets == 2 and r.mesh.n_points == 5
    p = r.mesh.points
    m = 4  # the new point: the midpoint of the longest edge, here edge 01 (ties by ids)
    np.testing.assert_array_equal(p[m], (p[0] + p[1]) / 2)
    assert [sorted(t) for t in r.mesh.tets.tolist()] == [[0, 2, 3, 4], [1, 2, 3, 4]]
    assert len(r.mesh.faces) == 6  # the two faces on edge 01 cut in two
    check_result(REGULAR, r)


def test_nothing_marked_gives_the_input():
    mesh = delaunay(3)
    r = tripart.refine_local(mesh, np.zeros(mesh.n_tets, bool))
    np.testing.assert_array_equal(r.mesh.points, mesh.points)
    np.testing.assert_array_equal(r.mesh.tets, mesh.tets)
    np.testing.assert_array_equal(r.mesh.faces, mesh.faces)
    np.testing.assert_array_equal(r.parent, np.arange(mesh.n_tets))
    assert r.stats.n_new_points == 0 and len(r.split_edges) == 0


def test_all_marked_and_deterministic():
    mesh = delaunay(4)
    r1 = tripart.refine_local(mesh, np.ones(mesh.n_tets, bool))
    r2 = tripart.refine_local(mesh, np.arange(mesh.n_tets))
    check_result(mesh, r1)
    for a, b in ((r1.mesh.points, r2.mesh.points), (r1.mesh.tets, r2.mesh.tets),
                 (r1.mesh.faces, r2.mesh.faces), (r1.parent, r2.parent)):  # fmt: skip
        np.testing.assert_array_equal(a, b)
    assert (np.bincount(r1.parent) >= 2).all()


def test_split_edges_are_input_edges_with_midpoints():
    mesh = delaunay(5)
    r = tripart.refine_local(mesh, [0, 1])
    e = mesh.edges[r.split_edges]
    mids = (mesh.points[e[:, 0]] + mesh.points[e[:, 1]]) / 2
    d = np.linalg.norm(mids[:, None] - r.mesh.points[None], axis=2).min(axis=1)
    assert (d < 1e-12).all()
    # and no other input edge was split: exactly the new points on input edges
    new = r.mesh.points[mesh.n_points :]
    ee = mesh.edges
    allmids = (mesh.points[ee[:, 0]] + mesh.points[ee[:, 1]]) / 2
    on = np.linalg.norm(allmids[:, None] - new[None], axis=2).min(axis=1) < 1e-12
    assert np.array_equal(np.flatnonzero(on), r.split_edges)


def test_rounds_and_callable_marks():
    mesh = kuhn_cube(2)
    corner = lambda c: np.linalg.norm(c, axis=1) < 0.5
    r = tripart.refine_local_rounds(mesh, corner, rounds=3)
    assert len(r.history) == 3
    check_result(mesh, r)
    assert r.mesh.n_tets > mesh.n_tets
    assert "tets" in str(r.stats)


def test_bad_marks_and_family():
    mesh = kuhn_cube(1)
    with pytest.raises(ValueError, match="marked tet index 6 .* the mesh has 6 tets"):
        tripart.refine_local(mesh, [6])
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        tripart.refine_local(mesh, np.ones(5, bool))
    with pytest.raises(ValueError, match="integer tet indices"):
        tripart.refine_local(mesh, [0.5])
    with pytest.raises(ValueError, match="unknown family 'trisect' for tetrahedra"):
        tripart.refine_local(mesh, [0], family="trisect")
    bad = tripart.TetMesh(mesh.points, mesh.tets, faces=[[1, 2, 4]])
    with pytest.raises(ValueError, match="not a face of the mesh's tetrahedra"):
        tripart.refine_local(bad, [0])


def test_triangles_unchanged_default_family():
    tri = tripart.examples.example("pentagon")
    a = tripart.refine_local(tri, [0])
    b = tripart.refine_local(tri, [0], family="trisect")
    np.testing.assert_array_equal(a.mesh.triangles, b.mesh.triangles)
    assert a.family == "trisect" and "triangles" in str(a.stats)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**16), share=st.floats(0.02, 0.5), n=st.integers(10, 30))
def test_hypothesis_delaunay(seed, share, n):
    mesh = delaunay(seed, n)
    marked = np.random.default_rng(seed).random(mesh.n_tets) < share
    r = tripart.refine_local(mesh, marked)
    check_result(mesh, r)


def test_the_checker_sees_a_hanging_point():
    """The oracle can fail: one tet bisected without the closure leaves hanging points."""
    mesh = kuhn_cube(1)
    t = mesh.tets[0]
    x = mesh.points[t]
    l2 = ((x[EDGES[:, 1]] - x[EDGES[:, 0]]) ** 2).sum(axis=1)
    a, b = EDGES[int(np.argmax(l2))]
    m = mesh.n_points
    points = np.vstack([mesh.points, (x[a] + x[b]) / 2])
    k1, k2 = t.copy(), t.copy()
    k1[b], k2[a] = m, m
    tets = np.vstack([k1, k2, mesh.tets[1:]])
    fake = with_boundary(points, tets)
    with pytest.raises(AssertionError):
        check_conforming(mesh, fake)


def test_family_names():
    mesh = kuhn_cube(1)
    a = tripart.refine_local(mesh, [0], family="bisect")
    b = tripart.refine_local(mesh, [0])
    np.testing.assert_array_equal(a.mesh.tets, b.mesh.tets)
    for bad in (None, 3):
        with pytest.raises(TypeError, match="a family is a name"):
            tripart.refine_local(mesh, [0], family=bad)


def test_inner_tagged_faces_are_cut_with_their_tets():
    """A tagged inner surface (the plane x = 1/2 of a Kuhn cube mesh) stays a set of faces
    of the output's tetrahedra, with its area and its tag."""
    base = kuhn_cube(2)
    f = base.tets[:, FACES].reshape(-1, 3)
    on = (base.points[f][:, :, 0] == 0.5).all(axis=1)
    inner = np.unique(np.sort(f[on], axis=1), axis=0)
    faces = np.vstack([base.faces, inner])
    tags = np.r_[np.zeros(len(base.faces), int), np.ones(len(inner), int)]
    mesh = tripart.TetMesh(base.points, base.tets, faces=faces, face_data={"t": tags})
    marks = np.flatnonzero(on)[:3] // 4  # tets with a face on the plane, and their children
    r = tripart.refine_local_rounds(mesh, marks, rounds=3)
    out = r.mesh
    own = {tuple(x) for x in np.sort(out.tets[:, FACES].reshape(-1, 3), axis=1).tolist()}
    assert all(tuple(x) in own for x in np.sort(out.faces, axis=1).tolist())
    sel = out.faces[out.face_data["t"] == 1]
    assert (out.points[sel][:, :, 0] == 0.5).all()
    p = out.points
    area = np.cross(p[sel[:, 1]] - p[sel[:, 0]], p[sel[:, 2]] - p[sel[:, 0]])
    assert np.isclose(np.linalg.norm(area, axis=1).sum() / 2, 1.0, rtol=1e-12)
    assert len(sel) > len(inner)  # the marked tets touch the plane: some faces were cut
