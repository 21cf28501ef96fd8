"""New points on the tagged faces of tetrahedral meshes onto the true geometry.

A ball (an OpenCASCADE ``.geo``) and a cylinder (a ``.step``) are written and meshed
here by the ``gmsh`` package, read by :func:`tripart.io.read` and refined by
``8t-le`` and ``8t-red`` with ``geometry=``. The oracles are independent of the
code: radii from numpy norms, midpoints of the previous level's edges found from the
tetrahedra, determinants for the orientation, face counts of
sorted vertex triples for conformity, and the exact volume of the ball.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from tet_meshes import kuhn_cubes

import tripart
from tripart import geometry as geo
from tripart.cli import main

try:  # the wheel loads a shared library: a missing system library is an OSError
    import gmsh
except (ImportError, OSError) as exc:  # pragma: no cover
    pytest.skip(f"gmsh is not usable: {exc}", allow_module_level=True)

BALL = """SetFactory("OpenCASCADE");
Sphere(1) = {0, 0, 0, 1};
Physical Volume("ball", 1) = {1};
Physical Surface("skin", 2) = {1};
Mesh.MeshSizeMax = 0.5;
"""
EXACT = 4 / 3 * np.pi


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    d = tmp_path_factory.mktemp("ball")
    model, msh = d / "ball.geo", d / "ball.msh"
    model.write_text(BALL)
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(model))
        gmsh.model.mesh.generate(3)
        gmsh.write(str(msh))
    finally:
        gmsh.finalize()
    return model, msh, tripart.io.read(msh)


def _det(points, tets):
    x = points[tets]
    d = x[:, 1:] - x[:, :1]
    return np.einsum("mi,mi->m", d[:, 0], np.cross(d[:, 1], d[:, 2]))


def _face_keys(tri, n):
    s = np.sort(np.asarray(tri, dtype=np.int64), axis=1)
    return (s[:, 0] * n + s[:, 1]) * n + s[:, 2]


def _check_conforming(mesh):
    """Every face of one or two tets; those of one are exactly the (tagged) boundary."""
    f = mesh.tets[:, [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]].reshape(-1, 3)
    keys, counts = np.unique(_face_keys(f, mesh.n_points), return_counts=True)
    assert counts.max() <= 2
    assert np.array_equal(keys[counts == 1], np.sort(_face_keys(mesh.faces, mesh.n_points)))
    assert len(np.unique(_rows(mesh.points))) == mesh.n_points  # no point twice


def _rows(x):
    """Each row of floats as one item (compared by its bytes)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    return x.view(np.dtype((np.void, 8 * x.shape[1]))).ravel()


def _midpoints(mesh):
    """``a + (b - a) / 2`` (``a`` the lower id: refinement's rounding) of every edge of
    ``mesh``'s tets, each row as one item."""
    e = mesh.tets[:, [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]].reshape(-1, 2)
    e = np.sort(e, axis=1)
    a, b = mesh.points[e[:, 0]], mesh.points[e[:, 1]]
    return _rows(a + (b - a) / 2)


@pytest.mark.parametrize("kind, scheme", [("gmsh", "8t-le"), ("sphere", "8t-red")])
def test_ball_new_boundary_points_on_the_sphere_and_the_volume_converges(ball, kind, scheme):
    model, _, mesh = ball
    assert len(mesh.faces) and set(mesh.face_data) >= {"gmsh:physical", "gmsh:geometrical"}
    g = geo.from_gmsh(model) if kind == "gmsh" else geo.Sphere([0, 0, 0], 1.0)
    errors, plain, prev = [abs(mesh.volumes.sum() - EXACT)], [], mesh
    for levels in (1, 2):
        m = tripart.refine(mesh, scheme, levels, geometry=g).mesh
        n_old = prev.n_points
        assert np.array_equal(m.points[:n_old], prev.points)  # old points never move
        on_faces = np.zeros(m.n_points, dtype=bool)
        on_faces[m.faces.ravel()] = True
        new = np.arange(m.n_points) >= n_old
        r = np.linalg.norm(m.points[on_faces & new], axis=1)
        assert (on_faces & new).sum() > 0 and np.abs(r - 1).max() < 1e-9
        mids = _midpoints(prev)  # inner points: exactly the previous level's midpoints
        assert np.isin(_rows(m.points[~on_faces & new]), mids).all()
        assert (_det(m.points, m.tets) > 0).all()
        _check_conforming(m)
        assert len(m.faces) == 4**levels * len(mesh.faces)
        for k in ("gmsh:physical", "gmsh:geometrical"):
            assert np.array_equal(np.unique(m.face_data[k]), np.unique(mesh.face_data[k]))
        errors.append(abs(_det(m.points, m.tets).sum() / 6 - EXACT))
        plain.append(tripart.refine(mesh, scheme, levels).mesh.volumes.sum())
        prev = m
    assert errors[1] < errors[0] / 2 and errors[2] < errors[1] / 2, errors
    # without geometry the volume is the input's (midpoints of chords): the error stays
    assert plain == pytest.approx([mesh.volumes.sum()] * 2, rel=1e-12)


