"""The table of a tetrahedron from the order of its six edges (partitions/tet_order.py),
against brute force: pairwise comparisons row by row, and the scheme's partition of
each tetrahedron on its own (a different path through the labelling)."""

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import tripart
from tripart.partitions.tet_order import PAIRS, composed, order_codes


def brute_codes(sq, key):
    """Bit b set when edge j is longer than edge k: larger sq, or equal sq and smaller key."""
    out = []
    for row_sq, row_key in zip(sq.T.tolist(), key.T.tolist(), strict=True):
        code = 0
        for b, (j, k) in enumerate(PAIRS):
            longer = (row_sq[j], -row_key[j]) > (row_sq[k], -row_key[k])
            code |= int(longer) << b
        out.append(code)
    return np.array(out)


def test_order_codes_against_pairwise_comparison_with_ties():
    rng = np.random.default_rng(3)
    sq = rng.integers(0, 3, (6, 500)).astype(float)  # many ties
    key = np.array([rng.permutation(100)[:6] for _ in range(500)]).T  # distinct per row
    assert np.array_equal(order_codes(sq, key), brute_codes(sq, key))


def test_the_lookup_covers_the_720_orders_and_nothing_else():
    lut, tables, longest, choice = composed(tripart.get_scheme("8t-le"))
    ranks = np.array(list(itertools.permutations(range(6))), dtype=float).T
    codes = order_codes(ranks, np.zeros_like(ranks))
    assert len(set(codes.tolist())) == 720
    assert (lut[codes] >= 0).all() and (lut >= 0).sum() == 720
    assert tables.shape == (54, 8, 4) and set(longest.tolist()) == set(range(6))
    # the longest edge of the composed table is the edge of largest rank
    assert np.array_equal(longest[lut[codes]], ranks.argmax(axis=0))
    assert set(choice.tolist()) == set(range(9))


def test_red_has_no_order_table():
    with pytest.raises(ValueError, match="not a function of the edge order"):
        composed(tripart.get_scheme("8t-red"))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(-2, 2), min_size=12, max_size=12), st.sampled_from(["8t-le", "8t-red"]))
def test_a_one_tet_mesh_refines_as_the_tet_partitions(coords, scheme):
    """Small integer corners: equal edge lengths everywhere (ties of every kind)."""
    tet = np.array(coords, dtype=float).reshape(4, 3)
    d = tet[1:] - tet[0]
    vol = np.linalg.det(d)
    if abs(vol) < 0.5:  # flat (integer corners: |6 V| is an integer)
        return
    if vol < 0:
        tet = tet[[0, 1, 3, 2]]
    r = tripart.refine(tripart.TetMesh(tet, [[0, 1, 2, 3]]), scheme)
    assert np.array_equal(r.mesh.points[r.mesh.tets], tripart.partition(scheme, tet))


@pytest.mark.parametrize("scheme", ["8t-le", "8t-red"])
def test_every_vertex_order_of_a_tet_refines_to_the_same_children(scheme):
    """A tet with six distinct edge lengths, given with its vertices in each of the 12
    orders of positive orientation: the same set of children (as coordinate sets), each
    positively oriented (with ties the global order depends on the ids, so no ties)."""
    tet = np.array([[0, 0, 0], [4, 0, 0], [1, 3, 0], [1, 1, 2]], dtype=float)
    want = None
    for perm in itertools.permutations(range(4)):
        if np.linalg.det(tet[list(perm[1:])] - tet[perm[0]]) < 0:
            continue
        r = tripart.refine(tripart.TetMesh(tet[list(perm)], [[0, 1, 2, 3]]), scheme)
        xyz = r.mesh.points[r.mesh.tets]
        assert (np.linalg.det(xyz[:, 1:] - xyz[:, :1]) > 0).all()
        kids = sorted(tuple(sorted(map(tuple, k.tolist()))) for k in xyz)
        want = kids if want is None else want
        assert kids == want
