"""Class closure (:doc:`/design/shapes`): every similarity class among all descendants of ``t0``.

Generation by generation, the triangles of the newest classes are partitioned
with the scheme's own :meth:`Scheme.apply` (all children, not only the new
ones), the children's apexes are grouped into classes within ``atol`` and
compared with the classes already known; the new ones form the next
generation. For 4T-LE and 7T-LE this ends; for other schemes it may not, so
the number of classes is capped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...partitions import Scheme, get_scheme
from .apex import apex, apex_angles, check_apexes, triangle
from .classes import ATOL, find_classes, unique_classes


@dataclass(frozen=True, eq=False)
class Closure:
    """The classes found by :func:`closure`, in order of discovery.

    See :doc:`/design/shapes`.

    Parameters
    ----------
    scheme : str
        The scheme's name.
    apexes : numpy.ndarray, shape ``(k, 2)``
        The classes, in order of discovery.
    generation : numpy.ndarray of int64, shape ``(k,)``
        The number of partition levels after which each class first appears (``t0`` is
        generation 0).
    complete : bool
        False when the cap stopped the search before the closure was exhausted.
    cap : int
        The most classes searched for.
    atol : float
        The tolerance classes were compared with.

    Examples
    --------
    >>> from tripart.shapes import closure
    >>> c = closure([0.3, 0.4], "7t-le")
    >>> c.size, c.complete, c.apexes.shape, c.angles_deg.shape
    (4, True, (4, 2), (4, 3))
    """

    scheme: str
    apexes: np.ndarray
    generation: np.ndarray
    complete: bool
    cap: int
    atol: float

    @property
    def size(self) -> int:
        """Number of classes ``k``."""
        return len(self.apexes)

    @property
    def angles_deg(self) -> np.ndarray:
        """``(gamma, beta, alpha)`` in degrees of every class, ``(k, 3)``."""
        return apex_angles(self.apexes)

    def as_dict(self) -> dict:
        """The JSON form of the closure.

        Returns
        -------
        dict
            ``scheme``, ``size``, ``complete``, ``cap`` and ``classes``: the
            ``generation``, ``apex`` and ``angles`` (degrees) of each class.
        """
        return {
            "scheme": self.scheme,
            "size": self.size,
            "complete": bool(self.complete),
            "cap": int(self.cap),
            "classes": [
                {
                    "generation": int(g),
                    "apex": [float(x) for x in p],
                    "angles": [float(x) for x in a],
                }
                for g, p, a in zip(self.generation, self.apexes, self.angles_deg, strict=True)
            ],
        }


def closure(
    t0: np.ndarray,
    scheme: str | Scheme = "7t-le",
    atol: float = ATOL,
    cap: int = 10_000,
) -> Closure:
    """The class closure of the class with apex ``t0`` under ``scheme``.

    Generation by generation, the triangles of the newest classes are partitioned with the
    scheme's own :meth:`Scheme.apply` (all children, not only the new ones), the children's
    apexes are grouped into classes within ``atol`` and compared with the classes already
    known; the new ones form the next generation. Stops when a generation brings no new class
    (``complete``), or when more than ``cap`` classes are known (not ``complete``; the first
    ``cap`` classes are returned). For 4T-LE and 7T-LE this ends; for other schemes it may not.

    Parameters
    ----------
    t0 : array_like, shape ``(2,)`` or ``(k, 2)``
        An apex, standing for the triangle ``(0, 0), (1, 0), t0`` as in :func:`chain`; or
        several apexes, whose closure is taken together (every distinct one is generation
        0).
    scheme : str or Scheme, default ``"7t-le"``
        A scheme of the registry.
    atol : float, default ``ATOL``
        Classes closer than this in each coordinate are equal.
    cap : int, default 10000
        The most classes, ``>= 1``.

    Returns
    -------
    Closure
        The classes and their generations.

    Raises
    ------
    ValueError
        For an unknown scheme, ``cap < 1``, a bad ``atol``, or an apex that is not finite
        or has ``b <= 0``.

    Examples
    --------
    >>> from tripart.shapes import closure
    >>> c = closure([0.3, 0.4], "4t-le")
    >>> c.size, c.complete, c.generation.tolist()
    (2, True, [0, 1])
    """
    sch = get_scheme(scheme, dim=2)
    if int(cap) != cap or cap < 1:
        raise ValueError(f"cap must be a positive integer, got {cap!r}")
    known = apex(triangle(check_apexes(np.asarray(t0, dtype=float).reshape(-1, 2), "t0")))
    known = known[unique_classes(known, atol)[0]]
    gen = np.zeros(len(known), dtype=np.int64)
    frontier = known
    level = 0
    while len(frontier):
        level += 1
        children, _ = sch.apply(triangle(frontier))
        kids = apex(children)
        first, _ = unique_classes(kids, atol)
        kids = kids[first]
        new = kids[find_classes(known, kids, atol) < 0]
        known = np.concatenate([known, new])
        gen = np.concatenate([gen, np.full(len(new), level)])
        if len(known) > cap:
            return Closure(sch.name, known[:cap], gen[:cap], False, int(cap), atol)
        frontier = new
    return Closure(sch.name, known, gen, True, int(cap), atol)
