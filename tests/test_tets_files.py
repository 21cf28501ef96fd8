"""Tetrahedral meshes in files and on the command line.

The volume mesh is made by the ``gmsh`` package (a box with a cylindrical hole, two
physical volumes, three physical surfaces, one of them inside); gmsh itself and meshio
read back what tripart wrote, and count the elements per group.
"""

import itertools
import json
import warnings

import meshio
import numpy as np
import pytest

import tripart
from tripart import io
from tripart.cli import main
from tripart.cli import memory as _memory
from tet_meshes import kuhn_cubes

try:
    import gmsh
except Exception as exc:  # noqa: BLE001 -- a missing or broken libgmsh
    pytest.skip(f"gmsh is not usable: {exc}", allow_module_level=True)

#: physical groups of the box: (dim, tag) -> name
GROUPS = {(3, 1): "left", (3, 2): "right", (2, 10): "hole", (2, 11): "interface",
          (2, 12): "inlet"}  # fmt: skip


def _box(path, size=0.45):
    """Two unit cubes side by side, less a cylinder through both along x; the two halves
    and the hole, the inner interface x = 1 and the outer face x = 0 as groups."""
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        occ = gmsh.model.occ
        a, b = occ.addBox(0, 0, 0, 1, 1, 1), occ.addBox(1, 0, 0, 1, 1, 1)
        cut, _ = occ.cut([(3, a), (3, b)], [(3, occ.addCylinder(0, 0.5, 0.5, 2, 0, 0, 0.2))])
        occ.fragment(cut, [])
        occ.synchronize()
        x = {e: occ.getCenterOfMass(*e)[0] for e in gmsh.model.getEntities(3)}
        gmsh.model.addPhysicalGroup(3, [t for (_, t), c in x.items() if c < 1], 1, "left")
        gmsh.model.addPhysicalGroup(3, [t for (_, t), c in x.items() if c > 1], 2, "right")
        surf: dict[int, list[int]] = {10: [], 11: [], 12: []}
        for d, t in gmsh.model.getEntities(2):
            c = occ.getCenterOfMass(d, t)[0]
            if gmsh.model.getType(d, t) == "Cylinder":
                surf[10].append(t)
            elif abs(c - 1) < 1e-9 or abs(c) < 1e-9:
                surf[11 if c > 0.5 else 12].append(t)
        for tag, ents in surf.items():
            gmsh.model.addPhysicalGroup(2, ents, tag, GROUPS[(2, tag)])
        gmsh.option.setNumber("Mesh.MeshSizeMax", size)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def _gmsh_counts(path) -> dict:
    """``{(dim, tag, name): elements}`` of every physical group, as gmsh reads the file."""
    gmsh.initialize()
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        out = {}
        for d, tag in gmsh.model.getPhysicalGroups():
            n = 0
            for e in gmsh.model.getEntitiesForPhysicalGroup(d, tag):
                n += sum(len(t) for t in gmsh.model.mesh.getElements(d, e)[1])
            out[(d, tag, gmsh.model.getPhysicalName(d, tag))] = n
        return out
    finally:
        gmsh.finalize()


def _meshio_counts(m: meshio.Mesh) -> dict:
    """``{(cell type, physical tag): cells}`` from meshio's blocks."""
    out: dict = {}
    for c, phys in zip(m.cells, m.cell_data["gmsh:physical"]):
        for tag, n in zip(*np.unique(phys, return_counts=True)):
            out[(c.type, int(tag))] = out.get((c.type, int(tag)), 0) + int(n)
    return out


@pytest.fixture(scope="module")
def box(tmp_path_factory):
    path = tmp_path_factory.mktemp("box") / "box.msh"
    _box(path)
    return path


def test_gmsh_volume_mesh_is_read_as_tets_with_groups(box):
    before = _gmsh_counts(box)
    assert {(d, t): n for d, t, n in before} == GROUPS  # the file has all five groups
    m = io.read(box)
    assert isinstance(m, tripart.TetMesh)
    vol, surf = m.cell_data["gmsh:physical"], m.face_data["gmsh:physical"]
    for (d, tag, _), n in before.items():
        assert int(np.sum((vol if d == 3 else surf) == tag)) == n
    assert m.n_tets == sum(n for (d, _, _), n in before.items() if d == 3)
    assert {k: tuple(np.asarray(v).ravel()[:2]) for k, v in m.field_data.items()} == {
        name: (t, d) for (d, t), name in GROUPS.items()
    }
    # the inner interface is made of faces shared by two tetrahedra, the others by one
    inner = np.sort(m.faces[surf == 11], axis=1)
    boundary = {tuple(f) for f in np.sort(m.boundary_faces, axis=1).tolist()}
    assert not any(tuple(f) in boundary for f in inner.tolist())
    assert all(tuple(f) in boundary for f in np.sort(m.faces[surf != 11], axis=1).tolist())


