"""The built-in example meshes have the properties their docstrings promise."""

from __future__ import annotations

import numpy as np
import pytest

from tripart import TriMesh
from tripart.core.geometry import signed_areas
from tripart.examples import EXAMPLES, delaunay, disk, example, pentagon, sphere, square
from tripart.quality import summary


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_registry_entries_are_valid_deterministic_and_described(name):
    function, description = EXAMPLES[name]
    a, b = example(name), function()
    assert isinstance(a, TriMesh) and a.n_triangles > 0
    TriMesh(a.points, a.triangles, lines=a.lines, line_data=a.line_data)  # validates
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.triangles, b.triangles)
    assert description and "\n" not in description
    assert f"{a.n_triangles} triangles" in description or name == "pentagon"


def test_unknown_example_lists_the_names():
    with pytest.raises(ValueError, match="unknown example 'nope'; known examples: square, disk"):
        example("nope")


def _check_planar(m: TriMesh, n_tags: int) -> None:
    """Counter-clockwise, and ``lines`` are exactly the boundary edges, tagged 1..n_tags
    in counter-clockwise order."""
    assert m.dim == 2
    assert (signed_areas(m.xyz) > 0).all()
    boundary = {tuple(e) for e in m.edges[m.boundary_edges].tolist()}
    assert {tuple(sorted(line)) for line in m.lines.tolist()} == boundary
    assert len(m.lines) == len(boundary)
    np.testing.assert_array_equal(m.lines[1:, 0], m.lines[:-1, 1])  # one closed loop
    assert m.lines[-1, 1] == m.lines[0, 0]
    tags = m.line_data["boundary"]
    assert tags.tolist() == sorted(tags.tolist()) and set(tags.tolist()) == set(
        range(1, n_tags + 1)
    )
    # walking the loop keeps the domain on the left: the loop's signed area is positive
    p = m.points[m.lines[:, 0]]
    q = m.points[m.lines[:, 1]]
    assert 0.5 * np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]) == pytest.approx(m.areas.sum())


@pytest.mark.parametrize("n", [1, 3, 8])
def test_square(n):
    m = square(n)
    assert m.n_triangles == 2 * n * n
    assert m.areas.sum() == pytest.approx(1.0, rel=1e-14)
    _check_planar(m, 4)
    bottom = m.lines[m.line_data["boundary"] == 1]
    assert (m.points[bottom.ravel(), 1] == 0).all()


@pytest.mark.parametrize("n_boundary", [12, 24, 32, 64])
def test_disk_is_good(n_boundary):
    m = disk(n_boundary)
    s = summary(m)
    assert s.min_angle >= 25.0
    assert s.mean_eta > 0.85
    assert s.class_area["A"] == 1.0
    r = np.linalg.norm(m.points, axis=1)
    assert r.max() <= 1 + 1e-12
    np.testing.assert_allclose(r[m.lines[:, 0]], 1.0, rtol=1e-14)
    _check_planar(m, 1)
    polygon = 0.5 * n_boundary * np.sin(2 * np.pi / n_boundary)
    assert m.areas.sum() == pytest.approx(polygon, rel=1e-12)


def test_default_disk_matches_its_description():
    s = summary(disk())
    assert s.triangles == 162 and round(s.min_angle, 1) == 42.7


def test_delaunay_is_the_shipped_good_mesh():
    m = delaunay()
    s = summary(m)
    assert (s.triangles, m.n_points, len(m.lines)) == (1218, 649, 78)
    assert s.min_angle >= 30.0  # Triangle's q30 constraint
    assert s.mean_eta > 0.9 and s.class_area["A"] == 1.0
    _check_planar(m, 1)
    # the boundary points lie on the 40-gon inscribed in the unit circle
    r = np.linalg.norm(m.points[m.lines[:, 0]], axis=1)
    assert r.max() <= 1 + 1e-12 and r.min() >= np.cos(np.pi / 40) - 1e-12
    polygon = 20 * np.sin(2 * np.pi / 40)
    assert m.areas.sum() == pytest.approx(polygon, rel=1e-12)


@pytest.mark.parametrize("n", [4, 5, 8])
def test_pentagon_is_poor(n):
    m = pentagon(n)
    s = summary(m)
    assert s.mean_eta <= 0.5
    assert s.class_area["C"] >= 0.3
    assert m.n_triangles == 3 * n
    assert m.areas.sum() == pytest.approx(2.5 * np.sin(2 * np.pi / 5), rel=1e-12)
    _check_planar(m, 5)


def test_default_pentagon_matches_its_docstring():
    s = summary(pentagon())
    assert s.triangles == 12
    assert s.mean_eta == pytest.approx(0.26, abs=0.005)
    assert s.class_area["C"] == pytest.approx(0.86, abs=0.005)


@pytest.mark.parametrize("subdivisions", [0, 1, 2, 3])
def test_sphere_is_a_closed_outward_surface(subdivisions):
    m = sphere(subdivisions)
    assert m.dim == 3 and m.n_triangles == 20 * 4**subdivisions and len(m.lines) == 0
    np.testing.assert_allclose(np.linalg.norm(m.points, axis=1), 1.0, rtol=1e-14)
    counts = np.bincount(m.triangle_edges.ravel(), minlength=len(m.edges))
    assert (counts == 2).all()  # closed: every edge in exactly two triangles
    assert m.n_points - len(m.edges) + m.n_triangles == 2  # Euler characteristic
    xyz = m.xyz
    normal = np.cross(xyz[:, 1] - xyz[:, 0], xyz[:, 2] - xyz[:, 0])
    assert (np.einsum("ij,ij->i", normal, xyz.mean(axis=1)) > 0).all()  # outward
    # consistent orientation: each edge is walked once each way
    t = m.triangles
    directed = {
        tuple(e) for e in np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]).tolist()
    }
    assert len(directed) == 3 * m.n_triangles


