"""Global refinement of tetrahedral meshes: conformity, volumes, orientation, parents,
interpolation and faces, checked by oracles written here (not the code under test)."""

import itertools
from collections import Counter
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tet_meshes import KUHN, REGULAR, delaunay, kuhn_cubes, positive

import tripart

SCHEMES = ("8t-le", "8t-red")


def det3(p, t):
    d = p[t[:, 1:]] - p[t[:, :1]]
    return np.einsum("mi,mi->m", d[:, 0], np.cross(d[:, 1], d[:, 2]))


def face_counts(tets):
    return Counter(f for t in tets.tolist() for f in itertools.combinations(sorted(t), 3))


def check_conforming(refined, source):
    """Every face of two tets or on the input's boundary; no point inside another's edge."""
    p = refined.points
    counts = face_counts(refined.tets)
    assert max(counts.values()) <= 2
    outer = [f for f, c in counts.items() if c == 1]
    # boundary faces lie in the input's boundary triangles, and cover them exactly
    src = [f for f, c in face_counts(source.tets).items() if c == 1]
    sp = source.points
    area = lambda x: np.linalg.norm(np.cross(x[1] - x[0], x[2] - x[0])) / 2
    total = sum(area(p[list(f)]) for f in outer)
    assert total == pytest.approx(sum(area(sp[list(f)]) for f in src), rel=1e-12)
    # every outer face's centroid on the plane of some input boundary face (all pairs)
    c = p[np.array(outer)].mean(axis=1)  # (k, 3)
    a, b, d = (sp[np.array(src)[:, i]] for i in range(3))  # (s, 3) each
    n = np.cross(b - a, d - a)
    off = np.abs(np.einsum("ksi,si->ks", c[:, None] - a[None], n))
    assert (off <= 1e-9 * np.linalg.norm(n, axis=1) ** 1.5).any(axis=1).all()
    # no hanging point: no mesh point strictly inside a mesh edge (geometry, brute force)
    edges = np.array(sorted({tuple(sorted(e)) for t in refined.tets.tolist()
                             for e in itertools.combinations(t, 2)}))
    a, b = p[edges[:, 0]], p[edges[:, 1]]
    ab = np.linalg.norm(b - a, axis=1)
    for lo in range(0, len(p), 64):
        q = p[lo : lo + 64]
        da = np.linalg.norm(q[None] - a[:, None], axis=2)
        db = np.linalg.norm(q[None] - b[:, None], axis=2)
        inside = (da + db - ab[:, None] < 1e-9 * ab[:, None]) & (da > 1e-9) & (db > 1e-9)
        assert not inside.any()


def check_parents(refined, parent, source):
    p, sp = refined.points, source.points
    vol = det3(p, refined.tets) / 6
    assert (vol > 0).all()  # orientation kept (the input is positive)
    sums = np.bincount(parent, vol, minlength=source.n_tets)
    # to rounding: the error of a determinant scales with the tet's size cubed, not with
    # its volume (a flat tet of volume 2.6e-7 in a box of 0.46 summed to 1.3e-11 relative)
    size3 = np.ptp(sp[source.tets], axis=1).max(axis=1) ** 3
    exact = det3(sp, source.tets) / 6
    assert (np.abs(sums - exact) <= 1e-12 * np.abs(exact) + 1e-14 * size3).all()
    # every child's vertices inside its parent: barycentric coordinates >= 0
    par = sp[source.tets[parent]]
    mat = np.transpose(par[:, 1:] - par[:, :1], (0, 2, 1))
    for k in range(4):
        lam = np.linalg.solve(mat, (p[refined.tets[:, k]] - par[:, 0])[..., None])[..., 0]
        assert (lam >= -1e-9).all() and (lam.sum(1) <= 1 + 1e-9).all()


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("mesh", [delaunay(14, 0), delaunay(10, 3), kuhn_cubes(1)],
                         ids=["delaunay14", "delaunay10", "kuhn"])
def test_refined_meshes_are_conforming_and_tile_their_parents(scheme, mesh):
    r = tripart.refine(mesh, scheme, levels=1)
    assert r.mesh.n_tets == 8 * mesh.n_tets and r.mesh.n_points == mesh.n_points + len(mesh.edges)
    check_conforming(r.mesh, mesh)
    check_parents(r.mesh, r.parent, mesh)
    r2 = tripart.refine(mesh, scheme, levels=2)
    check_conforming(r2.mesh, mesh)
    check_parents(r2.mesh, r2.parent, mesh)


