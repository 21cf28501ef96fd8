"""The partitions of :doc:`/design/partitions`, as data: one registry of tables.

After the canonical labelling (``AB`` longest, ``|BC| <= |AC|``), every
partition is a :class:`Table`: the nodes it uses, as barycentric weights on
``A, B, C`` (the three corners first), and its children, as triples of node
numbers. A :class:`Scheme` is one table, or several tables with a rule that
picks one per triangle from its canonical squared edge lengths (the hybrids,
and ``7t-d``, whose Delaunay triangulation depends on the shape).

Global refinement, local refinement and the shape analysis all read these
tables; nothing else in tripart knows what 7T-LE is.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import ClassVar, Literal, overload

import numpy as np

from ..core.geometry import canonical_vertices, squared_edge_lengths
from .kernel import apply_tables
from .delaunay7 import Delaunay7
from .tables import CANONICAL_EDGES, NAMED_POINTS, Table
from .tets import TET_SCHEMES, TetScheme

__all__ = ["CANONICAL_EDGES", "CONFORMING", "NAMED_POINTS", "SCHEMES", "TRI_SCHEMES", "Registry",
           "Scheme", "Table", "get_scheme"]  # fmt: skip

def _t(*triples: str) -> Table:
    return Table.from_names([tuple(t.split()) for t in triples])


LE = _t("A M C", "M B C")
T3_LE = _t("A M Mac", "M C Mac", "M B C")
T3_SE = _t("A M C", "M B Mbc", "M Mbc C")
T4_LE = _t("A M Mac", "M B Mbc", "M Mbc C", "M C Mac")
T4_SIMILAR = _t("A M Mac", "M B Mbc", "Mac Mbc C", "M Mbc Mac")
T7_LE = _t("A P1 R2", "P2 B Q1", "R1 Q2 C", "P1 R1 R2", "P2 Q1 Q2", "P1 P2 R1", "P2 Q2 R1")
T9_SIMILAR = _t(
    "A P1 R2", "P1 P2 G", "P2 B Q1", "R2 G R1", "G Q1 Q2", "R1 Q2 C",
    "G R2 P1", "Q1 G P2", "Q2 R1 G",
)  # fmt: skip
T3_TRISECT = _t("A P1 C", "P1 P2 C", "P2 B C")
T5_TRISECT_SE = _t("A P1 C", "P1 P2 C", "P2 B Q1", "P2 Q1 Q2", "P2 Q2 C")
T5_TRISECT_ME = _t("A P1 R2", "P1 R1 R2", "P1 C R1", "P1 P2 C", "P2 B C")


# ----------------------------------------------------------------------------
# Schemes and the registry
# ----------------------------------------------------------------------------
Selector = Callable[[np.ndarray], np.ndarray]


def is_obtuse(sq: np.ndarray) -> np.ndarray:
    """Strictly obtuse, from canonical squared lengths ``(|AB|^2, |BC|^2, |CA|^2)``."""
    return sq[:, 0] > sq[:, 1] + sq[:, 2]


def _select_obtuse(sq: np.ndarray) -> np.ndarray:
    """Table 0 on obtuse triangles, table 1 otherwise."""
    return np.where(is_obtuse(sq), 0, 1)


def _select_paper(sq: np.ndarray) -> np.ndarray:
    """The paper's rule: 4T-LE where ``(a-1)^2 + b^2 < 1/2`` (i.e. ``2|CA|^2 < |AB|^2``),
    else 7T-LE on obtuse triangles, else the self-similar 4T partition."""
    return np.where(2 * sq[:, 2] < sq[:, 0], 0, np.where(is_obtuse(sq), 1, 2))


@dataclass(frozen=True, eq=False)
class Scheme:
    """A named partition: one table, or several with a per-triangle rule.

    The tables are read on the canonically labelled triangle (``AB`` longest,
    ``|BC| <= |AC|``; see :doc:`/design/labelling`). The registered schemes are in :data:`tripart.SCHEMES`;
    :func:`get_scheme` turns a name into one.

    Parameters
    ----------
    name : str
        Name in the registry (``"7t-le"``, ``"hybrid-paper"``, ...).
    summary : str
        One line for humans.
    tables : tuple of Table
        The partitions; one, or several chosen per triangle by ``selector``.
    selector : callable, optional
        Canonical squared lengths ``(m, 3)`` to a table index per triangle
        ``(m,)``; ``None`` for a single table.
    refusal : str, optional
        Why the scheme cannot be used for conforming global refinement, if it
        cannot; ``None`` for a conforming scheme.

    Examples
    --------
    >>> import tripart
    >>> s = tripart.get_scheme("7t-le")
    >>> s.name, s.conforming, s.edge_division, s.max_children
    ('7t-le', True, 3, 7)
    """

    name: str
    summary: str
    tables: tuple[Table, ...]
    selector: Selector | None = None
    #: why the scheme cannot be used for conforming global refinement, if it cannot
    refusal: str | None = field(default=None)
    #: the dimension of the cells it partitions: 2, triangles (a
    #: :class:`~tripart.partitions.tets.TetScheme` has 3)
    dim: ClassVar[int] = 2

    def select(self, sq: np.ndarray) -> np.ndarray:
        """Table index for each triangle from canonical squared lengths.

        Parameters
        ----------
        sq : numpy.ndarray, shape ``(m, 3)``
            ``(|AB|^2, |BC|^2, |CA|^2)`` of each canonically labelled triangle.

        Returns
        -------
        numpy.ndarray of int64, shape ``(m,)``
            Index into :attr:`tables` (all zeros for a single table).

        Examples
        --------
        >>> import numpy as np, tripart
        >>> tripart.get_scheme("hybrid-bisect").select(np.array([[4.0, 1.0, 1.0], [2.0, 1.0, 1.5]]))
        array([0, 1])
        """
        if self.selector is None:
            return np.zeros(len(sq), dtype=np.int64)
        return np.asarray(self.selector(sq), dtype=np.int64)

    @property
    def conforming(self) -> bool:
        """Whether the scheme can refine a mesh conformingly (no :attr:`refusal`)."""
        return self.refusal is None

    @cached_property
    def edge_division(self) -> int:
        """Parts each edge is cut into (2 or 3 for the registered schemes).

        ``ValueError`` when the tables do not cut every edge into the same number of parts (a
        scheme built without a ``refusal`` that is not conforming).
        """
        divs = {d for t in self.tables for d in t.edge_divisions}
        if len(divs) != 1 or divs == {1}:
            raise ValueError(
                f"scheme {self.name!r} cannot refine a mesh conformingly: its tables cut the "
                f"edges into {sorted(divs)} parts, not all into the same number (> 1)"
            )
        return divs.pop()

    @cached_property
    def max_children(self) -> int:
        """The largest number of children of a table."""
        return max(t.n_children for t in self.tables)

    @cached_property
    def min_children(self) -> int:
        """The smallest number of children of a table."""
        return min(t.n_children for t in self.tables)

    def apply(self, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Partition independent triangles.

        The children of each triangle are contiguous and keep its orientation.
        Unlike :func:`partition`, triangles may get different numbers of children.

        Parameters
        ----------
        xyz : array_like, shape ``(m, 3, d)``
            Triangles, ``d`` = 2 or 3.

        Returns
        -------
        children : numpy.ndarray, shape ``(k, 3, d)``
            The children of all triangles, triangle by triangle.
        parent : numpy.ndarray of int, shape ``(k,)``
            The triangle each child comes from.

        Raises
        ------
        ValueError
            If ``xyz`` does not have shape ``(m, 3, 2)`` or ``(m, 3, 3)``.

        Examples
        --------
        >>> import tripart
        >>> children, parent = tripart.get_scheme("hybrid-paper").apply(
        ...     [[[0, 0], [1, 0], [0.3, 0.3]], [[0, 0], [1, 0], [0.5, 0.8]]])
        >>> children.shape, parent.tolist()
        ((11, 3, 2), [0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1])
        """
        xyz = np.asarray(xyz, dtype=float)
        if xyz.ndim != 3 or xyz.shape[1] != 3 or xyz.shape[2] not in (2, 3):
            raise ValueError(f"expected triangles of shape (m, 3, 2|3), got {xyz.shape}")
        abc, flipped = canonical_vertices(xyz)
        choice = self.select(squared_edge_lengths(abc)) if self.selector is not None else None
        counts = np.array([t.n_children for t in self.tables])
        n_out = len(xyz) * counts[0] if choice is None else int(counts[choice].sum())
        out = np.empty((n_out, 3, xyz.shape[2]))
        parent = np.repeat(np.arange(len(xyz)), len(out) // max(len(xyz), 1) if choice is None
                           else counts[choice])  # fmt: skip

        def corners(k: int, rows) -> np.ndarray:  # node coordinates: weights @ corners
            return np.einsum("pk,mkd->mpd", self.tables[k].weights, abc[rows])

        apply_tables(choice, [t.children for t in self.tables], flipped, corners, out)
        return out, parent


