"""Nearly flat triangles: what tripart accepts it refines validly or refuses clearly, and
what it returns it accepts again. Checked in exact rational arithmetic of the floats.

Every float is an integer times ``2**-1074``, so the exact orientation determinant of
float coordinates is an exact integer computation on ``x * 2**1074``.
"""

from __future__ import annotations

import sys
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tripart import CONFORMING
from tripart.partitions import TRI_SCHEMES as SCHEMES  # the triangle schemes: SCHEMES.of_dim(2)
from tripart import TriMesh
from tripart import io
from tripart import refine
from tripart.core.robust import MAX_COORDINATE, orientation, unsound
from tripart.refinement.local import refine_local
from tripart.cli import main

REFUSAL = r"input triangle \d+ .*too flat to refine at double precision"


def exact(a: np.ndarray) -> np.ndarray:
    """Float array as exact Python integers ``a * 2**1074`` (object array)."""

    def one(x: float) -> int:
        num, den = x.as_integer_ratio()
        return num * ((1 << 1074) // den)

    return np.frompyfunc(one, 1, 1)(np.asarray(a, dtype=np.float64))


def exact_det(xyz: np.ndarray) -> np.ndarray:
    """Exact orientation determinants (2-D) or normals (3-D, ``(m, 3)``) of ``xyz (m, 3, d)``."""
    e = exact(xyz)
    u, v = e[:, 1] - e[:, 0], e[:, 2] - e[:, 0]
    if xyz.shape[-1] == 2:
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    return np.stack([u[:, (k + 1) % 3] * v[:, (k + 2) % 3] - u[:, (k + 2) % 3] * v[:, (k + 1) % 3]
                     for k in range(3)], axis=1)  # fmt: skip


def flat_triangle(rng: np.random.Generator, dim: int = 2) -> TriMesh:
    """A nearly flat triangle that ``TriMesh`` accepts: area / longest edge^2 from 1e-14
    to 1e-11, size 1e-3 to 1e3, offset up to 1e4, any direction."""
    while True:
        offset = rng.uniform(-1e4, 1e4, dim) * rng.choice([0.0, 1e-4, 1.0])
        size = 10 ** rng.uniform(-3, 3)
        d = rng.normal(size=dim)
        d /= np.linalg.norm(d)
        n = rng.normal(size=dim)
        n -= (n @ d) * d
        n /= np.linalg.norm(n)
        ratio, t = 10 ** rng.uniform(-14, -11), rng.uniform(0, 1)
        pts = np.array([offset, offset + size * d, offset + size * (t * d + 2 * ratio * n)])
        try:
            return TriMesh(pts, [[0, 1, 2]])
        except ValueError:
            continue


def assert_children_valid(before: TriMesh, after: TriMesh, parent: np.ndarray) -> None:
    """Every child has, exactly, the orientation of its parent and non-zero area; the
    result passes validation."""
    det_p = exact_det(before.points[before.triangles])
    det_c = exact_det(after.points[after.triangles])
    if after.dim == 2:
        assert all(p != 0 for p in det_p)
        bad = [i for i, (c, p) in enumerate(zip(det_c, det_p[parent])) if not c * p > 0]
    else:
        dots = (det_c * det_p[parent]).sum(axis=1)
        bad = [i for i, x in enumerate(dots) if not x > 0]
    assert not bad, f"{len(bad)} children inverted or flat, first {bad[0]}"
    TriMesh(after.points, after.triangles)  # what it returns, it accepts


def fuzz(schemes, dim: int, seed: int, n: int, levels=(1, 2, 3), soup: bool = False) -> dict:
    rng = np.random.default_rng(seed)
    outcome = {"refined": 0, "refused": 0}
    for scheme in schemes:
        for _ in range(n):
            mesh = flat_triangle(rng, dim)
            lv = int(rng.choice(levels))
            try:
                r = refine(mesh, scheme, levels=lv, soup=soup)
            except ValueError as exc:
                assert "too flat to refine at double precision" in str(exc)
                outcome["refused"] += 1
                continue
            assert_children_valid(mesh, r.mesh, r.parent)
            outcome["refined"] += 1
    return outcome


@pytest.mark.parametrize("scheme", CONFORMING)
def test_flat_fuzz_global(scheme):
    out = fuzz([scheme], 2, seed=zlib.crc32(scheme.encode()), n=80)
    assert out["refined"] and out["refused"], out  # both outcomes are exercised


def test_flat_fuzz_soup_every_scheme():
    out = fuzz(list(SCHEMES), 2, seed=7, n=16, levels=(1, 2), soup=True)
    assert out["refined"] and out["refused"], out


@pytest.mark.parametrize("scheme", ["7t-le", "4t-le", "9t-similar"])
def test_flat_fuzz_3d(scheme):
    out = fuzz([scheme], 3, seed=11, n=30, levels=(1, 2, 3))
    assert out["refined"], out


def test_fuzz_finds_inverted_children_without_the_check(monkeypatch):
    """The fuzz is adversarial enough: without the check, exact arithmetic finds
    inverted or flat children (what tripart returned before this rule)."""
    monkeypatch.setattr(sys.modules["tripart.refinement.uniform"], "check_refined", lambda *a, **k: None)
    with pytest.raises(AssertionError, match="inverted or flat"):
        fuzz(["7t-le"], 2, seed=3, n=60)


@pytest.mark.parametrize("family", ["trisect", "bisect"])
def test_flat_fuzz_local(family):
    rng = np.random.default_rng(5)
    outcome = {"refined": 0, "refused": 0}
    for _ in range(60):
        one = flat_triangle(rng)
        # a second, fat triangle on the flat one's longest edge: the closure reaches it
        p = one.points
        apex = (p[0] + p[1]) / 2 + np.array([[0, -1], [1, 0]]) @ (p[1] - p[0])
        mesh = TriMesh(np.vstack([p, apex]), [[0, 1, 2], [1, 0, 3]])
        try:
            r = refine_local(mesh, [1], family)
        except ValueError as exc:
            assert "too flat to refine at double precision" in str(exc)
            assert "input triangle 0" in str(exc)
            outcome["refused"] += 1
            continue
        assert_children_valid(mesh, r.mesh, r.parent)
        outcome["refined"] += 1
    assert outcome["refined"] and outcome["refused"], outcome


def test_refusal_names_the_input_triangle():
    rng = np.random.default_rng(3)
    while True:
        flat = flat_triangle(rng)
        try:
            refine(flat, "7t-le", levels=2)
        except ValueError:
            break
    fat = TriMesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]])
    pts = np.vstack([fat.points + 5e4, flat.points])
    mesh = TriMesh(pts, [[0, 1, 2], [3, 4, 5]])
    with pytest.raises(ValueError, match=r"^input triangle 1 .*too flat.*a child at level [12]"):
        refine(mesh, "7t-le", levels=2)


