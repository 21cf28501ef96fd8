"""8T-LE on marked tetrahedra, kept conforming by the skeleton closure (:doc:`/design/tetrahedra`).

The family ``"8t-le"`` of :class:`tripart.AdaptiveMesh` on a tetrahedral mesh:

1. **Marking.** All six edges of every target are *split* edges.
2. **Face rule.** Whenever a face has a split edge, its longest edge (the global
   edge order of :func:`tripart.refinement.tets.edge_order`) is split too; repeat
   until nothing changes (:func:`closed_split_edges`, array operations over all
   faces per sweep; every sweep only adds longer edges, so it ends).
3. **Patterns by bisection.** Every tetrahedron with a split edge is bisected at
   its longest split edge; its children keep the parent's other edges whole
   (the two halves and the two new edges are not split) and are bisected in the
   next round at their longest split edge, until no tetrahedron holds a split
   edge (:func:`closure_rounds`, the rounds of
   :func:`tripart.refinement.tet_rounds.bisect_rounds` driven by the split edges
   instead of by hanging points; at most three rounds).

With all six edges split this is 8T-LE itself (step 1 bisects ``AB``, step 2 the
``A`` half at the longest edge of the original face ``ACD`` and the ``B`` half at
that of ``BCD``, step 3 each grandchild at the one original edge it holds); with
fewer, it is the restriction of that sequence to the split edges: the
Plaza–Carey partial patterns, with no table but the ``le`` bisection's. Every
face of the mesh is cut by the 2-D longest-edge pattern of its own split edges
(longest edge first, then each half at its one original edge), whichever side
cuts it, and a face made inside a tetrahedron has one original edge, cut at its
midpoint from both sides alike: so the result conforms. Each child is a node of
the bisection forest, so coarsening, transfer and level meshes are the forest's.
"""

from __future__ import annotations

import numpy as np

from ...core.tetmesh import TetMesh
from ..tet_lookup import BASE, _Midpoints, _tet_edge_keys
from ..tet_rounds import TetRounds, bisect_rounds
from ..tets import edge_order

__all__ = ["closed_split_edges", "closure_rounds"]

#: the local edges (into 01 02 03 12 13 23) of the four faces of a tetrahedron
FACE_EDGES = np.array([[3, 4, 5], [1, 2, 5], [0, 2, 4], [0, 1, 3]])


def _face_longest(sq: np.ndarray, key: np.ndarray) -> np.ndarray:
    """``(m, 4)`` local edge of the longest edge of each face of each tetrahedron."""
    s, k = sq[:, FACE_EDGES], key[:, FACE_EDGES]  # (m, 4, 3)
    cand = s == s.max(axis=2, keepdims=True)
    at = np.where(cand, k, np.iinfo(np.int64).max).argmin(axis=2)
    return np.take_along_axis(np.broadcast_to(FACE_EDGES, s.shape), at[..., None], 2)[..., 0]


def closed_split_edges(points: np.ndarray, tets: np.ndarray, target: np.ndarray
                       ) -> tuple[np.ndarray, int]:  # fmt: skip
    """The split edges of the closure: all six edges of each ``target`` tetrahedron,
    closed by the face rule. Returns their sorted keys ``lo * BASE + hi`` and the
    number of sweeps that added edges."""
    mesh = TetMesh(points, tets, validate=False)
    l2, key = edge_order(mesh)
    te = mesh.tet_edges
    longest = np.take_along_axis(te, _face_longest(l2[te], key[te]), axis=1)  # (m, 4)
    split = np.zeros(len(mesh.edges), dtype=bool)
    split[te[target].ravel()] = True
    sweeps = 0
    while True:
        hit = split[te[:, FACE_EDGES]].any(axis=2)  # (m, 4): a face with a split edge
        need = longest[hit]
        if split[need].all():
            break
        split[need] = True
        sweeps += 1
    e = mesh.edges[split]
    return np.sort(e[:, 0] * BASE + e[:, 1]), sweeps


def closure_rounds(points, tets, target, mids: _Midpoints, faces, point_data, on_faces=None,
                   move=None) -> TetRounds:  # fmt: skip
    """8T-LE on the ``target`` tetrahedra with the skeleton closure: the split edges of
    :func:`closed_split_edges`, then rounds of bisection at each tetrahedron's longest
    split edge until none holds one. The arguments and the returned tuple are those
    of :func:`tripart.refinement.tet_rounds.bisect_rounds` (``on_faces`` is told of
    every round the same way; a ``move`` hook is passed on where ``bisect_rounds`` takes
    one), so the forest records the same nodes."""
    split, _ = closed_split_edges(points, tets, target)
    target = np.isin(_tet_edge_keys(tets), split).any(axis=1)
    more = {} if move is None else {"move": move}
    return bisect_rounds(points, tets, target, mids, faces, point_data, on_faces,
                         split=split, **more)  # fmt: skip