def test_without_geometry_the_output_is_unchanged(ball):
    _, _, mesh = ball
    a = tripart.refine(mesh, "8t-le", 2).mesh
    b = tripart.refine(mesh, "8t-le", 2, geometry=lambda p, t: p).mesh  # moves nothing
    assert np.array_equal(a.points, b.points) and np.array_equal(a.tets, b.tets)
    assert np.array_equal(a.faces, b.faces)


def test_a_move_that_would_invert_a_tet_is_refused_saying_where(ball):
    _, _, mesh = ball
    points, tets, faces = (np.array(a) for a in (mesh.points, mesh.tets, mesh.faces))
    with pytest.raises(ValueError) as info:
        tripart.refine(mesh, "8t-le", 1, geometry=geo.Sphere([0, 0, 0], 0.5))
    msg = str(info.value)
    hit = re.search(r"moving new point (\d+) \(tag 2\) from (\[[^]]*\]) onto the geometry at "
                    r"(\[[^]]*\]) would leave a child of input tet (\d+) \(level 1\) (inverted|flat)",
                    msg)  # fmt: skip
    assert hit, msg
    p, old, new, tet = int(hit[1]), eval(hit[2]), eval(hit[3]), int(hit[4])
    plain = tripart.refine(mesh, "8t-le", 1)
    assert np.allclose(plain.mesh.points[p], old, atol=1e-12)  # where it was
    assert np.allclose(new, 0.5 * np.array(old) / np.linalg.norm(old), atol=1e-12)
    assert p in plain.mesh.tets[plain.parent == tet]  # on a child of that input tet
    for a, b in ((points, mesh.points), (tets, mesh.tets), (faces, mesh.faces)):
        assert np.array_equal(a, b)  # the input is untouched


def _tagged_cube():
    """Two by two Kuhn cubes with their boundary faces tagged by side (x = 0 untagged)."""
    m = kuhn_cubes(2)
    f = m.boundary_faces
    c = m.points[f].mean(axis=1)
    side = np.select([c[:, 0] == 0, c[:, 0] == 2, c[:, 1] == 0, c[:, 1] == 2, c[:, 2] == 0],
                     [0, 5, 3, 2, 4], default=1)  # fmt: skip
    return tripart.TetMesh(m.points, m.tets, faces=f, face_data={"gmsh:physical": side})


def test_a_point_on_faces_of_two_tags_moves_by_the_lowest_one_but_0():
    mesh = _tagged_cube()
    calls = []

    def record(points, tags):
        calls.append((points.copy(), np.asarray(tags).copy()))
        return points

    r = tripart.refine(mesh, "8t-le", 2, geometry=record).mesh
    assert len(calls) == 2  # one call per level, with all its points
    pts, tags = calls[-1]
    level1 = tripart.refine(mesh, "8t-le", 1).mesh
    n1 = level1.n_points
    expect = {}
    for face, tag in zip(r.faces.tolist(), r.face_data["gmsh:physical"].tolist()):
        for v in face:
            if v >= n1:
                expect.setdefault(v, set()).add(tag)
    want = {v: min(t - {0}) if t - {0} else 0 for v, t in expect.items()}
    got = {tuple(p): int(t) for p, t in zip(pts.tolist(), tags.tolist())}
    assert len(got) == len(want)
    assert {tuple(r.points[v]): t for v, t in want.items()} == got
    assert set(got.values()) >= {0, 1, 2, 3}  # corners, edges and faces of x = 0 alike


