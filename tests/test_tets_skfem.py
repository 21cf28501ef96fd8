"""``MeshTet.save`` files: named boundaries (facet masks) and subdomains survive refinement.

Every file is written by scikit-fem's own ``save`` and read back with its own
``MeshTet.load``; the oracle is geometry (facets on the planes the boundaries were
made from, found by scikit-fem's ``facets_satisfying``) and counts (4 facets per
facet and 8 tetrahedra per tetrahedron a level), never tripart's own face lists.
"""

from __future__ import annotations

import warnings

import meshio
import numpy as np
import pytest
import skfem
from skfem.generic_utils import OrientedBoundary

import tripart
from tripart import io
from tripart.cli import main
from tripart.io.skfem import FACET

#: scikit-fem's reference tetrahedron facets, as columns of the stored vertex order
FACETS = np.array(skfem.refdom.RefTet.facets)
PLANES = {"left": lambda x: x[0] == 0, "top": lambda x: x[2] == 1}


def cube(refined: int = 1, order=None) -> skfem.MeshTet:
    """The unit cube's tetrahedra, with the boundaries of :data:`PLANES` and the subdomain
    ``low`` (z < 1/2); ``order (4,)`` permutes every tetrahedron's vertex columns."""
    m = skfem.MeshTet().refined(refined)
    if order is not None:
        m = skfem.MeshTet(m.p, m.t[list(order)])
    return m.with_boundaries(PLANES).with_subdomains({"low": lambda x: x[2] < 0.5})


def load(path) -> skfem.MeshTet:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return skfem.MeshTet.load(str(path))


def read(path):
    with warnings.catch_warnings():  # scikit-fem's tets are of both orientations
        warnings.simplefilter("ignore")
        return io.read(path)


def facet_set(m: skfem.MeshTet, facets) -> set[tuple[float, ...]]:
    """Facets as sorted tuples of their rounded vertex coordinates (id-free)."""
    xyz = np.round(m.p[:, m.facets[:, np.asarray(facets)]].T, 12)  # (k, 3, 3)
    return {tuple(sorted(map(tuple, f))) for f in xyz.tolist()}


def area(m: skfem.MeshTet, facets) -> float:
    a, b, c = (m.p[:, m.facets[i, np.asarray(facets)]].T for i in range(3))
    return float(np.linalg.norm(np.cross(b - a, c - a), axis=1).sum() / 2)


def check(m: skfem.MeshTet, fine: skfem.MeshTet, levels: int) -> None:
    """``fine`` is ``m`` refined ``levels`` times, with every boundary and subdomain exact."""
    assert fine.t.shape[1] == m.t.shape[1] * 8**levels
    assert sorted(fine.boundaries) == sorted(m.boundaries)
    for name, plane in PLANES.items():
        got = np.asarray(fine.boundaries[name])
        assert len(got) == len(m.boundaries[name]) * 4**levels  # the children, no more
        want = fine.facets_satisfying(plane, boundaries_only=True)
        assert facet_set(fine, got) == facet_set(fine, want)  # exactly the plane's facets
        assert area(fine, got) == pytest.approx(area(m, m.boundaries[name]), rel=1e-12)
    # a fine tetrahedron is in the subdomain iff the coarse one it lies in is
    parent = containing(m, fine.p[:, fine.t].mean(axis=1).T)
    low = np.flatnonzero(np.isin(parent, m.subdomains["low"]))
    np.testing.assert_array_equal(np.sort(fine.subdomains["low"]), low)
    assert len(low) == len(m.subdomains["low"]) * 8**levels


def containing(m: skfem.MeshTet, x: np.ndarray) -> np.ndarray:
    """The tetrahedron of ``m`` each point ``x (k, 3)`` lies in (by barycentric
    coordinates; the points are inner points of the children, far from any face)."""
    a = m.p[:, m.t[0]].T  # (M, 3)
    edges = np.stack([m.p[:, m.t[i]].T - a for i in (1, 2, 3)], axis=2)  # (M, 3, 3)
    lam = np.linalg.solve(edges[None], (x[:, None, :] - a[None])[..., None])[..., 0]
    inside = (lam > -1e-9).all(axis=2) & (lam.sum(axis=2) < 1 + 1e-9)  # (k, M)
    assert (inside.sum(axis=1) == 1).all()
    return inside.argmax(axis=1)


