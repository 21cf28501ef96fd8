"""Partitions as data: the tables, the one kernel that applies them, the registry.

A partition is a :class:`Table` of new points (barycentric weights on the
canonically labelled triangle) and children (triples of local node numbers);
a :class:`Scheme` is one table, or several with a rule that picks one per
triangle. :data:`SCHEMES` is the registry every layer and the CLI read, the
tetrahedron schemes of :mod:`tripart.partitions.tets` in it beside the triangle
ones, each scheme with the dimension of its cells (``dim``: 2 or 3;
``SCHEMES.of_dim(2)`` holds :data:`TRI_SCHEMES`); :func:`get_scheme` turns a name into a
scheme once, at the API edge, and :func:`partition` (:mod:`tripart.partitions.single`)
partitions single cells.
7T-D's tables, reached by Lawson flips from 7T-LE, are built in
:mod:`tripart.partitions.delaunay7`.
"""

from .registry import (
    CONFORMING, LE, SCHEMES, T3_LE, T3_SE, T3_TRISECT, T4_LE, T4_SIMILAR, T5_TRISECT_ME,
    T5_TRISECT_SE, T7_LE, T9_SIMILAR, TRI_SCHEMES, Registry, Scheme, get_scheme, is_obtuse,
)  # fmt: skip
from .single import partition
from .tables import CANONICAL_EDGES, NAMED_POINTS, Table

__all__ = [
    "CANONICAL_EDGES", "CONFORMING", "LE", "NAMED_POINTS", "Registry", "SCHEMES", "Scheme",
    "T3_LE", "T3_SE", "T3_TRISECT", "T4_LE", "T4_SIMILAR", "T5_TRISECT_ME", "T5_TRISECT_SE",
    "T7_LE", "T9_SIMILAR", "TRI_SCHEMES", "Table", "get_scheme", "is_obtuse", "partition",
]  # fmt: skip