def test_cli_refuses_a_flat_triangle(tmp_path, capsys):
    rng = np.random.default_rng(3)
    while True:
        flat = flat_triangle(rng)
        try:
            refine(flat, "7t-le")
        except ValueError:
            break
    src, out = tmp_path / "flat.vtu", tmp_path / "out.vtu"
    io.write(flat, src)
    assert main(["refine", str(src), "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "too flat to refine at double precision" in err[0]
    assert not out.exists()


def test_written_output_reads_back(tmp_path):
    rng = np.random.default_rng(8)
    for _ in range(10):
        mesh = flat_triangle(rng)
        try:
            r = refine(mesh, "7t-le", levels=2)
        except ValueError:
            continue
        io.write(r.mesh, tmp_path / "r.vtu")
        back = io.read(tmp_path / "r.vtu")
        assert np.array_equal(back.points[:, :2], r.mesh.points)
        assert back.n_triangles == r.mesh.n_triangles


# -- the predicate ---------------------------------------------------------------------

floats = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(st.lists(floats, min_size=4, max_size=4), st.floats(0, 1), st.floats(-1e-12, 1e-12))
def test_certified_sign_is_exact(ab, t, h):
    """A certified sign is the exact sign, on nearly collinear points at any offset."""
    a, b = np.array(ab[:2]), np.array(ab[2:])
    c = a + t * (b - a) + h * np.array([-(b - a)[1], (b - a)[0]])
    xyz = np.array([[a, b, c]])
    sign = orientation(xyz)[0]
    d = exact_det(xyz)[0]
    if sign != 0:
        assert (d > 0) == (sign > 0) and d != 0
    if not unsound(xyz[0], [[0, 1, 2]])[0]:
        assert d != 0


def test_orientation_3d_is_the_sign_of_a_normal_component():
    rng = np.random.default_rng(2)
    xyz = rng.normal(size=(200, 3, 3))
    sign = orientation(xyz)
    n = exact_det(xyz)
    k = np.abs(np.cross(xyz[:, 1] - xyz[:, 0], xyz[:, 2] - xyz[:, 0])).argmax(axis=1)
    assert all((n[i, k[i]] > 0) == (sign[i] > 0) for i in range(len(xyz)))
    assert (sign != 0).all()


def test_collinear_is_not_certified():
    xyz = np.array(
        [[[0.0, 0.0], [1.0, 1.0], [3.0, 3.0]], [[1e4, 1e4], [1e4 + 1, 1e4 + 1], [0.1, 0.1]]]
    )
    assert (orientation(xyz) == 0).all()
    with pytest.raises(ValueError, match="zero area"):
        TriMesh(xyz[1], [[0, 1, 2]])


# -- coordinates too large to measure -----------------------------------------------------


def test_huge_coordinates_are_refused_with_the_reason():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]) * 1e160
    with pytest.raises(ValueError, match=r"point 1 .*1e\+160.*overflow.*scale the mesh"):
        TriMesh(pts, [[0, 1, 2]])


