"""Adaptive P1 finite elements on the Fichera corner with tripart.AdaptiveMesh and scikit-fem.

    python examples/fichera.py --rounds 14 [--family 8t-le] [-o fichera-out]

The domain is the cube (-1, 1)^3 without the octant (0, 1)^3, meshed by Kuhn cubes
(six tetrahedra each). Each round solves -laplace(u) = 1, u = 0 on the boundary, with
P1 elements of scikit-fem (``MeshTet``), estimates the error by the residual estimator

    eta_T^2 = h_T^2 |T| + sum over the interior faces F of T of (1/2) h_F |[du_h/dn]|^2 |F|

(the jumps of the normal derivative across the faces, with scikit-fem's
InteriorFacetBasis), marks the tetrahedra that carry theta = 0.5 of the squared total
(Doerfler marking, --theta) and refines them: with ``tripart.AdaptiveMesh`` (the
longest-edge bisection forest, or with --family 8t-le 8T-LE with its skeleton closure;
the mesh goes to scikit-fem by tripart.io.to_skfem) and
with scikit-fem's own ``MeshTet.refined(marked)``. Printed per round: the degrees of
freedom N, the estimate eta, the smallest dihedral angle and the smallest mean ratio
eta (tripart.quality) of the mesh; at the end the fitted rate of eta against N (the
optimal rate of P1 is N^-1/3). With -o, the table is written to fichera-rounds.csv.
"""

from __future__ import annotations

import argparse
import csv
from itertools import permutations
from pathlib import Path

import numpy as np

from tripart import AdaptiveMesh, TetMesh
from tripart.quality import tet_eta, tet_min_dihedral

METHODS = ("tripart", "scikit-fem")


def fichera_mesh(n: int = 2) -> TetMesh:
    """Kuhn mesh of (-1, 1)^3 without (0, 1)^3: cubes of side 1/n, six tetrahedra each."""
    k = 2 * n
    g = np.stack(np.meshgrid(*[np.arange(k + 1)] * 3, indexing="ij"), -1).reshape(-1, 3)
    idx = lambda c: (c[..., 0] * (k + 1) + c[..., 1]) * (k + 1) + c[..., 2]
    corners = np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3)
    corners = corners[~(corners >= n).all(axis=1)]  # drop the cubes of the missing octant
    tets = []
    for perm in permutations(range(3)):
        v = [corners]
        for axis in perm:
            v.append(v[-1] + np.eye(3, dtype=int)[axis])
        tets.append(np.stack([idx(x) for x in v], axis=1))
    t = np.concatenate(tets)
    used, t = np.unique(t, return_inverse=True)
    pts = g[used] / n - 1.0
    t = t.reshape(-1, 4)
    d = pts[t[:, 1:]] - pts[t[:, :1]]
    neg = np.einsum("mi,mi->m", d[:, 0], np.cross(d[:, 1], d[:, 2])) < 0
    t[np.ix_(neg, [2, 3])] = t[np.ix_(neg, [3, 2])]
    return TetMesh(pts, t)


def solve(m):
    """P1 solution of -laplace(u) = 1, u = 0 on the boundary: (basis, u_h)."""
    from skfem import Basis, ElementTetP1, asm, condense, solve
    from skfem.models.poisson import laplace, unit_load

    basis = Basis(m, ElementTetP1())
    return basis, solve(*condense(asm(laplace, basis), asm(unit_load, basis),
                                  D=basis.get_dofs()))  # fmt: skip


def estimator(m, basis, uh: np.ndarray) -> np.ndarray:
    """The residual estimator eta_T (see the module docstring), one per tetrahedron."""
    from skfem import Functional, InteriorFacetBasis
    from skfem.helpers import dot, grad

    fb = [InteriorFacetBasis(m, basis.elem, side=i) for i in (0, 1)]
    w = {f"u{i}": fb[i].interpolate(uh) for i in (0, 1)}

    @Functional
    def jump(w):
        return w.h * dot(grad(w["u0"]) - grad(w["u1"]), w.n) ** 2

    per_facet = np.zeros(m.facets.shape[1])
    np.add.at(per_facet, fb[0].find, jump.elemental(fb[0], **w))
    x = m.p.T[m.t.T]
    d = x[:, 1:] - x[:, :1]
    vol = np.abs(np.einsum("mi,mi->m", d[:, 0], np.cross(d[:, 1], d[:, 2]))) / 6
    h = np.cbrt(vol)
    return np.sqrt(h**2 * vol + 0.5 * per_facet[m.t2f].sum(axis=0))


