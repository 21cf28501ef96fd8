"""``tripart.AdaptiveMesh(tets, family="8t-le")``: 8T-LE on the marked tetrahedra with the
skeleton closure. Oracles written here: the targets' children against the uniform 8T-LE
of the same tetrahedron (``tripart.refine(..., "8t-le")``, the same global edge order),
every closure tetrahedron's children against the 4-cliques of the graph of its split
edges (the Plaza–Carey patterns, built from the definition), and the checks of
``test_adaptive_tets`` (conformity by sorted face triples and by geometry, volumes,
orientation, exact transfer, carried tags, coarsening back to the input)."""

from __future__ import annotations

from itertools import combinations, pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_adaptive_tets import check_step, coarsen_all, linear
from test_tets_local import EDGES, check_conforming, delaunay, kuhn_cube

import tripart

#: the faces of a tetrahedron as local vertex triples
FACE3 = [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]


def as_set(xyz: np.ndarray) -> set:
    """Tetrahedra ``(k, 4, 3)`` as a set of sets of corner coordinates."""
    return {frozenset(map(tuple, t)) for t in xyz.tolist()}


def leaves_under(h, node: int, depth: int) -> np.ndarray:
    """The leaves (rows of ``h.mesh``) ``depth`` bisections below forest ``node``."""
    up = h.node
    for _ in range(depth):
        up = np.where(up >= 0, h._tets.parent[np.maximum(up, 0)], -1)
    return np.flatnonzero(up == node)


def check_targets(h, before: tripart.TetMesh, nodes: np.ndarray, marked) -> None:
    """Each marked tet of ``before`` has exactly 8 children, those of 8T-LE."""
    for i in np.atleast_1d(marked):
        kids = leaves_under(h, int(nodes[i]), 3)
        assert len(kids) == 8
        one = tripart.TetMesh(before.points, before.tets[[i]], validate=False)
        want = tripart.refine(one, "8t-le").mesh.xyz
        assert as_set(h.mesh.xyz[kids]) == as_set(want)


def cliques(points: np.ndarray, tet: np.ndarray, split: set) -> set:
    """The children of the Plaza–Carey pattern of ``tet`` with the ``split`` edges (pairs
    of its corners): the 4-cliques of the graph of the definition, as coordinate sets."""
    d = lambda e: float(((points[e[0]] - points[e[1]]) ** 2).sum())
    key = lambda e: (-d(e), tuple(sorted(e)))  # longest first; ties: smaller pair

    def longest(face):
        return min((tuple(sorted(e)) for e in combinations(face, 2)), key=key)

    node = {v: tuple(points[v]) for v in tet}
    adj: set = set()
    for a, b in combinations(tet, 2):
        e = tuple(sorted((a, b)))
        if e not in split:
            adj.add(frozenset((node[a], node[b])))
            continue
        m = tuple((points[a] + points[b]) / 2)
        node[e] = m
        adj |= {frozenset((m, node[a])), frozenset((m, node[b]))}
    for face in combinations(tet, 3):
        L = longest(face)
        for e in (tuple(sorted(p)) for p in combinations(face, 2)):
            if e in split:
                other = node[next(v for v in face if v not in e)] if e == L else node[L]
                adj.add(frozenset((node[e], other)))
    for e in (tuple(sorted(p)) for p in combinations(tet, 2)):  # longest of both faces
        o = tuple(sorted(v for v in tet if v not in e))
        faces = [f for f in combinations(tet, 3) if set(e) <= set(f)]
        if e in split and o in split and all(longest(f) == e for f in faces):
            adj.add(frozenset((node[e], node[o])))
    vs = list(node.values())
    return {frozenset(c) for c in combinations(vs, 4)
            if all(frozenset(p) in adj for p in combinations(c, 2))}  # fmt: skip


