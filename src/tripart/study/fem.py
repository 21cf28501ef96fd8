"""Does a better eta mean better finite elements? P1 errors on refined meshes (scikit-fem).

The model problem is ``-Laplace(u) = f`` on the unit square with ``u = 0`` on the
boundary and the smooth exact solution ``u = sin(pi x) sin(pi y)`` (so
``f = 2 pi^2 u``). One initial unstructured Delaunay mesh of the square
(:func:`initial_mesh`) is refined globally by each conforming scheme, level after
level, with tripart; on every level the problem is solved with continuous P1
elements (scikit-fem) and the errors ``||u - u_h||_L2`` and ``|u - u_h|_H1`` are
computed by quadrature against the exact solution. A rate is the negated
least-squares slope of ``log(error)`` against ``log(N)`` (``N`` = degrees of
freedom, all mesh vertices) over the last :data:`FIT_LEVELS` levels, so that
``error ~ N^-rate``: for quasi-uniform refinement (red, ``4t-similar``)
P1 theory gives ``h1_rate = 1/2`` and ``l2_rate = 1``.

**Rate of a shape-regular, non-quasi-uniform family.** For P1, the squared H1
error is about ``sum_T h_T^2 |u|^2_{H2(T)} ~ sum_T |T|^2`` (``h_T^2 ~ |T|`` on a
shape-regular family and a smooth ``u``). One level of a partition whose children
have area fractions ``w_i`` multiplies that sum by ``sum_i w_i^2`` and the number
of triangles by ``c``, so ``|u - u_h|_H1 ~ N^-s`` with
``s = log(1 / sum w_i^2) / (2 log c)``. For 7T-LE, ``w`` is 1/9 (five children)
and 2/9 (two): ``sum w^2 = 13/81`` and ``s = log(81/13) / (2 log 7) = 0.470``,
below the ``1/2`` of a partition with equal areas (:func:`predicted_h1_rate`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core.mesh import TriMesh
from ..partitions import CONFORMING, TRI_SCHEMES, get_scheme
from ..analysis.quality import eta
from ..refinement.uniform import refine_once

#: the problem, in words
PROBLEM = (
    "-Laplace(u) = f on the unit square, u = 0 on the boundary, exact solution "
    "u = sin(pi x) sin(pi y), f = 2 pi^2 u; continuous P1 elements (scikit-fem)"
)
#: rates are fitted over this many finest levels
FIT_LEVELS = 3
#: default cap on the degrees of freedom of one level
DEFAULT_MAX_DOFS = 100_000


def initial_mesh() -> TriMesh:
    """The initial mesh: Delaunay triangulation of 16 boundary points (4 segments per
    side) and 9 interior points, a 3 x 3 grid jittered by a seeded random number
    generator (seed 0, up to 0.06): 32 triangles of mixed shapes."""
    from scipy.spatial import Delaunay

    s = np.linspace(0, 1, 5)[:-1]
    side = [np.column_stack([s, 0 * s]), np.column_stack([1 + 0 * s, s]),
            np.column_stack([1 - s, 1 + 0 * s]), np.column_stack([0 * s, 1 - s])]  # fmt: skip
    g = np.array([0.25, 0.5, 0.75])
    inner = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    inner = inner + np.random.default_rng(0).uniform(-0.06, 0.06, inner.shape)
    pts = np.concatenate(side + [inner])
    tri = Delaunay(pts).simplices
    d = pts[tri]
    cross = (d[:, 1, 0] - d[:, 0, 0]) * (d[:, 2, 1] - d[:, 0, 1]) - (
        d[:, 1, 1] - d[:, 0, 1]
    ) * (d[:, 2, 0] - d[:, 0, 0])
    tri[cross < 0] = tri[cross < 0][:, [0, 2, 1]]
    return TriMesh(pts, tri)


def child_area_fractions(scheme: str, xyz: np.ndarray) -> np.ndarray:
    """Area of each child over its parent's, ``(m, c)``, for triangles ``xyz (m, 3, 2)``
    partitioned by a single-table ``scheme``."""
    from ..core.geometry import areas

    kids, parent = get_scheme(scheme, dim=2).apply(np.asarray(xyz, dtype=float))
    frac = areas(kids) / areas(np.asarray(xyz, dtype=float))[parent]
    return frac.reshape(len(xyz), -1)


def predicted_h1_rate(fractions: np.ndarray) -> float:
    """``log(1 / sum w^2) / (2 log c)`` for the child area fractions ``w (c,)``."""
    w = np.asarray(fractions, dtype=float)
    return float(np.log(1.0 / np.sum(w**2)) / (2.0 * np.log(len(w))))


def solve_errors(mesh: TriMesh) -> tuple[int, float, float]:
    """Solve the model problem on ``mesh``; returns ``(dofs, L2 error, H1-seminorm error)``."""
    from skfem import Basis, BilinearForm, ElementTriP1, Functional, LinearForm, MeshTri
    from skfem import condense, solve
    from skfem.helpers import dot, grad

    m = MeshTri(np.ascontiguousarray(mesh.points[:, :2].T), np.ascontiguousarray(mesh.triangles.T))
    basis = Basis(m, ElementTriP1(), intorder=4)

    def exact(x):
        return np.sin(np.pi * x[0]) * np.sin(np.pi * x[1])

    @BilinearForm
    def laplace(u, v, _):
        return dot(grad(u), grad(v))

    @LinearForm
    def load(v, w):
        return 2 * np.pi**2 * exact(w.x) * v

    @Functional
    def l2(w):
        return (w["uh"] - exact(w.x)) ** 2

    @Functional
    def h1(w):
        x, y = w.x
        gx = np.pi * np.cos(np.pi * x) * np.sin(np.pi * y)
        gy = np.pi * np.sin(np.pi * x) * np.cos(np.pi * y)
        du = grad(w["uh"])
        return (du[0] - gx) ** 2 + (du[1] - gy) ** 2

    a, b = laplace.assemble(basis), load.assemble(basis)
    uh = solve(*condense(a, b, D=m.boundary_nodes()))
    field_uh = basis.interpolate(uh)
    return int(m.nvertices), float(np.sqrt(l2.assemble(basis, uh=field_uh))), float(
        np.sqrt(h1.assemble(basis, uh=field_uh))
    )


def fitted_rate(dofs, errors, last: int = FIT_LEVELS) -> float:
    """``-slope`` of the least-squares line through ``(log N, log error)``, last levels."""
    x, y = np.log(np.asarray(dofs[-last:], float)), np.log(np.asarray(errors[-last:], float))
    return float(-np.polyfit(x, y, 1)[0])


def solve_at_level(scheme: str, level: int, mesh: TriMesh | None = None) -> tuple[int, float, float]:
    """:func:`solve_errors` on level ``level`` of ``scheme`` from :func:`initial_mesh` (or
    ``mesh``): one level past a study's cap, to see where its fitted rate goes."""
    current = mesh or initial_mesh()
    for _ in range(level):
        current = refine_once(current, TRI_SCHEMES[scheme]).mesh
    return solve_errors(current)


