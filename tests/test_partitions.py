"""Invariants of every partition of one triangle (SPEC sections 1 and 2).

Loops over the registry ``SCHEMES``; the triangles come from Hypothesis (random
coordinates in 2-D and 3-D, rejected when near-degenerate, and triangles built
from an apex of the geometric diagram) and from ``meshes.ADVERSARIAL``.

Shapes are compared by sorted side lengths: congruent when they agree to
``TOL`` relative to the longest side, similar when the side ratios (sorted sides
over the longest) agree to ``TOL``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from meshes import (
    ADVERSARIAL,
    SPEC_CHILDREN,
    TOL,
    area,
    barycentric,
    circle_margin,
    congruent,
    keys,
    node_ids,
    node_points,
    plane_coords,
    same_orientation,
    similar,
    spec_choice,
    sq_sides,
)
from scipy.optimize import linear_sum_assignment

from tripart import CONFORMING
from tripart.partitions import TRI_SCHEMES as SCHEMES  # the triangle schemes: SCHEMES.of_dim(2)
from tripart import partition

AREA_RTOL = 1e-12

# ----------------------------------------------------------------------------
# triangles
# ----------------------------------------------------------------------------


def well_shaped(t: np.ndarray) -> bool:
    """Not near-degenerate: area at least 1% of the longest side squared, and not tiny."""
    longest = sq_sides(t).max()
    return bool(longest > 1e-2 and area(t) >= 1e-2 * longest)


coords = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False, allow_subnormal=False)
random_triangles = (
    st.sampled_from([2, 3])
    .flatmap(lambda d: hnp.arrays(np.float64, (3, d), elements=coords))
    .filter(well_shaped)
)


@st.composite
def apex_triangles(draw: st.DrawFn) -> np.ndarray:
    """A triangle with a given diagram apex ``(a, b)``, moved by a random similarity
    (scale, rotation, reflection, translation, vertex order; in 2-D or 3-D)."""
    a = draw(st.floats(0.0, 0.5))
    b = draw(st.floats(0.02, 1.0))
    assume((a - 1) ** 2 + b**2 <= 1)
    t = np.array([[0.0, 0.0], [1.0, 0.0], [a, b]]) * draw(st.floats(0.1, 10.0))
    if draw(st.booleans()):
        t[:, 1] *= -1
    phi = draw(st.floats(0, 2 * np.pi))
    t = t @ np.array([[np.cos(phi), np.sin(phi)], [-np.sin(phi), np.cos(phi)]])
    t = t[list(draw(st.permutations([0, 1, 2])))]
    if draw(st.booleans()):  # 3-D: embed in the plane spanned by two rotated axes
        q, _ = np.linalg.qr(np.array(draw(hnp.arrays(np.float64, (3, 3), elements=coords))))
        assume(abs(np.linalg.det(q)) > 0.5)
        t = t @ q[:2]
    return t + draw(st.floats(-5, 5))


any_triangles = st.one_of(random_triangles, apex_triangles())


def has_ties(t: np.ndarray, rtol: float = 1e-6) -> bool:
    s = np.sort(sq_sides(t))
    return bool(np.min(np.diff(s)) <= rtol * s[-1])


# ----------------------------------------------------------------------------
# every scheme: counts, area, orientation, cover
# ----------------------------------------------------------------------------


def expected_count(name: str, t: np.ndarray) -> int | None:
    base, near = spec_choice(name, t[None])
    return None if near[0] else SPEC_CHILDREN[base[0]]


def check_count(name: str, t: np.ndarray, kids: np.ndarray) -> None:
    n = expected_count(name, t)
    scheme = SCHEMES[name]
    assert {tb.n_children for tb in scheme.tables} <= set(SPEC_CHILDREN.values())
    if n is not None:
        assert len(kids) == n
    assert len(kids) in {tb.n_children for tb in scheme.tables}


def check_area(t: np.ndarray, kids: np.ndarray, rtol: float = AREA_RTOL) -> None:
    assert np.isclose(area(kids).sum(), area(t), rtol=rtol, atol=0)


def check_orientation(t: np.ndarray, kids: np.ndarray) -> None:
    assert same_orientation(kids, np.broadcast_to(t, kids.shape)).all()


def check_cover(t: np.ndarray, kids: np.ndarray, seed: int = 0) -> None:
    """Children inside the parent, and every sample point of the parent in exactly one child."""
    lam, off = barycentric(kids, np.broadcast_to(t, kids.shape[:2] + t.shape))
    assert lam.min() >= -TOL and off.max() <= TOL
    w = np.random.default_rng(seed).dirichlet(np.ones(3), 200)
    pts = w @ t
    lam, _ = barycentric(pts[:, None, :], np.broadcast_to(kids, (len(pts),) + kids.shape))
    inside = (lam > -1e-12).all(axis=-1)
    assert (inside.sum(axis=1) >= 1).all(), "a point of the parent is in no child"
    strict = (lam > 1e-9).all(axis=-1)
    assert (strict.sum(axis=1) <= 1).all(), "children overlap"


def test_registry_is_the_spec() -> None:
    assert set(SCHEMES) == set(SPEC_CHILDREN) | {"hybrid-bisect", "hybrid-trisect", "hybrid-paper"}
    assert set(CONFORMING) == {
        "4t-le", "4t-similar", "7t-le", "7t-d", "9t-similar", "hybrid-bisect", "hybrid-trisect",
    }  # fmt: skip


@pytest.mark.parametrize("name", list(SCHEMES))
def test_tables_are_consistent(name: str) -> None:
    """Barycentric weights sum to 1; conforming schemes cut every edge the same way."""
    scheme = SCHEMES[name]
    for tb in scheme.tables:
        assert np.allclose(tb.weights.sum(axis=1), 1.0, rtol=0, atol=1e-15)
        assert (tb.weights >= 0).all()
        assert all(len(set(c)) == 3 for c in tb.children.tolist())
    divisions = {tb.edge_divisions for tb in scheme.tables}
    uniform = len(divisions) == 1 and len(set(next(iter(divisions)))) == 1
    assert uniform == scheme.conforming


@pytest.mark.parametrize("name", list(SCHEMES))
@given(t=any_triangles, reverse=st.booleans())
def test_counts_area_orientation_cover(name: str, t: np.ndarray, reverse: bool) -> None:
    """Child count per the SPEC, area conserved, orientation kept, parent covered."""
    t = t[::-1] if reverse else t
    kids = partition(name, t)
    check_count(name, t, kids)
    check_area(t, kids)
    check_orientation(t, kids)
    if t.shape[1] == 2:  # CCW in, all positive; CW in, all negative
        u, v = kids[:, 1] - kids[:, 0], kids[:, 2] - kids[:, 0]
        signed = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
        (ux, uy), (vx, vy) = t[1] - t[0], t[2] - t[0]
        assert (signed > 0).all() if ux * vy - uy * vx > 0 else (signed < 0).all()
    check_cover(t, kids)


@pytest.mark.parametrize("name", list(SCHEMES))
@given(t=random_triangles, shift=st.integers(1, 2))
def test_independent_of_vertex_order(name: str, t: np.ndarray, shift: int) -> None:
    """Without ties the partition depends on the triangle, not on how it is numbered."""
    assume(not has_ties(t))
    nodes = np.array(list(node_points(t).values()))
    ref = keys(node_ids(partition(name, t), nodes))
    assert keys(node_ids(partition(name, np.roll(t, shift, axis=0)), nodes)) == ref
    rev = keys(node_ids(partition(name, t[::-1]), nodes))
    assert rev == keys(node_ids(partition(name, t), nodes)[:, ::-1])


@pytest.mark.parametrize("tri", list(ADVERSARIAL), ids=str)
@pytest.mark.parametrize("name", list(SCHEMES))
def test_adversarial_triangles(name: str, tri: str) -> None:
    t = ADVERSARIAL[tri]
    kids = partition(name, t)
    # rounding of the coordinates: relative to the size, and to the area for flat ones
    size2 = sq_sides(t).max()
    rtol = AREA_RTOL * max(1.0, 1e-2 * size2 / area(t), np.abs(t).max() / np.sqrt(size2))
    check_count(name, t, kids)
    check_area(t, kids, rtol)
    check_orientation(t, kids)
    check_orientation(t[::-1], partition(name, t[::-1]))
    assert (area(kids) > 1e-6 * area(t)).all()


# ----------------------------------------------------------------------------
# the definitions of SPEC section 2 and the similarity facts
# ----------------------------------------------------------------------------
SPEC_DEFINITIONS = {
    "le": ["A M C", "M B C"],
    "4t-le": ["A M Mac", "M B Mbc", "M Mbc C", "M C Mac"],
    "3t-le": ["A M Mac", "M C Mac", "M B C"],
    "3t-se": ["A M C", "M B Mbc", "M Mbc C"],
    "4t-similar": ["A M Mac", "M B Mbc", "Mac Mbc C", "Mac M Mbc"],
    "7t-le": ["A P1 R2", "P2 B Q1", "R1 Q2 C", "P1 R1 R2", "P2 Q1 Q2", "P1 P2 R1", "P2 Q2 R1"],
    "9t-similar": [
        "A P1 R2", "P2 B Q1", "R1 Q2 C", "P1 P2 G", "G Q1 Q2", "R2 G R1",
        "P1 G R2", "P2 Q1 G", "G Q2 R1",
    ],
    "3t-trisect": ["A P1 C", "P1 P2 C", "P2 B C"],
    "5t-trisect-se": ["A P1 C", "P1 P2 C", "P2 B Q1", "P2 Q1 Q2", "P2 Q2 C"],
    "5t-trisect-me": ["A P1 R2", "P1 R1 R2", "P1 C R1", "P1 P2 C", "P2 B C"],
}  # fmt: skip


def test_every_single_table_scheme_has_a_definition() -> None:
    single = {n for n, s in SCHEMES.items() if len(s.tables) == 1}
    assert single == set(SPEC_DEFINITIONS)


@pytest.mark.parametrize("name", list(SPEC_DEFINITIONS))
@given(t=any_triangles)
def test_children_are_the_spec_definition(name: str, t: np.ndarray) -> None:
    assume(not has_ties(t))
    pts = node_points(t)
    names = list(pts)
    want = [frozenset(names.index(n) for n in c.split()) for c in SPEC_DEFINITIONS[name]]
    got = node_ids(partition(name, t), np.array(list(pts.values())))
    assert sorted(map(sorted, map(frozenset, got.tolist()))) == sorted(map(sorted, want))


def assert_groups(t: np.ndarray, kids: np.ndarray, groups: list) -> None:
    """``groups``: (reference triangle, scale, count, area fraction). The children
    split into the groups so that each child is congruent to its reference scaled,
    similar to the reference, of that area fraction, and congruent to its group."""
    slots = [(g, ref, s) for g, (ref, s, n, _) in enumerate(groups) for _ in range(n)]
    assert len(slots) == len(kids)
    cost = np.array(
        [[0.0 if congruent(k, ref * s) else 1.0 for (_, ref, s) in slots] for k in kids]
    )
    rows, cols = linear_sum_assignment(cost)
    assert cost[rows, cols].sum() == 0, "children do not split into the expected classes"
    for g, (ref, _, _, frac) in enumerate(groups):
        members = kids[[r for r, c in zip(rows, cols) if slots[c][0] == g]]
        assert all(similar(k, ref) for k in members)
        assert np.allclose(area(members), frac * area(t), rtol=TOL, atol=0)
        assert all(congruent(k, members[0]) for k in members)


@given(t=any_triangles)
def test_7t_le_similarity_facts(t: np.ndarray) -> None:
    p = node_points(t)
    t1 = np.array([p["M"], p["Mbc"], p["C"]])  # Rivara's t1
    mbc = np.array([p["M"], p["B"], p["C"]])  # the half of longest-edge bisection
    groups = [(t, 1 / 3, 3, 1 / 9), (t1, 2 / 3, 2, 1 / 9), (mbc, 2 / 3, 2, 2 / 9)]
    assert_groups(t, partition("7t-le", t), groups)


@given(t=any_triangles)
def test_4t_le_similarity_facts(t: np.ndarray) -> None:
    p = node_points(t)
    t1 = np.array([p["M"], p["Mbc"], p["C"]])
    assert_groups(t, partition("4t-le", t), [(t, 1 / 2, 2, 1 / 4), (t1, 1, 2, 1 / 4)])


@pytest.mark.parametrize("name, n", [("9t-similar", 9), ("4t-similar", 4)])
@given(t=any_triangles)
def test_self_similar_all_similar(name: str, n: int, t: np.ndarray) -> None:
    assert_groups(t, partition(name, t), [(t, 1 / np.sqrt(n), n, 1 / n)])


# ----------------------------------------------------------------------------
# hybrids
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", [n for n in SCHEMES if n.startswith("hybrid")])
@given(t=any_triangles)
def test_hybrid_chooses_as_specified(name: str, t: np.ndarray) -> None:
    base, near = spec_choice(name, t[None])
    assume(not near[0])
    nodes = np.array(list(node_points(t).values()))
    got = keys(node_ids(partition(name, t), nodes))
    assert got == keys(node_ids(partition(str(base[0]), t), nodes))


# ----------------------------------------------------------------------------
# 7T-D: the Delaunay triangulation of the nine points
# ----------------------------------------------------------------------------
NINE = ("A", "B", "C", "P1", "P2", "Q1", "Q2", "R1", "R2")


def nine_points(t: np.ndarray) -> np.ndarray:
    p = node_points(t)
    return np.array([p[n] for n in NINE])


def same_children(t: np.ndarray, kids: np.ndarray, other: np.ndarray) -> bool:
    """The same children, orientation included (in any order)."""
    pts = nine_points(t)
    return keys(node_ids(kids, pts)) == keys(node_ids(other, pts))


def check_7t_d(t: np.ndarray) -> np.ndarray:
    kids = partition("7t-d", t)
    assert len(kids) == 7
    assert (area(kids) > 1e-6 * area(t)).all(), "a flat child"
    check_area(t, kids)
    check_cover(t, kids)
    pts = nine_points(t)
    ids = node_ids(kids, pts)
    assert set(ids.ravel()) == set(range(9))
    assert circle_margin(plane_coords(kids, t), plane_coords(pts, t)) >= -TOL
    return ids


@given(t=any_triangles)
def test_7t_d_is_delaunay(t: np.ndarray) -> None:
    check_7t_d(t)


@given(t=any_triangles)
def test_7t_d_keeps_7t_le_where_that_is_delaunay(t: np.ndarray) -> None:
    pts = plane_coords(nine_points(t), t)
    le = partition("7t-le", t)
    margin = circle_margin(plane_coords(le, t), pts)
    assume(margin >= 0 or margin < -1e-6)  # far enough from a tie to know the answer
    if margin >= 0:
        assert same_children(t, partition("7t-d", t), le)


@given(t=random_triangles)
def test_7t_d_matches_scipy_on_generic_triangles(t: np.ndarray) -> None:
    from scipy.spatial import Delaunay

    pts = nine_points(t)
    ids = check_7t_d(t)
    kids = partition("7t-d", t)
    assume(circle_margin(plane_coords(kids, t), plane_coords(pts, t)) > 1e-6)  # unique
    simp = Delaunay(plane_coords(pts, t)).simplices
    simp = simp[area(pts[simp]) > 1e-9 * area(t)]  # Qhull's flat triangles on the edges
    assert {frozenset(s) for s in simp.tolist()} == {frozenset(s) for s in ids.tolist()}


H = np.sqrt(3) / 2
CO_CIRCULAR = {
    "equilateral": np.array([[0.0, 0.0], [1.0, 0.0], [0.5, H]]),
    "equilateral-rotated": np.array([[0.5, H], [0.0, 0.0], [1.0, 0.0]]),
    "equilateral-cw-scaled": np.array([[0.0, 0.0], [0.5, H], [1.0, 0.0]]) * 7.0 + 3.0,
    "equilateral-3d": ADVERSARIAL["equilateral-3d"],
    "right-isosceles": np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
    "right-isosceles-hyp-first": np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),
    "right-isosceles-3d": np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 1.0, 1.0]]) * 0.5,
    "isosceles-tall": np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 2.0]]),
    "isosceles-obtuse": np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.2]]),
    "isosceles-near-right": np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.45]]),
}


@pytest.mark.parametrize("tri", list(CO_CIRCULAR))
def test_7t_d_on_co_circular_input(tri: str) -> None:
    t = CO_CIRCULAR[tri]
    check_7t_d(t)
    first = partition("7t-d", t)
    for _ in range(3):
        np.testing.assert_array_equal(partition("7t-d", t), first)  # deterministic
    le = partition("7t-le", t)
    if circle_margin(plane_coords(le, t), plane_coords(nine_points(t), t)) >= -TOL:
        # 7T-LE is (weakly) Delaunay: the ties keep every 7T-LE edge
        assert same_children(t, first, le)
    elif tri.startswith(("equilateral", "right")):
        pytest.fail("7T-LE should be Delaunay on this triangle")


def test_equilateral_7t_d_is_7t_le() -> None:
    t = CO_CIRCULAR["equilateral"]
    pts = plane_coords(nine_points(t), t)
    # six of the nine points are co-circular: the hexagon of trisection points
    ring = np.linalg.norm(pts[3:] - pts[:3].mean(axis=0), axis=1)
    assert np.ptp(ring) < 1e-12
    assert same_children(t, partition("7t-d", t), partition("7t-le", t))


# ----------------------------------------------------------------------------
# bad input
# ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "tri, message",
    [([[0, 0], [1, 0]], r"\(3, 2\) or \(3, 3\).*\(2, 2\)"), ([0, 1, 2], r"shape \(3,\)"),
     ([[0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0]], r"3, 4\)")],
)  # fmt: skip
def test_partition_rejects_bad_shapes(tri: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        partition("7t-le", tri)


def test_unknown_scheme_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="unknown scheme 'nope'; known schemes: le, .*7t-d"):
        partition("nope", ADVERSARIAL["equilateral"])


@pytest.mark.parametrize("tri", [[[0, 0], [1, 0], [np.nan, 1]], [[0, 0], [1, 0], [2, 0]]])
def test_partition_rejects_non_finite_and_flat_triangles(tri: list) -> None:
    with pytest.raises(ValueError, match="non-finite|zero area"):
        partition("7t-d", tri)
