"""The smallest angle an :class:`~tripart.AdaptiveMesh` can ever have (:doc:`/design/local`).

Under the red-green rule every leaf is a regular descendant of an input
triangle ``t`` (its shape is a class of ``closure(t, "7t-le")``, or of
``"4t-le"`` for bisection), or a child of a partial pattern applied once to
such a descendant. So, for the input mesh, the bound is::

    min over classes c of closure(classes of the input, regular scheme) of
        min(smallest angle of c,
            smallest angle of the children of each partial pattern applied to c)

The closure is taken for all input classes at once (generation by
generation, as :func:`tripart.analysis.shapes.closure` does for one class, with the same
class tolerance). Ties in the longest edge change which edge a pattern splits
only on a triangle symmetric under swapping those edges, so they cannot change
the children's angles.

What it holds for: the leaves as the tables make them in exact arithmetic from the
input's points, up to the class tolerance (classes whose apexes agree within ``atol``
are one; ``atol`` is ``ATOL``, or ``REL`` times the flattest apex height when that is
smaller, so merging moves an angle by a few ``1e-7`` degrees at most, or by about
``REL`` of itself on flat classes). A nearly flat input triangle's class is computed
from its points in rational arithmetic, where floating point would lose it. The mesh
an :class:`~tripart.AdaptiveMesh` returns has its new points rounded: each split puts
a point within ``4 u X`` of the exact one on its edge (``u = 2**-53``, ``X`` the
largest coordinate), so a point of a level-``L`` leaf is within ``delta = 4 L u X``
and an angle of a leaf whose shortest edge is ``h`` within ``4 delta / h`` radians of
the exact leaf's. That is nothing near the origin, but on random meshes ``1e-8``
wide at ``1e4`` refined five levels the rounded leaves went 0.1 to 0.5 degrees below
the bound (in 5 of 6, measured 2026-12-20) while the exact ones stay above it
(``tests/test_adaptive_reliability.py`` checks both statements).

The work is bounded. Nearly flat input has a large closure (under 7T-LE, measured
2026-12-20: 400 to 700 classes for an apex height of ``1e-4``, 700 to 1,500 for
``1e-5``, 1,100 to 3,000 for ``1e-6`` at ``a`` = 0.1, 0.3, 0.45, but 18,336 at
``a = 0.2117``, and more than 20,000 there for ``1e-7``), so when the closure passes
``cap`` classes (default :data:`CAP`; on the flattest case, 0.8 to 2.1 s of CPU and a
40 to 48 MB peak in two runs) no bound is certified and a one-line ``ValueError``
says so; so does a class too flat (apex height under about ``1e-9``) for ``FLOOR``.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from .forest import FAMILIES
from ...core.geometry import angles
from ...core.mesh import TriMesh
from ...partitions import get_scheme
from ...analysis.shapes import ATOL, apex, closure, triangle

#: classes the closure may reach before the bound is refused (the work it may take)
CAP = 100_000

#: relative class tolerance on flat classes (of the flattest apex height), and the
#: smallest tolerance: the classes' apexes are computed to about ``1e-16`` a step
REL = 1e-4
FLOOR = 1e-13

#: input triangles with an apex height ``b`` below this have their class computed in
#: rational arithmetic (in floating point, ``b`` loses about ``1e-16 / b`` of itself)
EXACT_BELOW = 1e-3


def class_closure(apexes: np.ndarray, scheme: str, cap: int = CAP,
                  atol: float = ATOL) -> np.ndarray:  # fmt: skip
    """All classes ``(k, 2)`` among the descendants, under ``scheme``, of classes ``apexes``
    (within ``atol``); ``ValueError`` when there are more than ``cap``."""
    found = closure(apexes, scheme, atol, cap)
    if not found.complete:
        b = float(np.min(np.asarray(apexes)[:, 1]))
        raise ValueError(
            f"no angle bound can be certified: the class closure under {scheme} passed "
            f"{cap} classes (the flattest input class has apex height {b:.3g}; nearly flat "
            "input has a closure too large to compute)"
        )
    return found.apexes


def class_tolerance(b: float) -> float:
    """The class tolerance for classes whose flattest apex height is ``b``: :data:`ATOL`,
    or ``REL * b`` below it, so that merging classes moves no angle by more than about
    ``REL`` of itself; ``ValueError`` below :data:`FLOOR`."""
    atol = min(ATOL, REL * b)
    if not atol >= FLOOR:
        raise ValueError(
            f"no angle bound can be certified: a class has apex height {b:.3g}, too flat "
            "for its descendants' classes to be told apart in floating point"
        )
    return atol


def exact_apex(xyz: np.ndarray) -> np.ndarray:
    """The class apexes ``(m, 2)`` of triangles ``xyz (m, 3, d)`` (:func:`apex`),
    computed in rational arithmetic from the floats and rounded once."""
    out = np.empty((len(xyz), 2))
    for i, t in enumerate(np.asarray(xyz, dtype=float).tolist()):
        p = [[Fraction(x) for x in v] for v in t]
        u = [p[1][k] - p[0][k] for k in range(len(p[0]))]
        v = [p[2][k] - p[0][k] for k in range(len(p[0]))]
        w = [p[2][k] - p[1][k] for k in range(len(p[0]))]
        sq = sorted(sum(x * x for x in e) for e in (u, v, w))
        r3, r2, r1 = sq
        if len(u) == 2:
            cross2 = (u[0] * v[1] - u[1] * v[0]) ** 2
        else:
            cross2 = sum(((u[(k + 1) % 3] * v[(k + 2) % 3] - u[(k + 2) % 3] * v[(k + 1) % 3]) ** 2
                          for k in range(3)), Fraction(0))  # fmt: skip
        out[i, 0] = float((r1 + r3 - r2) / (2 * r1))
        out[i, 1] = np.sqrt(float(cross2 / (r1 * r1)))  # b^2 exact, one rounding, sqrt
    return out


def input_apexes(mesh: TriMesh) -> np.ndarray:
    """The classes of the input triangles: :func:`apex`, and :func:`exact_apex` for
    those flatter than :data:`EXACT_BELOW`."""
    ab = apex(mesh.xyz)
    flat = np.flatnonzero(~(ab[:, 1] >= EXACT_BELOW))
    if flat.size:
        ab[flat] = exact_apex(mesh.xyz[flat])
    return ab


def bound_table(apexes: np.ndarray, family: str, cap: int = CAP) -> dict[str, float]:
    """Smallest angle (degrees) of the closure classes, and of each partial pattern's children."""
    names = FAMILIES[family][1]
    atol = class_tolerance(float(np.min(apexes[:, 1])))
    while True:  # a closure flatter than its input is taken again, more finely
        classes = class_closure(apexes, names[0b111], cap, atol)
        finer = class_tolerance(float(classes[:, 1].min()))
        if finer >= atol:
            break
        atol = finer
    tri = triangle(classes)
    out = {names[0b111]: float(angles(tri).min())}
    for code, name in names.items():
        if code != 0b111:
            kids, _ = get_scheme(name, dim=2).apply(tri)
            out[name] = float(angles(kids).min())
    out["classes"] = float(len(classes))
    return out


def min_angle_bound(mesh: TriMesh, family: str, cap: int = CAP) -> float:
    """Degrees: the smallest angle any leaf of an adaptive ``mesh`` of ``family`` can have
    (in exact arithmetic, see above); ``ValueError`` when the closure passes ``cap``."""
    if int(cap) != cap or cap < 1:
        raise ValueError(f"cap must be a positive whole number, got {cap!r}")
    table = bound_table(input_apexes(mesh), family, int(cap))
    return min(v for k, v in table.items() if k != "classes")