@dataclass(frozen=True)
class FemResult:
    """Per scheme: dofs, L2 and H1 errors and mean eta per level (level 1 first), rates."""

    initial_triangles: int
    schemes: dict[str, dict] = field(default_factory=dict)

    def as_dict(self) -> dict:
        """``{"problem", "initial_triangles", "fit_levels", "schemes": {...}}``."""
        return {"problem": PROBLEM, "initial_triangles": self.initial_triangles,
                "fit_levels": FIT_LEVELS, "schemes": self.schemes}  # fmt: skip

    def error_at(self, scheme: str, norm: str, dofs: float) -> float:
        """The fitted error ``C N^-rate`` of ``scheme`` at ``dofs`` (``norm``: l2 or h1)."""
        s = self.schemes[scheme]
        n, e = np.log(s["dofs"][-FIT_LEVELS:]), np.log(s[norm][-FIT_LEVELS:])
        slope, icpt = np.polyfit(n, e, 1)
        return float(np.exp(icpt + slope * np.log(dofs)))

    def dofs_for(self, scheme: str, norm: str, error: float) -> float:
        """Degrees of freedom at which the fitted error of ``scheme`` equals ``error``."""
        s = self.schemes[scheme]
        n, e = np.log(s["dofs"][-FIT_LEVELS:]), np.log(s[norm][-FIT_LEVELS:])
        slope, icpt = np.polyfit(n, e, 1)
        return float(np.exp((np.log(error) - icpt) / slope))


def fem_study(
    schemes: tuple[str, ...] = CONFORMING,
    max_dofs: int = DEFAULT_MAX_DOFS,
    mesh: TriMesh | None = None,
) -> FemResult:
    """Refine :func:`initial_mesh` (or ``mesh``) by each scheme while a level has at most
    ``max_dofs`` vertices (predicted from the triangle count before refining) and at
    least :data:`FIT_LEVELS` levels are computed; solve and measure on every level."""
    mesh = mesh or initial_mesh()
    out: dict[str, dict] = {}
    for name in schemes:
        s = TRI_SCHEMES[name]
        current, rows, etas = mesh, list[tuple[int, float, float]](), list[float]()
        while True:
            # a level has about n_triangles / 2 vertices; 'max_children' bounds its growth
            if len(rows) >= FIT_LEVELS and current.n_triangles * s.max_children / 2 > max_dofs:
                break
            current = refine_once(current, s).mesh
            rows.append(solve_errors(current))
            etas.append(float(eta(current.xyz).mean()))
        dofs, l2, h1 = (list(x) for x in zip(*rows, strict=True))
        out[name] = {"dofs": dofs, "l2": l2, "h1": h1, "mean_eta": etas,
                     "l2_rate": fitted_rate(dofs, l2),
                     "h1_rate": fitted_rate(dofs, h1)}  # fmt: skip
    return FemResult(mesh.n_triangles, out)
