"""New boundary points on the true geometry (``geometry=``), on models gmsh writes.

The models (a plate with a circular hole as a ``.geo``, an OpenCASCADE sphere, a
``.step`` part) are written and meshed here by the ``gmsh`` package; the meshes are
read by :func:`tripart.io.read`. The oracles are independent of the code: radii from
numpy norms, the exact area of the plate and the exact volume of the ball.
"""

from __future__ import annotations

import numpy as np
import pytest

import tripart
from tripart import geometry as geo
from tripart.cli import main
from tripart.cli import refine as refine_cli

try:  # the wheel loads a shared library: a missing system library is an OSError
    import gmsh
except (ImportError, OSError) as exc:  # pragma: no cover
    pytest.skip(f"gmsh is not usable: {exc}", allow_module_level=True)

R = 0.2  # the hole's radius; the plate is [-1, 1]^2
PLATE = """r = @R@; lc = 0.3;
Point(1) = {-1, -1, 0, lc}; Point(2) = {1, -1, 0, lc}; Point(3) = {1, 1, 0, lc};
Point(4) = {-1, 1, 0, lc}; Point(5) = {0, 0, 0, lc}; Point(6) = {r, 0, 0, lc};
Point(7) = {0, r, 0, lc}; Point(8) = {-r, 0, 0, lc}; Point(9) = {0, -r, 0, lc};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Circle(5) = {6, 5, 7}; Circle(6) = {7, 5, 8}; Circle(7) = {8, 5, 9}; Circle(8) = {9, 5, 6};
Curve Loop(1) = {1, 2, 3, 4}; Curve Loop(2) = {5, 6, 7, 8};
Plane Surface(1) = {1, 2};
Physical Curve("outer", 1) = {1, 2, 3, 4};
Physical Curve("hole", 2) = {5, 6, 7, 8};
Physical Surface("plate", 3) = {1};
""".replace("@R@", str(R))
SPHERE = """SetFactory("OpenCASCADE");
Sphere(1) = {0, 0, 0, 1};
Physical Surface("sphere", 1) = {1};
Mesh.MeshSizeMax = 0.6;
"""
EXACT_AREA = 4 - np.pi * R**2


def _mesh_model(model, out, dim=2) -> None:
    """Mesh a model file with gmsh and write ``out`` (gmsh initialised and finalized)."""
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(model))
        gmsh.model.mesh.generate(dim)
        gmsh.write(str(out))
    finally:
        gmsh.finalize()


@pytest.fixture(scope="module")
def plate(tmp_path_factory):
    d = tmp_path_factory.mktemp("plate")
    (d / "plate.geo").write_text(PLATE)
    _mesh_model(d / "plate.geo", d / "plate.msh")
    return d / "plate.geo", d / "plate.msh", tripart.io.read(d / "plate.msh")


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    d = tmp_path_factory.mktemp("sphere")
    (d / "sphere.geo").write_text(SPHERE)
    _mesh_model(d / "sphere.geo", d / "sphere.msh")
    return d / "sphere.geo", tripart.io.read(d / "sphere.msh")


def _hole_points(mesh, first=0):
    """Points of the lines of physical group 2 (the hole), from id ``first`` on."""
    ids = np.unique(mesh.lines[mesh.line_data["gmsh:physical"] == 2])
    return ids[ids >= first]


def _levels(mesh, geometry, levels=2):
    return [mesh] + [r.mesh for r in tripart.refinement.uniform.refine_levels(
        mesh, "7t-le", levels, geometry=geometry)]  # fmt: skip


