"""Small canonical and random meshes for the tests, and the invariant checks run on them.

Meshes: seeded random Delaunay meshes of the unit square, structured meshes (both
diagonal directions), meshes full of ties (right isosceles grid on exact binary
coordinates, equilateral lattice, isosceles fan), a closed 3-D surface (icosphere),
an open 3-D surface (a bent strip), and single adversarial triangles.

Single triangles, computed independently of tripart: the named points of SPEC
section 1, shape comparison (similar, congruent), circumcircle margins, barycentric
coordinates, the diagram apex and the SPEC's choice rule for the hybrid schemes.

Checks on meshes: conformity (edge use, boundary, hanging points, duplicate points),
orientation, Euler characteristic.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import Delaunay, cKDTree

from tripart import TriMesh
from tripart.examples import sphere

SQ3 = np.sqrt(3.0)

# ----------------------------------------------------------------------------
# meshes
# ----------------------------------------------------------------------------


def _ccw(points: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Triangles reordered counter-clockwise (2-D), zero-area ones dropped."""
    xyz = points[tri]
    u, v = xyz[:, 1] - xyz[:, 0], xyz[:, 2] - xyz[:, 0]
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    scale = np.einsum("ij,ij->i", u, u) + np.einsum("ij,ij->i", v, v)
    tri = np.where((cross < 0)[:, None], tri[:, [0, 2, 1]], tri)
    return tri[np.abs(cross) > 1e-9 * scale]


def random_delaunay(seed: int, n_inner: int = 30, n_side: int = 3) -> TriMesh:
    """Delaunay mesh of the unit square: corners, ``n_side`` points per side, random inside."""
    rng = np.random.default_rng(seed)
    s = np.sort(rng.uniform(0.05, 0.95, (4, n_side)), axis=1)
    z, o = np.zeros(n_side), np.ones(n_side)
    side = np.concatenate([np.c_[s[0], z], np.c_[o, s[1]], np.c_[s[2], o], np.c_[z, s[3]]], axis=0)
    corners = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])
    pts = np.concatenate([corners, side, rng.uniform(0.05, 0.95, (n_inner, 2))])
    return TriMesh(pts, _ccw(pts, Delaunay(pts).simplices))


def structured(nx: int, ny: int, width: float = 1.0, height: float = 1.0, diagonal: str = "/"):
    """Grid of ``nx * ny`` rectangles of a ``width x height`` box, each cut by one diagonal.

    ``diagonal="/"`` cuts from lower left to upper right, ``"\\"`` the other way.
    With square cells on binary coordinates the triangles are exactly right isosceles.
    """
    x = np.linspace(0.0, width, nx + 1)
    y = np.linspace(0.0, height, ny + 1)
    pts = np.stack(np.meshgrid(x, y, indexing="xy"), axis=-1).reshape(-1, 2)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    v00 = (j * (nx + 1) + i).ravel()
    v10, v01, v11 = v00 + 1, v00 + nx + 1, v00 + nx + 2
    if diagonal == "/":
        tri = np.concatenate([np.c_[v00, v10, v11], np.c_[v00, v11, v01]])
    elif diagonal == "\\":
        tri = np.concatenate([np.c_[v00, v10, v01], np.c_[v10, v11, v01]])
    else:
        raise ValueError(f"diagonal must be '/' or '\\\\', got {diagonal!r}")
    return TriMesh(pts, tri)


def right_isosceles_grid(n: int = 4, diagonal: str = "/") -> TriMesh:
    """Square cells of side ``1/n`` (n a power of two: exact ties in every triangle)."""
    return structured(n, n, diagonal=diagonal)