def test_inner_tagged_points_only_and_bad_input():
    tet = tripart.TetMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 1, 2, 3]])
    with pytest.raises(ValueError, match="this tetrahedral mesh has none"):
        tripart.refine(tet, "8t-le", geometry=geo.Sphere([0, 0, 0], 1))
    mesh = _tagged_cube()
    with pytest.raises(ValueError, match="soup"):
        tripart.refine(mesh, "8t-le", soup=True, geometry=lambda p, t: p)
    only = geo.ByTag({1: lambda p, t: p + [0, 0, 0.1]})  # the top (z = 2) lifted
    out = tripart.refine(mesh, "8t-red", 1, geometry=only).mesh
    plain = tripart.refine(mesh, "8t-red", 1).mesh
    moved = np.flatnonzero((out.points != plain.points).any(axis=1))
    top = np.unique(out.faces[out.face_data["gmsh:physical"] == 1])
    assert set(moved.tolist()) == {int(v) for v in top if v >= mesh.n_points}  # 1 is lowest
    assert np.allclose(out.points[moved, 2], 2.1)


def test_step_cylinder_lateral_points_on_the_cylinder(tmp_path):
    step, msh = tmp_path / "rod.step", tmp_path / "rod.msh"
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.occ.addCylinder(0, 0, 0, 0, 0, 1, 0.5, 1)
        gmsh.model.occ.synchronize()
        gmsh.write(str(step))
        gmsh.clear()
        gmsh.open(str(step))  # meshed from the file, as a user would
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.4)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(msh))
    finally:
        gmsh.finalize()
    with pytest.warns(UserWarning, match="dropped"):  # gmsh's points and lines
        mesh = tripart.io.read(msh)
    z = mesh.points[mesh.faces, 2]
    lateral = np.unique(mesh.face_data["gmsh:geometrical"][np.ptp(z, axis=1) > 0])
    assert len(lateral) == 1 and len(mesh.faces)  # the one surface that is not flat
    out = tripart.refine(mesh, "8t-le", 1, geometry=geo.from_gmsh(step)).mesh
    tags = out.face_data["gmsh:geometrical"]
    side = np.unique(out.faces[tags == lateral[0]])
    side = side[side >= mesh.n_points]
    # the lateral surface has the lowest tag here: the rim points go onto it too, radially
    assert lateral[0] == tags.min()
    r = np.hypot(out.points[side, 0], out.points[side, 1])
    assert len(side) and np.abs(r / 0.5 - 1).max() < 1e-9
    flat = np.unique(out.faces[tags != lateral[0]])
    z = out.points[flat[flat >= mesh.n_points], 2]
    assert np.abs(np.minimum(np.abs(z), np.abs(z - 1))).max() < 1e-9  # the ends stay flat
    assert (_det(out.points, out.tets) > 0).all()
    _check_conforming(out)


def test_cli_geometry_on_a_tet_mesh(ball, tmp_path, capsys):
    model, msh, mesh = ball
    out = tmp_path / "fine.msh"
    args = ["refine", str(msh), "-o", str(out), "--scheme", "8t-le", "--levels", "2"]
    assert main([*args, "--geometry", str(model), "-q"]) == 0
    m = tripart.io.read(out)
    new = np.unique(m.faces)
    new = new[new >= mesh.n_points]
    assert (
        m.n_tets == 64 * mesh.n_tets
        and np.abs(np.linalg.norm(m.points[new], axis=1) - 1).max() < 1e-9
    )
    bad = tmp_path / "bad.msh"
    assert main([*args[:3], str(bad), *args[4:], "--geometry", "sphere:0,0,0,0.5"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "would leave a child of input tet" in err[0] and not bad.exists()
    assert main([*args[:3], str(bad), *args[4:], "--geometry", "missing.geo"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such file" in err[0] and not bad.exists()
    bare = tmp_path / "bare.msh"
    tripart.io.write(tripart.TetMesh(mesh.points, mesh.tets), bare)
    assert main(["refine", str(bare), "-o", str(bad), "--scheme", "8t-red", "--geometry",
                 str(model)]) == 1  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "has none" in err[0] and not bad.exists()