def test_large_coordinates_below_the_limit_refine_validly():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.3, 0.8]]) * MAX_COORDINATE
    mesh = TriMesh(pts, [[0, 1, 2]])
    r = refine(mesh, "7t-le", levels=2)
    assert np.isfinite(r.mesh.edge_squared_lengths).all()
    assert_children_valid(mesh, r.mesh, r.parent)


def test_cli_refuses_huge_coordinates(tmp_path, capsys):
    src = tmp_path / "huge.obj"
    src.write_text("v 0 0 0\nv 1e160 0 0\nv 0 1e160 0\nf 1 2 3\n")
    assert main(["refine", str(src), "-o", str(tmp_path / "out.vtu")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "overflow" in err[0]


def test_the_2d_screen_passes_ordinary_meshes_and_not_nearly_flat_ones():
    """Children of well-shaped parents skip the certified test; nearly flat parents
    (area / longest edge squared of 1e-14) never do (their children are checked)."""
    from meshes import random_delaunay

    from tripart.core import robust as _robust

    mesh = random_delaunay(3, n_inner=2000)
    pts = _robust._columns(mesh.points)
    assert _robust._safe_parents(pts, mesh.triangles).all()
    flat = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 2e-14]])
    assert not _robust._safe_parents(_robust._columns(flat), np.array([[0, 1, 2]])).any()


@pytest.mark.parametrize("levels", [1, 2])
def test_the_screen_for_several_levels_clears_only_sound_descendants(levels):
    """Triangles the L-level screen on the input clears (some just above its bound) have,
    after L levels, only children of exactly their orientation that pass validation and
    the certified measure; nearly flat ones are not cleared."""
    from tripart.core import robust as _robust

    rng = np.random.default_rng(21)
    cleared = near = 0
    for _ in range(400):
        offset = rng.uniform(-1e4, 1e4, 2) * rng.choice([0.0, 1e-2, 1.0])
        size = 10 ** rng.uniform(-3, 1)
        d = rng.normal(size=2)
        d /= np.linalg.norm(d)
        ratio, t = 10 ** rng.uniform(-12, -9), rng.uniform(0, 1)
        pts = np.array([offset, offset + size * d,
                        offset + size * (t * d + 2 * ratio * np.array([-d[1], d[0]]))])  # fmt: skip
        try:
            mesh = TriMesh(pts, [[0, 1, 2]])
        except ValueError:
            continue
        cols = _robust._columns(mesh.points)
        if not _robust._safe_parents(cols, mesh.triangles, levels=levels)[0]:
            continue
        cleared += 1
        near += not _robust._safe_parents(cols, mesh.triangles, levels=levels + 1)[0]
        for scheme in ("7t-le", "4t-le", "9t-similar", "hybrid-bisect"):
            r = refine(mesh, scheme, levels=levels)
            assert_children_valid(mesh, r.mesh, r.parent)
            got = _robust._measure(_robust._columns(r.mesh.points), r.mesh.triangles)
            assert (got.sign == orientation(mesh.xyz)[0]).all() and not got.flat.any()
    assert cleared > 20 and near > 5, (cleared, near)  # and some close to the bound
    flat = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1e-12]])
    cols = _robust._columns(flat)
    assert _robust._safe_parents(cols, np.array([[0, 1, 2]]))[0]
    assert not _robust._safe_parents(cols, np.array([[0, 1, 2]]), levels=2)[0]


def test_the_check_measures_children_of_unscreened_input_triangles(monkeypatch):
    """At level 2 the check clears by the input triangles' bound and measures the rest:
    with a screen that clears nothing the result is the same, and with one that clears
    all but the triangles on one vertex, their children are measured."""
    from meshes import random_delaunay

    from tripart.core import robust as _robust

    mesh = random_delaunay(4, n_inner=300)
    calls = []
    real = _robust._safe_parents

    def none_safe(pts, tri, levels=1):
        calls.append(levels)
        return np.zeros(len(tri), dtype=bool)

    monkeypatch.setattr(_robust, "_safe_parents", none_safe)
    r = refine(mesh, "7t-le", levels=2)
    assert calls and calls[-1] == 2
    monkeypatch.setattr(_robust, "_safe_parents", real)
    assert np.array_equal(refine(mesh, "7t-le", levels=2).mesh.triangles, r.mesh.triangles)

    measured = []
    real_rows = _robust._measure_rows

    def spy(points, tri):
        measured.append(len(tri))
        return real_rows(points, tri)

    monkeypatch.setattr(_robust, "_measure_rows", spy)
    def all_but_one_vertex(pts, tri, levels=1):
        return real(pts, tri, levels) & (tri[:, 0] != mesh.triangles[0, 0])

    monkeypatch.setattr(_robust, "_safe_parents", all_but_one_vertex)
    refine(mesh, "7t-le", levels=2)
    assert sum(measured) > 0  # children of the triangles on that vertex were measured