def equilateral_lattice(n: int = 4) -> TriMesh:
    """Equilateral triangles of side ``1/n`` filling a rhombus (every edge length ties)."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="xy")
    pts = np.c_[(i + 0.5 * j).ravel(), (0.5 * SQ3 * j).ravel()] / n
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="xy")
    v00 = (j * (n + 1) + i).ravel()
    v10, v01, v11 = v00 + 1, v00 + n + 1, v00 + n + 2
    return TriMesh(pts, np.concatenate([np.c_[v00, v10, v01], np.c_[v10, v11, v01]]))


def fan(n: int = 7) -> TriMesh:
    """Regular ``n``-gon cut into isosceles triangles around its centre."""
    a = 2 * np.pi * np.arange(n) / n
    pts = np.concatenate([[[0.0, 0.0]], np.c_[np.cos(a), np.sin(a)]])
    k = np.arange(n)
    return TriMesh(pts, np.c_[np.zeros(n, int), 1 + k, 1 + (k + 1) % n])


def icosphere(subdivisions: int = 1) -> TriMesh:
    """Closed 3-D surface: the built-in sphere (an icosahedron split at edge midpoints)."""
    return sphere(subdivisions)


def bent_strip(n: int = 6) -> TriMesh:
    """Open 3-D surface: a strip bent around a half cylinder (a grid mapped by (cos, sin, z))."""
    flat = structured(n, 2, width=np.pi, height=1.0)
    u, v = flat.points[:, 0], flat.points[:, 1]
    return TriMesh(np.c_[np.cos(u), np.sin(u), v + 0.2 * u], flat.triangles)


def mixed_orientation(mesh: TriMesh) -> TriMesh:
    """The same mesh with every third triangle's vertex order reversed."""
    tri = mesh.triangles.copy()
    tri[::3] = tri[::3, ::-1]
    return TriMesh(mesh.points, tri)


def with_boundary_lines(mesh: TriMesh, interior: int = 0) -> TriMesh:
    """The mesh with its boundary edges (walked along the triangles) as tagged lines.

    ``interior`` more lines are taken from interior edges. ``line_data`` holds
    ``tag`` (1 + line index mod 4) and ``orig`` (the line's own index).
    """
    t = mesh.triangles
    walked = np.stack([t, t[:, [1, 2, 0]]], axis=2).reshape(-1, 2)
    bnd = np.isin(mesh.triangle_edges.ravel(), mesh.boundary_edges)
    lines = walked[bnd]
    if interior:
        inner = np.setdiff1d(np.arange(len(mesh.edges)), mesh.boundary_edges)[:interior]
        lines = np.concatenate([lines, mesh.edges[inner]])
    k = np.arange(len(lines))
    return TriMesh(
        mesh.points, t, mesh.point_data, mesh.cell_data, lines,
        {"tag": 1 + k % 4, "orig": k},
    )  # fmt: skip


def named_meshes() -> dict[str, TriMesh]:
    """Every test mesh by name (2-D and 3-D, random, structured, ties, surfaces)."""
    return {
        "delaunay0": random_delaunay(0),
        "delaunay1": random_delaunay(1, n_inner=20),
        "delaunay2-mixed": mixed_orientation(random_delaunay(2, n_inner=15)),
        "structured/": structured(3, 2, width=1.0, height=0.7, diagonal="/"),
        "structured\\": structured(2, 3, width=1.3, height=1.0, diagonal="\\"),
        "right-isosceles/": right_isosceles_grid(4, "/"),
        "right-isosceles\\": right_isosceles_grid(2, "\\"),
        "equilateral": equilateral_lattice(3),
        "fan": fan(7),
        "icosphere": icosphere(1),
        "bent-strip": bent_strip(5),
    }


#: single triangles that stress the canonical labelling and the tolerances
ADVERSARIAL: dict[str, np.ndarray] = {
    "equilateral": np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5 * SQ3]]),
    "right-isosceles": np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
    "isosceles-tall": np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 3.0]]),
    "isosceles-obtuse": np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.1]]),
    "needle": np.array([[0.0, 0.0], [1.0, 0.0], [0.999, 1e-3]]),
    "flat-obtuse": np.array([[0.0, 0.0], [1.0, 0.0], [0.3, 1e-4]]),
    "far-away": np.array([[1e3, 1e3], [1e3 + 1.0, 1e3], [1e3 + 0.2, 1e3 + 0.7]]),
    "tiny": np.array([[0.0, 0.0], [1e-7, 0.0], [3e-8, 6e-8]]),
    "huge": np.array([[0.0, 0.0], [1e8, 0.0], [3e7, 6e7]]),
    "tilted-3d": np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [-0.5, 0.3, 2.0]]),
    "equilateral-3d": np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
}


# ----------------------------------------------------------------------------
# single triangles: named points, shapes, circumcircles
# ----------------------------------------------------------------------------
#: tolerance for shape comparisons and for points sitting on nodes, relative to the size
TOL = 1e-9


