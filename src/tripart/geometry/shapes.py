"""Geometries by formula: circles, spheres, signed-distance functions, one per tag.

Every geometry here is a callable ``(points (k, d), tags (k,)) -> points (k, d)``
and has the two things refinement asks of one (:func:`project`, :func:`tag_keys`):
``project(points, tags, dim, key)`` (``dim``: 1 for points on a line, 2 on a
surface; ``key``: the data array the tags come from) and ``tag_keys``, the data
arrays it reads tags from, in order of preference. A plain function has
neither: it is called with the points and tags, and its tags come from
:data:`DEFAULT_KEYS`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Protocol

import numpy as np

#: data arrays the tags come from, in order of preference, for a geometry that says none:
#: the Gmsh physical group, else the Gmsh entity (the first present on the mesh is used)
DEFAULT_KEYS = ("gmsh:physical", "gmsh:geometrical")

#: the docstrings of every geometry's ``__call__`` and ``project`` (one text, kept here)
_POINTS = """
        Parameters
        ----------
        points : numpy.ndarray, shape ``(k, d)``
            The points.
        tags : numpy.ndarray of int, shape ``(k,)``
            Their tags.
"""
_MOVED = """
        Returns
        -------
        numpy.ndarray, shape ``(k, d)``
            The moved points (those of other tags as they were).
        """
CALL_DOC = (
    "The points moved, as refinement moves points on lines (2-D points) or on\n"
    "        surfaces (3-D points).\n" + _POINTS + _MOVED
)
PROJECT_DOC = (
    "The points moved onto entities of dimension ``dim``, as refinement calls it.\n"
    + _POINTS
    + """        dim : int
            1 for points on lines (curves), 2 on surfaces.
        key : str, optional
            The data array the tags come from (``None``: the mesh has none);
            a CAD model reads ``gmsh:geometrical`` as entities and
            ``gmsh:physical`` as physical groups.
