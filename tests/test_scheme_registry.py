"""One registry of schemes with a dimension: the tetrahedron schemes beside the triangle
schemes, each scheme used only on its own cells, the old names kept."""

import numpy as np
import pytest
from tet_meshes import KUHN, kuhn_cubes

import tripart
from tripart.partitions import TRI_SCHEMES
from tripart.partitions.tets import TET_SCHEMES, TetScheme, get_tet_scheme

#: the triangle schemes as they were registered before the tetrahedra joined, in order
TRIANGLE_NAMES = [
    "le", "3t-le", "3t-se", "4t-le", "4t-similar", "7t-le", "7t-d", "9t-similar",
    "3t-trisect", "5t-trisect-se", "5t-trisect-me", "hybrid-bisect", "hybrid-trisect",
    "hybrid-paper",
]  # fmt: skip
TRIANGLE = [[0.0, 0.0], [3.0, 0.0], [1.0, 1.0]]


def test_one_registry_knows_both_dimensions():
    reg = tripart.SCHEMES
    assert list(reg) == TRIANGLE_NAMES + ["8t-le", "8t-red"]
    assert len(reg) == len(TRIANGLE_NAMES) + 2
    assert [(s.name, s.dim) for s in reg.entries()] == (
        [(n, 2) for n in TRIANGLE_NAMES] + [("le", 3), ("8t-le", 3), ("8t-red", 3)]
    )
    assert list(reg.of_dim(2)) == TRIANGLE_NAMES == list(TRI_SCHEMES)
    assert list(reg.of_dim(3)) == ["le", "8t-le", "8t-red"] == list(TET_SCHEMES)
    for name, s in TET_SCHEMES.items():  # the same objects, not copies
        assert reg.of_dim(3)[name] is s and tripart.get_scheme(name, dim=3) is s
        assert s.dim == 3 and isinstance(s, TetScheme)
    assert reg["8t-le"] is TET_SCHEMES["8t-le"] is tripart.get_scheme("8t-le")
    assert reg["8t-red"] is tripart.get_scheme("8t-red") is get_tet_scheme("8t-red")
    with pytest.raises(ValueError, match="no schemes of dimension 4"):
        reg.of_dim(4)
    with pytest.raises(TypeError):
        reg.of_dim(2)["new"] = TRI_SCHEMES["le"]  # type: ignore[index]


def test_triangle_names_and_behaviour_are_kept():
    for name in TRIANGLE_NAMES:  # every triangle name gives the triangle scheme, as before
        s = tripart.SCHEMES[name]
        assert s is TRI_SCHEMES[name] is tripart.get_scheme(name) is tripart.get_scheme(name, 2)
        assert s.dim == 2 and isinstance(s, tripart.Scheme)
    assert tripart.SCHEMES["le"].tables[0].n_children == 2  # le: the triangle bisection
    assert set(tripart.CONFORMING) <= set(TRI_SCHEMES)
    assert tripart.partition("le", TRIANGLE).shape == (2, 3, 2)


def test_le_names_one_scheme_of_each_dimension():
    tri_le, tet_le = tripart.get_scheme("le", dim=2), tripart.get_scheme("le", dim=3)
    assert (tri_le.dim, tet_le.dim) == (2, 3) and tet_le is TET_SCHEMES["le"]
    kids = tripart.partition("le", KUHN)  # picked by the cells: a tetrahedron
    assert kids.shape == (2, 4, 3)
    vol = lambda t: abs(np.linalg.det(t[..., 1:, :] - t[..., :1, :])) / 6
    assert vol(kids).sum() == pytest.approx(vol(KUHN.astype(float)))


def test_a_scheme_on_the_wrong_cells_names_its_dimension():
    tri = tripart.TriMesh(TRIANGLE, [[0, 1, 2]])
    tets = kuhn_cubes(1)
    cases = [
        (lambda: tripart.refine(tri, "8t-le"), "'8t-le' has dimension 3: it partitions tetra"),
        (lambda: tripart.refine(tri, TET_SCHEMES["8t-red"]), "'8t-red' has dimension 3"),
        (lambda: tripart.refine(tets, "7t-le"), "'7t-le' has dimension 2: it partitions tri"),
        (lambda: tripart.refine(tets, TRI_SCHEMES["4t-le"]), "'4t-le' has dimension 2"),
        (lambda: tripart.partition("7t-le", KUHN), "'7t-le' has dimension 2"),
        (lambda: tripart.partition("8t-le", TRIANGLE), "'8t-le' has dimension 3"),
        (lambda: tripart.partition(TRI_SCHEMES["7t-le"], KUHN), "'7t-le' has dimension 2"),
        (lambda: get_tet_scheme("9t-similar"), "'9t-similar' has dimension 2"),
        (lambda: get_tet_scheme(TRI_SCHEMES["le"]), "'le' has dimension 2"),
        (lambda: tripart.get_scheme("8t-le", dim=2), "'8t-le' has dimension 3"),
        (lambda: tripart.get_scheme(TET_SCHEMES["le"], dim=2), "'le' has dimension 3"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError, match=message):
            call()
    with pytest.raises(ValueError, match="unknown scheme 'nope'; known schemes: le, .*8t-red"):
        tripart.get_scheme("nope")
    with pytest.raises(ValueError, match="unknown tetrahedron scheme 'nope'; known: le, 8t-le"):
        tripart.get_scheme("nope", dim=3)
    with pytest.raises(ValueError, match="unknown tetrahedron scheme 'nope'"):
        get_tet_scheme("nope")
    with pytest.raises(ValueError, match="dim must be 2 .* or 3"):
        tripart.get_scheme("7t-le", dim=1)
    with pytest.raises(TypeError):
        tripart.get_scheme(7)  # type: ignore[call-overload]


def test_a_tet_scheme_object_refines_like_its_name():
    mesh = kuhn_cubes(1)
    by_name = tripart.refine(mesh, "8t-le", levels=2)
    by_object = tripart.refine(mesh, tripart.SCHEMES["8t-le"], levels=2)
    assert np.array_equal(by_name.mesh.tets, by_object.mesh.tets)
    assert np.array_equal(by_name.mesh.points, by_object.mesh.points)
    assert np.array_equal(by_name.parent, by_object.parent)
