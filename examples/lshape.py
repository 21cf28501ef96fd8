"""Adaptive refinement of the L-shaped domain towards its re-entrant corner.

    python examples/lshape.py --rounds 6 -o lshape-out

The domain is (-1, 1)^2 without (0, 1) x (-1, 0); the harmonic function
u = r^(2/3) sin(2 theta / 3) vanishes on the two edges at the re-entrant corner
and its gradient is singular there. Each round estimates, on every triangle,
the error of the linear interpolant of u (sampled at the edge midpoints and the
centroid, scaled by sqrt(area) / h: an energy-norm estimate), marks the triangles that
carry half of the squared total (Doerfler marking, --theta), and refines them
with tripart.adaptive.refine_local, for the bisection and the trisection
family. Global refinement (4t-le, 7t-le) is shown for comparison.

If scikit-fem is installed (pip install tripart[fem]), each mesh also gets a
P1 finite element solution of -laplace(u) = 0 with u = exact on the boundary,
and its energy error |u - u_h|_H1 is plotted.

Writes into the output directory: lshape-meshes.png (final meshes, whole and
near the corner), lshape-error.png (error against number of points, log-log),
lshape-min-angle.png (minimum angle per round), lshape-rounds.csv, and with
scikit-fem lshape-energy.png.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from tripart import TriMesh, refine
from tripart.adaptive import refine_local
from tripart.geometry import squared_edge_lengths
from tripart.quality import summary

OUTPUTS = ("lshape-meshes.png", "lshape-error.png", "lshape-min-angle.png", "lshape-rounds.csv")
FEM_OUTPUTS = ("lshape-energy.png",)
FAMILIES = {"bisect": "4t-le", "trisect": "7t-le"}  # local family -> global scheme
COLORS = {"bisect": "tab:blue", "trisect": "tab:red"}
ALPHA = 2 / 3


def lshape_mesh(n: int = 4) -> TriMesh:
    """Structured mesh of the L-shape: squares of side 1/n, each cut by a diagonal."""
    g = np.linspace(-1.0, 1.0, 2 * n + 1)
    x, y = np.meshgrid(g, g, indexing="ij")
    k = 2 * n + 1
    idx = np.arange(k * k).reshape(k, k)
    lo = idx[:-1, :-1].ravel()
    cx, cy = (x[:-1, :-1].ravel() + 0.5 / n), (y[:-1, :-1].ravel() + 0.5 / n)
    keep = ~((cx > 0) & (cy < 0))  # drop the squares of the missing quadrant
    a, b, c, d = lo[keep], lo[keep] + k, lo[keep] + k + 1, lo[keep] + 1
    tri = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    used, tri = np.unique(tri, return_inverse=True)
    pts = np.column_stack([x.ravel(), y.ravel()])[used]
    return TriMesh(pts, tri.reshape(-1, 3))


def exact(p: np.ndarray) -> np.ndarray:
    """u = r^(2/3) sin(2 theta / 3), theta in [0, 3 pi / 2] measured from the +x axis."""
    r = np.hypot(p[..., 0], p[..., 1])
    theta = np.mod(np.arctan2(p[..., 1], p[..., 0]), 2 * np.pi)
    return r**ALPHA * np.sin(ALPHA * theta)


def exact_gradient(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """grad u = (2/3) r^(-1/3) (sin(-theta / 3), cos(-theta / 3))."""
    r = np.hypot(x, y)
    theta = np.mod(np.arctan2(y, x), 2 * np.pi)
    s = ALPHA * r ** (ALPHA - 1)
    return s * np.sin((ALPHA - 1) * theta), s * np.cos((ALPHA - 1) * theta)


#: sample points (barycentric): the three edge midpoints and the centroid
_SAMPLES = np.array([[0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [1 / 3, 1 / 3, 1 / 3]])


def indicator(mesh: TriMesh) -> np.ndarray:
    """Energy-norm estimate of the P1 interpolation error on each triangle.

    ``sqrt(area) * max|u - I u| / h`` with the maximum over the sample points
    and ``h`` the longest edge: for smooth ``u`` both this and
    ``|u - I u|_H1(T)`` scale like ``h |D^2 u| sqrt(area)``.
    """
    xyz = mesh.xyz
    q = np.einsum("sk,mkd->msd", _SAMPLES, xyz)  # (m, 4, 2)
    interp = np.einsum("sk,mk->ms", _SAMPLES, exact(xyz))  # the interpolant is linear
    h = np.sqrt(squared_edge_lengths(xyz).max(axis=1))
    return np.sqrt(mesh.areas) / h * np.abs(exact(q) - interp).max(axis=1)


def doerfler(eta: np.ndarray, theta: float) -> np.ndarray:
    """The fewest triangles whose squared indicators carry ``theta`` of the total."""
    order = np.argsort(-(eta**2), kind="stable")
    cum = np.cumsum(eta[order] ** 2)
    n = int(np.searchsorted(cum, theta * cum[-1])) + 1
    return order[:n]


def energy_error(mesh: TriMesh) -> float:
    """|u - u_h|_H1 of the P1 solution of -laplace(u) = 0, u = exact on the boundary."""
    from skfem import Basis, ElementTriP1, Functional, MeshTri, asm, condense, solve
    from skfem.models.poisson import laplace

    m = MeshTri(mesh.points.T.copy(), mesh.triangles.T.copy())
    basis = Basis(m, ElementTriP1(), intorder=4)
    boundary = basis.get_dofs().all()
    uh = np.zeros(basis.N)
    uh[boundary] = exact(m.p[:, boundary].T)
    uh = solve(*condense(asm(laplace, basis), x=uh, D=boundary))

    @Functional
    def err2(w):
        ux, uy = exact_gradient(w.x[0], w.x[1])
        return (ux - w["uh"].grad[0]) ** 2 + (uy - w["uh"].grad[1]) ** 2

    return float(np.sqrt(err2.assemble(basis, uh=basis.interpolate(uh))))


def measure(mesh: TriMesh, fem: bool) -> dict:
    eta = indicator(mesh)
    row = {
        "points": mesh.n_points,
        "triangles": mesh.n_triangles,
        "error_h1": float(np.sqrt((eta**2).sum())),
        "min_angle": summary(mesh).min_angle,
    }
    if fem:
        row["energy"] = energy_error(mesh)
    return row


def run(rounds: int, theta: float, n: int, fem: bool) -> tuple[dict, dict, dict]:
    """Adaptive rounds per family, global levels for comparison, final meshes."""
    start = lshape_mesh(n)
    adaptive, uniform, meshes = {}, {}, {}
    for family, scheme in FAMILIES.items():
        mesh, rows = start, []
        for k in range(rounds + 1):
            rows.append({"round": k, **measure(mesh, fem)})
            if k < rounds:
                r = refine_local(mesh, doerfler(indicator(mesh), theta), family)
                rows[-1].update(marked=r.stats.n_marked, closure=r.stats.n_closure)
                mesh = r.mesh
        adaptive[family], meshes[family] = rows, mesh
        budget = max(rows[-1]["points"], 4 * start.n_points)
        rows = [{"round": 0, **measure(start, fem)}]
        while rows[-1]["points"] <= budget:  # global levels until past the adaptive size
            mesh = refine(start, scheme, levels=len(rows)).mesh
            rows.append({"round": len(rows), **measure(mesh, fem)})
        uniform[family] = rows
    return adaptive, uniform, meshes


def _loglog(ax, adaptive: dict, uniform: dict, key: str, slope: float, ylabel: str):
    for family, rows in adaptive.items():
        c = COLORS[family]
        n, e = [r["points"] for r in rows], [r[key] for r in rows]
        ax.loglog(n, e, "o-", color=c, label=f"local, {family}")
        u = uniform[family]
        ax.loglog([r["points"] for r in u], [r[key] for r in u], "s--", color=c, alpha=0.6,
                  label=f"global {FAMILIES[family]}")  # fmt: skip
    n0 = adaptive["bisect"][0]["points"]
    n1 = max(r["points"] for rows in adaptive.values() for r in rows)
    e0 = adaptive["bisect"][0][key]
    ax.loglog([n0, n1], [e0 * 0.5, e0 * 0.5 * (n1 / n0) ** slope], "k:", label=f"N^{slope:g}")
    ax.set_xlabel("number of points N")
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=9)


def plot(adaptive: dict, uniform: dict, meshes: dict, out: Path, fem: bool) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 10), constrained_layout=True)
    for col, (family, mesh) in enumerate(meshes.items()):
        for row, half in enumerate((1.05, 0.06)):
            ax = axes[row, col]
            p, t = mesh.points, mesh.triangles
            ax.triplot(p[:, 0], p[:, 1], t, color=COLORS[family], lw=0.4 if row == 0 else 0.6)
            ax.set_xlim(-half, half)
            ax.set_ylim(-half, half)
            ax.set_aspect("equal")
            where = "whole domain" if row == 0 else f"zoom: |x|, |y| < {half:g}"
            ax.set_title(f"{family}: {mesh.n_triangles} triangles, {mesh.n_points} points\n{where}")
    fig.savefig(out / "lshape-meshes.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.5, 5), constrained_layout=True)
    _loglog(ax, adaptive, uniform, "error_h1", -0.5, "interpolation error estimate (H1 seminorm)")
    ax.set_title("u = r^(2/3) sin(2θ/3) on the L-shape")
    fig.savefig(out / "lshape-error.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
    for family, rows in adaptive.items():
        ax.plot([r["round"] for r in rows], [r["min_angle"] for r in rows], "o-",
                color=COLORS[family], label=family)  # fmt: skip
    ax.set_xlabel("round")
    ax.set_ylabel("minimum angle (degrees)")
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend()
    ax.set_title("minimum angle of the locally refined meshes")
    fig.savefig(out / "lshape-min-angle.png", dpi=130)
    plt.close(fig)

    if fem:
        fig, ax = plt.subplots(figsize=(6.5, 5), constrained_layout=True)
        _loglog(ax, adaptive, uniform, "energy", -0.5, "energy error |u - u_h|_H1")
        ax.set_title("P1 finite elements (scikit-fem), -Δu = 0, u = g on the boundary")
        fig.savefig(out / "lshape-energy.png", dpi=130)
        plt.close(fig)


def write_csv(adaptive: dict, uniform: dict, path: Path) -> None:
    rows = [
        {"refinement": f"{kind} {family}", **r}
        for kind, table in (("local", adaptive), ("global", uniform))
        for family, rs in table.items()
        for r in rs
    ]
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=6, help="adaptive rounds (default 6)")
    ap.add_argument("-o", "--output", default="lshape-out", help="output directory")
    ap.add_argument("--theta", type=float, default=0.5, help="Doerfler fraction (default 0.5)")
    ap.add_argument("--n", type=int, default=4, help="initial squares per unit length")
    ap.add_argument("--no-fem", action="store_true", help="skip the scikit-fem solves")
    args = ap.parse_args(argv)
    try:
        import skfem  # noqa: F401

        fem = not args.no_fem
    except ImportError:
        fem = False
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    adaptive, uniform, meshes = run(args.rounds, args.theta, args.n, fem)
    plot(adaptive, uniform, meshes, out, fem)
    write_csv(adaptive, uniform, out / "lshape-rounds.csv")
    for family, rows in adaptive.items():
        last = rows[-1]
        extra = f", energy error {last['energy']:.3e}" if fem else ""
        print(
            f"{family}: {last['points']} points, {last['triangles']} triangles, "
            f"interpolation error (H1 estimate) {last['error_h1']:.3e}{extra}, "
            f"min angle {last['min_angle']:.1f} deg"
        )
    print(f"plots in {out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