@pytest.mark.parametrize("scheme", SCHEMES)
@settings(max_examples=12, deadline=None)
@given(n=st.integers(5, 14), seed=st.integers(0, 2**32 - 1), ties=st.booleans())
def test_random_meshes(scheme, n, seed, ties):
    rng = np.random.default_rng(seed)
    pts = rng.integers(0, 3, (n, 3)).astype(float) if ties else rng.random((n, 3))
    pts = np.unique(pts, axis=0)
    if len(pts) < 5 or np.linalg.matrix_rank(pts[1:] - pts[0]) < 3:
        return
    from scipy.spatial import Delaunay

    t = Delaunay(pts).simplices
    # grid points can give flat tets of four coplanar points; dropping them would leave
    # overlapping faces (a non-conforming input), so such point sets are not used
    if len(t) == 0 or (np.abs(det3(pts, t)) <= 1e-9).any():
        return
    mesh = tripart.TetMesh(pts, positive(pts, t))
    r = tripart.refine(mesh, scheme)
    check_conforming(r.mesh, mesh)
    check_parents(r.mesh, r.parent, mesh)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_kuhn_cubes_exact_volumes(scheme):
    mesh = kuhn_cubes(2)
    r = tripart.refine(mesh, scheme, levels=2)
    p = [[Fraction(v) for v in row] for row in r.mesh.points.tolist()]  # dyadic: exact

    def vol(t):
        a, b, c, d = (p[i] for i in t)
        u, v, w = ([x - y for x, y in zip(q, a, strict=True)] for q in (b, c, d))
        return (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
                + u[2] * (v[0] * w[1] - v[1] * w[0])) / 6

    vols = [vol(t) for t in r.mesh.tets.tolist()]
    assert sum(vols) == 8 and set(vols) == {Fraction(1, 6 * 64)}
    check_conforming(r.mesh, mesh)


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("tet", [REGULAR, KUHN, np.array([[0, 0, 0], [3, 0, 0], [1, 2, 0], [1, 1, 2]])])
def test_a_one_tet_mesh_is_the_partition_of_the_tet(scheme, tet):
    tet = tet.astype(float)
    if det3(tet, np.array([[0, 1, 2, 3]]))[0] < 0:
        tet = tet[[0, 1, 3, 2]]
    r = tripart.refine(tripart.TetMesh(tet, [[0, 1, 2, 3]]), scheme)
    assert np.array_equal(r.mesh.points[r.mesh.tets], tripart.partition(scheme, tet))


def test_two_regular_tets_on_a_face_are_conforming():
    apex = -REGULAR[0] * 5 / 3  # the reflection of vertex 0 through the face 1 2 3
    pts = np.vstack([REGULAR, apex]).astype(float)
    mesh = tripart.TetMesh(pts, positive(pts, np.array([[0, 1, 2, 3], [4, 1, 2, 3]])))
    for scheme in SCHEMES:
        r = tripart.refine(mesh, scheme, levels=2)
        check_conforming(r.mesh, mesh)
        check_parents(r.mesh, r.parent, mesh)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_data_faces_determinism(scheme):
    mesh = kuhn_cubes(2)
    bf = mesh.boundary_faces
    a = np.array([0.3, -1.2, 2.0])
    m = tripart.TetMesh(mesh.points, mesh.tets, point_data={"u": mesh.points @ a + 0.5},
                        cell_data={"c": np.arange(mesh.n_tets) * 10}, faces=bf,
                        face_data={"tag": np.arange(len(bf)) + 100})
    r = tripart.refine(m, scheme, levels=2)
    out = r.mesh
    assert np.allclose(out.point_data["u"], out.points @ a + 0.5, rtol=0, atol=1e-12)
    assert (out.cell_data["c"] == r.parent * 10).all()
    # each refined face: a face of the refined tets, inside its parent face, same normal
    faces = face_counts(out.tets)
    assert len(out.faces) == 16 * len(bf)
    assert all(tuple(sorted(f)) in faces for f in out.faces.tolist())
    parent_face = out.face_data["tag"] - 100
    x, px = out.points[out.faces], mesh.points[bf[parent_face]]
    n, pn = (np.cross(y[:, 1] - y[:, 0], y[:, 2] - y[:, 0]) for y in (x, px))
    assert np.allclose(np.cross(n, pn), 0) and (np.einsum("ki,ki->k", n, pn) > 0).all()
    assert np.allclose(np.bincount(parent_face, np.linalg.norm(n, axis=1)),
                       np.linalg.norm(pn[np.unique(parent_face, return_index=True)[1]], axis=1))
    # the faces' triangles are exactly the refined mesh's boundary
    assert sorted(map(tuple, np.sort(out.faces, 1).tolist())) == sorted(
        f for f, c in faces.items() if c == 1)
    again = tripart.refine(m, scheme, levels=2)
    for u, v in ((out.points, again.mesh.points), (out.tets, again.mesh.tets),
                 (out.faces, again.mesh.faces), (r.parent, again.parent)):
        assert np.array_equal(u, v)
    w = tripart.refine(m, scheme, levels=2, workers=2)
    assert np.array_equal(w.mesh.tets, out.tets)
    assert np.array_equal(m.refined(scheme, levels=2).tets, out.tets)