"""
    + _MOVED
)


def documented(doc: str) -> Callable[[Callable], Callable]:
    """A decorator giving a function the docstring ``doc`` (one text for many methods)."""

    def give(fn: Callable) -> Callable:
        fn.__doc__ = doc
        return fn

    return give


class Geometry(Protocol):
    """What ``geometry=`` takes: ``(points (k, d), tags (k,)) -> points (k, d)``."""

    def __call__(self, points: np.ndarray, tags: np.ndarray) -> np.ndarray: ...


def tag_keys(geometry: object) -> tuple[str, ...]:
    """The data arrays ``geometry`` reads its tags from, in order of preference.

    Parameters
    ----------
    geometry : callable
        A geometry (its attribute ``tag_keys`` if it has one).

    Returns
    -------
    tuple of str
        ``geometry.tag_keys``, else :data:`DEFAULT_KEYS`.
    """
    return tuple(getattr(geometry, "tag_keys", DEFAULT_KEYS))


def as_geometry(geometry: object) -> Geometry:
    """``geometry`` as refinement calls it: a mapping becomes a :class:`ByTag`.

    Parameters
    ----------
    geometry : callable or mapping
        A geometry, or ``{tag: geometry}``.

    Returns
    -------
    Geometry
        The callable.

    Raises
    ------
    TypeError
        If ``geometry`` is neither callable nor a mapping.
    """
    if isinstance(geometry, Mapping):
        return ByTag(geometry)
    if not callable(geometry):
        raise TypeError(
            "geometry must be a callable (points (k, d), tags (k,)) -> points (k, d), a "
            f"dict {{tag: geometry}} or a tripart.geometry object, got {type(geometry).__name__}"
        )
    return geometry  # type: ignore[return-value]


def project(
    geometry: object, points: np.ndarray, tags: np.ndarray, dim: int, key: str | None = None
) -> np.ndarray:
    """``points`` moved by ``geometry``: its ``project`` if it has one, else a call.

    Parameters
    ----------
    geometry : callable
        The geometry.
    points : numpy.ndarray, shape ``(k, d)``
        The points to move.
    tags : numpy.ndarray of int, shape ``(k,)``
        Their tags.
    dim : int
        1 for points on lines (curves), 2 for points on surfaces.
    key : str, optional
        The data array the tags come from (``None``: the mesh has none, tags are 0).

    Returns
    -------
    numpy.ndarray, shape ``(k, d)``
        The moved points.

    Raises
    ------
    ValueError
        If the geometry returns an array of another shape or non-finite values.
    """
    pts = np.array(points, dtype=np.float64)
    if len(pts) == 0:
        return pts
    fn = getattr(geometry, "project", None)
    out = fn(pts, tags, dim, key) if fn is not None else geometry(pts.copy(), tags)  # type: ignore[operator]
    out = np.asarray(out, dtype=np.float64)
    if out.shape != pts.shape:
        raise ValueError(
            f"the geometry returned an array of shape {out.shape} for {pts.shape} points"
        )
    bad = ~np.isfinite(out).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"the geometry moved the point {pts[i].tolist()} (tag {int(tags[i])}) to "
            f"{out[i].tolist()}, not a finite point ({int(bad.sum())} such points)"
        )
    return out


def _mask(tags: np.ndarray | None, which: frozenset[int] | None, k: int) -> np.ndarray:
    if which is None or tags is None:
        return np.ones(k, dtype=bool)
    return np.isin(np.asarray(tags), list(which))


def _tag_set(tags: int | Iterable[int] | None) -> frozenset[int] | None:
    if tags is None:
        return None
    if isinstance(tags, (int, np.integer)):
        return frozenset([int(tags)])
    return frozenset(int(t) for t in tags)


class _Shape:
    """A geometry by formula: the points of the chosen tags moved, the others kept."""

    tags: frozenset[int] | None
    tag_keys = DEFAULT_KEYS

    @documented(CALL_DOC)
    def __call__(self, points: np.ndarray, tags: np.ndarray | None = None) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64)
        return self.project(pts, tags, pts.shape[1] - 1)

    @documented(PROJECT_DOC)
    def project(
        self, points: np.ndarray, tags: np.ndarray | None, dim: int, key: str | None = None
    ) -> np.ndarray:
        out = np.array(points, dtype=np.float64)
        sel = _mask(tags, self.tags, len(out))
        if sel.any():
            out[sel] = self._onto(out[sel])
        return out

    def _onto(self, pts: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError


class _Round(_Shape):
    """A circle (2-D) or sphere (3-D): ``c + r (x - c) / |x - c|``."""

    def __init__(self, center, radius: float, tags: int | Iterable[int] | None, d: int):
        c = np.asarray(center, dtype=np.float64).reshape(-1)
        if c.shape != (d,) or not np.isfinite(c).all():
            raise ValueError(
                f"{type(self).__name__} needs a centre of {d} finite numbers, got {center!r}"
            )
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"{type(self).__name__} needs a radius > 0, got {radius!r}")
        self.center, self.radius, self.tags = c, float(radius), _tag_set(tags)

    def _onto(self, pts: np.ndarray) -> np.ndarray:
        if pts.shape[1] != len(self.center):
            raise ValueError(
                f"{type(self).__name__} is {len(self.center)}-D, the points are {pts.shape[1]}-D"
            )
        v = pts - self.center
        r = np.sqrt(np.einsum("ij,ij->i", v, v))
        at = r == 0
        if at.any():
            raise ValueError(
                f"point {pts[int(np.flatnonzero(at)[0])].tolist()} is the centre of "
                f"{self!r}: it has no nearest point on it"
            )
        return self.center + v * (self.radius / r)[:, None]

    def __repr__(self) -> str:
        tags = "" if self.tags is None else f", tags={sorted(self.tags)}"
        return f"{type(self).__name__}({self.center.tolist()}, {self.radius}{tags})"


class Circle(_Round):
    """The circle of ``center`` (2 numbers) and ``radius``: ``x -> c + r (x - c) / |x - c|``.

    Parameters
    ----------
    center : array_like, shape ``(2,)``
        The centre.
    radius : float
        The radius, ``> 0``.
    tags : int or iterable of int, optional
        The tags whose points go onto the circle (the others are kept);
        ``None``: every point it is given.

    Raises
    ------
    ValueError
        For a bad centre or radius; when called, for 3-D points or a point at the centre.

    Examples
    --------
    >>> import numpy as np, tripart
    >>> hole = tripart.geometry.Circle([0, 0], 0.5, tags=2)
    >>> hole(np.array([[0.4, 0.3], [1.0, 0.0]]), np.array([2, 1])).round(3).tolist()
    [[0.4, 0.3], [1.0, 0.0]]
    >>> hole(np.array([[0.3, 0.0]]), np.array([2])).tolist()
    [[0.5, 0.0]]
    """

    def __init__(self, center, radius: float, tags: int | Iterable[int] | None = None):
        super().__init__(center, radius, tags, 2)


class Sphere(_Round):
    """The sphere of ``center`` (3 numbers) and ``radius``: ``x -> c + r (x - c) / |x - c|``.

    Parameters
    ----------
    center : array_like, shape ``(3,)``
        The centre.
    radius : float
        The radius, ``> 0``.
    tags : int or iterable of int, optional
        The tags whose points go onto the sphere (the others are kept);
        ``None``: every point it is given.

    Raises
    ------
    ValueError
        For a bad centre or radius; when called, for 2-D points or a point at the centre.

    Examples
    --------
    >>> import numpy as np, tripart
    >>> s = tripart.geometry.Sphere([0, 0, 0], 1.0)
    >>> s(np.array([[0.0, 0.0, 0.5]]), np.array([1])).tolist()
    [[0.0, 0.0, 1.0]]
    """

    def __init__(self, center, radius: float, tags: int | Iterable[int] | None = None):
        super().__init__(center, radius, tags, 3)


class SignedDistance(_Shape):
    """The zero set of ``f``: Newton steps ``x <- x - f(x) grad f(x) / |grad f(x)|^2``.

    For a true signed distance (``|grad f| = 1``) one step lands on the nearest
    point; for another level-set function the steps converge quadratically near
    the zero set. The gradient is ``grad`` if given, else central differences of
    step ``h max(1, |x|_inf)`` per point.

    Parameters
    ----------
    f : callable
        ``f(points (k, d)) -> (k,)``, zero on the curve or surface.
    grad : callable, optional
        ``grad(points (k, d)) -> (k, d)``; default: central differences.
    tags : int or iterable of int, optional
        The tags whose points are moved (the others are kept); ``None``: all.
    steps : int, default 8
        Most Newton steps; fewer when ``f`` is zero at every point.
    h : float, default 1e-6
        Relative step of the central differences.

    Raises
    ------
    ValueError
        When called: ``f`` or ``grad`` returns a wrong shape or non-finite values,
        or the gradient is zero at a point (the message names it).

    Examples
    --------
    >>> import numpy as np, tripart
    >>> ellipse = tripart.geometry.SignedDistance(lambda p: p[:, 0]**2 / 4 + p[:, 1]**2 - 1)
    >>> x = ellipse(np.array([[1.9, 0.1], [0.1, 0.9]]), np.zeros(2, int))
    >>> bool(np.abs(x[:, 0]**2 / 4 + x[:, 1]**2 - 1).max() < 1e-12)
    True
    """

    def __init__(
        self,
        f: Callable[[np.ndarray], np.ndarray],
        grad: Callable[[np.ndarray], np.ndarray] | None = None,
        tags: int | Iterable[int] | None = None,
        steps: int = 8,
        h: float = 1e-6,
    ):
        if not callable(f) or (grad is not None and not callable(grad)):
            raise TypeError("SignedDistance needs a callable f (and grad, if given)")
        self.f, self.grad, self.tags = f, grad, _tag_set(tags)
        self.steps, self.h = int(steps), float(h)

    def _value(self, x: np.ndarray) -> np.ndarray:
        v = np.asarray(self.f(x), dtype=np.float64).reshape(-1)
        if v.shape != (len(x),) or not np.isfinite(v).all():
            raise ValueError(f"f must return {len(x)} finite values for {len(x)} points")
        return v

    def _gradient(self, x: np.ndarray) -> np.ndarray:
        if self.grad is not None:
            g = np.asarray(self.grad(x), dtype=np.float64)
        else:  # central differences, one coordinate at a time
            step = self.h * np.maximum(1.0, np.abs(x).max(axis=1))
            g = np.empty_like(x)
            for k in range(x.shape[1]):
                e = np.zeros_like(x)
                e[:, k] = step
                g[:, k] = (self._value(x + e) - self._value(x - e)) / (2 * step)
        if g.shape != x.shape or not np.isfinite(g).all():
            raise ValueError(f"the gradient must be {x.shape} finite values")
        return g

    def _onto(self, pts: np.ndarray) -> np.ndarray:
        x = pts.copy()
        for _ in range(self.steps):
            v = self._value(x)
            if not v.any():
                break
            g = self._gradient(x)
            sq = np.einsum("ij,ij->i", g, g)
            flat = (sq == 0) & (v != 0)
            if flat.any():
                i = int(np.flatnonzero(flat)[0])
                raise ValueError(
                    f"the gradient of f is zero at {x[i].tolist()}: no Newton step to the "
                    "zero set from there"
                )
            x -= (v / np.where(sq == 0, 1.0, sq))[:, None] * g
        return x

    def __repr__(self) -> str:
        return f"SignedDistance({getattr(self.f, '__name__', 'f')}, steps={self.steps})"


class ByTag:
    """One geometry per tag: the points of tag ``t`` go to ``geometries[t]``, others stay.

    Parameters
    ----------
    geometries : mapping of int to geometry
        ``{tag: geometry}``; each is given only the points of its tag.
    tag_keys : tuple of str, optional
        The data arrays the tags come from (default :data:`DEFAULT_KEYS`).

    Raises
    ------
    TypeError
        If a value is not a geometry.

    Examples
    --------
    >>> import numpy as np, tripart
    >>> g = tripart.geometry.ByTag({2: tripart.geometry.Circle([0, 0], 1.0)})
    >>> g(np.array([[0.5, 0.0], [0.5, 0.0]]), np.array([2, 1])).tolist()
    [[1.0, 0.0], [0.5, 0.0]]
    """

    def __init__(self, geometries: Mapping[int, object], tag_keys: tuple[str, ...] = DEFAULT_KEYS):
        self.geometries = {int(t): as_geometry(g) for t, g in geometries.items()}
        self.tag_keys = tuple(tag_keys)

    @documented(CALL_DOC)
    def __call__(self, points: np.ndarray, tags: np.ndarray) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64)
        return self.project(pts, tags, pts.shape[1] - 1)

    @documented(PROJECT_DOC)
    def project(
        self, points: np.ndarray, tags: np.ndarray, dim: int, key: str | None = None
    ) -> np.ndarray:
        out = np.array(points, dtype=np.float64)
        tags = np.asarray(tags)
        for t, g in self.geometries.items():
            sel = tags == t
            if sel.any():
                out[sel] = project(g, out[sel], tags[sel], dim, key)
        return out

    def __repr__(self) -> str:
        return f"ByTag({self.geometries!r})"
