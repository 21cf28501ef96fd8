"""The new-triangle maps ``N4`` and ``N7`` (:doc:`/design/shapes`), read off the partition tables.

``N4(t)`` is the class of ``t1 = M Mbc C``, the new class of 4T-LE; ``N7(t)`` is
the class of ``tn1 = P1 P2 R1``, the new class of 7T-LE that is similar to the
half ``M B C`` of the longest-edge bisection. Neither is derived by hand: a
:class:`NewClassMap` builds the canonical triangles of the apexes, takes the
child named in :mod:`tripart.partitions` (located by its node names) with the
table's own barycentric weights, and computes the child's apex. Everything is
pure numpy on arrays of apexes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...partitions import TRI_SCHEMES, Scheme, Table
from .apex import apex_xy, canonical_triangle


def child_index(table: Table, names: str | tuple[str, ...]) -> int:
    """Index of the child of ``table`` with the node names ``names`` (``"M Mbc C"``).

    The match ignores rotation of the triple (orientation is kept).
    ``ValueError`` when no child matches.
    """
    want = tuple(names.split()) if isinstance(names, str) else tuple(names)
    kids = [tuple(table.names[k] for k in c) for c in table.children]
    for i, kid in enumerate(kids):
        if any(kid[r:] + kid[:r] == want for r in range(3)):
            return i
    raise ValueError(f"no child {' '.join(want)!r} in the table; children are {kids}")


@dataclass(frozen=True, eq=False)
class NewClassMap:
    """The map ``t -> class of one named child of one table``, on arrays of apexes.

    Calling the map on apexes ``(..., 2)`` gives the apexes ``(..., 2)`` of the new classes. It
    is read off the partition table (the child located by its node names, with the table's own
    barycentric weights), never derived by hand; see
    :doc:`/design/shapes`.

    Parameters
    ----------
    scheme : str
        The registry entry (``"4t-le"``, ``"7t-le"``).
    child : str
        The node names of the child that carries the new class (``"M Mbc C"``).
    table : int, default 0
        The table number in the scheme.
    description : str, default ``""``
        One line for humans.
    step_order : int, default 1
        How far the map moves a flat class with apex height ``b``: at least about ``b **
        step_order`` in the diagram (measured: ``>= 0.84 b^2`` for ``N4``, ``>= b`` for
        ``N7``, away from exact fixed points). Where that is below the class tolerance a
        chain can stop too early; :func:`chain` warns.

    Examples
    --------
    >>> from tripart.shapes import N7
    >>> N7([0.3, 0.4]).round(12).tolist(), N7([[0.3, 0.4]] * 5).shape
    ([0.4, 0.8], (5, 2))
    """

    scheme: str
    child: str
    table: int = 0
    description: str = ""
    step_order: int = 1

    @cached_property
    def _table(self) -> Table:
        return TRI_SCHEMES[self.scheme].tables[self.table]

    @cached_property
    def index(self) -> int:
        """Position of the child in the table."""
        return child_index(self._table, self.child)

    @cached_property
    def weights(self) -> np.ndarray:
        """Barycentric weights ``(3, 3)`` of the child's vertices on ``A, B, C`` (read-only)."""
        w = self._table.weights[self._table.children[self.index]]
        w.setflags(write=False)
        return w

    def child_triangles(self, ab: np.ndarray) -> np.ndarray:
        """The child of the canonical triangles of apexes ``ab``.

        Same coordinates as ``Table.apply(canonical_triangle(ab))[..., index, :, :]`` without
        building the other children.

        Parameters
        ----------
        ab : array_like, shape ``(..., 2)``
            Apexes.

        Returns
        -------
        numpy.ndarray, shape ``(..., 3, 2)``
            The child of each canonical triangle.

        Examples
        --------
        >>> from tripart.shapes import N4
        >>> N4.child_triangles([[0.3, 0.4]] * 5).shape
        (5, 3, 2)
        """
        abc = canonical_triangle(ab)
        return np.einsum("kj,...jd->...kd", self.weights, abc)

    def map_ab(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The map on separate coordinate arrays: ``(a, b) -> (a', b')``.

        The child's vertex ``k`` is ``w[k] . (A, B, C)`` with ``A = (1, 0)``, ``B = (0, 0)``,
        ``C = (a, b)``, i.e. ``(w[k, 0] + w[k, 2] a, w[k, 2] b)``; its apex comes from
        :func:`tripart.analysis.shapes.apex.apex_xy`. Elementwise numpy only.

        Parameters
        ----------
        a, b : numpy.ndarray, shape ``(...)``
            The coordinates of the apexes.

        Returns
        -------
        a : numpy.ndarray, shape ``(...)``
            First coordinate of the new classes' apexes.
        b : numpy.ndarray, shape ``(...)``
            Second coordinate.

        Examples
        --------
        >>> import numpy as np
        >>> from tripart.shapes import N7
        >>> a, b = N7.map_ab(np.array([0.3, 0.4]), np.array([0.1, 0.2]))
        >>> a.shape, b.shape
        ((2,), (2,))
        """
        w = self.weights
        x = tuple(w[k, 0] + w[k, 2] * a for k in range(3))
        y = tuple(w[k, 2] * b for k in range(3))
        return apex_xy(x, y)

    def __call__(self, ab: np.ndarray) -> np.ndarray:
        """Apexes of the new class of the classes with apexes ``ab``.

        Parameters
        ----------
        ab : array_like, shape ``(..., 2)``
            Apexes.

        Returns
        -------
        numpy.ndarray, shape ``(..., 2)``
            The apexes of the new classes.
        """
        ab = np.asarray(ab, dtype=float)
        a, b = self.map_ab(ab[..., 0], ab[..., 1])
        return np.stack([a, b], axis=-1)


#: ``N4``: the class of 4T-LE's ``t1`` (children ``M Mbc C`` and ``M C Mac``)
N4 = NewClassMap("4t-le", "M Mbc C", description="t1 of 4T-LE (M Mbc C)", step_order=2)
#: ``N7``: the class of 7T-LE's ``tn1`` (children ``P1 P2 R1`` and ``P2 Q2 R1``)
N7 = NewClassMap("7t-le", "P1 P2 R1", description="tn1 of 7T-LE (P1 P2 R1)", step_order=1)

#: the maps by scheme name, for the CLI choices
MAPS: dict[str, NewClassMap] = {"4t-le": N4, "7t-le": N7}


def get_map(scheme: str | Scheme | NewClassMap) -> NewClassMap:
    """The new-class map of ``scheme``.

    Parameters
    ----------
    scheme : str, Scheme or NewClassMap
        ``"4t-le"`` or ``"7t-le"`` (see :data:`MAPS`), by name or as the registry's
        :class:`~tripart.Scheme`; a map is returned as is.

    Returns
    -------
    NewClassMap
        :data:`N4` or :data:`N7`.

    Raises
    ------
    ValueError
        For any other scheme, or a Scheme that is not the registry's.
    TypeError
        For anything but a name, a Scheme or a map.

    Examples
    --------
    >>> from tripart.shapes import N7, get_map
    >>> get_map("7t-le") is N7
    True
    """
    if isinstance(scheme, NewClassMap):
        return scheme
    if isinstance(scheme, Scheme):  # the registry's own scheme only: the maps are its tables
        if TRI_SCHEMES.get(scheme.name) is not scheme:
            raise ValueError(f"no new-triangle map for scheme {scheme.name!r} (not the registry's)")
        scheme = scheme.name
    if not isinstance(scheme, str):
        raise TypeError(f"a scheme is a name or a Scheme, got {type(scheme).__name__}: {scheme!r}")
    try:
        return MAPS[scheme]
    except KeyError:
        raise ValueError(
            f"no new-triangle map for scheme {scheme!r}; chains are defined for {', '.join(MAPS)}"
        ) from None