@pytest.mark.parametrize("scheme", ["8t-le", "8t-red"])
@pytest.mark.parametrize("ext", ["vtu", "vtk", "xdmf", "msh"])
@pytest.mark.parametrize("levels", [1, 2])
def test_boundaries_survive_refinement(tmp_path, scheme, ext, levels):
    m = cube()
    m.save(str(tmp_path / f"in.{ext}"))
    mesh = read(tmp_path / f"in.{ext}")
    assert isinstance(mesh, tripart.TetMesh)
    fine = tripart.refine(mesh, scheme, levels=levels).mesh
    io.write(fine, tmp_path / f"out.{ext}")
    check(m, load(tmp_path / f"out.{ext}"), levels)


def test_reading_gives_tagged_faces_and_writing_removes_them(tmp_path):
    m = cube()
    m.save(str(tmp_path / "in.vtu"))
    mesh = read(tmp_path / "in.vtu")
    assert "skfem:b:left" not in mesh.cell_data and "skfem:s:low" in mesh.cell_data
    assert len(mesh.faces) == sum(len(b) for b in m.boundaries.values())
    assert set(mesh.face_data) == {FACET, "skfem:b:left", "skfem:b:top"}
    for name, plane in PLANES.items():  # each face on its plane, flagged for its name only
        on = mesh.face_data[f"skfem:b:{name}"] == 1
        assert on.sum() == len(m.boundaries[name])
        assert plane(mesh.points[mesh.faces[on]].transpose(2, 0, 1)).all()
    # every face is oriented toward its tetrahedron (outward normals point away)
    tri = mesh.points[mesh.faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.einsum("ki,ki->k", normal, tri.mean(axis=1) - 0.5) < 0).all()
    io.write(mesh, tmp_path / "out.vtu")
    out = meshio.read(tmp_path / "out.vtu")
    assert [c.type for c in out.cells] == ["tetra"]  # the faces went back into masks
    assert FACET not in out.cell_data
    back = load(tmp_path / "out.vtu")
    for name in PLANES:  # unrefined: the same facets
        assert facet_set(back, back.boundaries[name]) == facet_set(m, m.boundaries[name])


@pytest.mark.parametrize("order", [(0, 1, 3, 2), (3, 1, 0, 2), (2, 3, 1, 0)])
def test_vertex_order_in_the_file_does_not_matter(tmp_path, order):
    """scikit-fem numbers a tetrahedron's facets by its stored vertex order, which
    tripart changes where it turns a negatively oriented tetrahedron."""
    m = cube(order=order)
    m.save(str(tmp_path / "in.vtu"))
    fine = tripart.refine(read(tmp_path / "in.vtu"), "8t-le").mesh
    io.write(fine, tmp_path / "out.vtu")
    check(m, load(tmp_path / "out.vtu"), 1)


def test_interior_oriented_boundary_keeps_its_side(tmp_path):
    m = skfem.MeshTet().refined(2)
    mid = m.facets_satisfying(lambda x: x[0] == 0.5)
    centroid_x = m.p[0][m.t].mean(axis=0)
    # the side: the tetrahedron at x < 1/2 for "west", at x > 1/2 for "east"
    ori_w = (centroid_x[m.f2t[1, mid]] < 0.5).astype(np.int64)
    m = m.with_boundaries({"west": OrientedBoundary(mid, ori_w),
                           "east": OrientedBoundary(mid, 1 - ori_w)})  # fmt: skip
    m.save(str(tmp_path / "in.vtu"))
    for scheme in ("8t-le", "8t-red"):
        fine = tripart.refine(read(tmp_path / "in.vtu"), scheme, levels=2).mesh
        io.write(fine, tmp_path / "out.vtu")
        # the side is in the file: the bit on the tetrahedron on the boundary's side
        # (scikit-fem 12's own MeshTet.load does not keep it, even for its own files)
        out = meshio.read(tmp_path / "out.vtu")
        p, t = out.points, out.cells[0].data
        for name, west in (("west", True), ("east", False)):
            mask = out.cell_data[f"skfem:b:{name}"][0].astype(np.int64)
            cell, j = np.nonzero((mask[:, None] >> np.arange(4)) & 1)
            assert len(cell) == len(mid) * 16
            facet = t[cell][np.arange(len(cell))[:, None], FACETS[j]]
            assert np.allclose(p[facet][..., 0], 0.5)  # on the plane x = 1/2
            assert ((p[t[cell]][..., 0].mean(axis=1) < 0.5) == west).all(), (scheme, name)
        assert len(load(tmp_path / "out.vtu").boundaries["west"]) == len(mid) * 16