_NOT_ALL = (
    "it does not split every edge, so neighbours disagree and leave hanging nodes; "
    "use soup mode, or local refinement"
)
_D7 = Delaunay7.build(T7_LE)

#: the triangle schemes by name: the registry's view of dimension 2, ``SCHEMES.of_dim(2)``
TRI_SCHEMES: dict[str, Scheme] = {
    s.name: s
    for s in (
        Scheme("le", "longest-edge bisection: join M to C (2 children)", (LE,), refusal=_NOT_ALL),
        Scheme("3t-le", "LE, then AMC bisected by M-Mac (3 children)", (T3_LE,), refusal=_NOT_ALL),
        Scheme("3t-se", "LE, then MBC bisected by M-Mbc (3 children)", (T3_SE,), refusal=_NOT_ALL),
        Scheme("4t-le", "Rivara's 4T longest-edge partition: M joined to C, Mac, Mbc", (T4_LE,)),
        Scheme("4t-similar", "self-similar red partition: join the midpoints", (T4_SIMILAR,)),
        Scheme("7t-le", "seven-triangle longest-edge partition (trisection)", (T7_LE,)),
        Scheme(
            "7t-d",
            "seven-triangle Delaunay partition of the nine trisection points",
            _D7.tables,
            _D7.select,
        ),
        Scheme("9t-similar", "self-similar 9T partition: thirds of each edge and G", (T9_SIMILAR,)),
        Scheme(
            "3t-trisect", "longest-edge trisection: P1, P2 joined to C", (T3_TRISECT,),
            refusal=_NOT_ALL,
        ),
        Scheme(
            "5t-trisect-se", "3T-trisect, then P2BC split by P2-Q1, P2-Q2", (T5_TRISECT_SE,),
            refusal=_NOT_ALL,
        ),
        Scheme(
            "5t-trisect-me", "3T-trisect, then AP1C split by P1-R2, P1-R1", (T5_TRISECT_ME,),
            refusal=_NOT_ALL,
        ),
        Scheme(
            "hybrid-bisect",
            "4T-LE on obtuse triangles, 4T-similar otherwise (midpoints only: conforming)",
            (T4_LE, T4_SIMILAR),
            _select_obtuse,
        ),
        Scheme(
            "hybrid-trisect",
            "7T-LE on obtuse triangles, 9T-similar otherwise (thirds only: conforming)",
            (T7_LE, T9_SIMILAR),
            _select_obtuse,
        ),
        Scheme(
            "hybrid-paper",
            "the paper's best-partition rule: 4T-LE, 7T-LE or 4T-similar by diagram zone",
            (T4_LE, T7_LE, T4_SIMILAR),
            _select_paper,
            refusal=(
                "it mixes bisection (4T-LE, 4T-similar) with trisection (7T-LE), so "
                "neighbouring triangles cut their shared edge at different points and "
                "leave hanging nodes; only soup mode (independent triangles, for shape "
                "statistics) allows it"
            ),
        ),
    )
}  # fmt: skip

