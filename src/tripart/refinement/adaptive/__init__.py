"""The adaptive hierarchy: :class:`~tripart.refinement.adaptive.hierarchy.AdaptiveMesh`.

The forest of refined triangles (:mod:`.forest`), the conforming closure of a
marking (:mod:`.closure`), P1 transfer between levels (:mod:`.transfer`), the
certified bound on the smallest angle (:mod:`.bound`) and new edge points moved onto
the true geometry (:mod:`.onto`). For tetrahedra, the bisection forest of
:mod:`.tets` (what ``AdaptiveMesh`` builds for a ``TetMesh``).
"""
