"""Files: reading and writing meshes through meshio, with data and tags carried.

:func:`read` and :func:`write` (in :mod:`.reading` and :mod:`.writing`, imported with meshio on
first use) take any format meshio knows. Beside them: atomic files
(:mod:`.atomic`), the per-format adapters (:mod:`.formats`), tripart's own VTU
and XDMF writers (:mod:`.vtu`, :mod:`.xdmf`), Gmsh tags and entities
(:mod:`.gmsh`, :mod:`.gmsh_entities`), scikit-fem's facet masks (:mod:`.skfem`,
:mod:`.skfem_tets`) and
its meshes in memory (:func:`to_skfem`, :func:`from_skfem` in :mod:`.skfem_mesh`),
partitioned ``.pvtu`` output (:mod:`.pieces`) and per-facet cell data
(:mod:`.celldata`).

**Reading.** :func:`read` turns any file meshio can read into a :class:`~tripart.TriMesh`:
every ``triangle`` block is concatenated into one triangle array (with its
cell data), every ``line`` block into ``TriMesh.lines`` (with its cell data as
``line_data``: Gmsh physical groups arrive as ``gmsh:physical`` and
``gmsh:geometrical``), and ``field_data`` (Gmsh physical names) is kept. Other
cell types are dropped with a warning that names them; a file without
triangles is a ``ValueError`` that names the cell types it has. A file with
``tetra`` cells is read as a :class:`~tripart.TetMesh` instead, its triangles
as the faces with their data, and a TetMesh is written as tetrahedra and
triangles (:mod:`.tets`).

**Data about facets and groups.** scikit-fem's facet masks ``skfem:b:NAME``
are read as tagged lines (faces, in a ``MeshTet`` file), split with the mesh, and
written back as masks of the children (``tripart.io.skfem``,
``tripart.io.skfem_tets``). Every Gmsh physical group of every entity is
kept: ``gmsh:physical`` is the first (0: none; no key when the file has no
groups), ``gmsh:physical:TAG`` marks each further one, read from a Gmsh 4.1
file's ``$Entities`` or from Gmsh 2.2's repeated elements, and written back
the same way (``tripart.io.gmsh``, ``tripart.io.gmsh_entities``). Other cell data
named like a per-facet encoding is carried per cell with a warning
(``tripart.io.celldata``).

**Dimension.** Most formats store three coordinates even for a planar mesh.
When the third coordinate of every point is exactly zero, :func:`read` drops
it, so a 2-D mesh stays 2-D through a round trip (``dim=3`` keeps it).

**Writing.** :func:`write` writes under a short temporary name beside the target (XDMF: the
``.xdmf`` and its ``.h5``) and renames into place only when every file is
complete, so a failure leaves no file behind and an existing file is kept.
Binary wherever the format has it: VTU as appended binary data, raw or
compressed by ``compression`` (zlib or lzma, in blocks on threads), Gmsh, STL,
VTK and PLY binary. Points are padded to 3-D for formats that need it. Formats that
store triangles only (STL, OFF, OBJ) lose the lines, with a warning, and data a
format cannot store is named in a warning (:func:`write_files` returns what the
files hold). In other formats every cell data key
must exist on every block: a key that only the triangles (or only the lines)
have is filled with 0 (integers) or NaN (floats) on the other kind, so after
a round trip both ``cell_data`` and ``line_data`` hold it. ``.msh`` is written
as Gmsh 4.1 (binary): the physical and geometrical tags of triangles and lines,
and the physical names, survive. Cells are written in blocks by tag pair, and
nodes by entity (a node on a line belongs to its curve, the others to their
surface), so cells and points come back grouped that way, in another order
when the mesh was not already grouped. Gmsh stores data as doubles: integer
data comes back as float. ``file_format="gmsh22"`` writes Gmsh 2.2, which
keeps the order but not cell data other than the tags (meshio 5.3 cannot read
Gmsh 2.2 ``$ElementData`` back). Messages meshio prints are turned into warnings.

Examples
--------
>>> import tripart
>>> tripart.io.formats("mesh.msh"), tripart.io.output_format("mesh.stl")
(['gmsh', 'ansys'], 'stl')
>>> "gmsh22" in tripart.io.writer_names()
True
>>> m = tripart.io.to_meshio(tripart.examples.example("pentagon"), "vtu")
>>> [c.type for c in m.cells], m.points.shape
(['triangle', 'line'], (14, 3))
>>> back = tripart.io.from_meshio(m)
>>> back.points.shape, back.lines.shape, sorted(back.line_data)
((14, 2), (14, 2), ['boundary'])
"""

import importlib

#: the functions available here, by the module that defines them (imported on first access)
PUBLIC = {
    "formats": ".registry", "writer_names": ".registry", "read": ".reading",
    "from_meshio": ".reading", "output_format": ".writing", "to_meshio": ".writing",
    "write": ".writing", "write_files": ".writing", "read_pieces": ".pieces",
    "to_skfem": ".skfem_mesh", "from_skfem": ".skfem_mesh",
}  # fmt: skip
#: types in the results of those functions, from the modules that define them
TYPES = {"Written": ".adapters"}

__all__ = list(PUBLIC) + list(TYPES)


def __getattr__(name: str):
    if name in PUBLIC or name in TYPES:
        where = PUBLIC.get(name) or TYPES[name]
        return getattr(importlib.import_module(where, __name__), name)
    raise AttributeError(f"module 'tripart.io' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(PUBLIC) | set(TYPES))
