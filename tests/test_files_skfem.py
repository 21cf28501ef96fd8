"""Files saved by scikit-fem: named boundaries and subdomains survive ``tripart refine``.

Every file here is written by scikit-fem's own ``save`` and read back with its own
``MeshTri.load``; the refinement runs through the command line.
"""

from __future__ import annotations

import warnings

import meshio
import numpy as np
import pytest
import skfem
import skfem.io.meshio as skfem_meshio
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial import Delaunay

from tripart import TriMesh
from tripart import io
from tripart import refine
from tripart.io.skfem import FACET
from tripart.cli import main
from tripart.partitions import TRI_SCHEMES as SCHEMES  # the triangle schemes: SCHEMES.of_dim(2)

CONFORMING = [name for name, s in SCHEMES.items() if s.conforming]


def run(capsys, *argv: str) -> str:
    assert main(["refine", *argv]) == 0
    return capsys.readouterr().out


def segments(mesh, facets) -> np.ndarray:
    """Facet end points, ``(k, 2, 2)``."""
    return mesh.p[:, mesh.facets[:, facets]].transpose(2, 1, 0)


def inside(child: np.ndarray, parent: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """``(len(child), len(parent))``: does child segment i lie in parent segment j?"""
    a, b = parent[None, :, 0], parent[None, :, 1]
    d = b - a
    length2 = np.einsum("...i,...i", d, d)
    out = np.ones((len(child), len(parent)), dtype=bool)
    for end in (child[:, None, 0], child[:, None, 1]):
        e = end - a
        s = np.einsum("...i,...i", e, d) / length2
        cross = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
        out &= (np.abs(cross) <= tol * length2) & (s >= -tol) & (s <= 1 + tol)
    return out


def parent_of(child: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """For each child segment, the parent segment it lies in (-1 if none)."""
    m = inside(child, parent)
    return np.where(m.any(axis=1), m.argmax(axis=1), -1)


def assert_refined_boundaries(before, after, k: int | None) -> None:
    """Each boundary of ``after`` covers those of ``before`` exactly: every facet lies in
    a facet of the same boundary, ``k`` of them in each (lengths add up when ``k`` is
    None, for local refinement)."""
    assert set(after.boundaries) == set(before.boundaries)
    for name, facets in before.boundaries.items():
        old, new = segments(before, facets), segments(after, after.boundaries[name])
        owner = parent_of(new, old)
        assert np.all(owner >= 0), f"{name}: {np.sum(owner < 0)} facets off the boundary"
        count = np.bincount(owner, minlength=len(old))
        if k is not None:
            assert np.all(count == k), (name, count)
        length = np.linalg.norm(new[:, 1] - new[:, 0], axis=1)
        total = np.bincount(owner, weights=length, minlength=len(old))
        np.testing.assert_allclose(total, np.linalg.norm(old[:, 1] - old[:, 0], axis=1))


def area(mesh, cells) -> float:
    x = mesh.p[:, mesh.t[:, cells]]
    d1, d2 = x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]
    return float(np.sum(np.abs(d1[0] * d2[1] - d1[1] * d2[0])) / 2)


def poisson_error(mesh) -> float:
    """Max nodal error of -u'' = 1 with u = 0 on ``left``, natural elsewhere: u = x - x^2/2."""
    from skfem import Basis, BilinearForm, ElementTriP1, LinearForm, condense, solve
    from skfem.helpers import dot, grad

    basis = Basis(mesh, ElementTriP1())
    a = BilinearForm(lambda u, v, w: dot(grad(u), grad(v))).assemble(basis)
    f = LinearForm(lambda v, w: v).assemble(basis)
    u = solve(*condense(a, f, D=basis.get_dofs("left")))
    x = mesh.p[0]
    return float(np.max(np.abs(u - (x - x**2 / 2))))


def square():
    m = skfem.MeshTri.init_sqsymmetric().refined(1).with_defaults()
    return m.with_subdomains({"lower": lambda x: x[1] < 0.5})


@pytest.mark.parametrize("scheme", CONFORMING)
@pytest.mark.parametrize("ext", [".vtu", ".msh"])
def test_boundaries_survive_every_scheme(tmp_path, capsys, scheme, ext):
    m = square()
    src, out = tmp_path / f"in{ext}", tmp_path / f"out{ext}"
    m.save(src)
    text = run(capsys, str(src), "-o", str(out), "-s", scheme)
    assert "0 lines" in text  # the facets went back into the masks
    r = skfem.MeshTri.load(out)
    k = SCHEMES[scheme].edge_division
    assert_refined_boundaries(m, r, k)
    assert np.all(r.p[1, r.t[:, r.subdomains["lower"]]].mean(axis=0) < 0.5)
    np.testing.assert_allclose(area(r, r.subdomains["lower"]), area(m, m.subdomains["lower"]))
    assert poisson_error(r) < 5e-3
    assert set(meshio.read(out).cell_data) <= {
        "skfem:b:left", "skfem:b:right", "skfem:b:top", "skfem:b:bottom", "skfem:s:lower",
        "gmsh:geometrical",
    }  # fmt: skip


def test_masks_are_what_scikit_fem_writes(tmp_path, capsys):
    """The refined masks equal scikit-fem's own encoding of the refined boundaries, in
    its local facet order, for two levels of 7T-LE on a random mesh."""
    rng = np.random.default_rng(3)
    p = np.c_[rng.random((40, 2)).T, [[0, 1, 0, 1], [0, 0, 1, 1]]]
    m = skfem.MeshTri(p, Delaunay(p.T).simplices.T).with_defaults()
    m.save(tmp_path / "in.vtu")
    run(capsys, str(tmp_path / "in.vtu"), "-o", str(tmp_path / "out.vtu"), "-l", "2")
    r = skfem.MeshTri.load(tmp_path / "out.vtu")
    assert_refined_boundaries(m, r, 9)
    written = meshio.read(tmp_path / "out.vtu").cell_data
    for key, val in r._encode_cell_data().items():
        np.testing.assert_array_equal(written[key][0], val[0])


def test_vertex_order_in_the_file_does_not_matter(tmp_path, capsys):
    """A file storing each triangle's vertices in another order (scikit-fem numbers facets
    by the sorted ids) refines to the same boundaries."""
    m = square()
    mio = skfem_meshio.to_meshio(m)
    rng = np.random.default_rng(0)
    t = mio.cells[0].data
    order = rng.permuted(np.tile([0, 1, 2], (len(t), 1)), axis=1)
    mio.cells[0].data[:] = np.take_along_axis(t, order, 1)
    meshio.write(tmp_path / "in.vtu", mio)
    assert_refined_boundaries(m, skfem.MeshTri.load(tmp_path / "in.vtu"), 1)
    run(capsys, str(tmp_path / "in.vtu"), "-o", str(tmp_path / "out.vtu"), "-s", "4t-le")
    assert_refined_boundaries(m, skfem.MeshTri.load(tmp_path / "out.vtu"), 2)


def test_interior_oriented_boundary_keeps_its_side(tmp_path, capsys):
    """A boundary around a subdomain (interior facets, flagged on the inner triangle)
    stays flagged on the inner children, even on a mesh of mixed orientation."""
    m = skfem.MeshTri().refined(3)
    inner = m.elements_satisfying(lambda x: (abs(x[0] - 0.5) < 0.3) & (abs(x[1] - 0.5) < 0.3))
    m = m.with_boundaries({"ring": m.facets_around(inner)}).with_subdomains({"inner": inner})
    m.save(tmp_path / "in.vtu")
    flagged = np.flatnonzero(meshio.read(tmp_path / "in.vtu").cell_data["skfem:b:ring"][0])
    assert np.isin(flagged, inner).all()  # what scikit-fem writes
    run(capsys, str(tmp_path / "in.vtu"), "-o", str(tmp_path / "out.vtu"))
    cd = meshio.read(tmp_path / "out.vtu").cell_data
    flagged = np.flatnonzero(cd["skfem:b:ring"][0])
    assert cd["skfem:s:inner"][0][flagged].all()
    r = skfem.MeshTri.load(tmp_path / "out.vtu")
    assert_refined_boundaries(m, r, 3)


def test_point_indicators_are_recomputed_not_interpolated(tmp_path, capsys):
    m = skfem.MeshTri.init_circle(2).with_subdomains({"right": lambda x: x[0] > 0})
    m = m.with_boundaries({"arc": lambda x: x[1] > 0.2}, boundaries_only=True)
    m.save(tmp_path / "in.vtu", encode_point_data=True)
    run(capsys, str(tmp_path / "in.vtu"), "-o", str(tmp_path / "out.vtu"))
    pd = meshio.read(tmp_path / "out.vtu").point_data
    r = skfem.MeshTri.load(tmp_path / "out.vtu")
    for key, val in r._encode_point_data().items():
        np.testing.assert_array_equal(pd[key], val)
        assert set(np.unique(pd[key])) <= {0.0, 1.0}


def test_local_refinement_keeps_boundaries(tmp_path, capsys):
    m = square()
    m.save(tmp_path / "in.msh")
    for family in ("trisect", "bisect"):
        run(
            capsys, str(tmp_path / "in.msh"), "-o", str(tmp_path / "out.msh"), "--local",
            "--mark-box", "0", "0", "0.3", "0.6", "--family", family, "--rounds", "2",
        )  # fmt: skip
        r = skfem.MeshTri.load(tmp_path / "out.msh")
        assert r.nelements > m.nelements
        assert_refined_boundaries(m, r, None)
        assert poisson_error(r) < 2e-2  # u = 0 on a wrong facet gives an error near 0.5


def test_random_facet_sets_survive(tmp_path):
    """Boundaries of random facets (interior ones too) through the library API, 4T-LE and
    7T-LE: each facet becomes exactly k facets of the same boundary, nothing else does."""
    rng = np.random.default_rng(11)
    for trial in range(4):
        p = rng.random((2, 30))
        m = skfem.MeshTri(p, Delaunay(p.T).simplices.T)
        pick = rng.random(m.nfacets) < 0.3
        m = m.with_boundaries({"a": np.flatnonzero(pick), "b": np.flatnonzero(~pick)[::2]})
        m.save(tmp_path / "in.vtu")
        mesh = io.read(tmp_path / "in.vtu")
        for scheme in ("4t-le", "7t-le"):
            io.write(refine(mesh, scheme).mesh, tmp_path / "out.vtu")
            r = skfem.MeshTri.load(tmp_path / "out.vtu")
            assert_refined_boundaries(m, r, SCHEMES[scheme].edge_division)


def test_reading_gives_tagged_lines_and_writing_removes_them(tmp_path):
    m = square()
    m.save(tmp_path / "in.vtu")
    mesh = io.read(tmp_path / "in.vtu")
    assert not any(k.startswith("skfem:b:") for k in mesh.cell_data)
    assert "skfem:s:lower" in mesh.cell_data
    n_facets = sum(len(f) for f in m.boundaries.values())  # no facet in two boundaries here
    assert len(mesh.lines) == n_facets and np.all(mesh.line_data[FACET] == 1)
    for name, facets in m.boundaries.items():
        flagged = mesh.lines[mesh.line_data[f"skfem:b:{name}"] == 1]
        assert np.array_equal(np.sort(np.sort(flagged, axis=1), axis=0),
                              np.sort(m.facets[:, facets].T, axis=0))  # fmt: skip
    out = io.to_meshio(mesh.refined("4t-le"), "vtu")
    assert [c.type for c in out.cells] == ["triangle"]


def test_user_lines_stay_beside_the_facets(tmp_path):
    """A file with its own line cells and scikit-fem masks keeps both."""
    m = square()
    mio = skfem_meshio.to_meshio(m)
    edge = m.facets[:, m.boundaries["top"]].T
    mio = meshio.Mesh(
        mio.points, [("triangle", mio.cells[0].data), ("line", edge)],
        cell_data={k: [v[0], np.zeros(len(edge), int)] for k, v in mio.cell_data.items()}
        | {"wall": [np.zeros(m.nelements, int), np.full(len(edge), 7)]},
    )  # fmt: skip
    meshio.write(tmp_path / "in.vtu", mio)
    out = refine(io.read(tmp_path / "in.vtu"), "7t-le").mesh
    io.write(out, tmp_path / "out.vtu")
    back = meshio.read(tmp_path / "out.vtu")
    assert [(c.type, len(c)) for c in back.cells] == [("triangle", 7 * m.nelements),
                                                      ("line", 3 * len(edge))]  # fmt: skip
    assert np.all(back.cell_data["wall"][1] == 7)
    assert_refined_boundaries(m, skfem.MeshTri.load(tmp_path / "out.vtu"), 3)


@pytest.mark.parametrize("bad", [np.array([9, 0]), np.array([0.5, 1.0])])
def test_a_mask_that_is_not_one_is_carried_per_cell_with_a_warning(tmp_path, bad):
    mesh = TriMesh([[0, 0], [1, 0], [0, 1], [1, 1]], [[0, 1, 2], [1, 3, 2]],
                   cell_data={"skfem:b:x": bad})  # fmt: skip
    with pytest.warns(UserWarning, match="skfem:b:x"):
        back = io.from_meshio(io.to_meshio(mesh))
    np.testing.assert_array_equal(back.cell_data["skfem:b:x"], bad)


def test_meshes_without_skfem_data_are_untouched(tmp_path):
    mesh = TriMesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]], cell_data={"skfem": np.array([3])})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        back = io.from_meshio(io.to_meshio(mesh))
    assert len(back.lines) == 0 and back.cell_data["skfem"].tolist() == [3]