@pytest.mark.parametrize(
    "call", [lambda: square(0), lambda: disk(3), lambda: pentagon(1.5), lambda: sphere(9)]
)
def test_bad_sizes_are_value_errors(call):
    with pytest.raises(ValueError, match="must be"):
        call()


# ----------------------------------------------------------------------------
# examples/lshape.py: the adaptive finite element loop, short version
# ----------------------------------------------------------------------------


def _lshape_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "lshape.py"
    spec = importlib.util.spec_from_file_location("lshape_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_lshape_adaptive_loop_keeps_the_bound_and_the_optimal_rate():
    import skfem  # noqa: F401  (a test dependency: the loop solves with scikit-fem)

    mod = _lshape_module()
    table, meshes, bounds = mod.adaptive_loop(rounds=7, theta=0.5, n=2, fem=True)
    assert set(table) == {"bisect", "trisect", "scikit-fem"}
    assert bounds["bisect"] == pytest.approx(45.0) and 18 < bounds["trisect"] < 19
    for name, rows in table.items():
        errors = [r["error"] for r in rows]
        assert all(b < a for a, b in zip(errors, errors[1:], strict=False))  # always better
        assert -0.7 < mod.rate(rows, last=4) < -0.4, name  # error ~ N^-1/2
        if name in bounds:
            assert min(r["min_angle"] for r in rows) >= bounds[name] - 1e-6
    # the estimator drives refinement to the re-entrant corner
    p, t = meshes["trisect"]
    xyz = p[t]
    u, v = xyz[:, 1] - xyz[:, 0], xyz[:, 2] - xyz[:, 0]
    area = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    c = xyz.mean(axis=1)[np.argmin(area)]
    assert np.hypot(*c) < 0.01 and area.max() / area.min() > 1e3


def test_lshape_loop_solves_on_the_refined_named_boundaries_exactly():
    import skfem  # noqa: F401

    from tripart import io

    mod = _lshape_module()
    seen = []

    def check(h, m):  # every round: the MeshTri solved on and the hierarchy it came from
        mesh = h.mesh
        back = io.from_skfem(m)  # the round trip is exact
        assert np.array_equal(back.points, mesh.points)
        assert np.array_equal(back.triangles, mesh.triangles)
        assert {tuple(x) for x in back.lines.tolist()} == {tuple(x) for x in mesh.lines.tolist()}
        same = io.to_skfem(back)
        assert np.array_equal(same.t, m.t) and set(same.boundaries) == set(m.boundaries)
        for name in m.boundaries:
            assert np.array_equal(same.boundaries[name], m.boundaries[name])
        # the refined boundaries are the facets on the same sides, found by their midpoints
        assert np.array_equal(np.sort(m.boundaries["reentrant"]),
                              m.facets_satisfying(mod.reentrant, boundaries_only=True))
        both = np.concatenate([m.boundaries["reentrant"], m.boundaries["outer"]])
        assert np.array_equal(np.sort(both), np.sort(m.boundary_facets()))
        seen.append(m.t.shape[1])

    mod.adaptive_loop(rounds=3, theta=0.5, n=2, fem=True, on_round=check)
    assert len(seen) == 2 * 4 and seen[3] > seen[0]


def test_lshape_moving_front_coarsens_behind_it():
    mod = _lshape_module()
    for family in ("bisect", "trisect"):
        rows = mod.moving_phase(steps=2, n=2, family=family, tol=2e-2)
        assert all(r["triangles"] < r["before_coarsening"] for r in rows[1:])
        sizes = [r["triangles"] for r in rows]
        assert max(sizes) < 3 * min(sizes)  # the mesh follows the front, it does not pile up


def test_lshape_example_main_writes_everything(tmp_path, capsys):
    mod = _lshape_module()
    assert mod.main(["--rounds", "2", "--n", "2", "--steps", "1", "-o", str(tmp_path)]) == 0
    for name in mod.OUTPUTS + mod.FEM_OUTPUTS:
        assert (tmp_path / name).stat().st_size > 0
    text = capsys.readouterr().out
    assert "scikit-fem: round" in text and "moving front, trisect" in text
    rows = (tmp_path / "lshape-rounds.csv").read_text().splitlines()
    assert rows[0].startswith("refinement,round,points") and len(rows) == 1 + 3 * 3 + 2 * 2


# examples/fichera.py: the adaptive loop on tetrahedra, short version
# ----------------------------------------------------------------------------


def test_fichera_loop_conforms_and_refines_towards_the_corner(tmp_path, capsys):
    import importlib.util
    from pathlib import Path

    pytest.importorskip("skfem")
    path = Path(__file__).resolve().parents[1] / "examples" / "fichera.py"
    spec = importlib.util.spec_from_file_location("fichera_example", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    start = mod.fichera_mesh(1)
    assert np.isclose(start.volumes.sum(), 7.0)  # the cube of volume 8 without an octant
    table = mod.main(["--rounds", "5", "-o", str(tmp_path)])
    for method in mod.METHODS:
        rows = table[method]
        assert len(rows) == 6
        dofs = [r["dofs"] for r in rows]
        assert dofs == sorted(set(dofs))  # more every round
        assert rows[-1]["eta"] < rows[0]["eta"] and rows[-1]["min_dihedral"] > 0
    assert "fitted rate" in capsys.readouterr().out
    lines = (tmp_path / "fichera-rounds.csv").read_text().splitlines()
    assert lines[0].startswith("method,round,dofs") and len(lines) == 1 + 2 * 6