AnyScheme = Scheme | TetScheme
_CELLS = {2: "triangles", 3: "tetrahedra"}


class Registry(Mapping[str, AnyScheme]):
    """Every scheme by name, each with the dimension of the cells it partitions.

    The triangle schemes (:attr:`Scheme.dim` 2) come first, then the tetrahedron
    schemes (:attr:`~tripart.partitions.tets.TetScheme.dim` 3). One name, ``le``
    (longest-edge bisection), names a scheme of each dimension: ``SCHEMES["le"]``
    and iteration give the triangle one, as before the tetrahedra joined;
    :meth:`of_dim` and :func:`get_scheme` with ``dim`` reach either, and
    :func:`tripart.refine` and :func:`partition` pick by the cells they are given.

    Parameters
    ----------
    views : dict of int to dict of str to scheme
        The schemes of each dimension, by name, in registry order.

    Examples
    --------
    >>> import tripart
    >>> list(tripart.SCHEMES)[-3:], tripart.SCHEMES["8t-le"].dim, tripart.SCHEMES["le"].dim
    (['hybrid-paper', '8t-le', '8t-red'], 3, 2)
    >>> [(s.name, s.dim) for s in tripart.SCHEMES.entries() if s.name == "le"]
    [('le', 2), ('le', 3)]
    """

    def __init__(self, views: dict[int, Mapping[str, AnyScheme]]) -> None:
        self._views = {d: MappingProxyType(dict(v)) for d, v in views.items()}

    def __getitem__(self, name: str) -> AnyScheme:
        for view in self._views.values():  # dimension 2 first
            if name in view:
                return view[name]
        raise KeyError(name)

    def __iter__(self) -> Iterator[str]:
        return iter(dict.fromkeys(n for v in self._views.values() for n in v))

    def __len__(self) -> int:
        return len(dict.fromkeys(n for v in self._views.values() for n in v))

    def __repr__(self) -> str:
        return f"Registry({', '.join(f'{s.name} ({s.dim})' for s in self.entries())})"

    @property
    def dims(self) -> tuple[int, ...]:
        """The dimensions of the registered schemes, ``(2, 3)``."""
        return tuple(self._views)

    def of_dim(self, dim: int) -> Mapping[str, AnyScheme]:
        """The schemes of one dimension by name, read-only.

        Parameters
        ----------
        dim : int
            2 for the triangle schemes, 3 for the tetrahedron schemes.

        Returns
        -------
        Mapping
            Name to scheme, in registry order (``of_dim(3)`` holds the schemes of
            :data:`tripart.partitions.tets.TET_SCHEMES`).

        Raises
        ------
        ValueError
            For a dimension with no schemes.

        Examples
        --------
        >>> import tripart
        >>> list(tripart.SCHEMES.of_dim(3))
        ['le', '8t-le', '8t-red']
        """
        if dim not in self._views:
            raise ValueError(f"no schemes of dimension {dim!r}; the dimensions are 2 and 3")
        return self._views[dim]

    def entries(self) -> tuple[AnyScheme, ...]:
        """Every scheme, dimension 2 then 3 (``le`` twice: once for each).

        Returns
        -------
        tuple of Scheme and TetScheme
            In registry order, as ``tripart schemes`` lists them.
        """
        return tuple(s for v in self._views.values() for s in v.values())


