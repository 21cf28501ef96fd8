"""Regions of the half-diagram (:doc:`/design/shapes`): where 4T-LE's ``t1`` beats 7T-LE's ``tn1``.

``R_R`` is the part of ``H`` where ``t1 = N4(t)`` has the larger minimum angle,
``R_N`` where ``tn1 = N7(t)`` has. Both classifications here come from the
actual partitions (the maps of :mod:`.maps`); the closed forms are the
analytic answers they are tested against.

**Closed forms.** With ``u = 1 - a`` and ``F(u; r) = (u sqrt(r^2 - u^2) + r^2
asin(u / r)) / 2`` (an antiderivative of ``sqrt(r^2 - u^2)``):

* ``|H| = F(1; 1) - F(1/2; 1) = pi/6 - sqrt(3)/8``;
* ``R_R = H ∩ {(a - 1)^2 + b^2 < 1/2}`` (the arc of the circle about ``(1, 0)``
  with radius ``1/sqrt(2)``), ``|R_R| = F(r; r) - F(1/2; r) = pi/16 - 1/8``
  with ``r = 1/sqrt(2)``.

**tn1's smallest angle.** ``tn1 = P1 P2 R1`` has sides ``P1P2 = |AB|/3``,
``P2R1 = 2|BC|/3`` and ``R1P1 = 2|MC|/3``: it is ``M B C`` scaled by ``2/3``,
with ``P1 ~ M``, ``P2 ~ B``, ``R1 ~ C``. The smallest angle is opposite the
shortest side, so it sits at ``P1`` where ``|BC| < min(1/2, |MC|)`` (``a < 1/4``,
``a^2 + b^2 < 1/4``), at ``P2`` where ``|MC|`` is shortest (``a > 1/4`` and the
triangle is obtuse, ``(a - 1/2)^2 + b^2 < 1/4``), and at ``R1`` elsewhere. The
three boundaries meet at ``(1/4, sqrt(3)/4)``. Areas: ``P2``: ``F(1/4; 1/2) =
sqrt(3)/32 + pi/48``; ``P1``: ``∫_0^{1/8} sqrt(2a - a^2) da + F(1/4; 1/2) -
F(1/8; 1/2)`` (``H``'s own arc is the lower bound for ``a < 1/8``); ``R1``: the rest.

**Hybrid rule** (:doc:`/design/partitions`, the ``hybrid-paper`` scheme's selector): 4T-LE in
``R_R`` (area ``pi/16 - 1/8``), 7T-LE on the rest of the obtuse quarter disc
(area ``pi/16 - (pi/16 - 1/8) = 1/8``), a self-similar partition elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.geometry import angles, squared_edge_lengths
from ...partitions import TRI_SCHEMES
from .apex import B_MAX, HALF_DIAGRAM_AREA, canonical_triangle, in_half_diagram, min_angle
from .maps import N4, N7

#: radius of the circle about (1, 0) that bounds R_R
RR_RADIUS = 1.0 / np.sqrt(2.0)
#: exact area of R_R
RR_AREA = np.pi / 16 - 1 / 8
#: the names of tn1's vertices in the 7T-LE table, in the child's order
TN1_VERTICES: tuple[str, ...] = tuple(N7.child.split())
#: hybrid zones in the order of the ``hybrid-paper`` selector's tables
HYBRID_ZONES = ("4t-le", "7t-le", "self-similar")


def _F(u: float, r: float) -> float:
    """Antiderivative of ``sqrt(r^2 - u^2)``."""
    return 0.5 * (u * np.sqrt(max(r * r - u * u, 0.0)) + r * r * np.arcsin(min(u / r, 1.0)))


def exact_areas() -> dict[str, float]:
    """Closed-form areas of the regions of the half-diagram ``H``.

    The closed forms are derived in the module :mod:`tripart.analysis.shapes.regions` and on
    :doc:`/design/shapes`.

    Returns
    -------
    dict of str to float
        ``H``, ``R_R``, ``R_N``, the tn1 smallest-angle zones (``zone:P1``, ``zone:P2``,
        ``zone:R1``) and the hybrid zones (``hybrid:4t-le``, ``hybrid:7t-le``,
        ``hybrid:self-similar``).

    Examples
    --------
    >>> import numpy as np
    >>> from tripart.shapes import exact_areas
    >>> bool(np.isclose(exact_areas()["R_R"], np.pi / 16 - 1 / 8))
    True
    """
    h = HALF_DIAGRAM_AREA
    p2 = _F(0.25, 0.5)
    # int_0^{1/8} sqrt(2a - a^2) da = int_{7/8}^{1} sqrt(1 - u^2) du
    p1 = (_F(1.0, 1.0) - _F(7 / 8, 1.0)) + (_F(0.25, 0.5) - _F(0.125, 0.5))
    return {
        "H": h,
        "R_R": RR_AREA,
        "R_N": h - RR_AREA,
        "zone:P1": p1,
        "zone:P2": p2,
        "zone:R1": h - p1 - p2,
        "hybrid:4t-le": RR_AREA,
        "hybrid:7t-le": 1 / 8,
        "hybrid:self-similar": h - np.pi / 16,
    }


def rr_mask(ab: np.ndarray) -> np.ndarray:
    """Where ``t1 = N4(t)`` has a larger minimum angle than ``tn1 = N7(t)`` (``R_R``).

    Parameters
    ----------
    ab : array_like, shape ``(..., 2)``
        Apexes in ``H``.

    Returns
    -------
    numpy.ndarray of bool, shape ``(...)``
        True in ``R_R``.

    Examples
    --------
    >>> from tripart.shapes import rr_mask
    >>> rr_mask([[0.45, 0.1], [0.3, 0.4]]).tolist()
    [True, False]
    """
    return min_angle(N4(ab)) > min_angle(N7(ab))


def tn1_smallest_vertex(ab: np.ndarray) -> np.ndarray:
    """Index into :data:`TN1_VERTICES` of the vertex of ``tn1`` with the smallest angle.

    Computed on the actual child ``P1 P2 R1`` of 7T-LE (vertex order of the table).
    """
    kids = N7.child_triangles(np.asarray(ab, dtype=float))
    return np.argmin(angles(kids), axis=-1)


def hybrid_zone(ab: np.ndarray) -> np.ndarray:
    """Index into :data:`HYBRID_ZONES` chosen by the ``hybrid-paper`` scheme's selector."""
    abc = canonical_triangle(np.asarray(ab, dtype=float)).reshape(-1, 3, 2)
    zone = TRI_SCHEMES["hybrid-paper"].select(squared_edge_lengths(abc))
    return zone.reshape(np.shape(ab)[:-1])