# -- (a) the plate with a hole -----------------------------------------------------------
@pytest.mark.parametrize("kind", ["gmsh", "circle"])
def test_plate_new_hole_points_on_the_circle_and_the_area_converges(plate, kind):
    path, _, mesh = plate
    g = geo.from_gmsh(path) if kind == "gmsh" else geo.Circle([0, 0], R, tags=2)
    fine, flat = _levels(mesh, g), _levels(mesh, None)
    errors, flat_errors = [], []
    for k, (m, f) in enumerate(zip(fine, flat)):
        if k:
            new = _hole_points(m, fine[k - 1].n_points)
            assert len(new) and np.abs(np.linalg.norm(m.points[new], axis=1) / R - 1).max() < 1e-9
            outer = np.unique(m.lines[m.line_data["gmsh:physical"] == 1])
            assert np.array_equal(np.abs(m.points[outer]).max(axis=1), np.ones(len(outer)))
            old = fine[k - 1].n_points  # only new points move
            assert np.array_equal(m.points[:old], fine[k - 1].points)
        errors.append(abs(m.areas.sum() - EXACT_AREA))
        flat_errors.append(abs(f.areas.sum() - EXACT_AREA))
    # edges are cut in three: h^2 is a ninth a level (the error tends to it from below)
    assert errors[1] < errors[0] / 7.5 and errors[2] < errors[1] / 7.5
    assert np.allclose(flat_errors, flat_errors[0], rtol=1e-9, atol=0)  # chords: it stays


def test_plate_only_points_on_lines_move(plate):
    _, _, mesh = plate
    moved = tripart.refine(mesh, "7t-le", geometry=geo.Circle([0, 0], R, tags=2)).mesh
    flat = tripart.refine(mesh, "7t-le").mesh
    differ = np.flatnonzero((moved.points != flat.points).any(axis=1))
    assert len(differ) and set(differ.tolist()) <= set(_hole_points(flat).tolist())
    assert np.array_equal(moved.triangles, flat.triangles)
    assert np.array_equal(moved.lines, flat.lines)


def test_cad_projection_agrees_with_the_circle_and_physical_tags(plate):
    path, _, mesh = plate
    a = tripart.refine(mesh, "4t-le", geometry=geo.from_gmsh(path)).mesh
    b = tripart.refine(mesh, "4t-le", geometry=geo.from_gmsh(path, tags="physical")).mesh
    c = tripart.refine(mesh, "4t-le", geometry={2: geo.Circle([0, 0], R)}).mesh
    # gmsh's closest point stops its search along the arc within about 1e-9 of the true one
    assert np.abs(a.points - c.points).max() < 1e-8 and np.abs(b.points - a.points).max() == 0


# -- (b) a sphere from an OCC .geo, refined as a surface ---------------------------------
def _volume(mesh) -> float:
    x = mesh.xyz
    return abs(np.einsum("ij,ij->i", x[:, 0], np.cross(x[:, 1], x[:, 2])).sum()) / 6


@pytest.mark.parametrize("kind", ["gmsh", "sphere"])
def test_sphere_every_point_at_radius_one_and_the_volume_converges(sphere, kind):
    path, mesh = sphere
    g = geo.from_gmsh(path) if kind == "gmsh" else geo.Sphere([0, 0, 0], 1.0)
    fine, flat = _levels(mesh, g), _levels(mesh, None)
    errors = [abs(_volume(m) - 4 * np.pi / 3) for m in fine]
    for k in (1, 2):
        r = np.linalg.norm(fine[k].points, axis=1)
        assert np.abs(r[fine[k - 1].n_points :] - 1).max() < 1e-9  # the new ones, strictly
        assert np.abs(r - 1).max() < 1e-6  # gmsh's own points, to its tolerance
        assert errors[k] < errors[k - 1] / 3
    flat_errors = [abs(_volume(m) - 4 * np.pi / 3) for m in flat]
    assert np.allclose(flat_errors, flat_errors[0], rtol=1e-9, atol=0)


