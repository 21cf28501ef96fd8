"""Partitions of single tetrahedra: le, 8t-le, 8t-red, checked against oracles in the test."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tet_meshes import KUHN, REGULAR

import tripart
from tripart.partitions.tets import TET_SCHEMES

EDGES = list(itertools.combinations(range(4), 2))  # 01 02 03 12 13 23


def vol(x):
    x = np.asarray(x, float)
    return np.linalg.det(x[..., 1:, :] - x[..., :1, :]) / 6


def sq(a, b):
    return float(((np.asarray(a, float) - np.asarray(b, float)) ** 2).sum())


def longest(pts, ids):
    """Longest of the edges between points ``ids`` (global order: l^2, then smallest ids)."""
    pairs = [tuple(sorted(p)) for p in itertools.combinations(ids, 2)]
    return min(pairs, key=lambda p: (-sq(pts[p[0]], pts[p[1]]), p))


def key(x):
    return tuple(np.round(np.asarray(x, float), 9).tolist())


coords = st.floats(-10, 10, allow_nan=False, width=32)
tets = st.lists(st.tuples(coords, coords, coords), min_size=4, max_size=4).map(np.array).filter(
    lambda t: abs(vol(t)) > 1e-3 * max(sq(t[i], t[j]) for i, j in EDGES) ** 1.5
)


@pytest.mark.parametrize("name", list(TET_SCHEMES))
@settings(max_examples=60, deadline=None)
@given(t=tets)
def test_children_tile_the_parent_with_its_orientation(name, t):
    kids = tripart.partition(name, t)
    n = len(TET_SCHEMES[name].tables[0].children)
    assert kids.shape == (n, 4, 3)
    v = vol(kids)
    assert np.allclose(v, vol(t) / n, rtol=1e-9, atol=0)  # equal volumes, same sign
    mids = {key(t[i]) for i in range(4)} | {key((t[i] + t[j]) / 2) for i, j in EDGES}
    assert {key(p) for p in kids.reshape(-1, 3)} <= mids


def face_triangles(kids, face):
    """Child faces lying on the parent face (as sets of rounded points)."""
    f = np.asarray(face, float)
    normal = np.cross(f[1] - f[0], f[2] - f[0])
    out = set()
    for k in kids:
        for tri in itertools.combinations(k, 3):
            if all(abs(np.dot(p - f[0], normal)) < 1e-9 * np.linalg.norm(normal) ** 1.5
                   for p in tri):
                out.add(frozenset(key(p) for p in tri))
    return out


def four_t_le(pts, ids):
    """4T-LE of a face from its longest edge (the oracle): M joined to the opposite
    vertex and to the midpoints of the two other edges."""
    a, b = longest(pts, ids)
    (c,) = set(ids) - {a, b}
    m = lambda i, j: key((pts[i] + pts[j]) / 2)
    P = lambda i: key(pts[i])
    return {frozenset(x) for x in [(P(a), m(a, b), m(a, c)), (m(a, b), P(c), m(a, c)),
                                   (m(a, b), P(b), m(b, c)), (m(a, b), P(c), m(b, c))]}


@settings(max_examples=60, deadline=None)
@given(t=tets)
def test_8t_le_puts_the_4t_le_of_each_face_on_the_face(t):
    kids = tripart.partition("8t-le", t)
    for ids in itertools.combinations(range(4), 3):
        assert face_triangles(kids, t[list(ids)]) == four_t_le(t, ids)
    # every child holds M = m(AB), AB the longest edge; M N (N = m(CD)) is an inner edge
    a, b = longest(t, range(4))
    c, d = sorted(set(range(4)) - {a, b})
    m, n = key((t[a] + t[b]) / 2), key((t[c] + t[d]) / 2)
    assert all(m in {key(p) for p in k} for k in kids)
    assert any({m, n} <= {key(p) for p in k} for k in kids)


@pytest.mark.parametrize("t", [REGULAR, KUHN, KUHN[[1, 3, 0, 2]]])
def test_8t_le_on_ties_follows_the_global_order(t):
    t = np.asarray(t, float)
    kids = tripart.partition("8t-le", t)
    for ids in itertools.combinations(range(4), 3):
        assert face_triangles(kids, t[list(ids)]) == four_t_le(t, ids)


def red_oracle_diagonal(t):
    """The diagonal of red refinement, as the pair of parent edges whose midpoints it joins."""
    cands = [((0, 1), (2, 3)), ((0, 2), (1, 3)), ((0, 3), (1, 2))]

    def rank(c):
        (a, b), (e, f) = c
        length = sq((t[a] + t[b]) / 2, (t[e] + t[f]) / 2)
        keys = sorted([(sq(t[a], t[b]), (a, b)), (sq(t[e], t[f]), (e, f))])
        return (length, keys)

    return min(cands, key=rank)


@settings(max_examples=60, deadline=None)
@given(t=tets)
def test_red_cuts_along_the_shortest_diagonal(t):
    kids = tripart.partition("8t-red", t)
    (a, b), (c, d) = red_oracle_diagonal(t)
    m, n = key((t[a] + t[b]) / 2), key((t[c] + t[d]) / 2)
    inner = [k for k in kids if not any(key(p) in {key(x) for x in t} for p in k)]
    assert len(inner) == 4 and all({m, n} <= {key(p) for p in k} for k in inner)
    for ids in itertools.combinations(range(4), 3):  # each face: its 4 midpoint triangles
        assert len(face_triangles(kids, t[list(ids)])) == 4


def test_red_tie_on_the_kuhn_tet():
    # the diagonals m(02)-m(13) and m(03)-m(12) are both of length^2 1/2; the parent edge
    # keys (l^2, ids) are {(2, 02), (2, 13)} and {(1, 12), (3, 03)}: the second is smaller
    t = KUHN.astype(float)
    assert red_oracle_diagonal(t) == ((0, 3), (1, 2))
    kids = tripart.partition("8t-red", t)
    m, n = key((t[0] + t[3]) / 2), key((t[1] + t[2]) / 2)
    assert sum({m, n} <= {key(p) for p in k} for k in kids) == 4


def test_le_bisects_the_longest_edge_and_shapes_broadcast():
    t = np.array([[0, 0, 0], [3, 0, 0], [1, 1, 0], [1, 0, 1.0]])
    kids = tripart.partition("le", t)
    assert {key(p) for p in kids.reshape(-1, 3)} == {key(p) for p in t} | {key([1.5, 0, 0])}
    many = tripart.partition("8t-le", np.stack([t, -t, 2 * t]).reshape(3, 1, 4, 3))
    assert many.shape == (3, 1, 8, 4, 3)
    assert np.allclose(many[2, 0], 2 * tripart.partition("8t-le", t))


def test_bad_tetrahedra_say_what():
    with pytest.raises(ValueError, match="zero volume"):
        tripart.partition("8t-le", [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    with pytest.raises(ValueError, match="'7t-le' has dimension 2: it partitions triangles"):
        tripart.partition("7t-le", KUHN)
    with pytest.raises(ValueError, match="non-finite"):
        tripart.partition("8t-red", [[0, 0, np.inf], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