def check_patterns(h, before: tripart.TetMesh, nodes: np.ndarray) -> int:
    """Every tet of ``before`` that was split: its leaves are the 4-cliques of its split
    edges (those whose midpoint is a corner of a leaf). Returns how many were checked."""
    out, p = h.mesh, h.mesh.xyz
    n = 0
    for i, t in enumerate(before.tets):
        kids = np.concatenate([leaves_under(h, int(nodes[i]), k) for k in (1, 2, 3)])
        if len(kids) == 0:
            continue
        corners = {tuple(x) for x in p[kids].reshape(-1, 3).tolist()}
        pts = before.points
        split = {tuple(sorted((int(t[a]), int(t[b])))) for a, b in EDGES
                 if tuple((pts[t[a]] + pts[t[b]]) / 2) in corners}  # fmt: skip
        assert as_set(p[kids]) == cliques(pts, t, split)
        n += 1
    assert n > 0 and out.n_tets > before.n_tets
    return n


@pytest.mark.parametrize("inp", [delaunay(0, 30), delaunay(4, 25), kuhn_cube(2)],
                         ids=["delaunay0", "delaunay4", "kuhn2"])  # fmt: skip
def test_8tle_targets_closure_patterns_and_coarsening(inp):
    h = tripart.AdaptiveMesh(inp, family="8t-le")
    rng = np.random.default_rng(len(inp.tets))
    for _ in range(2):
        before, nodes = h.mesh, h.node
        marked = rng.choice(h.n_tets, 2, replace=False)
        s = h.refine(marked)
        check_step(h, inp, before)
        check_targets(h, before, nodes, marked)
        check_patterns(h, before, nodes)
        assert s.waves <= 3  # a tet's split edges take at most three bisections
    before = h.mesh  # a partial coarsening conforms as well
    h.coarsen(rng.random(h.n_tets) < 0.7)
    check_step(h, inp, before)
    coarsen_all(h, inp)


def test_all_marked_is_uniform_8tle():
    inp = kuhn_cube(1)
    h = tripart.AdaptiveMesh(inp, family="8t-le")
    h.refine(np.ones(inp.n_tets, bool))
    want = tripart.refine(inp, "8t-le").mesh
    assert as_set(h.mesh.xyz) == as_set(want.xyz) and h.mesh.n_points == want.n_points


def test_level_meshes_and_prolongation():
    inp = delaunay(6, 25)
    h = tripart.AdaptiveMesh(inp, family="8t-le")
    for marks in ([0], [3, 7]):
        h.refine(marks)
    levels = [h.level_mesh(j) for j in range(h.max_level + 1)]
    np.testing.assert_array_equal(levels[0].tets, inp.tets)
    np.testing.assert_array_equal(levels[-1].tets, h.mesh.tets)
    for j, (c, f) in enumerate(pairwise(levels)):
        check_conforming(inp, f)
        pr = h.prolongation(j)
        np.testing.assert_allclose(pr @ linear(c.points), linear(f.points), atol=1e-12)
        assert (np.asarray(pr.sum(axis=1)).ravel() == 1.0).all()


def test_the_pattern_oracle_sees_a_wrong_pattern():
    inp = delaunay(0, 40)
    h = tripart.AdaptiveMesh(inp)  # LE-local bisection: its patterns are not the cliques
    before, nodes = h.mesh, h.node
    h.refine(np.arange(0, inp.n_tets, 5))
    with pytest.raises(AssertionError):
        check_patterns(h, before, nodes)


@settings(max_examples=4, deadline=None)
@given(st.integers(0, 10**6), st.lists(st.booleans(), min_size=2, max_size=4))
def test_random_refine_coarsen_sequences(seed, kinds):
    inp = delaunay(seed % 7, 12)
    h = tripart.AdaptiveMesh(inp, family="8t-le")
    rng = np.random.default_rng(seed)
    for refine in kinds:
        before = h.mesh
        if refine or h.max_level == 0:
            h.refine(rng.choice(h.n_tets, 1))
        else:
            h.coarsen(rng.random(h.n_tets) < 0.5)
        check_step(h, inp, before)
    coarsen_all(h, inp)