#: every scheme, triangles (dimension 2) and tetrahedra (dimension 3): see :class:`Registry`
SCHEMES = Registry({2: TRI_SCHEMES, 3: TET_SCHEMES})

#: the triangle schemes usable for conforming global refinement (:doc:`/design/partitions`);
#: the tetrahedron ones are ``8t-le`` and ``8t-red`` (:doc:`/design/tetrahedra`)
CONFORMING = tuple(name for name, s in TRI_SCHEMES.items() if s.conforming)


def _wrong_dim(s: AnyScheme, dim: int) -> ValueError:
    other = ", ".join(SCHEMES.of_dim(dim))
    return ValueError(
        f"scheme {s.name!r} has dimension {s.dim}: it partitions {_CELLS[s.dim]}, not "
        f"{_CELLS[dim]} (schemes of dimension {dim}: {other})"
    )


@overload
def get_scheme(name: Scheme, dim: Literal[2] | None = None) -> Scheme: ...
@overload
def get_scheme(name: TetScheme, dim: Literal[3] | None = None) -> TetScheme: ...
@overload
def get_scheme(name: str | Scheme | TetScheme, dim: Literal[2]) -> Scheme: ...
@overload
def get_scheme(name: str | Scheme | TetScheme, dim: Literal[3]) -> TetScheme: ...
@overload
def get_scheme(name: str | Scheme | TetScheme, dim: int | None = None) -> AnyScheme: ...


