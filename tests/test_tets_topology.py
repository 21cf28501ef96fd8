"""Edges and faces of refined tetrahedral meshes by formula, against a fresh sort."""

import numpy as np
import pytest
from tet_meshes import delaunay, kuhn_cubes

import tripart
from tripart.core.tetmesh import TET_EDGES, TET_FACES
from tripart.refinement.tets import refine_tets_once


def check_topology(mesh):
    """Edge and face ids as the mesh knows them, against the vertex pairs and triples."""
    edges, te = mesh.edges, mesh.tet_edges
    pairs = np.sort(mesh.tets[:, TET_EDGES], axis=2)
    assert (edges[te] == pairs).all()  # every tet edge id names the right pair
    assert len(np.unique(edges, axis=0)) == len(edges)  # no edge twice
    assert (np.bincount(te.ravel(), minlength=len(edges)) > 0).all()  # no edge unused
    fresh = tripart.TetMesh(mesh.points, mesh.tets, validate=False)
    assert len(edges) == len(fresh.edges) and mesh.n_faces == fresh.n_faces
    tri = np.sort(mesh.tets[:, TET_FACES], axis=2).reshape(-1, 3)
    tf = mesh.tet_faces.ravel()
    assert (tf >= 0).all() and (tf < mesh.n_faces).all()
    n = mesh.n_points
    key = (tri[:, 0] * n + tri[:, 1]) * n + tri[:, 2]
    # same id exactly when the same triple
    pairs_ = np.unique(np.c_[tf, key], axis=0)
    assert len(pairs_) == mesh.n_faces == len(np.unique(key))


@pytest.mark.parametrize("scheme", ["8t-le", "8t-red"])
@pytest.mark.parametrize(
    "mesh",
    [delaunay(40, 4), kuhn_cubes(2), delaunay(12, 9)],
    ids=["delaunay40", "kuhn", "delaunay12"],
)
def test_formula_topology_matches_a_sort(scheme, mesh):
    m = mesh
    for _ in range(3):
        r, _ = refine_tets_once(m, scheme, topology=True)
        assert "_edges" in r.__dict__ and "_faces" in r.__dict__  # known, not sorted
        check_topology(r)
        plain, _ = refine_tets_once(m, scheme, topology=False)
        assert np.array_equal(plain.tets, r.tets) and np.array_equal(plain.points, r.points)
        m = r


def test_three_levels_on_formula_topology_stay_conforming():
    """Levels 2 and 3 run on edges and faces named by formula (their point ids, and with
    them the ties of the edge order, follow that numbering): still conforming."""
    from test_tets_refine import check_conforming, check_parents

    mesh = delaunay(9, 6)
    for scheme in ("8t-le", "8t-red"):
        r = tripart.refine(mesh, scheme, levels=3)
        check_conforming(r.mesh, mesh)
        check_parents(r.mesh, r.parent, mesh)


@pytest.mark.parametrize("spare", [0, 3_000_000])  # the packed sort; too many points for it
def test_faces_of_a_mesh_from_arrays_are_numbered_in_the_order_of_their_triples(spare):
    mesh = delaunay(300, 2)
    p = np.vstack([mesh.points, np.zeros((spare, 3))])  # unused points widen the keys
    m = tripart.TetMesh(p, mesh.tets, validate=False)
    triples = [tuple(sorted(f)) for t in m.tets.tolist() for f in np.array(t)[TET_FACES].tolist()]
    ids = {f: i for i, f in enumerate(sorted(set(triples)))}  # ids by the sorted triples
    assert m.n_faces == len(ids)
    assert m.tet_faces.ravel().tolist() == [ids[f] for f in triples]


@pytest.mark.parametrize("scheme", ["8t-le", "8t-red"])
def test_edges_without_faces(scheme):
    """``name_faces=False``: the same edges by formula, the faces left to a sort at first use."""
    m = delaunay(40, 4)
    full, _ = refine_tets_once(m, scheme, topology=True)
    edges_only, _ = refine_tets_once(m, scheme, topology=True, name_faces=False)
    assert "_edges" in edges_only.__dict__ and "_faces" not in edges_only.__dict__
    assert np.array_equal(edges_only.edges, full.edges)
    assert np.array_equal(edges_only.tet_edges, full.tet_edges)
    check_topology(edges_only)  # the faces, sorted now, are a valid numbering
    for levels in (2, 3):  # refine_tets asks for faces only when a level after needs them
        a = tripart.refine(m, scheme, levels=levels).mesh
        b = m
        for _ in range(levels):
            b, _ = refine_tets_once(b, scheme, topology=True)
        assert np.array_equal(a.tets, b.tets) and np.array_equal(a.points, b.points)