# -- (c) a .step part --------------------------------------------------------------------
def test_step_part_cylinder_points_on_the_cylinder(tmp_path):
    step, msh = tmp_path / "part.step", tmp_path / "part.msh"
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.addBox(0, 0, 0, 1, 1, 1, 1)
        gmsh.model.occ.addCylinder(0.5, 0.5, -0.5, 0, 0, 2, 0.3, 2)
        gmsh.model.occ.cut([(3, 1)], [(3, 2)])
        gmsh.model.occ.synchronize()
        gmsh.write(str(step))
    finally:
        gmsh.finalize()
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:  # meshed from the file itself, as a user would
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(step))
        cylinder = [
            t for d, t in gmsh.model.getEntities(2) if gmsh.model.getType(d, t) == "Cylinder"
        ]
        circles = [t for d, t in gmsh.model.getEntities(1) if gmsh.model.getType(d, t) == "Circle"]
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.4)
        gmsh.model.mesh.generate(2)
        gmsh.write(str(msh))
    finally:
        gmsh.finalize()
    assert len(cylinder) == 1
    with pytest.warns(UserWarning):  # vertex cells dropped
        mesh = tripart.io.read(msh)
    out = tripart.refine(mesh, "7t-le", geometry=geo.from_gmsh(step)).mesh
    tags = out.cell_data["gmsh:geometrical"]
    on = np.unique(out.triangles[tags == cylinder[0]])
    new = on[on >= mesh.n_points]
    d = np.hypot(out.points[new, 0] - 0.5, out.points[new, 1] - 0.5)
    assert len(new) and np.abs(d - 0.3).max() < 1e-9
    flat = tripart.refine(mesh, "7t-le").mesh  # the chords are inside, by far more
    assert np.abs(np.hypot(flat.points[new, 0] - 0.5, flat.points[new, 1] - 0.5) - 0.3).max() > 1e-3
    box = out.points[np.unique(out.triangles[tags != cylinder[0]])]  # the flat faces stay flat
    assert np.isclose(np.minimum(box, 1 - box).min(axis=1), 0, atol=1e-12).all()
    rims = np.unique(out.lines[np.isin(out.line_data["gmsh:geometrical"], circles)])
    rims = out.points[rims[rims >= mesh.n_points]]  # on the curves: the cylinder's rims
    assert len(rims) and np.abs(np.hypot(rims[:, 0] - 0.5, rims[:, 1] - 0.5) - 0.3).max() < 1e-9
    assert np.isclose(np.minimum(rims[:, 2], 1 - rims[:, 2]), 0, atol=1e-12).all()


def test_untagged_lines_on_a_surface_go_onto_the_surface(sphere):
    path, mesh = sphere
    with_lines = tripart.TriMesh(mesh.points, mesh.triangles, cell_data=mesh.cell_data,
                                 lines=mesh.edges[:20])  # fmt: skip
    out = tripart.refine(with_lines, "7t-le", geometry=geo.from_gmsh(path)).mesh
    on = np.unique(out.lines)
    r = np.linalg.norm(out.points[on[on >= mesh.n_points]], axis=1)
    assert len(r) == 40 and np.abs(r - 1).max() < 1e-9


# -- (d) callables, signed distances, refusals, all or nothing ---------------------------
def test_a_callable_and_signed_distances_agree_with_the_circle(plate):
    _, _, mesh = plate

    def hole(points, tags):
        out = points.copy()
        on = tags == 2
        out[on] *= R / np.linalg.norm(points[on], axis=1)[:, None]
        return out

    ref = tripart.refine(mesh, "7t-le", geometry=geo.Circle([0, 0], R, tags=[2])).mesh
    for g in (hole, geo.SignedDistance(lambda p: np.linalg.norm(p, axis=1) - R, tags=2),
              {2: geo.SignedDistance(lambda p: (p * p).sum(axis=1) - R * R)}):  # fmt: skip
        got = tripart.refine(mesh, "7t-le", geometry=g).mesh
        assert np.abs(got.points - ref.points).max() < 1e-12


def _square():
    return tripart.TriMesh([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 1, 2], [0, 2, 3]],
                           lines=[[0, 1], [1, 2], [2, 3], [3, 0]],
                           line_data={"gmsh:physical": [1, 2, 2, 2]})  # fmt: skip


def _lift(points, tags):  # the bottom side's points far above the square: inverted children
    out = points.copy()
    out[tags == 1, 1] += 2
    return out


