"""The true geometry behind a mesh: where refinement puts its new boundary points.

A *geometry* maps points and their tags to points on the curve or surface the
tags name: any callable ``(points (k, d), tags (k,)) -> points (k, d)``, or a
built-in one: :class:`Circle`, :class:`Sphere`, :class:`SignedDistance`,
:class:`ByTag` (one geometry per tag; a ``dict`` is taken as one) and a CAD
model read by the ``gmsh`` package, :func:`from_gmsh`. :func:`tripart.refine` and
:class:`tripart.AdaptiveMesh` take one as ``geometry=`` (see
:doc:`/guide/geometry`). This layer knows nothing of meshes; it imports numpy,
and gmsh only when a model is read.

Examples
--------
>>> import numpy as np, tripart
>>> circle = tripart.geometry.Circle([0, 0], 2.0)
>>> circle(np.array([[1.0, 0.0], [0.0, 3.0]]), np.zeros(2, int)).tolist()
[[2.0, 0.0], [0.0, 2.0]]
"""

from .cad import CAD_SUFFIXES, GmshModel, from_gmsh, from_spec
from .shapes import ByTag, Circle, SignedDistance, Sphere, as_geometry, project, tag_keys

__all__ = [
    "CAD_SUFFIXES", "ByTag", "Circle", "GmshModel", "SignedDistance", "Sphere",
    "as_geometry", "from_gmsh", "from_spec", "project", "tag_keys",
]  # fmt: skip
