""":class:`tripart.AdaptiveMesh` on tetrahedra with ``geometry=``: face points onto it.

:meth:`TetMover.hook` gives the ``move`` of
:func:`tripart.refinement.tet_rounds.bisect_rounds` for one refine step of an
:class:`~tripart.refinement.adaptive.tets.AdaptiveTetMesh`. After each round of
bisection, before the next round takes its longest edges, the round's new
midpoints on an edge of a tracked face move onto the geometry as surface points
(dimension 2), with the rule of global refinement
(:mod:`tripart.refinement.onto_tets`): the tag of the faces on that edge, read
from the first of the geometry's tag arrays the ``face_data`` has, the lowest
other than 0 when the faces differ (on a curve between two tagged surfaces).
Every face on the edge counts, cut in this round or not, so the tag does not
depend on which side was bisected first. Every tetrahedron with a moved corner
is then checked positive (:func:`~tripart.refinement.onto_tets.check_moved_tets`);
a refusal raises before anything is committed. A midpoint found again (a region
coarsened and refined again) keeps the place it was moved to, and is not moved
twice. Point data and the transfer keep their linear interpolation along the
chord (:doc:`/guide/geometry`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ...core.tetmesh import TetMesh
from ..onto import _tags, apply_moves
from ..onto_tets import check_moved_tets, lowest_tags, prepare_tets
from ..tet_lookup import _Midpoints, _pair_keys

__all__ = ["TetMover"]


class TetMover:
    """The geometry of an adaptive tetrahedral mesh, and the tags of its input faces."""

    def __init__(self, mesh: TetMesh, geometry: object) -> None:
        self.geometry, self.key = prepare_tets(mesh, geometry)
        self.face_tag = _tags(mesh.face_data, self.key, len(mesh.faces))
        self.n_input = mesh.n_points

    def hook(self, mids: _Midpoints, root: np.ndarray, face_root: np.ndarray) -> Callable:
        """The ``move`` of one step: ``mids`` the step's midpoints, ``root`` and
        ``face_root`` the input tetrahedron and face of each row given to the rounds."""
        face_tag = self.face_tag[face_root]

        def move(points, n_old, tets, parent, faces, face_parent):
            if len(faces) == 0:
                return points
            f = np.asarray(faces, dtype=np.int64)
            pid = mids.find(_pair_keys(f, np.roll(f, -1, axis=1))).ravel()
            on = pid >= n_old  # new midpoints of the faces' edges
            ids, tags = lowest_tags(pid[on], np.repeat(face_tag[face_parent], 3)[on])
            done = apply_moves(self.geometry, points, ids, tags, np.full(len(ids), 2), self.key)
            if done is None:
                return points
            out, moved, ids, tags, old, new = done
            used = np.zeros(len(out), dtype=bool)  # the points as the round's mesh numbers them
            used[: self.n_input] = True
            used[tets.ravel()] = True
            check_moved_tets(out, tets, moved, (ids, tags, old, new), root[parent], None,
                             np.cumsum(used) - 1)  # fmt: skip
            return out

        return move