def test_a_move_that_inverts_a_child_is_refused_saying_where():
    sq = _square()
    before = sq.points.copy()
    with pytest.raises(ValueError, match=r"new point \d+ \(tag 1\) from \[0\.3333\d*, 0\.0\] "
                       r"onto the geometry at \[0\.3333\d*, 2\.0\] .*input triangle 0 \(level 1\) "
                       "inverted"):  # fmt: skip
        tripart.refine(sq, "7t-le", geometry=_lift)
    assert np.array_equal(sq.points, before) and not sq.points.flags.writeable
    h = tripart.AdaptiveMesh(sq, geometry=_lift)
    with pytest.raises(ValueError, match=r"new point \d+ \(tag 1\).*input triangle 0 inverted"):
        h.refine([0])
    assert h.mesh.n_triangles == 2 and h.history == [] and np.array_equal(h.mesh.points, before)
    assert len(h._forest.points) == 4  # the step's points are gone with it


def test_a_move_that_turns_a_surface_child_over_is_refused(sphere):
    _, mesh = sphere
    with pytest.raises(ValueError, match=r"new point \d+ \(tag 1\) from \[.*\] onto the "
                       r"geometry at \[.*\] would leave a child of input triangle \d+ "
                       r"\(level 1\) inverted"):  # fmt: skip
        tripart.refine(mesh, "7t-le", geometry=lambda p, t: -p)  # to the antipodes


def test_bad_geometries_and_meshes_are_refused(plate, sphere):
    sq = _square()
    no_lines = tripart.TriMesh(sq.points, sq.triangles)
    with pytest.raises(ValueError, match="has none: give it its boundary lines"):
        tripart.refine(no_lines, "7t-le", geometry=geo.Circle([0, 0], 1))
    with pytest.raises(ValueError, match="shape"):
        tripart.refine(sq, "7t-le", geometry=lambda p, t: p[:1])
    with pytest.raises(ValueError, match="not a finite point"):
        tripart.refine(sq, "7t-le", geometry=lambda p, t: p * np.nan)
    tet = tripart.TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])
    with pytest.raises(ValueError, match="this tetrahedral mesh has none"):
        tripart.refine(tet, "8t-le", geometry=geo.Sphere([0, 0, 0], 1))
    with pytest.raises(ValueError, match="soup"):
        tripart.refine(sq, "7t-le", soup=True, geometry=_lift)
    with pytest.raises(TypeError, match="geometry must be a callable"):
        tripart.refine(sq, "7t-le", geometry=3)
    with pytest.raises(ValueError, match=r"tag 1 \(gmsh:physical\) names no physical curve"):
        tripart.refine(sq, "7t-le", geometry=geo.from_gmsh(sphere[0]))
    other = tripart.TriMesh(sq.points, sq.triangles, lines=sq.lines,
                            line_data={"gmsh:geometrical": [5, 5, 5, 5]})  # fmt: skip
    with pytest.raises(ValueError, match=r"tag 5 \(gmsh:geometrical\) names no curve"):
        tripart.refine(other, "7t-le", geometry=geo.from_gmsh(sphere[0]))
    untagged = tripart.TriMesh(sq.points, sq.triangles, lines=sq.lines)
    with pytest.raises(ValueError, match="needs the mesh's Gmsh tags"):
        tripart.refine(untagged, "7t-le", geometry=geo.from_gmsh(plate[0]))
    with pytest.raises(ValueError, match="centre"):
        geo.Circle([0, 0], 1)(np.zeros((1, 2)), np.zeros(1, int))


def test_identity_geometry_changes_nothing(plate):
    _, _, mesh = plate
    a = tripart.refine(mesh, "7t-le", 2).mesh
    b = tripart.refine(mesh, "7t-le", 2, geometry=lambda p, t: p).mesh
    for x, y in ((a.points, b.points), (a.triangles, b.triangles), (a.lines, b.lines),
                 (a.edges, b.edges)):  # fmt: skip
        assert np.array_equal(x, y)


def test_gmsh_is_left_as_it_was_found(plate):
    path, _, mesh = plate
    g = geo.from_gmsh(path)
    assert not gmsh.isInitialized()
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("user")
        gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
        gmsh.model.occ.synchronize()
        tripart.refine(mesh, "4t-le", geometry=g)
        assert gmsh.model.getCurrent() == "user" and len(gmsh.model.getEntities(2)) == 1
        assert "user" in gmsh.model.list() and len(gmsh.model.list()) == 2  # "" and "user"
    finally:
        gmsh.finalize()