def test_refusals_and_bad_faces():
    mesh = kuhn_cubes(1)
    with pytest.raises(ValueError, match="'le' cannot refine a mesh conformingly"):
        tripart.refine(mesh, "le")
    with pytest.raises(ValueError, match="'7t-le' has dimension 2: it partitions triangles"):
        tripart.refine(mesh, "7t-le")
    with pytest.raises(ValueError, match="soup mode"):
        tripart.refine(mesh, "8t-le", soup=True)
    far = tripart.TetMesh(np.vstack([mesh.points, [[5, 5, 5]]]), mesh.tets, faces=[[0, 1, 8]])
    with pytest.raises(ValueError, match=r"face 0 \[0, 1, 8\] is not a face"):
        tripart.refine(far, "8t-red")
    r = tripart.refine(mesh, "8t-le", levels=0)
    assert r.mesh is mesh and r.parent.tolist() == list(range(6))


def test_red_against_scikit_fem():
    """scikit-fem's MeshTet1.refined() is red refinement with its own diagonal rule: the
    same points and volume; our diagonal is never longer than the one it took."""
    skfem = pytest.importorskip("skfem")
    mesh = delaunay(60, 21)
    sk = skfem.MeshTet1(mesh.points.T.copy(), mesh.tets.T.copy()).refined()
    ours = tripart.refine(mesh, "8t-red").mesh
    assert sk.t.shape[1] == ours.n_tets
    ids = {tuple(np.round(p, 12)): i for i, p in enumerate(ours.points)}
    assert len(ids) == ours.n_points == sk.p.shape[1]
    to_ours = np.array([ids[tuple(np.round(p, 12))] for p in sk.p.T])
    sk_tets = to_ours[sk.t.T]
    assert np.abs(det3(ours.points, sk_tets)).sum() / 6 == pytest.approx(mesh.volumes.sum())

    def diagonals(tets):
        """For each input tet, the squared length of the octahedron diagonal used."""
        edges = {tuple(sorted(e)) for t in tets.tolist() for e in itertools.combinations(t, 2)}
        n, te, p = mesh.n_points, mesh.tet_edges, ours.points
        out = np.zeros(mesh.n_tets)
        for k, (a, b) in enumerate(((0, 5), (1, 4), (2, 3))):
            for i in range(mesh.n_tets):
                u, v = n + te[i, a], n + te[i, b]
                if (min(u, v), max(u, v)) in edges:
                    out[i] = ((p[u] - p[v]) ** 2).sum()
        return out

    mine, theirs = diagonals(ours.tets), diagonals(sk_tets)
    assert (mine > 0).all() and (theirs > 0).all()
    assert (mine <= theirs).all() and (mine < theirs).any()


def test_the_check_of_the_children_names_the_input_tet():
    from tripart.refinement.tets import _check_children

    good = tripart.refine(kuhn_cubes(1), "8t-le")
    _check_children(good.mesh, good.parent, "8t-le", 1)  # no error
    tets = good.mesh.tets.copy()
    tets[13] = tets[13][[0, 1, 3, 2]]  # inverted
    bad = tripart.TetMesh(good.mesh.points, tets, validate=False)
    with pytest.raises(ValueError, match=f"level 1: a child of input tet {good.parent[13]} is"):
        _check_children(bad, good.parent, "8t-le", 1)
    tets = tets.copy()  # (the mesh froze the array)
    tets[40] = tets[40][[0, 1, 3, 2]]  # another, in the second of two blocks: the first named
    bad = tripart.TetMesh(good.mesh.points, tets, validate=False)
    for workers in (1, 2, 3):
        with pytest.raises(ValueError, match=f"input tet {good.parent[13]} is"):
            _check_children(bad, good.parent, "8t-le", 1, workers=workers)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_every_child_has_an_eighth_of_its_parents_volume(scheme):
    # what the screened orientation check rests on: on even integer coordinates every
    # midpoint, and so every determinant here, is exact in double precision
    rng = np.random.default_rng(5)
    p = 4.0 * rng.integers(-50, 50, (40, 3))
    t = np.array([rng.choice(40, 4, replace=False) for _ in range(30)])
    t = positive(p, t)
    t = t[det3(p, t) > 0]
    mesh = tripart.TetMesh(p, t)
    r = tripart.refine(mesh, scheme, levels=2)
    assert (det3(r.mesh.points, r.mesh.tets) * 64 == det3(p, t)[r.parent]).all()


def _nearly_flat(offset=1e4, h=1e-11):
    """A fat tet and a nearly flat one (``6 |V| = h``), far from the origin."""
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1 / 3, 1 / 3, h], [0, 0, -1]]) + offset
    return tripart.TetMesh(p, [[0, 2, 1, 4], [0, 1, 2, 3]])