# -- other per-facet encodings: carried per cell, with one warning naming the key ----------
@pytest.mark.parametrize("key", ["facet_markers", "edge_mask", "side_set", "boundary_facets"])
def test_per_facet_cell_data_warns_once_and_is_inherited(tmp_path, capsys, key):
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    data = {key: [np.array([5, 6])], "material": [np.array([1, 2])]}
    meshio.write(tmp_path / "in.vtu", meshio.Mesh(pts, [("triangle", [[0, 1, 2], [1, 3, 2]])],
                                                   cell_data=data))  # fmt: skip
    assert main(["refine", str(tmp_path / "in.vtu"), "-o", str(tmp_path / "out.vtu")]) == 0
    err = capsys.readouterr().err
    assert err.count(repr(key)) == 1 and "per-facet" in err
    assert "material" not in err
    out = meshio.read(tmp_path / "out.vtu").cell_data
    assert sorted(np.unique(out[key][0], return_counts=True)[1].tolist()) == [7, 7]
    np.testing.assert_array_equal(out[key][0] - 4, out["material"][0])


@given(seed=st.integers(0, 2**32 - 1), flip=st.booleans())
def test_any_masks_round_trip_through_lines(seed, flip):
    """Random masks (any facet, on either or both sides of an interior facet), on meshes of
    random or mixed orientation: facet lines and back give the same masks, and after
    4T-LE every flagged facet has exactly two flagged halves on the same side."""
    rng = np.random.default_rng(seed)
    p = rng.random((25, 2))
    t = Delaunay(p).simplices
    t = np.where((rng.random(len(t)) < 0.5)[:, None] & flip, t[:, [0, 2, 1]], t)
    masks = {"skfem:b:a": rng.integers(0, 8, len(t)), "skfem:b:b": rng.integers(0, 8, len(t))}
    mesh = TriMesh(p, t, cell_data=masks)
    back = io.from_meshio(io.to_meshio(mesh))
    assert back.n_triangles == len(t) and len(back.lines) > 0
    again = io.to_meshio(back)
    for key, val in masks.items():
        np.testing.assert_array_equal(again.cell_data[key][0], val)
    result = refine(back, "4t-le")
    fine = io.to_meshio(result.mesh)
    pairs = np.array([[0, 1], [1, 2], [0, 2]])  # scikit-fem's facets of the sorted ids
    s, fs = np.sort(t, axis=1), np.sort(fine.cells[0].data, axis=1)
    for key, val in masks.items():
        bits = ((val[:, None] >> np.arange(3)) & 1).astype(bool)
        fine_bits = ((fine.cell_data[key][0][:, None] >> np.arange(3)) & 1).astype(bool)
        assert fine_bits.sum() == 2 * bits.sum()
        # each flagged child facet lies in a facet its own parent triangle flags
        old_cell, new_cell = np.nonzero(bits)[0], np.nonzero(fine_bits)[0]
        old = p[s[:, pairs]][bits]
        new = fine.points[:, :2][fs[:, pairs]][fine_bits]
        same_side = old_cell[None, :] == result.parent[new_cell][:, None]
        assert np.all((inside(new, old) & same_side).any(axis=1))