# -- (e) adaptive meshes -----------------------------------------------------------------
def test_adaptive_mesh_with_geometry_over_two_rounds(plate):
    path, _, mesh = plate
    h = tripart.AdaptiveMesh(mesh, geometry=geo.from_gmsh(path))
    errors = [abs(mesh.areas.sum() - EXACT_AREA)]
    for _ in range(2):
        n = h.mesh.n_points
        h.refine(lambda c: np.linalg.norm(c, axis=1) < 0.5)
        new = _hole_points(h.mesh, n)
        assert len(new) and np.abs(np.linalg.norm(h.mesh.points[new], axis=1) / R - 1).max() < 1e-9
        errors.append(abs(h.mesh.areas.sum() - EXACT_AREA))
    assert errors[1] < errors[0] / 7.5 and errors[2] < errors[1] / 7.5
    h.coarsen(np.ones(h.n_triangles, bool))  # a level back, and again: the forest's points
    h.refine(lambda c: np.linalg.norm(c, axis=1) < 0.5)
    assert np.abs(np.linalg.norm(h.mesh.points[_hole_points(h.mesh)], axis=1) / R - 1).max() < 1e-9


def test_adaptive_sphere_surface(sphere):
    _, mesh = sphere
    h = tripart.AdaptiveMesh(mesh, family="bisect", geometry=geo.Sphere([0, 0, 0], 1))
    h.refine(lambda c: c[:, 2] > 0)
    r = np.linalg.norm(h.mesh.points, axis=1)
    assert h.mesh.n_points > mesh.n_points and np.abs(r[mesh.n_points :] - 1).max() < 1e-9


# -- (f) the command line ----------------------------------------------------------------
def test_cli_geometry_end_to_end(plate, tmp_path, capsys):
    path, msh, _ = plate
    out = tmp_path / "out.msh"
    assert main(["refine", str(msh), "-o", str(out), "-l", "2", "--geometry", str(path), "-q"]) == 0
    m = tripart.io.read(out)
    assert np.abs(np.linalg.norm(m.points[_hole_points(m)], axis=1) / R - 1).max() < 1e-9
    spec = tmp_path / "spec.msh"
    assert main(["refine", str(msh), "-o", str(spec), "--geometry", f"circle:0,0,{R}@2", "-q"]) == 0
    s = tripart.io.read(spec)
    assert np.abs(np.linalg.norm(s.points[_hole_points(s)], axis=1) / R - 1).max() < 1e-9


@pytest.mark.parametrize("model, message", [
    ("missing.geo", "no such file"), ("bad.geo", "cannot read the CAD model"),
    ("plate.msh", "not a CAD model"), ("circle:0,0", "expected 3 numbers"),
    ("circle:0,0,1@2.5", "whole numbers"), ("sphere:0,0,0,-1", "radius > 0"),
])  # fmt: skip
def test_cli_geometry_errors_before_any_work(plate, tmp_path, capsys, monkeypatch, model, message):
    _, msh, _ = plate
    (tmp_path / "bad.geo").write_text("Point(1) = {0, 0;\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(refine_cli, "load_input", lambda args: pytest.fail("input read"))
    out = tmp_path / "out.msh"
    model = str(msh) if model == "plate.msh" else model
    assert main(["refine", str(msh), "-o", str(out), "--geometry", model]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and not out.exists()


def test_cli_geometry_that_would_invert_fails_in_one_line(plate, tmp_path, capsys):
    _, msh, _ = plate
    out = tmp_path / "out.msh"  # every line point onto the hole: the outer ones cross the plate
    assert main(["refine", str(msh), "-o", str(out), "--geometry", f"circle:0,0,{R}"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "would leave a child of input triangle" in err[0]
    assert not out.exists()
    assert main(["refine", str(msh), "-o", str(out), "--soup", "--geometry", "x.geo"]) == 2