def sq_sides(t: np.ndarray) -> np.ndarray:
    return ((np.roll(t, -1, axis=-2) - t) ** 2).sum(-1)


def area(t: np.ndarray) -> np.ndarray:
    u, v = t[..., 1, :] - t[..., 0, :], t[..., 2, :] - t[..., 0, :]
    if t.shape[-1] == 2:
        return 0.5 * np.abs(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0])
    return 0.5 * np.linalg.norm(np.cross(u, v), axis=-1)


def node_points(t: np.ndarray) -> dict[str, np.ndarray]:
    """The named points of SPEC section 1, from the test's own canonical labelling."""
    a, b, c = canonical(t)
    return {
        "A": a, "B": b, "C": c, "M": (a + b) / 2, "Mbc": (b + c) / 2, "Mac": (a + c) / 2,
        "P1": (2 * a + b) / 3, "P2": (a + 2 * b) / 3, "Q1": (2 * b + c) / 3,
        "Q2": (b + 2 * c) / 3, "R1": (2 * c + a) / 3, "R2": (c + 2 * a) / 3,
        "G": (a + b + c) / 3,
    }  # fmt: skip


def node_ids(children: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """For each child vertex the index of the node it sits on (it must sit on one)."""
    d = np.linalg.norm(children[:, :, None, :] - nodes[None, None], axis=-1)
    ids = np.argmin(d, axis=-1)
    size = np.sqrt(sq_sides(nodes[:3]).max())
    assert np.take_along_axis(d, ids[..., None], -1).max() <= TOL * size, "vertex off the nodes"
    return ids


def keys(ids: np.ndarray) -> set[tuple[int, ...]]:
    """Children as node triples rotated to start at the smallest (orientation kept)."""
    rot = np.argmin(ids, axis=1)
    return {tuple(np.roll(r, -k)) for r, k in zip(ids.tolist(), rot)}


def sides(t: np.ndarray) -> np.ndarray:
    return np.sort(np.sqrt(sq_sides(t)), axis=-1)


def similar(t: np.ndarray, u: np.ndarray) -> bool:
    s, r = sides(t), sides(u)
    return bool(np.abs(s / s[-1] - r / r[-1]).max() <= TOL)


def congruent(t: np.ndarray, u: np.ndarray) -> bool:
    s, r = sides(t), sides(u)
    return bool(np.abs(s - r).max() <= TOL * max(s[-1], r[-1]))


def plane_coords(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """2-D coordinates of points ``x (..., d)`` in the plane of ``t`` (orthonormal frame)."""
    if t.shape[1] == 2:
        return x
    e1 = (t[1] - t[0]) / np.linalg.norm(t[1] - t[0])
    v = t[2] - t[0] - np.dot(t[2] - t[0], e1) * e1
    e2 = v / np.linalg.norm(v)
    return np.stack([(x - t[0]) @ e1, (x - t[0]) @ e2], axis=-1)


def circle_margin(kids: np.ndarray, pts: np.ndarray) -> float:
    """min over children and points (not the child's vertices) of |p - c|^2 / R^2 - 1:
    negative when a point is strictly inside a child's circumcircle."""
    a, b, c = kids[:, 0], kids[:, 1], kids[:, 2]
    b, c = b - a, c - a
    d = 2 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
    bb, cc = (b * b).sum(-1), (c * c).sum(-1)
    centre = a + np.c_[c[:, 1] * bb - b[:, 1] * cc, b[:, 0] * cc - c[:, 0] * bb] / d[:, None]
    r2 = ((a - centre) ** 2).sum(-1)
    q = ((pts[None] - centre[:, None]) ** 2).sum(-1) / r2[:, None] - 1  # (c, 9)
    own = (np.linalg.norm(pts[None, None] - kids[:, :, None], axis=-1) < 1e-12).any(axis=1)
    return float(np.where(own, np.inf, q).min())


# ----------------------------------------------------------------------------
# independent geometry: barycentric coordinates, the diagram apex, the SPEC's rules
# ----------------------------------------------------------------------------


def barycentric(p: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Barycentric coordinates ``(..., 3)`` of points ``p (..., d)`` in ``tri (..., 3, d)``,
    and the distance from the plane of the triangle (0 in 2-D), relative to its size."""
    a = tri[..., 0, :]
    u, v, w = tri[..., 1, :] - a, tri[..., 2, :] - a, p - a
    uu, uv, vv = (u * u).sum(-1), (u * v).sum(-1), (v * v).sum(-1)
    wu, wv = (w * u).sum(-1), (w * v).sum(-1)
    det = uu * vv - uv * uv
    s = (vv * wu - uv * wv) / det
    t = (uu * wv - uv * wu) / det
    off = np.linalg.norm(w - s[..., None] * u - t[..., None] * v, axis=-1)
    return np.stack([1 - s - t, s, t], axis=-1), off / np.sqrt(np.maximum(uu, vv))


def canonical(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``A, B, C`` of one triangle by SPEC section 1 (AB longest, |BC| <= |AC|)."""
    best = None
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1), (1, 0, 2), (2, 1, 0), (0, 2, 1)):
        a, b, c = tri[i], tri[j], tri[k]
        key = (np.sum((a - b) ** 2), -np.sum((b - c) ** 2))
        if best is None or key > best[0]:
            best = (key, (a, b, c))
    return best[1]


def apex(xyz: np.ndarray) -> np.ndarray:
    """Apex ``(a, b)`` in the geometric diagram (SPEC section 3) of triangles ``(m, 3, d)``.

    Longest edge to (0,0)-(1,0), middle angle at (0,0), smallest at (1,0): the
    apex is the point opposite the longest edge, ``b > 0``, ``a <= 1/2``.
    """
    xyz = np.asarray(xyz, dtype=float)
    sq = ((np.roll(xyz, -1, axis=1) - xyz) ** 2).sum(-1)  # edge i: v[i] -> v[i+1]
    i = np.argmax(sq, axis=1)
    rows = np.arange(len(xyz))
    p, q, r = xyz[rows, i], xyz[rows, (i + 1) % 3], xyz[rows, (i + 2) % 3]
    d = q - p
    L2 = (d * d).sum(-1)
    s = ((r - p) * d).sum(-1) / L2  # along the longest edge from p
    h = np.linalg.norm(r - p - s[:, None] * d, axis=-1) / np.sqrt(L2)
    return np.c_[np.minimum(s, 1 - s), h]  # the middle angle is at the nearer end


#: child counts of the single-table partitions (SPEC section 2)
SPEC_CHILDREN = {
    "le": 2, "3t-le": 3, "3t-se": 3, "4t-le": 4, "4t-similar": 4, "7t-le": 7, "7t-d": 7,
    "9t-similar": 9, "3t-trisect": 3, "5t-trisect-se": 5, "5t-trisect-me": 5,
}  # fmt: skip
#: the hybrids (SPEC sections 2 and 4): base scheme on obtuse / on the rest
HYBRIDS = {"hybrid-bisect": ("4t-le", "4t-similar"), "hybrid-trisect": ("7t-le", "9t-similar")}


def spec_choice(name: str, xyz: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """The single-table scheme the SPEC applies to each triangle, and a mask of
    triangles within ``tol`` of a zone boundary (where either answer is acceptable)."""
    a, b = apex(xyz).T
    obt = (a - 0.5) ** 2 + b**2 - 0.25  # < 0: obtuse
    near = np.zeros(len(a), dtype=bool)
    if name in HYBRIDS:
        yes, no = HYBRIDS[name]
        return np.where(obt < 0, yes, no), np.abs(obt) < tol
    if name == "hybrid-paper":
        rr = (a - 1) ** 2 + b**2 - 0.5
        choice = np.where(rr < 0, "4t-le", np.where(obt < 0, "7t-le", "4t-similar"))
        return choice, (np.abs(rr) < tol) | ((np.abs(obt) < tol) & (rr >= 0))
    return np.full(len(a), name), near


# ----------------------------------------------------------------------------
# checks on meshes
# ----------------------------------------------------------------------------


def normals(xyz: np.ndarray) -> np.ndarray:
    """Twice the signed area (2-D, ``(m,)``) or area normal (3-D, ``(m, 3)``)."""
    u, v = xyz[:, 1] - xyz[:, 0], xyz[:, 2] - xyz[:, 0]
    if xyz.shape[-1] == 2:
        return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    return np.cross(u, v)


def same_orientation(child: np.ndarray, parent: np.ndarray) -> np.ndarray:
    """True where child ``(k, 3, d)`` keeps the orientation of parent ``(k, 3, d)``."""
    nc, npar = normals(child), normals(parent)
    if child.shape[-1] == 2:
        return np.sign(nc) == np.sign(npar)
    return (nc * npar).sum(-1) > 0


def hanging_points(points: np.ndarray, edges: np.ndarray, used: np.ndarray) -> np.ndarray:
    """Pairs ``(edge, point)`` with a used point strictly inside the edge (not at its ends).

    A cKDTree counts, for every edge at once, the points in the ball on the edge's
    midpoint whose radius is just under half its length; only edges with such points
    (apexes of obtuse neighbours, or hanging nodes) are examined one point at a time.
    """
    p, q = points[edges[:, 0]], points[edges[:, 1]]
    half = 0.5 * np.linalg.norm(q - p, axis=1)
    tree = cKDTree(points[used])
    mid = 0.5 * (p + q)
    r = half * (1 - 1e-9)
    cand = np.flatnonzero(tree.query_ball_point(mid, r, return_length=True) > 0)
    if cand.size == 0:
        return np.empty((0, 2), dtype=np.int64)
    lists = tree.query_ball_point(mid[cand], r[cand])
    counts = np.array([len(x) for x in lists])
    e = np.repeat(cand, counts)
    k = used[np.concatenate([np.asarray(x, dtype=np.int64) for x in lists])]
    d = points[edges[e, 1]] - points[edges[e, 0]]
    w = points[k] - points[edges[e, 0]]
    s = (w * d).sum(-1) / (d * d).sum(-1)
    off = np.linalg.norm(w - s[:, None] * d, axis=1) / (2 * half[e])
    bad = (off < 1e-9) & (s > 1e-9) & (s < 1 - 1e-9)
    return np.c_[e[bad], k[bad]]


def boundary_length(mesh: TriMesh) -> float:
    e = mesh.edges[mesh.boundary_edges]
    return float(np.linalg.norm(mesh.points[e[:, 1]] - mesh.points[e[:, 0]], axis=1).sum())


def assert_conforming(mesh: TriMesh, original: TriMesh) -> None:
    """Every edge used once (boundary, on the original boundary) or twice; same boundary
    length as ``original``; no used point inside another edge; no duplicate points."""
    use = np.bincount(mesh.triangle_edges.ravel(), minlength=len(mesh.edges))
    assert use.min() >= 1 and use.max() <= 2, f"edge used {use.max()} times"
    assert np.isclose(boundary_length(mesh), boundary_length(original), rtol=1e-12, atol=0)
    # each boundary edge of the result lies on a boundary edge of the original
    be = mesh.edges[mesh.boundary_edges]
    ob = original.edges[original.boundary_edges]
    if len(be):
        o0, o1 = original.points[ob[:, 0]], original.points[ob[:, 1]]
        for end in (0, 1):
            x = mesh.points[be[:, end]][:, None, :]  # (b, 1, d) against (1, o, d)
            d = (o1 - o0)[None]
            s = ((x - o0[None]) * d).sum(-1) / (d * d).sum(-1)
            off = np.linalg.norm(x - o0[None] - s[..., None] * d, axis=-1)
            on = (off <= 1e-9 * np.linalg.norm(d, axis=-1)) & (s > -1e-9) & (s < 1 + 1e-9)
            assert on.any(axis=1).all(), "a boundary edge is not on the original boundary"
    used = np.unique(mesh.triangles)
    bad = hanging_points(mesh.points, mesh.edges, used)
    assert len(bad) == 0, f"point {bad[0, 1]} lies inside edge {mesh.edges[bad[0, 0]].tolist()}"
    scale = np.ptp(mesh.points[used], axis=0).max()
    pairs = cKDTree(mesh.points[used]).query_pairs(1e-12 * scale)
    assert not pairs, f"duplicate points {sorted(pairs)[:3]}"


def euler_characteristic(mesh: TriMesh) -> int:
    return len(np.unique(mesh.triangles)) - len(mesh.edges) + mesh.n_triangles
