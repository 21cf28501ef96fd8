"""Topology by formula (issue 10): tables carry it, levels hand it on, no sort after the input.

The refined mesh's ``edges``, ``triangle_edges`` and ``line_edges`` come from
the parent's ids (SPEC 5.2); here they are checked against a fresh numbering
of the same triangles on random, tie-heavy (equilateral, right-isosceles) and
3-D meshes at several levels, and for independence of the thread blocks.
"""

from __future__ import annotations

import numpy as np
import pytest
from meshes import (
    equilateral_lattice,
    icosphere,
    random_delaunay,
    right_isosceles_grid,
    with_boundary_lines,
)

import tripart.core.edges as edges_module
from tripart import CONFORMING
from tripart.partitions import TRI_SCHEMES as SCHEMES  # the triangle schemes: SCHEMES.of_dim(2)
from tripart import TriMesh
from tripart import partition
from tripart import refine
from tripart.core.mesh import unique_edges
from tripart.partitions import Table
from tripart.partitions.tables import NAMED_POINTS

MESHES = {
    "random": lambda: with_boundary_lines(random_delaunay(3, n_inner=12), interior=2),
    "equilateral": lambda: with_boundary_lines(equilateral_lattice(2)),
    "right-isosceles": lambda: with_boundary_lines(right_isosceles_grid(2, "\\")),
    "icosphere": lambda: icosphere(0),
}


def fresh(mesh: TriMesh) -> TriMesh:
    """The same triangles, numbered from scratch (edges by a sort)."""
    return TriMesh(mesh.points, mesh.triangles, lines=mesh.lines)


def assert_topology_matches_a_fresh_numbering(mesh: TriMesh) -> None:
    e, te, t = mesh.edges, mesh.triangle_edges, mesh.triangles
    ref = fresh(mesh)
    assert e.shape == ref.edges.shape and te.shape == t.shape
    assert (e[:, 0] < e[:, 1]).all(), "an edge does not list its lower vertex first"
    # every local edge of every triangle is the edge its id names
    local = np.sort(np.stack([t, np.roll(t, -1, axis=1)], axis=2), axis=2)
    np.testing.assert_array_equal(e[te], local)
    # the same edges as the fresh numbering, each once: a bijection of ids
    n = np.int64(mesh.n_points)
    order = np.argsort(e[:, 0] * n + e[:, 1])
    np.testing.assert_array_equal(e[order], ref.edges)
    to_ref = np.empty(len(e), dtype=np.int64)
    to_ref[order] = np.arange(len(e))
    np.testing.assert_array_equal(to_ref[te], ref.triangle_edges)
    le = mesh.line_edges
    np.testing.assert_array_equal(np.where(le >= 0, to_ref[le], -1), ref.line_edges)
    assert mesh.n_nonmanifold_edges == 0 and len(mesh.boundary_edges) == len(ref.boundary_edges)


@pytest.mark.parametrize("name", list(MESHES))
@pytest.mark.parametrize("scheme", CONFORMING)
def test_carried_topology_equals_a_fresh_numbering(scheme: str, name: str) -> None:
    mesh = MESHES[name]()
    levels = 3 if SCHEMES[scheme].max_children <= 4 else 2
    for level in range(1, levels + 1):
        mesh = refine(mesh, scheme).mesh
        assert "_edges" not in mesh.__dict__, "topology of the last level is computed lazily"
        assert_topology_matches_a_fresh_numbering(mesh)
        assert "_edges_sorted" not in mesh.__dict__, "a refined mesh was numbered by a sort"


@pytest.mark.parametrize("scheme", ["7t-le", "hybrid-trisect", "7t-d", "hybrid-bisect"])
def test_several_levels_at_once_hand_on_their_topology(scheme: str) -> None:
    m = MESHES["random"]()
    two = refine(m, scheme, levels=2).mesh
    step = refine(refine(m, scheme).mesh, scheme).mesh
    np.testing.assert_array_equal(two.triangles, step.triangles)
    np.testing.assert_array_equal(two.edges, step.edges)
    np.testing.assert_array_equal(two.triangle_edges, step.triangle_edges)
    assert_topology_matches_a_fresh_numbering(two)


@pytest.mark.parametrize("scheme", ["7t-le", "hybrid-trisect", "4t-le"])
def test_topology_does_not_depend_on_threads(scheme: str) -> None:
    m = MESHES["random"]()
    one = refine(m, scheme, levels=2, workers=1).mesh
    for workers in (2, 5):
        many = refine(m, scheme, levels=2, workers=workers).mesh
        np.testing.assert_array_equal(many.edges, one.edges)
        np.testing.assert_array_equal(many.triangle_edges, one.triangle_edges)
        np.testing.assert_array_equal(many.line_edges, one.line_edges)


