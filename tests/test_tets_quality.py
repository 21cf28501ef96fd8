"""Tetrahedron quality against oracles computed here: scipy for the radii, Girard's
formula for the solid angles, projected vectors for the dihedral angles."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial import ConvexHull
from tet_meshes import KUHN, REGULAR

import tripart

q = tripart.quality


def radii(t):
    """In-radius (Chebyshev centre, by a linear program) and circumradius (a linear solve)."""
    hull = ConvexHull(t)
    a, b = hull.equations[:, :3], hull.equations[:, 3]  # a x + b <= 0, |a| = 1
    res = linprog([0, 0, 0, -1], A_ub=np.c_[a, np.ones(len(a))], b_ub=-b,
                  bounds=[(None, None)] * 3 + [(0, None)])
    centre = np.linalg.solve(2 * (t[1:] - t[0]), (t[1:] ** 2).sum(1) - (t[0] ** 2).sum())
    return res.x[3], np.linalg.norm(centre - t[0])


def dihedral(t, i, j):
    """Angle at edge ij between the faces on it, from vectors orthogonal to the edge."""
    k, l = sorted(set(range(4)) - {i, j})
    e = (t[j] - t[i]) / np.linalg.norm(t[j] - t[i])
    u, v = t[k] - t[i], t[l] - t[i]
    u, v = u - (u @ e) * e, v - (v @ e) * e
    return np.degrees(np.arccos(u @ v / np.linalg.norm(u) / np.linalg.norm(v)))


def solid(t, i):
    """Girard: the solid angle at a vertex is the sum of the dihedral angles there minus pi."""
    return sum(np.radians(dihedral(t, *sorted((i, j)))) for j in range(4) if j != i) - np.pi


def oracle(t):
    t = np.asarray(t, float)
    vol = abs(np.linalg.det(t[1:] - t[0])) / 6
    l2 = sum(((t[i] - t[j]) ** 2).sum() for i, j in itertools.combinations(range(4), 2))
    r_in, r_c = radii(t)
    dih = [dihedral(t, i, j) for i, j in itertools.combinations(range(4), 2)]
    om = [solid(t, i) for i in range(4)]
    reg = np.arccos(23 / 27)
    return {"eta": 12 * (3 * vol) ** (2 / 3) / l2, "rho": 3 * r_in / r_c,
            "sigma": min(np.sin(np.array(om) / 2)) / np.sin(reg / 2),
            "dih": (min(dih), max(dih)), "omega": om}


def test_kuhn_check_values_of_the_specification():
    o = oracle(KUHN)
    assert o["eta"] == pytest.approx(0.755953, abs=1e-6)
    assert o["rho"] == pytest.approx(0.717439, abs=1e-6)
    assert o["sigma"] == pytest.approx(0.479584, abs=1e-6)
    assert q.tet_eta(KUHN) == pytest.approx(0.755953, abs=1e-6)
    assert q.tet_radius_ratio(KUHN) == pytest.approx(0.717439, abs=1e-6)
    assert q.tet_min_solid_angle(KUHN) == pytest.approx(0.479584, abs=1e-6)
    assert (q.tet_min_dihedral(KUHN), q.tet_max_dihedral(KUHN)) == pytest.approx((45, 90))


@pytest.mark.parametrize("scale", [1e-3, 1.0, 7e4])
def test_the_regular_tetrahedron_is_one(scale):
    t = REGULAR * scale + 3.0
    for f in (q.tet_eta, q.tet_radius_ratio, q.tet_min_solid_angle):
        assert f(t) == pytest.approx(1.0, abs=1e-12)
    assert q.tet_min_dihedral(t) == pytest.approx(np.degrees(np.arccos(1 / 3)))
    assert np.allclose(q.tet_solid_angles(t), np.arccos(23 / 27))


def test_random_tetrahedra_match_the_oracles():
    rng = np.random.default_rng(7)
    ts = rng.normal(size=(40, 4, 3))
    got = {"eta": q.tet_eta(ts), "rho": q.tet_radius_ratio(ts), "sigma": q.tet_min_solid_angle(ts),
           "min": q.tet_min_dihedral(ts), "max": q.tet_max_dihedral(ts),
           "omega": q.tet_solid_angles(ts)}
    for i, t in enumerate(ts):
        o = oracle(t)
        for k in ("eta", "rho", "sigma"):
            assert got[k][i] == pytest.approx(o[k], rel=1e-6)
        assert (got["min"][i], got["max"][i]) == pytest.approx(o["dih"], rel=1e-9)
        assert got["omega"][i] == pytest.approx(o["omega"], rel=1e-9)
    assert got["eta"].shape == (40,) and q.tet_eta(ts.reshape(4, 10, 4, 3)).shape == (4, 10)
    # invariant under relabelling and reflection
    assert np.allclose(q.tet_radius_ratio(ts[:, [2, 0, 3, 1]] * [1, -1, 1]), got["rho"])


def test_summary_and_bad_shapes():
    s = q.tet_summary(np.stack([KUHN, REGULAR]))
    assert s.tets == 2 and s.min_eta == pytest.approx(0.755953, abs=1e-6)
    assert s.mean_eta == pytest.approx((1 + 0.7559526299) / 2)
    assert s.min_dihedral == pytest.approx(45) and s.max_dihedral == pytest.approx(90)
    with pytest.raises(ValueError, match=r"\(\.\.\., 4, 3\)"):
        q.tet_eta(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="no tetrahedra"):
        q.tet_summary(np.zeros((0, 4, 3)))


def _families():
    """Random, Kuhn, regular, flat (coplanar corners), nearly flat and sliver-like tets."""
    rng = np.random.default_rng(3)
    flat = rng.normal(size=(300, 4, 3))
    flat[:, :, 2] = 0.0
    near = rng.normal(size=(300, 4, 3))
    near[:, 3] = near[:, 0] + near[:, 1] - near[:, 2] + 1e-7 * rng.normal(size=(300, 3))
    return {
        "random": rng.normal(size=(3000, 4, 3)), "kuhn": np.stack([KUHN] * 7),
        "regular": np.stack([REGULAR * 5.0 - 2.0] * 3), "flat": flat, "near-flat": near,
        "mixed": np.concatenate([rng.normal(size=(999, 4, 3)), near, [KUHN, REGULAR]]),
    }  # fmt: skip


def _same(a, b):
    return (np.isnan(a) and np.isnan(b)) or a == pytest.approx(b, rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("family", list(_families()))
@pytest.mark.parametrize("chunk", [1 << 13, 64])
def test_summary_is_the_measures_extremes(family, chunk, monkeypatch):
    """Every field of the summary against the per-tet functions, in one chunk and in
    many (a short last one), on two threads; a mesh gives what its tets' corners give."""
    from tripart.analysis import tet_quality

    x = _families()[family]
    monkeypatch.setattr(tet_quality, "CHUNK", chunk)
    monkeypatch.setattr(tripart.core.threads, "MIN_ROWS", 1)  # threads even for a few tets
    with np.errstate(all="ignore"):
        s = q.tet_summary(x)
        eta, dih = q.tet_eta(x), q.tet_dihedral_angles(x)
        want = {"tets": len(x), "mean_eta": eta.mean(), "min_eta": eta.min(),
                "min_radius_ratio": q.tet_radius_ratio(x).min(), "min_dihedral": dih.min(),
                "max_dihedral": dih.max(), "min_solid_angle": q.tet_solid_angles(x).min(),
                "min_solid_angle_normalized": q.tet_min_solid_angle(x).min()}  # fmt: skip
        # points and tets as a TetMesh holds them (one takes no flat tets)
        mesh = SimpleNamespace(points=x.reshape(-1, 3), tets=np.arange(4 * len(x)).reshape(-1, 4))
        of_mesh = q.tet_summary(mesh)
    for key, value in want.items():
        assert _same(getattr(s, key), value), (key, getattr(s, key), value)
        assert _same(getattr(of_mesh, key), value), key
    assert np.allclose(dih.min(axis=-1), q.tet_min_dihedral(x), equal_nan=True)