def test_point_indicators_are_recomputed_not_interpolated(tmp_path):
    m = cube()
    m.save(str(tmp_path / "in.vtu"), encode_point_data=True)
    mesh = read(tmp_path / "in.vtu")
    assert "skfem:b:left" not in mesh.point_data  # not interpolated: recomputed
    io.write(tripart.refine(mesh, "8t-red").mesh, tmp_path / "out.vtu")
    out = meshio.read(tmp_path / "out.vtu")
    p = out.points
    np.testing.assert_array_equal(out.point_data["skfem:b:left"], p[:, 0] == 0)
    np.testing.assert_array_equal(out.point_data["skfem:b:top"], p[:, 2] == 1)
    low = out.cells[0].data[out.cell_data["skfem:s:low"][0] != 0]
    want = np.zeros(len(p))
    want[low.ravel()] = 1
    np.testing.assert_array_equal(out.point_data["skfem:s:low"], want)


def test_the_command_line_keeps_them(tmp_path, capsys):
    m = cube()
    m.save(str(tmp_path / "in.vtu"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(["refine", str(tmp_path / "in.vtu"), "-o", str(tmp_path / "out.vtu"),
                     "--scheme", "8t-red", "--levels", "2", "--quiet"])  # fmt: skip
    assert code == 0
    capsys.readouterr()
    check(m, load(tmp_path / "out.vtu"), 2)


@pytest.mark.parametrize("bad", [16.0, 1.5, -1.0])
def test_a_mask_that_is_not_one_is_carried_per_cell_with_a_warning(tmp_path, bad):
    t = skfem.MeshTet().t.T
    data = np.zeros(len(t))
    data[0] = bad
    mesh = meshio.Mesh(skfem.MeshTet().p.T, [("tetra", t)], cell_data={"skfem:b:x": [data]})
    meshio.write(tmp_path / "bad.vtu", mesh)
    with pytest.warns(UserWarning, match=r"not one \(an integer 0..15 per tetrahedron\)"):
        back = io.read(tmp_path / "bad.vtu")
    assert len(back.faces) == 0 and back.cell_data["skfem:b:x"][0] == bad


def west_east() -> tuple[skfem.MeshTet, np.ndarray]:
    """A cube with the inner plane x = 1/2 named twice, once from each side."""
    m = skfem.MeshTet().refined(2)
    mid = m.facets_satisfying(lambda x: x[0] == 0.5)
    west = (m.p[0][m.t].mean(axis=0)[m.f2t[1, mid]] < 0.5).astype(np.int64)
    return m.with_boundaries({"west": OrientedBoundary(mid, west),
                              "east": OrientedBoundary(mid, 1 - west)}), mid  # fmt: skip


@pytest.mark.parametrize("scheme", ["8t-le", "8t-red"])
def test_from_skfem_faces_keep_their_side_in_memory_and_in_files(tmp_path, scheme):
    m, mid = west_east()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fine = tripart.refine(io.from_skfem(m), scheme).mesh
    sk = io.to_skfem(fine)
    cx = sk.p[0][sk.t].mean(axis=0)
    for name, west in (("west", True), ("east", False)):
        got = sk.boundaries[name]
        assert isinstance(got, OrientedBoundary) and len(got) == 4 * len(mid)
        assert ((cx[sk.f2t[got.ori, got]] < 0.5) == west).all()
    io.write(fine, tmp_path / "out.vtu")  # and in a file: masks on the same side
    out = meshio.read(tmp_path / "out.vtu")
    assert [c.type for c in out.cells] == ["tetra"]
    p, t = out.points, out.cells[0].data
    for name, west in (("west", True), ("east", False)):
        cell = np.flatnonzero(out.cell_data[f"skfem:b:{name}"][0])
        assert len(cell) == 4 * len(mid)  # one flagged facet per child tet here
        assert ((p[t[cell]][..., 0].mean(axis=1) < 0.5) == west).all()
