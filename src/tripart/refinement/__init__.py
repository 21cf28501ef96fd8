"""Refinement of whole meshes by the partitions' tables.

:mod:`~tripart.refinement.uniform` refines every triangle (global refinement,
:func:`tripart.refine`), built from the canonical labelling
(:mod:`~tripart.refinement.labelling`), ids by formula
(:mod:`~tripart.refinement.ids`) and the interpolation of point data
(:mod:`~tripart.refinement.interpolation`), and with ``geometry=`` the new
boundary points moved onto it, every move checked
(:mod:`~tripart.refinement.onto`; on the faces of tetrahedral meshes,
:mod:`~tripart.refinement.onto_tets`); :mod:`~tripart.refinement.local`
refines marked triangles and closes the mesh conformingly;
:mod:`tripart.refinement.adaptive` keeps the hierarchy (refine, coarsen,
transfer); :mod:`tripart.refinement.blocks` refines in blocks, on threads or
Dask workers, to partitioned files.

(The layer is ``refinement``, not ``refine``, because ``tripart.refine`` is the
function users call.)
"""
