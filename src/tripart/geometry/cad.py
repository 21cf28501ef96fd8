"""CAD models through the ``gmsh`` package: ``.geo``, ``.step``, ``.brep`` (and IGES).

:func:`from_gmsh` reads the model once, to check it and to list its curves,
surfaces and physical groups. Each projection opens it again in a model of its
own (``gmsh.model.add``, ``gmsh.merge``, synchronize), calls
``gmsh.model.getClosestPoint(dim, tag, coords)`` once per entity with all the
points of that entity, and removes that model; gmsh is finalized again if it
was not initialized before, else the caller's current model and its
``General.Terminal`` option are restored. So other users of gmsh in the same
process keep their models (options a ``.geo`` file sets are gmsh's global
options, and stay set).
"""

from __future__ import annotations

import contextlib
import itertools
import os
from collections.abc import Iterator

import numpy as np

from .shapes import CALL_DOC, PROJECT_DOC, Circle, Sphere, documented

#: file endings gmsh reads as CAD models here
CAD_SUFFIXES = (".geo", ".step", ".stp", ".brep", ".iges", ".igs")
_names = itertools.count()


@contextlib.contextmanager
def _opened(path: str) -> Iterator[object]:
    """The model of ``path`` open in gmsh, in a model of its own, for the ``with`` block."""
    import gmsh

    ours = not gmsh.isInitialized()
    if ours:
        gmsh.initialize(readConfigFiles=False, interruptible=False)
        previous, terminal = None, None
    else:
        previous = gmsh.model.getCurrent()
        terminal = gmsh.option.getNumber("General.Terminal")
    gmsh.option.setNumber("General.Terminal", 0)
    name = f"tripart-geometry-{os.getpid()}-{next(_names)}"
    try:
        gmsh.model.add(name)
        try:
            gmsh.merge(path)
            gmsh.model.geo.synchronize()
        except Exception as exc:  # noqa: BLE001 (gmsh raises Exception, with its message)
            raise ValueError(f"cannot read the CAD model {path}: {exc}") from None
        yield gmsh
    finally:
        if ours:
            gmsh.finalize()
        else:
            with contextlib.suppress(Exception):
                gmsh.model.setCurrent(name)
                gmsh.model.remove()
            if previous is not None:
                gmsh.model.setCurrent(previous)
            if terminal is not None:
                gmsh.option.setNumber("General.Terminal", terminal)


class GmshModel:
    """A CAD model read by gmsh, as a geometry: points go to their entity's nearest point.

    Made by :func:`from_gmsh`. A point's tag names its CAD entity in one of two
    ways, read from the mesh's data:

    * ``gmsh:geometrical``, the entity (curve or surface) the cell was meshed
      on: the point goes to the nearest point of that entity. Preferred
      (``tags="auto"``): it is exact, and it is all a ``.step`` or ``.brep``
      file has (they hold no physical groups). It holds when the mesh was made
      by gmsh from this same model (gmsh numbers entities as it reads them).
    * ``gmsh:physical``, the physical group: the point goes to the nearest point
      over the group's entities (of the point's dimension). Used when the mesh
      has no entity tags, or with ``tags="physical"``.

    Tag 0 (no entity, no group) leaves a point where it is; a tag that names no
    entity or group of the model is an error.

    Parameters
    ----------
    path : str or os.PathLike
        The model file (:data:`CAD_SUFFIXES`).
    tags : {"auto", "entity", "physical"}, default ``"auto"``
        Which tags to read: the data arrays of :attr:`tag_keys`.

    Attributes
    ----------
    path : str
        The model file.
    entities : dict of int to set of int
        The tags of the model's curves (1) and surfaces (2).
    groups : dict of (int, int) to list of int
        ``(dim, physical tag) -> entity tags`` of every physical group.
    """

    def __init__(self, path: str | os.PathLike, tags: str = "auto"):
        path = os.fspath(path)
        if tags not in ("auto", "entity", "physical"):
            raise ValueError(f"tags must be 'auto', 'entity' or 'physical', got {tags!r}")
        if not path.lower().endswith(CAD_SUFFIXES):
            raise ValueError(
                f"{path}: not a CAD model gmsh reads here (the ending must be one of "
                f"{', '.join(CAD_SUFFIXES)})"
            )
        if not os.path.isfile(path):
            raise ValueError(f"{path}: no such file")
        self.path, self.tags = path, tags
        with _opened(path) as gmsh:
            self.entities = {d: {int(t) for _, t in gmsh.model.getEntities(d)} for d in (1, 2)}  # type: ignore[attr-defined]
            self.groups = {
                (int(d), int(t)): [int(e) for e in gmsh.model.getEntitiesForPhysicalGroup(d, t)]  # type: ignore[attr-defined]
                for d, t in gmsh.model.getPhysicalGroups()  # type: ignore[attr-defined]
            }
        if not self.entities[1] and not self.entities[2]:
            raise ValueError(f"{path}: the model has no curves or surfaces")

    @property
    def tag_keys(self) -> tuple[str, ...]:
        """The data arrays the tags come from, in order of preference."""
        return {"auto": ("gmsh:geometrical", "gmsh:physical"), "entity": ("gmsh:geometrical",),
                "physical": ("gmsh:physical",)}[self.tags]  # fmt: skip

    def _targets(self, tag: int, dim: int, physical: bool) -> list[int]:
        what = "curve" if dim == 1 else "surface"
        if physical:
            if (dim, tag) not in self.groups:
                have = sorted(t for d, t in self.groups if d == dim)
                raise ValueError(f"tag {tag} (gmsh:physical) names no physical {what} of "
                                 f"{self.path} (its physical {what}s: {have})")  # fmt: skip
            return self.groups[(dim, tag)]
        if tag not in self.entities[dim]:
            raise ValueError(f"tag {tag} (gmsh:geometrical) names no {what} of {self.path} "
                             f"(its {what}s: {sorted(self.entities[dim])}); was the mesh "
                             "made from this model?")  # fmt: skip
        return [tag]

    @documented(CALL_DOC)
    def __call__(self, points: np.ndarray, tags: np.ndarray) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64)
        return self.project(pts, tags, pts.shape[1] - 1, self.tag_keys[0])

    @documented(PROJECT_DOC)
    def project(
        self, points: np.ndarray, tags: np.ndarray, dim: int, key: str | None = None
    ) -> np.ndarray:
        if key not in ("gmsh:geometrical", "gmsh:physical"):
            raise ValueError(
                "a CAD model needs the mesh's Gmsh tags (gmsh:geometrical or gmsh:physical) "
                f"on its {'lines' if dim == 1 else 'triangles'} to tell which entity each "
                f"point lies on, and the mesh has {'none' if key is None else repr(key)}"
            )
        pts = np.array(points, dtype=np.float64)
        tags = np.asarray(tags).astype(np.int64)
        xyz = np.zeros((len(pts), 3))
        xyz[:, : pts.shape[1]] = pts  # a 2-D mesh lies in the plane z = 0
        todo = [(int(t), self._targets(int(t), dim, key == "gmsh:physical"))
                for t in np.unique(tags) if t != 0]  # fmt: skip
        if not todo:
            return pts
        with _opened(self.path) as gmsh:
            for t, entities in todo:
                sel = np.flatnonzero(tags == t)
                here = xyz[sel]
                best, dist = here.copy(), np.full(len(sel), np.inf)
                for e in entities:  # one call per entity, with all the points of the tag
                    got, _ = gmsh.model.getClosestPoint(dim, e, here.ravel())  # type: ignore[attr-defined]
                    got = np.asarray(got, dtype=np.float64).reshape(-1, 3)
                    d = np.einsum("ij,ij->i", got - here, got - here)
                    nearer = d < dist
                    best[nearer], dist[nearer] = got[nearer], d[nearer]
                pts[sel] = best[:, : pts.shape[1]]
        return pts

    def __repr__(self) -> str:
        return f"GmshModel({self.path!r}, tags={self.tags!r})"