def test_xdmf_from_scikit_fem(tmp_path, capsys):
    m = square()
    m.save(tmp_path / "in.xdmf")
    run(capsys, str(tmp_path / "in.xdmf"), "-o", str(tmp_path / "out.xdmf"))
    r = skfem.MeshTri.load(tmp_path / "out.xdmf")
    assert_refined_boundaries(m, r, 3)
    assert poisson_error(r) < 5e-3


def test_masks_on_a_3d_surface_keep_their_side():
    """On a 3-D surface (consistently oriented) the facet lines follow the flagged
    triangle's walk: after 7T-LE each flagged child facet lies in a facet its own parent
    flags."""
    from tripart.examples import sphere

    base = sphere(1)
    rng = np.random.default_rng(5)
    masks = {"skfem:b:a": rng.integers(0, 8, base.n_triangles)}
    mesh = io.from_meshio(io.to_meshio(TriMesh(base.points, base.triangles, cell_data=masks)))
    n_bits = np.unpackbits(masks["skfem:b:a"].astype(np.uint8)).sum()
    assert mesh.dim == 3 and len(mesh.lines) == n_bits
    result = refine(mesh, "7t-le")
    fine = io.to_meshio(result.mesh)
    pairs = np.array([[0, 1], [1, 2], [0, 2]])
    bits = ((masks["skfem:b:a"][:, None] >> np.arange(3)) & 1).astype(bool)
    fine_bits = ((fine.cell_data["skfem:b:a"][0][:, None] >> np.arange(3)) & 1).astype(bool)
    assert fine_bits.sum() == 3 * bits.sum()
    s, fs = np.sort(base.triangles, axis=1), np.sort(fine.cells[0].data, axis=1)
    old_cell, new_cell = np.nonzero(bits)[0], np.nonzero(fine_bits)[0]
    old = base.points[s[:, pairs]][bits]  # (k, 2, 3)
    new = fine.points[fs[:, pairs]][fine_bits]
    d = old[None, :, 1] - old[None, :, 0]
    on = np.ones((len(new), len(old)), dtype=bool)
    for end in (new[:, None, 0], new[:, None, 1]):
        e = end - old[None, :, 0]
        t = np.einsum("...i,...i", e, d) / np.einsum("...i,...i", d, d)
        on &= (np.linalg.norm(np.cross(d, e), axis=-1) < 1e-9) & (t > -1e-9) & (t < 1 + 1e-9)
    same = old_cell[None, :] == result.parent[new_cell][:, None]
    assert np.all((on & same).any(axis=1))


def test_soup_says_the_boundaries_are_lost(tmp_path, capsys):
    square().save(tmp_path / "in.vtu")
    out = tmp_path / "out.vtu"
    assert main(["refine", str(tmp_path / "in.vtu"), "-o", str(out), "--soup"]) == 0
    err = capsys.readouterr().err
    assert "'skfem:b:left'" in err and "without facets" in err
    r = skfem.MeshTri.load(out)
    assert all(len(f) == 0 for f in r.boundaries.values())
