"""TetMesh: validation, orientation, edges by integer keys, faces and their data."""

import itertools
import warnings

import numpy as np
import pytest
from scipy.spatial import Delaunay
from tet_meshes import delaunay, kuhn_cubes

import tripart
from tripart.core.tetmesh import TET_EDGES

UNIT = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])


def test_arrays_are_read_only_and_copied():
    pts = UNIT.copy()
    data = np.arange(4.0)
    m = tripart.TetMesh(pts, [[0, 1, 2, 3]], point_data={"u": data}, cell_data={"c": [7]})
    assert not m.points.flags.writeable and not m.tets.flags.writeable
    assert not m.point_data["u"].flags.writeable
    pts[0, 0] = 5
    data[0] = 9
    assert m.points[0, 0] == 0 and m.point_data["u"][0] == 0 and data.flags.writeable
    with pytest.raises(AttributeError):
        m.points = pts


@pytest.mark.parametrize(
    "points, tets, message",
    [
        (UNIT, [[0, 1, 2, 4]], "tet 0 has vertex index out of range"),
        (UNIT, [[0, 1, 2, -1]], "tet 0 has vertex index out of range"),
        (UNIT, [[0, 1, 2, 3], [0, 1, 1, 3]], "tet 1 repeats a vertex"),
        (np.vstack([UNIT, [[1, 1, 0]]]), [[0, 1, 2, 3], [0, 1, 2, 4]], "tet 1 .* zero volume"),
        (np.vstack([UNIT[:3], [[np.nan, 0, 1]]]), [[0, 1, 2, 3]], "point 3 has a non-finite"),
        (UNIT[:, :2], [[0, 1, 2, 3]], r"points must have shape \(n, 3\)"),
        (UNIT, [[0, 1, 2]], r"tets must have shape \(m, 4\)"),
    ],
)
def test_bad_input_says_what_and_where(points, tets, message):
    with pytest.raises(ValueError, match=message):
        tripart.TetMesh(points, tets)


def test_negative_tets_are_turned_with_one_warning():
    rng = np.random.default_rng(0)
    p = rng.random((40, 3))
    t = Delaunay(p).simplices.copy()
    vol = np.einsum("mi,mi->m", p[t[:, 1]] - p[t[:, 0]],
                    np.cross(p[t[:, 2]] - p[t[:, 0]], p[t[:, 3]] - p[t[:, 0]]))
    t[vol > 0] = t[vol > 0][:, [0, 1, 3, 2]]  # all negative now
    with pytest.warns(UserWarning, match=f"{len(t)} of {len(t)} tets were negatively"):
        m = tripart.TetMesh(p, t)
    assert (m.volumes > 0).all()
    # the same vertex sets
    assert (np.sort(m.tets, axis=1) == np.sort(t, axis=1)).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tripart.TetMesh(p, m.tets)


def test_edges_by_keys_match_a_set_oracle():
    m = delaunay(60, 1)
    p = m.points
    want = sorted({tuple(sorted((int(t[i]), int(t[j])))) for t in m.tets for i, j in TET_EDGES})
    assert m.edges.tolist() == [list(e) for e in want]
    for i, j in itertools.product(range(0, m.n_tets, 7), range(6)):
        a, b = m.tets[i, TET_EDGES[j]]
        assert m.edges[m.tet_edges[i, j]].tolist() == sorted([int(a), int(b)])
    d = p[m.edges[:, 0]] - p[m.edges[:, 1]]
    assert np.allclose(m.edge_squared_lengths, (d**2).sum(1))


def test_boundary_faces_are_the_faces_of_one_tet_and_outward():
    m = delaunay(50, 2)
    p = m.points
    count: dict = {}
    for t in m.tets:
        for f in itertools.combinations(sorted(t.tolist()), 3):
            count[f] = count.get(f, 0) + 1
    want = sorted(f for f, c in count.items() if c == 1)
    got = m.boundary_faces
    assert sorted(tuple(sorted(f)) for f in got.tolist()) == want
    # outward: the normal points away from the centroid of the point cloud (convex hull)
    x = p[got]
    n = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    assert (np.einsum("ki,ki->k", n, x.mean(1) - p.mean(0)) > 0).all()


def test_faces_and_face_data():
    m = tripart.TetMesh(UNIT, [[0, 1, 2, 3]], faces=[[0, 1, 2], [0, 2, 3]],
                        face_data={"tag": [3, 4]})
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3]] and m.face_data["tag"].tolist() == [3, 4]
    with pytest.raises(ValueError, match="face data 'tag' has 1 rows, expected 2"):
        tripart.TetMesh(UNIT, [[0, 1, 2, 3]], faces=[[0, 1, 2], [0, 2, 3]],
                        face_data={"tag": [3]})
    with pytest.raises(ValueError, match="face 0 repeats a vertex"):
        tripart.TetMesh(UNIT, [[0, 1, 2, 3]], faces=[[0, 0, 2]])
    assert m.edge_ids([[1, 0], [2, 3], [0, 0]]).tolist() == [0, 5, -1]


def test_kuhn_cubes_fill_the_cube():
    m = kuhn_cubes(2)
    assert m.n_tets == 48 and np.allclose(m.volumes.sum(), 8) and np.allclose(m.volumes, 1 / 6)
    assert len(m.boundary_faces) == 6 * 4 * 2


def test_the_chunked_check_has_the_volumes_and_edges_of_the_plain_formulas(monkeypatch):
    """6 V and the longest edge by chunks (a short last one): those of ``signed_volumes``
    and of the edge vectors' norms, bit for bit (the check decides on them)."""
    from tripart.core import tetmesh

    rng = np.random.default_rng(5)
    pts, tets = rng.normal(size=(300, 3)) * 1e3, rng.integers(0, 300, size=(1000, 4))
    monkeypatch.setattr(tetmesh, "CHECK_CHUNK", 64)
    vol6, longest = tetmesh._volumes_and_longest(pts, tets)
    xyz = pts[tets]
    edges = [np.linalg.norm(xyz[:, j] - xyz[:, i], axis=1) for i, j in tetmesh.TET_EDGES]
    assert np.array_equal(vol6, 6 * tetmesh.signed_volumes(xyz))
    assert np.allclose(longest, np.max(edges, axis=0), rtol=1e-15, atol=0)
