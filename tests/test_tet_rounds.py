"""The lookups of the tetrahedral rounds (``tripart.refinement.tet_lookup``) and the
rounds' search for hanging points, checked against oracles written here: a Python dict
of the midpoints, and every living tetrahedron's six edges looked up after every round."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import Delaunay

import tripart
from tripart.refinement import tet_rounds
from tripart.refinement.tet_lookup import _Midpoints, _tet_edge_keys


def test_midpoints_agree_with_a_dict():
    rng = np.random.default_rng(3)
    mids, oracle = _Midpoints(), {}
    for batch in range(12):  # batches of distinct new keys; the table grows several times
        keys = np.unique(rng.integers(1, 1 << 40, 1 + 50 * batch))
        keys = keys[[int(k) not in oracle for k in keys]]
        ids = rng.permutation(len(keys)) + 1000 * batch
        mids.add(keys, ids)
        oracle.update(zip(keys.tolist(), ids.tolist(), strict=True))
        probe = np.concatenate([keys, rng.integers(1, 1 << 40, 200), np.array(list(oracle))])
        got = mids.find(probe.reshape(-1, 1))
        assert got.shape == (len(probe), 1)
        assert got.ravel().tolist() == [oracle.get(int(k), -1) for k in probe]
    assert mids.keys.tolist() == sorted(oracle)
    assert mids.ids.tolist() == [oracle[k] for k in sorted(oracle)]
    copy = mids.copy()
    copy.add(np.array([7]), np.array([-5]))
    assert mids.find(np.array([7])).tolist() == [-1] and copy.find(np.array([7])).tolist() == [-5]


def _mesh(n: int, seed: int) -> tripart.TetMesh:
    p = np.random.default_rng(seed).random((n, 3))
    t = Delaunay(p).simplices.astype(np.int64)
    d = p[t[:, 1:]] - p[t[:, :1]]
    neg = np.einsum("mi,mi->m", d[:, 0], np.cross(d[:, 1], d[:, 2])) < 0
    t[neg] = t[neg][:, [0, 1, 3, 2]]
    return tripart.TetMesh(p, t)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_round_finds_exactly_the_hanging_tets(monkeypatch, seed):
    """After each round the next targets are the living tetrahedra that have an edge
    whose midpoint is a corner of some living tetrahedron, found here over all of them."""
    mesh = _mesh(300, seed)
    marked = np.random.default_rng(seed).random(mesh.n_tets) < 0.1
    seen = []
    hanging = tet_rounds._hanging

    def checked(abcd, mid, again, was, fresh, t, kid, mids, used, made, start, inc):
        out = hanging(abcd, mid, again, was, fresh, t, kid, mids, used, made, start, inc)
        alive = np.flatnonzero(inc.store["alive"].a)
        cells = inc.store["cells"].a[alive]
        corner = np.zeros(len(used), dtype=bool)
        corner[cells.ravel()] = True
        found = mids.find(_tet_edge_keys(cells))
        hang = ((found >= 0) & corner[np.maximum(found, 0)]).any(axis=1)
        assert np.array_equal(np.sort(out), alive[hang])
        seen.append(len(out))
        return out

    monkeypatch.setattr(tet_rounds, "_hanging", checked)
    r = tripart.refine_local(mesh, marked)
    assert len(seen) == r.stats.closure_rounds + 1 and seen[-1] == 0


def test_the_rows_keep_the_children_where_their_parent_was():
    """The row order made at the end: the children of every input tetrahedron contiguous,
    in input order, each bisection's two children next to each other."""
    mesh = _mesh(200, 5)
    marked = np.zeros(mesh.n_tets, dtype=bool)
    marked[::7] = True
    r = tripart.refine_local(mesh, marked)
    assert np.all(np.diff(r.parent) >= 0)
    assert np.array_equal(np.unique(r.parent), np.arange(mesh.n_tets))
    counts = np.bincount(r.parent, minlength=mesh.n_tets)
    assert (counts[marked] >= 2).all()
    vol = lambda m: np.abs(m.volumes)
    assert np.allclose(np.bincount(r.parent, weights=vol(r.mesh)), vol(mesh))


def test_most_tets_on_a_face_without_numbering_the_faces():
    from tripart.refinement.adaptive.tets import _most_on_a_face

    for seed in range(3):
        mesh = _mesh(100, seed)
        oracle = tripart.TetMesh(mesh.points, mesh.tets)  # the faces numbered
        counts = np.bincount(oracle.tet_faces.ravel())
        assert _most_on_a_face(mesh) == counts.max() == 2
        assert "_faces" not in mesh.__dict__
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1], [0.3, 0.3, 1]], float)
    three = tripart.TetMesh(p, [[0, 1, 2, 3], [0, 2, 1, 4], [0, 1, 2, 5]], validate=False)
    assert _most_on_a_face(three) == 3
    with pytest.raises(ValueError, match="a face has 3 tetrahedra"):
        tripart.AdaptiveMesh(three)