@pytest.mark.parametrize("file_format", [None, "gmsh22"])
def test_refined_box_read_back_by_gmsh_and_meshio(box, tmp_path, file_format):
    before = _gmsh_counts(box)
    m = io.read(box)
    fine = tripart.refine(m, "8t-le", 2).mesh
    out = tmp_path / "fine.msh"
    io.write(fine, out, file_format=file_format)
    after = _gmsh_counts(out)
    assert after == {(d, t, name): n * (8 if d == 3 else 4) ** 2
                     for (d, t, name), n in before.items()}  # fmt: skip
    back = meshio.read(out)
    assert _meshio_counts(back) == {
        ("tetra" if d == 3 else "triangle", t): n for (d, t, _), n in after.items()
    }
    again = io.read(out)
    assert isinstance(again, tripart.TetMesh)
    assert (again.n_tets, len(again.faces), again.n_points) == (
        fine.n_tets, len(fine.faces), fine.n_points)  # fmt: skip
    assert again.volumes.sum() == pytest.approx(m.volumes.sum(), rel=1e-12)


@pytest.mark.parametrize("ext", ["vtu", "xdmf", "vtk"])
def test_vtu_xdmf_round_trips_through_meshio(box, tmp_path, ext):
    fine = tripart.refine(io.read(box), "8t-le", 1).mesh
    fine = tripart.TetMesh(fine.points, fine.tets, point_data={"x": fine.points[:, 0]},
                           cell_data=fine.cell_data, faces=fine.faces,
                           face_data=fine.face_data)  # fmt: skip
    path = tmp_path / f"fine.{ext}"
    w = io.write_files(fine, path)
    assert (w.tets, w.triangles, w.points) == (fine.n_tets, len(fine.faces), fine.n_points)
    if ext == "vtu":
        assert w.encoding == "raw binary" and b"<AppendedData" in path.read_bytes()
    back = meshio.read(path)
    assert [(c.type, len(c.data)) for c in back.cells] == [
        ("tetra", fine.n_tets), ("triangle", len(fine.faces))]  # fmt: skip
    np.testing.assert_array_equal(back.cells[0].data, fine.tets)
    np.testing.assert_array_equal(back.cells[1].data, fine.faces)
    np.testing.assert_array_equal(back.points, fine.points)
    np.testing.assert_array_equal(back.point_data["x"], fine.points[:, 0])
    for key in ("gmsh:physical", "gmsh:geometrical"):
        np.testing.assert_array_equal(back.cell_data[key][0], fine.cell_data[key])
        np.testing.assert_array_equal(back.cell_data[key][1], fine.face_data[key])
    again = io.read(path)
    np.testing.assert_array_equal(again.tets, fine.tets)
    np.testing.assert_array_equal(again.face_data["gmsh:physical"], fine.face_data["gmsh:physical"])


def test_tets_without_faces(tmp_path):
    m = kuhn_cubes(2)
    path = tmp_path / "cubes.msh"
    io.write(m, path)
    back = io.read(path)
    assert isinstance(back, tripart.TetMesh) and len(back.faces) == 0
    assert back.n_tets == m.n_tets == 48
    assert back.volumes.sum() == pytest.approx(8.0)
    io.write(back.refined("8t-le"), tmp_path / "fine.vtu")
    assert meshio.read(tmp_path / "fine.vtu").cells[0].data.shape == (384, 4)