@dataclass(frozen=True, eq=False)
class Regions:
    """Exact areas and Monte-Carlo estimates from ``samples`` uniform points of H's box.

    Made by :func:`regions`; the keys of the dictionaries are those of :func:`exact_areas`.

    Parameters
    ----------
    samples : int
        Number of sample points.
    seed : int
        Seed of the generator.
    exact : dict of str to float
        The closed-form areas.
    mc : dict of str to float
        The Monte-Carlo estimates of the areas.
    se : dict of str to float
        Their standard errors.

    Examples
    --------
    >>> from tripart.shapes import regions
    >>> r = regions(samples=1000)
    >>> r.samples, sorted(r.exact) == sorted(r.mc) == sorted(r.se)
    (1000, True)
    """

    samples: int
    seed: int
    exact: dict[str, float]
    mc: dict[str, float]
    se: dict[str, float]

    def as_dict(self) -> dict:
        """The JSON form (keys as in the ``tripart regions`` command).

        Returns
        -------
        dict
            Areas and shares of ``H``, ``R_R``, the tn1 zones and the hybrid zones, exact
            and estimated, with ``samples`` and ``seed``.
        """
        h = self.exact["H"]

        def shares(prefix: str, names: tuple[str, ...], table: dict[str, float]) -> dict:
            return {n: table[f"{prefix}:{n}"] / h for n in names}

        return {
            "half_diagram_area": h,
            "rr_area_exact": self.exact["R_R"],
            "rr_area_mc": self.mc["R_R"],
            "rr_area_mc_se": self.se["R_R"],
            "rr_fraction": self.exact["R_R"] / h,
            "rr_fraction_mc": self.mc["R_R"] / self.mc["H"],
            "tn1_smallest_angle_share": {
                n: self.mc[f"zone:{n}"] / self.mc["H"] for n in TN1_VERTICES
            },
            "tn1_smallest_angle_share_exact": shares("zone", TN1_VERTICES, self.exact),
            "hybrid_zone_share": shares("hybrid", HYBRID_ZONES, self.exact),
            "samples": self.samples,
            "seed": self.seed,
        }


def regions(samples: int = 200_000, seed: int = 0, chunk: int = 1 << 18) -> Regions:
    """Exact areas and Monte-Carlo estimates of the regions of H.

    ``samples`` points uniform in the box ``[0, 1/2] x [0, B_MAX]`` (seeded); an area is ``box
    area x fraction of samples``, its standard error ``box area x sqrt(p (1 - p) / samples)``.

    Parameters
    ----------
    samples : int, default 200000
        Sample points, ``>= 1``.
    seed : int, default 0
        Seed of ``numpy.random.default_rng``.
    chunk : int, default 262144
        Samples at a time, which bounds the memory.

    Returns
    -------
    Regions
        The exact areas, the estimates and their standard errors.

    Raises
    ------
    ValueError
        If ``samples`` is not a positive integer.

    Examples
    --------
    >>> from tripart.shapes import regions
    >>> r = regions(samples=10_000, seed=0)
    >>> bool(abs(r.mc["R_R"] - r.exact["R_R"]) < 4 * r.se["R_R"])
    True
    """
    if int(samples) != samples or samples < 1:
        raise ValueError(f"samples must be a positive integer, got {samples!r}")
    rng = np.random.default_rng(seed)
    box = 0.5 * B_MAX
    names = ["H", "R_R", "R_N"] + [f"zone:{n}" for n in TN1_VERTICES]
    names += [f"hybrid:{z}" for z in HYBRID_ZONES]
    counts = dict.fromkeys(names, 0)
    left = int(samples)
    while left:  # loop over chunks of samples
        m = min(left, chunk)
        left -= m
        p = rng.random((m, 2)) * [0.5, B_MAX]
        p = p[in_half_diagram(p) & (p[:, 1] > 0)]
        rr = rr_mask(p)
        counts["H"] += len(p)
        counts["R_R"] += int(rr.sum())
        counts["R_N"] += int((~rr).sum())
        zone = np.bincount(tn1_smallest_vertex(p), minlength=3)
        hyb = np.bincount(hybrid_zone(p), minlength=3)
        for i, n in enumerate(TN1_VERTICES):
            counts[f"zone:{n}"] += int(zone[i])
        for i, z in enumerate(HYBRID_ZONES):
            counts[f"hybrid:{z}"] += int(hyb[i])
    frac = {k: v / samples for k, v in counts.items()}
    mc = {k: box * f for k, f in frac.items()}
    se = {k: box * np.sqrt(f * (1 - f) / samples) for k, f in frac.items()}
    return Regions(int(samples), int(seed), exact_areas(), mc, se)
