"""``tripart.AdaptiveMesh(tetmesh, geometry=G)``: new points on the tagged faces onto the
true geometry, round after round of bisection.

The gmsh-made ball of ``test_geometry_tets`` (an OpenCASCADE ``.geo`` meshed by the
``gmsh`` package) is refined near its boundary. The oracles are independent of the code:
each new point is found as the midpoint of two of its neighbours in the output (by its
bytes for inner points, radially projected for boundary points), radii by numpy norms,
faces counted by sorted vertex triples and hanging points by geometry
(``test_tets_local.check_conforming``), volumes by determinants.
"""

from __future__ import annotations

import re
from itertools import pairwise

import numpy as np
import pytest
from test_geometry_tets import _rows, _tagged_cube, ball  # noqa: F401  (ball: a fixture)
from test_tets_local import check_conforming, det6

import tripart
from tripart import geometry as geo

UNIT = geo.Sphere([0, 0, 0], 1.0)
TET_FACES = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]


def _linear(x):
    return x @ np.array([1.0, -2.0, 0.5]) + 3.0


@pytest.fixture(scope="module")
def skin(ball):  # noqa: F811  (the fixture imported above)
    """The ball with a linear point field ``f``."""
    m = ball[2]
    return tripart.TetMesh(m.points, m.tets, {"f": _linear(m.points)}, m.cell_data, m.faces,
                           m.face_data)  # fmt: skip


def _near_skin(mesh, side):
    """Tetrahedra with a face on the boundary, their centroid beyond x = 0.3 ``side`` (+-1)."""
    tf = np.sort(mesh.tets[:, TET_FACES].reshape(-1, 3), axis=1)
    hit = np.isin(_rows(tf), _rows(np.sort(mesh.faces, axis=1))).reshape(-1, 4).any(axis=1)
    return hit & (side * mesh.xyz.mean(axis=1)[:, 0] > 0.3)


def _chords(mesh, new):
    """For each point of ``new``: the two neighbours ``a < b`` in ``mesh`` whose midpoint
    ``a + (b - a) / 2`` it is (bytes equal), else whose midpoint projected onto the unit
    sphere it is (the nearest, to 1e-12); ``(len(new), 2)``, -1 where no pair fits, and a mask of the
    second kind."""
    e = np.unique(np.sort(mesh.tets[:, [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]]
                          .reshape(-1, 2), axis=1), axis=0)  # fmt: skip
    nbr = [[] for _ in range(mesh.n_points)]
    for a, b in e.tolist():
        nbr[a].append(b)
        nbr[b].append(a)
    out, radial = np.full((len(new), 2), -1), np.zeros(len(new), dtype=bool)
    p = mesh.points
    for i, v in enumerate(new.tolist()):
        n = np.array(sorted(nbr[v]))
        a, b = (n[k] for k in np.triu_indices(len(n), 1))
        mid = p[a] + (p[b] - p[a]) / 2
        exact = np.flatnonzero(_rows(mid) == _rows(p[v : v + 1])[0])
        if len(exact):
            out[i] = a[exact[0]], b[exact[0]]
            continue
        on = mid / np.linalg.norm(mid, axis=1, keepdims=True)
        d = np.abs(on - p[v]).max(axis=1)
        if d.min() < 1e-12:  # (the nearest: two chords can be that close to collinear)
            out[i], radial[i] = (a[np.argmin(d)], b[np.argmin(d)]), True
    return out, radial