@pytest.mark.parametrize("scheme", SCHEMES)
def test_a_nearly_flat_tet_stops_the_refinement(scheme):
    mesh = _nearly_flat()
    assert tripart.refine(mesh, scheme, levels=2).mesh.n_tets == 128
    with pytest.raises(ValueError, match=f"^{scheme} level 3: a child of input tet 1 is"):
        tripart.refine(mesh, scheme, levels=3)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_the_screened_check_agrees_with_the_check_of_every_child(scheme):
    from tripart.refinement.tets import _check_children, refine_tets_once

    def outcome(*args, **kw):
        try:
            _check_children(*args, **kw)
        except ValueError as e:
            return str(e)
        return None

    rng = np.random.default_rng(3)
    raised = 0
    for _ in range(40):  # nearly flat tets, near and far from the origin
        p = rng.random((4, 3))
        p[3] = p[:3].mean(axis=0) + 0.3 * (p[1] - p[0]) + 10 ** rng.uniform(-11, -8) * rng.random(3)
        p += 10 ** rng.uniform(0, 6)
        try:
            coarse = tripart.TetMesh(p, positive(p, np.array([[0, 1, 2, 3]])))
        except ValueError:  # too flat for the mesh itself
            continue
        root = np.arange(1)
        for level in (1, 2, 3):
            fine, step = refine_tets_once(coarse, scheme)
            root = root[step]
            full = outcome(fine, root, scheme, level)
            assert outcome(fine, root, scheme, level, coarse=coarse) == full
            if full:
                raised += 1
                break
            coarse = fine
    assert raised > 0  # some of them did reach a bad child


@pytest.mark.parametrize("scheme", SCHEMES)
def test_threads_give_the_same_result(scheme):
    # every output array, and the topology handed to the next level, for 1 to 3 threads
    mesh = delaunay(400, 11)
    m = tripart.TetMesh(mesh.points, mesh.tets, cell_data={"c": np.arange(mesh.n_tets)},
                        faces=mesh.boundary_faces)  # fmt: skip
    one = tripart.refine(m, scheme, levels=2, workers=1)
    for workers in (2, 3):
        r = tripart.refine(m, scheme, levels=2, workers=workers)
        for a, b in ((one.mesh.points, r.mesh.points), (one.mesh.tets, r.mesh.tets),
                     (one.parent, r.parent), (one.mesh.faces, r.mesh.faces),
                     (one.mesh.cell_data["c"], r.mesh.cell_data["c"])):  # fmt: skip
            assert a.dtype == b.dtype and np.array_equal(a, b)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_tagged_inner_faces_split_like_the_tets(scheme):
    mesh = delaunay(25, 8)
    inner = np.array([f for f, c in face_counts(mesh.tets).items() if c == 2])
    m = tripart.TetMesh(mesh.points, mesh.tets, faces=inner, face_data={"k": np.arange(len(inner))},
                        point_data={"ids": np.arange(mesh.n_points)})
    with pytest.warns(UserWarning, match="point data 'ids' is not floating point"):
        r = tripart.refine(m, scheme, levels=2)
    counts = face_counts(r.mesh.tets)
    assert len(r.mesh.faces) == 16 * len(inner) and "ids" not in r.mesh.point_data
    assert all(counts.get(tuple(sorted(f))) == 2 for f in r.mesh.faces.tolist())
    assert (np.bincount(r.mesh.face_data["k"]) == 16).all()


@pytest.mark.parametrize("scheme", SCHEMES)
def test_workers_1_and_2_give_identical_results(scheme):
    """Every array of the result, data and faces included, whatever ``workers`` is; a
    bad count is refused as for triangles."""
    m = delaunay(400, seed=11)
    bf = m.boundary_faces
    rng = np.random.default_rng(3)
    m = tripart.TetMesh(m.points, m.tets, point_data={"u": rng.random(m.n_points)},
                        cell_data={"c": np.arange(m.n_tets)}, faces=bf,
                        face_data={"tag": np.arange(len(bf))})  # fmt: skip
    runs = [tripart.refine(m, scheme, levels=2, workers=w) for w in (1, 2, None)]
    one = runs[0]
    assert one.mesh.n_tets == m.n_tets * 64
    for other in runs[1:]:
        assert np.array_equal(one.parent, other.parent)
        for name in ("points", "tets", "faces"):
            assert np.array_equal(getattr(one.mesh, name), getattr(other.mesh, name)), name
        for kind in ("point_data", "cell_data", "face_data"):
            a, b = getattr(one.mesh, kind), getattr(other.mesh, kind)
            assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="workers"):
            tripart.refine(m, scheme, workers=bad)
    with pytest.raises(TypeError, match="workers"):
        tripart.refine(m, scheme, workers="2")