def from_gmsh(path: str | os.PathLike, tags: str = "auto") -> GmshModel:
    """A CAD model (``.geo``, ``.step``, ``.brep``, ``.iges``) read by the ``gmsh`` package.

    New points go to the nearest point (``gmsh.model.getClosestPoint``) of the
    entity their tag names: the entity tag ``gmsh:geometrical`` when the mesh
    has it (exact: the entity the parent edge was meshed on), else the nearest
    over the entities of the physical group ``gmsh:physical``
    (see :class:`GmshModel`). gmsh is left as it was found.

    Parameters
    ----------
    path : str or os.PathLike
        The model file.
    tags : {"auto", "entity", "physical"}, default ``"auto"``
        Which of the mesh's tags name the entities.

    Returns
    -------
    GmshModel
        The geometry, for ``tripart.refine(..., geometry=...)``.

    Raises
    ------
    ValueError
        In one line: a path that is no file or has another ending, a model gmsh
        cannot read (its message), a model with no curves or surfaces.
    ImportError
        If the ``gmsh`` package is not installed.

    Examples
    --------
    >>> import tripart
    >>> tripart.geometry.from_gmsh("missing.geo")
    Traceback (most recent call last):
    ...
    ValueError: missing.geo: no such file
    """
    return GmshModel(path, tags)


def _numbers(text: str, n: int, spec: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != n or not np.isfinite(vals).all():
        raise ValueError(f"{spec!r}: expected {n} numbers separated by commas")
    return vals


def from_spec(spec: str) -> object:
    """A geometry from the command line's ``--geometry`` text.

    Parameters
    ----------
    spec : str
        A CAD file (:data:`CAD_SUFFIXES`), ``circle:CX,CY,R`` or
        ``sphere:CX,CY,CZ,R``, the last two with an optional ``@TAG,TAG...``
        (the tags whose points move; default all).

    Returns
    -------
    GmshModel or Circle or Sphere
        The geometry.

    Raises
    ------
    ValueError
        In one line, for a bad text, a missing file or a model gmsh cannot read.

    Examples
    --------
    >>> import tripart
    >>> tripart.geometry.from_spec("circle:0,0,0.2@2")
    Circle([0.0, 0.0], 0.2, tags=[2])
    """
    kind, sep, rest = spec.partition(":")
    if sep and kind.lower() in ("circle", "sphere"):
        body, at, tag_text = rest.partition("@")
        tags = None
        if at:
            vals = _numbers(tag_text, tag_text.count(",") + 1, spec)
            if not all(float(v).is_integer() for v in vals):
                raise ValueError(f"{spec!r}: the tags after @ must be whole numbers")
            tags = [int(v) for v in vals]
        if kind.lower() == "circle":
            *c, r = _numbers(body, 3, spec)
            return Circle(c, r, tags)
        *c, r = _numbers(body, 4, spec)
        return Sphere(c, r, tags)
    return from_gmsh(spec)