def test_surface_apart_from_the_volume_is_dropped_with_a_warning(tmp_path):
    m = kuhn_cubes(1)
    p = np.vstack([m.points, [[5, 5, 5], [6, 5, 5], [5, 6, 5]]])
    on = m.boundary_faces[:2]
    tri = np.vstack([on, [[8, 9, 10]]])
    path = tmp_path / "mixed.vtu"
    meshio.write(path, meshio.Mesh(p, [("tetra", m.tets), ("triangle", tri), ("line", [[0, 1]])]))
    with pytest.warns(UserWarning) as rec:
        back = io.read(path)
    text = " ".join(str(r.message) for r in rec)
    assert "1 of 3 triangles are no face of the tetrahedra" in text
    assert "dropped: 1 line" in text
    np.testing.assert_array_equal(back.faces, on)


def test_surface_formats_refuse_tets(tmp_path):
    with pytest.raises(ValueError, match="stl stores surfaces only, not tetrahedra"):
        io.write(kuhn_cubes(1), tmp_path / "m.stl")
    assert not list(tmp_path.iterdir())


def test_triangle_files_still_read_as_trimesh(tmp_path):
    path = tmp_path / "p.msh"
    io.write(tripart.examples.example("pentagon"), path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert isinstance(io.read(path), tripart.TriMesh)


# -- the command line ---------------------------------------------------------------------
def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_refines_a_volume_mesh_as_the_api_does(box, tmp_path, capsys):
    out = tmp_path / "out.msh"
    code, text, err = _run(capsys, "refine", box, "-o", out, "--scheme", "8t-le", "--levels", 2)
    assert code == 0, err
    m = io.read(box)
    fine = tripart.refine(m, "8t-le", 2).mesh
    lines = dict(line.split(":", 1) for line in text.strip().splitlines())
    q0, q1 = tripart.quality.tet_summary(m.xyz), tripart.quality.tet_summary(fine.xyz)
    assert f"eta mean {q0.mean_eta:.4f}" in lines["before"]
    assert f"dihedral min {q1.min_dihedral:.2f}" in lines["after"]
    assert f"{fine.n_tets} tets, {len(fine.faces)} triangles, {fine.n_points} points" in lines["wrote"]
    back = io.read(out)  # the very mesh the API makes (Gmsh 4.1 regroups by entity)
    assert sorted(map(tuple, back.points.tolist())) == sorted(map(tuple, fine.points.tolist()))
    before = _gmsh_counts(box)
    assert _gmsh_counts(out) == {(d, t, name): n * (8 if d == 3 else 4) ** 2
                                 for (d, t, name), n in before.items()}  # fmt: skip
    assert not [f for f in tmp_path.iterdir() if f.name != "out.msh"]  # no temporary left


def test_cli_json_and_exact_memory_counts(box, tmp_path, capsys):
    out = tmp_path / "out.vtu"
    code, text, _ = _run(capsys, "refine", box, "-o", out, "-s", "8t-red", "-l", 2, "--json")
    assert code == 0
    report = json.loads(text)
    fine = tripart.refine(io.read(box), "8t-red", 2).mesh
    assert report["scheme"] == "8t-red" and report["after"]["tets"] == fine.n_tets
    assert report["after"]["min_dihedral"] == pytest.approx(
        tripart.quality.tet_summary(fine.xyz).min_dihedral)  # fmt: skip
    files = report["files"]
    assert (files["tets"], files["triangles"], files["points"]) == (
        fine.n_tets, len(fine.faces), fine.n_points)  # fmt: skip
    assert report["memory"]["predicted_peak_bytes"] > _memory.BASELINE
    # the guard's counts and bytes are the refined mesh's, exactly
    c = _memory.predict_tet_counts(io.read(box), 2)
    assert (c.points, c.tets, c.faces, c.edges, c.triangles) == (
        fine.n_points, fine.n_tets, len(fine.faces), len(fine.edges), fine.n_faces)  # fmt: skip
    assert _memory.tet_bytes(io.read(box), c) == _memory.tet_bytes(fine)


def test_cli_memory_guard_refuses_tets(box, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(_memory, "available_memory", lambda: (10**6, "/proc/meminfo"))
    code, _, err = _run(capsys, "refine", box, "-o", tmp_path / "o.vtu", "-s", "8t-le")
    assert code != 0 and "GiB available" in err and "--force" in err
    assert not list(tmp_path.iterdir())
    code, _, err = _run(capsys, "refine", box, "-o", tmp_path / "o.vtu", "-s", "8t-le", "--force")
    assert code == 0, err


@pytest.mark.parametrize(
    "extra, says",
    [(["-s", "8t-le", "--local", "--mark-box", 0, 0, 1, 1], "--local on tetrahedra bisects"),
     (["-s", "8t-le", "--soup"], "--soup is not available for tetrahedra"),
     (["-s", "8t-le", "--blocks", 2], "--blocks is not available for tetrahedra"),
     (["--local", "--mark-box", 0, 0, 1, 1, "--soup"], "do not apply"),
     ([], "holds tetrahedra: refine it with --scheme 8t-le or 8t-red"),
     (["-s", "8t-le", "-o", "x.stl"], "stl stores surfaces only")],
)  # fmt: skip
def test_cli_options_not_for_tets_are_one_line_usage_errors(box, tmp_path, capsys, extra, says):
    out = ["-o", tmp_path / "o.vtu"] if "-o" not in extra else []
    code, _, err = _run(capsys, "refine", box, *out, *extra)
    assert code == 2 and len(err.strip().splitlines()) == 1 and says in err, err
    assert "Traceback" not in err and not list(tmp_path.iterdir())


def test_cli_tet_scheme_on_triangles_is_refused(tmp_path, capsys):
    code, _, err = _run(capsys, "refine", "--example", "pentagon", "-o", tmp_path / "o.vtu",
                        "-s", "8t-le")  # fmt: skip
    assert code == 2 and "holds triangles" in err


@pytest.mark.parametrize("ext", ["xdmf", "vtk", "msh"])
def test_cli_writes_tets_without_faces(tmp_path, capsys, ext):
    src = tmp_path / "cubes.vtu"
    io.write(kuhn_cubes(2), src)
    out = tmp_path / f"o.{ext}"
    code, _, err = _run(capsys, "refine", src, "-o", out, "-s", "8t-le", "--no-summary")
    assert code == 0, err
    back = meshio.read(out)
    assert [(c.type, len(c.data)) for c in back.cells if c.type == "tetra"] == [("tetra", 384)]


def test_cli_quality_and_study_on_tets(box, capsys):
    code, text, _ = _run(capsys, "quality", box, "--json")
    q = tripart.quality.tet_summary(io.read(box).xyz)
    assert code == 0 and json.loads(text)["min_dihedral"] == pytest.approx(q.min_dihedral)
    code, text, _ = _run(capsys, "quality", box)
    assert code == 0 and f"{q.tets} tets, eta mean {q.mean_eta:.4f}" in text
    code, _, err = _run(capsys, "study", box)
    assert code == 1 and len(err.strip().splitlines()) == 1 and "holds tetrahedra" in err


def test_chunked_summary_is_the_summary(box, monkeypatch):
    from tripart.analysis import tet_quality
    from tripart.cli import _tets

    m = io.read(box)
    whole = tripart.quality.tet_summary(m.xyz)
    monkeypatch.setattr(tet_quality, "CHUNK", 100)  # 16 chunks, the last one short
    for parts in (_tets.summary(m), tripart.quality.tet_summary(m.xyz)):
        for key, value in vars(whole).items():
            assert getattr(parts, key) == pytest.approx(value, rel=1e-14), key


def test_cli_on_a_volume_with_a_surface_apart_says_what_it_does(tmp_path, capsys):
    """The triangles on the volume are refined with it; the others are dropped, and the
    one warning line on stderr says how many and why; the rest of the run is as usual."""
    m = kuhn_cubes(1)
    p = np.vstack([m.points, [[5, 5, 5], [6, 5, 5], [5, 6, 5]]])
    on = m.boundary_faces[:2]
    path, out = tmp_path / "mixed.vtu", tmp_path / "out.vtu"
    tri = np.vstack([on, [[8, 9, 10]]])
    meshio.write(path, meshio.Mesh(p, [("tetra", m.tets), ("triangle", tri)]))
    code, text, err = _run(capsys, "refine", path, "-o", out, "-s", "8t-le")
    assert code == 0, err
    (line,) = err.strip().splitlines()
    assert line.startswith("tripart: warning: 1 of 3 triangles are no face of the tetrahedra")
    assert "they are dropped" in line
    assert "48 tets, 8 triangles" in text
    back = meshio.read(out)
    tets, tri = back.cells_dict["tetra"], back.cells_dict["triangle"]
    faces = {tuple(sorted(f)) for t in tets.tolist() for f in itertools.combinations(t, 3)}
    assert len(tri) == 4 * len(on) and all(tuple(sorted(f)) in faces for f in tri.tolist())
    used = np.unique(np.concatenate([tets.ravel(), tri.ravel()]))
    assert np.abs(back.points[used]).max() <= 1  # no cell of the surface apart (at x >= 5)


def test_cli_tets_and_no_faces_write_no_triangles(tmp_path, capsys):
    src, out = tmp_path / "cubes.vtu", tmp_path / "fine.vtu"
    meshio.write(src, meshio.Mesh(kuhn_cubes(2).points, [("tetra", kuhn_cubes(2).tets)]))
    code, text, err = _run(capsys, "refine", src, "-o", out, "-s", "8t-red", "--levels", "2")
    assert code == 0 and err == ""
    back = meshio.read(out)
    assert [(c.type, len(c.data)) for c in back.cells] == [("tetra", 48 * 64)]
    assert isinstance(io.read(out), tripart.TetMesh) and len(io.read(out).faces) == 0


def test_cli_local_on_tets_is_the_adaptive_mesh(box, tmp_path, capsys):
    out = tmp_path / "out.vtu"
    code, text, err = _run(capsys, "refine", box, "-o", out, "--local", "--mark-box",
                           -10, -10, 0.3, 0.3, "--rounds", 2)  # fmt: skip
    assert code == 0, err
    m = io.read(box)
    h = tripart.AdaptiveMesh(m)
    for _ in range(2):
        c = h.mesh.xyz.mean(axis=1)
        h.refine((c[:, 0] <= 0.3) & (c[:, 1] <= 0.3))
    back = io.read(out)
    assert back.n_tets == h.n_tets > m.n_tets
    np.testing.assert_allclose(back.points, h.mesh.points)
    assert "round 2: marked" in text and "bisected" in text
    assert f"{h.n_tets} tets" in text.splitlines()[-2]  # the after: line
    code, text, _ = _run(capsys, "refine", box, "-o", tmp_path / "j.vtu", "--local",
                         "--mark-cells", 999, "--json")  # fmt: skip
    assert code != 0 and not (tmp_path / "j.vtu").exists()


def test_cli_local_mark_box_in_z(box, tmp_path, capsys):
    """Six numbers bound z too: the marks are the tets whose centroid is in the box."""
    out = tmp_path / "out.vtu"
    code, text, err = _run(capsys, "refine", box, "-o", out, "--local", "--mark-box",
                           -10, -10, -10, 0.3, 0.3, 0.3)  # fmt: skip
    assert code == 0, err
    h = tripart.AdaptiveMesh(io.read(box))
    c = h.mesh.xyz.mean(axis=1)
    inside = np.all(c <= 0.3, axis=1)
    assert inside.any() and not inside.all()
    h.refine(inside)
    back = io.read(out)
    assert back.n_tets == h.n_tets
    np.testing.assert_allclose(back.points, h.mesh.points)
    assert f"marked {int(inside.sum())}," in text
    for bad, msg in [([0, 0, 1, 1, 1], "or 6 (XMIN YMIN ZMIN"),
                     ([0, 0, 1, 1, 1, 0], "ZMIN <= ZMAX")]:  # fmt: skip
        code, _, err = _run(capsys, "refine", box, "-o", out, "--local", "--mark-box", *bad)
        assert code == 2 and msg in err and "Traceback" not in err


def test_one_level_counts_without_the_input_faces():
    """One level's guard does not sort the input's faces (the refinement does not need
    them): the same points, tets and faces as the full count, edges and triangles left
    out; two levels count them."""
    from tripart.cli import memory as _memory
    from tet_meshes import delaunay

    mesh = delaunay(40, 3)
    quick = _memory.predict_tet_counts(mesh, 1, topology=False)
    assert "_faces" not in mesh.__dict__  # the faces were never numbered
    full = _memory.predict_tet_counts(mesh, 1)
    assert "_faces" in mesh.__dict__  # (the check above can see them)
    assert (quick.points, quick.tets, quick.faces) == (full.points, full.tets, full.faces)
    assert quick.edges is None and quick.triangles is None
    assert _memory.predict_tet_counts(mesh, 2, topology=False) == _memory.predict_tet_counts(mesh, 2)
    fine = tripart.refine(mesh, "8t-le").mesh
    assert (quick.points, quick.tets) == (fine.n_points, fine.n_tets)