def _step(h, inp, before, marked):
    """Refine, and check the step against the oracles; returns the new points' mask of
    the output and how many of them moved."""
    h.refine(marked)
    m = h.mesh
    check_conforming(inp, m, tiles=False)
    assert (det6(m.xyz) > 0).all()
    assert np.array_equal(m.points[: inp.n_points], inp.points)  # input points stay
    new = np.flatnonzero(~np.isin(_rows(m.points), _rows(before.points)))
    on_faces = np.zeros(m.n_points, dtype=bool)
    on_faces[m.faces.ravel()] = True
    ends, radial = _chords(m, new)
    assert (ends >= 0).all()  # every new point: a midpoint, or one moved radially
    assert np.array_equal(radial, on_faces[new])  # the moved ones: exactly those on faces
    r = np.linalg.norm(m.points[new[radial]], axis=1)
    assert np.abs(r - 1).max(initial=0) < 1e-9
    assert on_faces[ends[radial]].all()  # moved from the chord of a boundary edge
    # P1 transfer and data: a new point's value is half of each end's, moved or not
    t = h.transfer
    f = t @ before.point_data["f"]
    np.testing.assert_allclose(f, m.point_data["f"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(f[new], f[ends].mean(axis=1), rtol=0, atol=1e-12)
    assert (np.asarray(t.sum(axis=1)).ravel() == 1).all() and (t.data > 0).all()
    return on_faces & np.isin(np.arange(m.n_points), new), int(radial.sum())


def test_adaptive_ball_new_boundary_points_on_the_sphere(skin):
    h = tripart.AdaptiveMesh(skin, geometry=UNIT)
    meshes, moved = [skin], []
    for _ in range(3):
        _, k = _step(h, skin, meshes[-1], _near_skin(meshes[-1], 1))
        meshes.append(h.mesh)
        moved.append(k)
    assert sum(moved) > 100 and moved[-1] > moved[-2] > 0, moved
    # the geometry gets closer: less volume missing than with the chords
    plain = tripart.AdaptiveMesh(skin)
    for m in meshes[:-1]:
        plain.refine(_near_skin(m, 1))
    exact = 4 / 3 * np.pi
    assert abs(det6(h.mesh.xyz).sum() / 6 - exact) < abs(det6(plain.mesh.xyz).sum() / 6 - exact)
    # coarsen everything: the input, exactly; then the same steps give the same meshes
    h.coarsen(np.ones(h.n_tets, bool))
    check_conforming(skin, h.mesh, tiles=False)  # a layer of moved points out
    assert (det6(h.mesh.xyz) > 0).all()
    while h.coarsen(np.ones(h.n_tets, bool)).n_regular:
        pass
    m = h.mesh
    for a, b in ((m.points, skin.points), (m.tets, skin.tets), (m.faces, skin.faces),
                 (m.point_data["f"], skin.point_data["f"])):  # fmt: skip
        assert a.dtype == b.dtype and np.array_equal(a, b)
    for k in skin.face_data:
        assert np.array_equal(m.face_data[k], skin.face_data[k])
    again = tripart.AdaptiveMesh(skin, geometry=UNIT)
    for before, after in pairwise(meshes):
        h.refine(_near_skin(before, 1))
        again.refine(_near_skin(before, 1))
        for x in (h.mesh, again.mesh):
            assert np.array_equal(x.points, after.points) and np.array_equal(x.tets, after.tets)
            assert np.array_equal(x.faces, after.faces)


def test_a_geometry_that_moves_nothing_changes_nothing(skin):
    a = tripart.AdaptiveMesh(skin)
    b = tripart.AdaptiveMesh(skin, geometry=lambda p, t: p)
    for _ in range(2):
        marks = _near_skin(a.mesh, -1)
        a.refine(marks)
        b.refine(marks)
        for x, y in ((a.mesh.points, b.mesh.points), (a.mesh.tets, b.mesh.tets)):
            assert np.array_equal(x, y)
        assert (a.transfer != b.transfer).nnz == 0


def _squeezed(points, tags):
    """Onto the unit sphere, but onto radius 0.5 where x > 0.5: inverts tets there."""
    q = points / np.linalg.norm(points, axis=1, keepdims=True)
    q[q[:, 0] > 0.5] *= 0.5
    return q


def test_a_move_that_would_invert_a_tet_is_refused_and_the_step_undone(skin):
    h = tripart.AdaptiveMesh(skin, geometry=_squeezed)
    for _ in range(2):  # the other side: moved as on the sphere
        h.refine(_near_skin(h.mesh, -1))
    assert (np.abs(np.linalg.norm(h.mesh.points[skin.n_points :], axis=1) - 1) < 1e-9).any()
    for _ in range(4):
        m = h.mesh
        state = [m.points, m.tets, m.faces, h.level, h.node, h.transfer.toarray()]
        n_steps = len(h.history)
        try:
            h.refine(_near_skin(m, 1))
        except ValueError as exc:
            msg = str(exc)
            break
    else:
        pytest.fail("no move was refused")
    hit = re.fullmatch(r"moving new point (\d+) \(tag 2\) from (\[[^]]*\]) onto the geometry "
                       r"at (\[[^]]*\]) would leave a child of input tet (\d+) (inverted|flat); "
                       r"nothing was moved: .*", msg)  # fmt: skip
    assert hit and "\n" not in msg, msg
    old, new, tet = np.array(eval(hit[2])), np.array(eval(hit[3])), int(hit[4])
    assert np.allclose(new, 0.5 * old / np.linalg.norm(old), atol=1e-12) and new[0] > 0.25
    assert 0 <= tet < skin.n_tets and skin.xyz[tet].max(axis=0)[0] > 0  # on the squeezed side
    assert len(h.history) == n_steps  # the hierarchy as it was
    got = [h.mesh.points, h.mesh.tets, h.mesh.faces, h.level, h.node, h.transfer.toarray()]
    assert all(np.array_equal(x, y) for x, y in zip(got, state))
    h.refine(_near_skin(h.mesh, -1))  # and it goes on
    while h.coarsen(np.ones(h.n_tets, bool)).n_regular:
        pass
    assert np.array_equal(h.mesh.points, skin.points) and np.array_equal(h.mesh.tets, skin.tets)


def test_a_point_on_faces_of_two_tags_moves_by_the_lowest_one_but_0():
    """The tags the geometry gets, after each round, against the faces around each point
    once the step is done (both sides of an edge cut then, whichever was cut first)."""
    mesh, calls = _tagged_cube(), []
    h = tripart.AdaptiveMesh(mesh, geometry=lambda p, t: calls.append((p, t)) or p.copy())
    for _ in range(3):
        h.refine(lambda c: c[:, 0] < 0.7)
    m = h.mesh
    want = {}
    for face, tag in zip(m.faces.tolist(), m.face_data["gmsh:physical"].tolist()):
        for v in face:
            if v >= mesh.n_points:
                want.setdefault(v, set()).add(tag)
    want = {tuple(m.points[v]): min(t - {0}) if t - {0} else 0 for v, t in want.items()}
    got = [(tuple(p), int(t)) for pts, tags in calls for p, t in zip(pts.tolist(), tags.tolist())]
    assert len(got) == len(want)  # every new face point once
    assert dict(got) == want
    assert set(want.values()) >= {0, 1, 2, 3}  # corners, edges and faces of x = 0 alike


def test_bad_input():
    tet = tripart.TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])
    with pytest.raises(ValueError, match="this tetrahedral mesh has none"):
        tripart.AdaptiveMesh(tet, geometry=UNIT)
    with pytest.raises(TypeError, match="geometry must be a callable"):
        tripart.AdaptiveMesh(_tagged_cube(), geometry=3)
