""":class:`tripart.AdaptiveMesh` with ``geometry=``: edge points onto the true geometry.

The forest calls :class:`Mover` as each edge is split, before any child is
labelled from the new points, so the children's longest edges are those of the
moved points. An edge point takes the tag of the input edge its edge was cut from:
a line's tag (dimension 1); else, on a 3-D surface, the tag of the input triangle
the edge lies in (dimension 2); else (inside a 2-D mesh) it stays. The points of an
edge are made once and kept by the forest, so a coarsened and refined again region
gets the same moved points. :meth:`Mover.check` measures, before a step is
committed, every child that has a moved point (the regular children made in the
step, and every closure triangle) against the triangle it was cut from, as
:func:`tripart.refinement.onto.onto_geometry` does for global refinement; a
refusal leaves the hierarchy as it was.
"""

from __future__ import annotations

import numpy as np

from ...core.mesh import TriMesh
from ...core.robust import _measure_rows
from ..onto import _tags, bad_children, has_curves, moved_points, prepare, refuse
from .forest import Forest, take_rows


class Mover:
    """The forest's ``on_split``: new edge points of tagged edges moved by the geometry."""

    def __init__(self, mesh: TriMesh, forest: Forest, geometry: object, line_edges: np.ndarray):
        self.geometry, self.key = prepare(mesh, geometry)
        self.forest, self.dim = forest, mesh.dim
        e0 = len(mesh.edges)
        self.n_edges0 = e0
        self.is_line = np.zeros(e0, dtype=bool)
        self.line_tag = np.zeros(e0, dtype=np.int64)
        on = (line_edges >= 0) & has_curves(mesh, self.key)
        self.is_line[line_edges[on]] = True
        self.line_tag[line_edges[on]] = _tags(mesh.line_data, self.key, len(mesh.lines))[on]
        self.face_tag = _tags(mesh.cell_data, self.key, mesh.n_triangles)
        d = mesh.dim
        self.chord = np.full((0, d), np.nan)  # where each moved point was made (nan: not moved)
        self.tag = np.zeros(0, dtype=np.int64)

    def _targets(self, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tag and dimension (0: stays) of the points of edges ``e``."""
        f = self.forest
        r = e.astype(np.int64)
        while True:  # up to the input edge, or the inner edge of a node, it was cut from
            p = np.take(f.eparent, r)
            up = p >= 0
            if not up.any():
                break
            r[up] = p[up]
        inp = r < self.n_edges0
        line = np.zeros(len(r), dtype=bool)
        line[inp] = self.is_line[r[inp]]
        tags = np.zeros(len(r), dtype=np.int64)
        tags[line] = self.line_tag[r[line]]
        dims = np.where(line, 1, 0)
        if self.dim == 3:
            node = np.take(f.eown[:, 0], r[~line])
            tags[~line] = np.take(self.face_tag, np.take(f.root, node))
            dims[~line] = 2
        return tags, dims

    def _grow(self, n: int) -> None:
        if len(self.chord) < n:
            size = max(n, 2 * len(self.chord))
            self.chord = np.concatenate(
                [self.chord, np.full((size - len(self.chord), self.dim), np.nan)]
            )
            self.tag = np.concatenate([self.tag, np.zeros(size - len(self.tag), np.int64)])

    def __call__(self, e: np.ndarray, p0: int) -> None:
        f = self.forest
        n1 = f.n_div - 1
        ids = p0 + np.arange(len(e) * n1)
        self._grow(p0 + len(ids))
        self.chord[ids] = np.nan
        tags, dims = (np.repeat(a, n1) for a in self._targets(e))
        sel = dims > 0
        if not sel.any():
            return
        ids, tags, dims = ids[sel], tags[sel], dims[sel]
        pts = f.points
        old = take_rows(pts, ids)
        new = moved_points(self.geometry, pts, ids, tags, dims, self.key)
        changed = (new != old).any(axis=1)
        pts[ids] = new  # (a view of the forest's points: written through)
        self.chord[ids[changed]] = old[changed]
        self.tag[ids[changed]] = tags[changed]

    def check(self, first_node: int, lv) -> None:
        """``ValueError`` if a child with a moved point, among the nodes from
        ``first_node`` on and the closure triangles of the leaves ``lv``, is flat or
        turned against the triangle it was cut from."""
        f = self.forest
        self._grow(len(f.points))
        moved = ~np.isnan(self.chord[: len(f.points), 0])
        if not moved.any():
            return
        nodes = np.arange(first_node, f.n_nodes)
        green = np.flatnonzero(lv.green >= 0)
        kids = np.concatenate([take_rows(f.tri, nodes).astype(np.int64),
                               np.take(lv.gid, lv.tri[green]).astype(np.int64)])  # fmt: skip
        cut_from = np.concatenate([np.take(f.parent, nodes), lv.node[green]]).astype(np.int64)
        has = moved[kids].any(axis=1)
        kids, cut_from = kids[has], cut_from[has]
        if len(kids) == 0:
            return
        parents_xyz = np.take(f.points, take_rows(f.tri, cut_from), axis=0)
        bad = bad_children(f.points, kids, parents_xyz)
        if bad.any():
            j = int(np.flatnonzero(bad)[0])
            p = int(kids[j][moved[kids[j]]][0])
            local = np.flatnonzero(lv.gid == p)
            flat = bool(_measure_rows(f.points, kids[j : j + 1]).flat[0])
            refuse(int(f.root[cut_from[j]]), None, int(local[0]) if len(local) else p,
                   self.chord[p], f.points[p], int(self.tag[p]), flat)  # fmt: skip