def test_segments_and_edge_points_follow_spec_5_2() -> None:
    """Segment k of parent edge e is child edge n e + k, from the edge's lower vertex id;
    edge point k of e is point n_points + (n - 1) e + k - 1."""
    m = MESHES["random"]()
    for scheme, n_div in (("7t-le", 3), ("4t-le", 2)):
        out = refine(m, scheme).mesh
        for e in (0, len(m.edges) // 2, len(m.edges) - 1):
            lo, hi = m.edges[e]
            chain = [lo] + [m.n_points + (n_div - 1) * e + k - 1 for k in range(1, n_div)]
            chain.append(hi)
            for k in range(n_div):
                assert sorted(out.edges[n_div * e + k]) == sorted(chain[k : k + 2])
            for k in range(1, n_div):
                want = m.points[lo] + k / n_div * (m.points[hi] - m.points[lo])
                np.testing.assert_allclose(out.points[chain[k]], want, rtol=0, atol=1e-15)


def test_bucketed_edge_numbering_equals_the_packed_sort(monkeypatch) -> None:
    """Past 63 bits of key the edges are numbered by buckets of lo: same result, no cliff."""
    m = random_delaunay(5, n_inner=60)
    want = unique_edges(m.triangles, m.n_points)
    for bits in (20, 16, 14):
        monkeypatch.setattr(edges_module, "_KEY_BITS", bits)
        got = unique_edges(m.triangles, m.n_points)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


@pytest.mark.parametrize("name", list(SCHEMES))
def test_tables_carry_their_topology(name: str) -> None:
    for t in SCHEMES[name].tables:
        assert isinstance(t, Table)
        np.testing.assert_array_equal(t.weights, [NAMED_POINTS[k] for k in t.names])
        assert (t.lattice.sum(axis=1) == t.n_div).all()
        codes = t.child_edges.ravel()
        seg, inner = codes[codes < 3 * t.n_div], codes[codes >= 3 * t.n_div] - 3 * t.n_div
        # every segment of every canonical edge bounds exactly one child
        want = sorted(e * t.n_div + s for e in range(3) for s in range(t.edge_divisions[e]))
        assert sorted(seg.tolist()) == want
        # every inner edge bounds exactly two children, as the node pair it names
        assert np.bincount(inner, minlength=t.n_inner).tolist() == [2] * t.n_inner
        for c, child in enumerate(t.children):
            for i in range(3):
                code = t.child_edges[c, i]
                if code >= 3 * t.n_div:
                    pair = sorted((child[i], child[(i + 1) % 3]))
                    assert t.inner_edges[code - 3 * t.n_div].tolist() == pair


def test_a_table_with_a_hanging_node_is_refused() -> None:
    with pytest.raises(ValueError, match="spans more than one segment"):
        _ = Table.from_names([("A", "M", "C"), ("A", "B", "C")]).child_edges
    with pytest.raises(ValueError, match="must carry all its lattice points"):
        _ = Table.from_names([("A", "P1", "C"), ("P1", "B", "C")]).edge_divisions


@pytest.mark.parametrize("scheme", ["7t-le", "9t-similar", "hybrid-bisect"])
def test_partition_of_an_array_of_triangles(scheme: str) -> None:
    rng = np.random.default_rng(1)
    tris = rng.random((2, 4, 3, 3))
    got = partition(scheme, tris)
    assert got.shape[:2] == (2, 4) and got.shape[-2:] == (3, 3)
    for i in range(2):
        for j in range(4):
            np.testing.assert_array_equal(got[i, j], partition(scheme, tris[i, j]))
    with pytest.raises(ValueError, match="triangle 3 of the array"):
        bad = tris.reshape(-1, 3, 3).copy()
        bad[3, 2] = bad[3, 0]
        partition(scheme, bad)


def test_partition_of_triangles_with_different_child_counts_is_refused() -> None:
    """``hybrid-trisect`` gives an obtuse triangle 7 children (7T-LE), an acute one 9
    (9T-similar): together they cannot form one ``(..., c, 3, d)`` array."""
    obtuse, acute = [[0, 0], [3, 0], [1, 0.5]], [[0, 0], [1, 0], [0.4, 0.8]]
    assert partition("hybrid-trisect", obtuse).shape[0] == 7
    assert partition("hybrid-trisect", acute).shape[0] == 9
    assert partition("hybrid-trisect", [acute, acute]).shape == (2, 9, 3, 2)
    with pytest.raises(ValueError, match="different numbers of children; use Scheme.apply"):
        partition("hybrid-trisect", [obtuse, acute])
    kids, parent = SCHEMES["hybrid-trisect"].apply(np.array([obtuse, acute], dtype=float))
    assert np.bincount(parent).tolist() == [7, 9] and kids.shape == (16, 3, 2)


def test_new_data_keeps_the_topology() -> None:
    m = refine(MESHES["random"](), "7t-le").mesh
    tagged = m.with_point_data(g=m.points[:, 0]).with_cell_data(c=np.arange(m.n_triangles))
    assert "_edges_sorted" not in tagged.__dict__
    np.testing.assert_array_equal(tagged.edges, m.edges)
    np.testing.assert_array_equal(tagged.triangle_edges, m.triangle_edges)


@pytest.mark.parametrize("levels", [2, 3.0])
def test_refined_with_a_number_says_to_name_the_levels(levels) -> None:
    m = MESHES["random"]()
    with pytest.raises(TypeError, match=r"mesh.refined\(levels="):
        m.refined(levels)  # scikit-fem's habit: refined(2) for two levels
    assert m.refined(levels=2).n_triangles == 49 * m.n_triangles


def test_the_global_refinement_module_is_not_shadowed_by_the_function() -> None:
    import importlib

    import tripart

    mod = importlib.import_module("tripart.refinement.uniform")
    assert mod.refine is tripart.refine and callable(tripart.refine)
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("tripart.refine")


@pytest.mark.parametrize("scheme", ["7t-le", "hybrid-trisect", "7t-d"])
def test_pieces_and_chunks_do_not_change_the_result(scheme: str, monkeypatch) -> None:
    """Blocks are cut into pieces (and the flipped rows merged in chunks) to stay in
    cache; tiny pieces and chunks, that split every block many times, change nothing."""
    import tripart.refinement.uniform as gr
    import tripart.refinement.interpolation as ip
    import tripart.partitions.kernel as kn
    import tripart.refinement.labelling as lb

    m = MESHES["random"]()
    ref = refine(m, scheme, levels=2)
    ref_edges = (ref.mesh.edges.copy(), ref.mesh.triangle_edges.copy())
    for module, size in ((gr, 7), (kn, 5), (lb, 3), (ip, 4)):
        monkeypatch.setattr(module, "PIECE" if module is not kn else "CHUNK", size)
    for workers in (1, 3):
        got = refine(m, scheme, levels=2, workers=workers)
        np.testing.assert_array_equal(got.mesh.triangles, ref.mesh.triangles)
        np.testing.assert_array_equal(got.mesh.points, ref.mesh.points)
        np.testing.assert_array_equal(got.parent, ref.parent)
        np.testing.assert_array_equal(got.mesh.edges, ref_edges[0])
        np.testing.assert_array_equal(got.mesh.triangle_edges, ref_edges[1])
        assert_topology_matches_a_fresh_numbering(got.mesh)


@pytest.mark.parametrize("family", ["bisect", "trisect"])
def test_chunks_do_not_change_local_refinement(family: str, monkeypatch) -> None:
    import tripart.partitions.kernel as kn
    from tripart import refine_local

    m = refine(MESHES["random"](), "4t-le").mesh
    marked = np.arange(0, m.n_triangles, 5)
    ref = refine_local(m, marked, family=family)
    monkeypatch.setattr(kn, "CHUNK", 3)
    got = refine_local(m, marked, family=family)
    np.testing.assert_array_equal(got.mesh.triangles, ref.mesh.triangles)
    np.testing.assert_array_equal(got.mesh.points, ref.mesh.points)
    np.testing.assert_array_equal(got.parent, ref.parent)



def lattice_children(n: int) -> list[tuple]:
    """The uniform partition of a triangle into ``n * n``, as triples of lattice points
    ``(i, j, k)`` (``i + j + k = n``), each counter-clockwise: the triangles pointing
    like the parent, and those turned half round."""
    up = [((i + 1, j, n - 1 - i - j), (i, j + 1, n - 1 - i - j), (i, j, n - i - j))
          for i in range(n) for j in range(n - i)]  # fmt: skip
    down = [((i, j + 1, n - 1 - i - j), (i + 1, j, n - 1 - i - j), (i + 1, j + 1, n - 2 - i - j))
            for i in range(n - 1) for j in range(n - 1 - i)]  # fmt: skip
    return up + down


def uniform_table(n: int) -> Table:
    """:func:`lattice_children` as a table, its nodes named as lattice points ``"i:j:k"``
    (but the corners ``A``, ``B``, ``C``)."""
    corner = {(n, 0, 0): "A", (0, n, 0): "B", (0, 0, n): "C"}
    return Table.from_names(
        [tuple(corner.get(p, ":".join(map(str, p))) for p in t) for t in lattice_children(n)]
    )


def rotated(tri: tuple) -> tuple:
    """The cyclic rotation of a triangle's vertices that starts at the smallest."""
    k = tri.index(min(tri))
    return tri[k:] + tri[:k]


@pytest.mark.parametrize("name", list(MESHES))
def test_an_edge_division_of_four_runs_through_the_kernel(name: str) -> None:
    """A table with quarter points (the uniform 16-triangle partition, nodes named as
    lattice points) refines through the same engine as the registered schemes: every
    child is a lattice triangle of its parent (``weights @ corners``), counter-clockwise
    like it, areas add up, the mesh is conforming, and the carried topology (edges, lines)
    is a fresh numbering's, at every level and for several levels at once."""
    from meshes import assert_conforming, barycentric, same_orientation

    from tripart import Scheme

    n = 4
    table = uniform_table(n)
    assert table.n_div == n and table.edge_divisions == (n, n, n) and table.n_children == n * n
    assert len(table.interior_nodes) == 3 and table.n_inner == 18
    s = Scheme("16t-uniform", "uniform partition into quarters", (table,))
    want = {rotated(t) for t in lattice_children(n)}
    start = MESHES[name]()
    mesh = start
    for level in (1, 2):
        out = refine(mesh, s)
        r = out.mesh
        assert r.n_triangles == n * n * mesh.n_triangles
        assert r.n_points == mesh.n_points + (n - 1) * len(mesh.edges) + 3 * mesh.n_triangles
        kids, par = r.xyz, mesh.xyz[out.parent]
        lam, off = barycentric(kids, np.broadcast_to(par[:, None], kids.shape[:2] + par.shape[1:]))
        assert off.max() <= 1e-12
        lat = np.rint(n * lam).astype(int)
        np.testing.assert_allclose(n * lam, lat, rtol=0, atol=1e-9)  # on the lattice
        per = lat.reshape(mesh.n_triangles, n * n, 3, 3)
        for t in range(mesh.n_triangles):  # a loop in the test only
            assert {rotated(tuple(map(tuple, c))) for c in per[t].tolist()} == want
        assert same_orientation(kids, par).all()
        np.testing.assert_allclose(np.bincount(out.parent, weights=r.areas), mesh.areas,
                                   rtol=1e-12, atol=0)  # fmt: skip
        assert_conforming(r, start)
        assert len(r.lines) == n * len(mesh.lines)
        assert_topology_matches_a_fresh_numbering(r)
        assert "_edges_sorted" not in r.__dict__
        mesh = r
    two = refine(start, s, levels=2).mesh  # the first level's topology handed on eagerly
    np.testing.assert_array_equal(two.triangles, mesh.triangles)
    np.testing.assert_array_equal(two.points, mesh.points)
    np.testing.assert_array_equal(two.edges, mesh.edges)
    np.testing.assert_array_equal(two.triangle_edges, mesh.triangle_edges)


def test_lattice_names_and_custom_schemes_are_checked() -> None:
    from tripart import Scheme
    from tripart.partitions.tables import exact_weights

    assert exact_weights("1:2:1") == exact_weights("2:4:2") == (0.25, 0.5, 0.25)
    assert exact_weights("0:1:1") == exact_weights("Mbc")
    for bad in ("Z", "1:2", "0:0:0", "1:-1:2", "a:b:c"):
        with pytest.raises(ValueError, match="unknown node"):
            exact_weights(bad)
    with pytest.raises(ValueError, match="nodes M, 2:2:0 are the same point"):
        _ = Table.from_names([("A", "M", "C"), ("M", "2:2:0", "C")]).lattice
    mixed = Scheme("mixed", "halves and thirds", (SCHEMES["4t-le"].tables[0], uniform_table(3)))
    with pytest.raises(ValueError, match=r"cuts? the edges into \[2, 3\] parts"):
        refine(MESHES["random"](), mixed)