def doerfler(eta: np.ndarray, theta: float) -> np.ndarray:
    """The fewest tetrahedra whose squared indicators carry ``theta`` of the total."""
    order = np.argsort(-(eta**2), kind="stable")
    cum = np.cumsum(eta[order] ** 2)
    return order[: int(np.searchsorted(cum, theta * cum[-1])) + 1]


def step(m, theta: float) -> tuple[dict, np.ndarray]:
    """Solve, estimate and mark on the scikit-fem mesh ``m``: the round's row and marks."""
    basis, uh = solve(m)
    eta = estimator(m, basis, uh)
    x = m.p.T[m.t.T]
    row = {
        "dofs": basis.N,
        "tets": m.t.shape[1],
        "eta": float(np.sqrt((eta**2).sum())),
        "min_dihedral": float(tet_min_dihedral(x).min()),
        "min_eta": float(tet_eta(x).min()),
    }
    return row, doerfler(eta, theta)


def adaptive_loop(rounds: int, theta: float = 0.5, n: int = 1,
                  family: str = "bisect") -> dict[str, list[dict]]:  # fmt: skip
    """The loop with tripart.AdaptiveMesh (``family``) and with MeshTet.refined(marked)."""
    from tripart.io import to_skfem

    table: dict[str, list[dict]] = {}
    h, rows = AdaptiveMesh(fichera_mesh(n), family=family), []
    for k in range(rounds + 1):
        row, marked = step(to_skfem(h.mesh), theta)
        rows.append({"round": k, **row})
        if k < rounds:
            h.refine(marked)
    table["tripart"] = rows
    m, rows = to_skfem(fichera_mesh(n)), []
    for k in range(rounds + 1):
        row, marked = step(m, theta)
        rows.append({"round": k, **row})
        if k < rounds:
            m = m.refined(marked)
    table["scikit-fem"] = rows
    return table


def fitted_rate(rows: list[dict], last: int = 5) -> float:
    """Slope of log eta against log N over the last rounds (the optimal P1 rate: -1/3)."""
    n = np.log([r["dofs"] for r in rows[-last:]])
    e = np.log([r["eta"] for r in rows[-last:]])
    return float(np.polyfit(n, e, 1)[0])


def main(argv: list[str] | None = None) -> dict[str, list[dict]]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=14)
    ap.add_argument("--theta", type=float, default=0.5)
    ap.add_argument("-n", type=int, default=1, help="cubes per unit length of the start mesh")
    ap.add_argument("--family", default="bisect", choices=["bisect", "8t-le"],
                    help="AdaptiveMesh family: LE bisection or 8T-LE with its closure")
    ap.add_argument("-o", "--out", type=Path, help="directory for fichera-rounds.csv")
    a = ap.parse_args(argv)
    table = adaptive_loop(a.rounds, a.theta, a.n, a.family)
    for method, rows in table.items():
        print(f"{method}: round, dofs, tets, eta, min dihedral (deg), min eta")
        for r in rows:
            print(f"  {r['round']:3d} {r['dofs']:7d} {r['tets']:8d} {r['eta']:.4e} "
                  f"{r['min_dihedral']:7.3f} {r['min_eta']:.4f}")  # fmt: skip
        print(f"  fitted rate of eta vs N (last 5 rounds): {fitted_rate(rows):.3f}")
    if a.out is not None:
        a.out.mkdir(parents=True, exist_ok=True)
        with open(a.out / "fichera-rounds.csv", "w", newline="") as fh:
            keys = ["method", *table["tripart"][0]]
            wr = csv.DictWriter(fh, keys)
            wr.writeheader()
            for method, rows in table.items():
                wr.writerows({"method": method, **r} for r in rows)
    return table


if __name__ == "__main__":
    main()