def get_scheme(name: str | Scheme | TetScheme, dim: int | None = None) -> AnyScheme:
    """Look a scheme up by name, of any dimension or of one.

    Parameters
    ----------
    name : str, Scheme or TetScheme
        A name of :data:`tripart.SCHEMES`; a scheme object is returned as is
        (once its dimension is checked).
    dim : {None, 2, 3}, default None
        The dimension of the cells to partition: 2 for triangles, 3 for
        tetrahedra; ``None`` takes the name's scheme of :data:`tripart.SCHEMES`
        (the triangle one for ``le``, which names one of each).

    Returns
    -------
    Scheme or TetScheme
        The registered scheme (a :class:`~tripart.partitions.tets.TetScheme` has
        ``dim == 3``).

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known names), or a scheme of
        the other dimension than ``dim`` (the message names its dimension).
    TypeError
        For neither a name nor a scheme.

    Examples
    --------
    >>> import tripart
    >>> tripart.get_scheme("4t-le").summary
    "Rivara's 4T longest-edge partition: M joined to C, Mac, Mbc"
    >>> tripart.get_scheme("8t-le").dim, tripart.get_scheme("le", dim=3).max_children
    (3, 2)
    >>> tripart.get_scheme("8t-red", dim=2)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: scheme '8t-red' has dimension 3: it partitions tetrahedra, not triangles ...
    >>> tripart.get_scheme("5t-le")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: unknown scheme '5t-le'; known schemes: le, 3t-le, 3t-se, 4t-le, ...
    """
    if dim is not None and dim not in SCHEMES.dims:
        raise ValueError(f"dim must be 2 (triangles) or 3 (tetrahedra), got {dim!r}")
    if isinstance(name, (Scheme, TetScheme)):
        if dim is not None and name.dim != dim:
            raise _wrong_dim(name, dim)
        return name
    if not isinstance(name, str):
        raise TypeError(f"a scheme is a name or a Scheme, got {type(name).__name__}: {name!r}")
    if dim is None:
        if name in SCHEMES:
            return SCHEMES[name]
        raise ValueError(f"unknown scheme {name!r}; known schemes: {', '.join(SCHEMES)}")
    view = SCHEMES.of_dim(dim)
    if name in view:
        return view[name]
    if name in SCHEMES:
        raise _wrong_dim(SCHEMES[name], dim)
    what = "scheme {!r}; known schemes" if dim == 2 else "tetrahedron scheme {!r}; known"
    raise ValueError(f"unknown {what.format(name)}: {', '.join(view)}")
