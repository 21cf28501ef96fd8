"""Reading any file meshio reads into a :class:`~tripart.TriMesh` (what each format keeps is
described in :mod:`tripart.io`), with the readers that loop at the end of a truncated file
guarded.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import meshio
import numpy as np

from . import celldata as _celldata
from . import gmsh as _gmsh
from . import gmsh_entities as _gmsh_entities
from . import skfem as _skfem
from . import tets as _tets
from . import vtu as _vtu
from ..core.mesh import TriMesh
from ..core.tetmesh import TetMesh
from .registry import _maps, _meshio_messages, formats

#: meshio readers that loop for ever at the end of a truncated file (``readline`` returning
#: ``""`` in a ``while True``), with the mode they open the file in: they read through an
#: :class:`_EndGuard`. Found by truncating a file of every format meshio writes at five
#: points (tests/test_reliability_inputs.py repeats that over every format, so a reader that
#: starts looping after a meshio update fails there).
_LOOPS_AT_END = {"ansys": "rb", "mdpa": "rb", "off": "r", "ply": "rb", "tecplot": "r", "wkt": "r"}


class _EndGuard:
    """A file that raises ``EOFError`` when read again and again at its end.

    Delegates everything to ``raw`` (numpy's ``fromfile`` uses its ``fileno``, ``tell``
    and ``seek``); ``read`` and ``readline`` count the empty results in a row and raise
    after :attr:`LIMIT`, which no reader that stops at the end reaches.
    """

    LIMIT = 1000

    def __init__(self, raw: Any):
        self._raw, self._empty = raw, 0

    def _count(self, got: Any) -> Any:
        self._empty = 0 if got else self._empty + 1
        if self._empty > self.LIMIT:
            raise EOFError("the file ends before the mesh does (truncated?)")
        return got

    def read(self, *args: Any) -> Any:
        return self._count(self._raw.read(*args))

    def readline(self, *args: Any) -> Any:
        return self._count(self._raw.readline(*args))

    def __iter__(self) -> Any:
        return iter(self.readline, self._raw.read(0))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._raw, name)


def _check_wkt(path: Path) -> None:
    """``EOFError`` for a WKT text whose parentheses do not close at its end.

    meshio matches a TIN with one regular expression whose float pattern can match a
    digit run in many ways, so on a text that does not match (a cut file) the match
    backtracks for a time that grows exponentially with the length: a 150-character cut
    took 3 s. A whole TIN ends with its closing parenthesis and balances them; checking
    that is one pass over the text.
    """
    text = path.read_text(errors="replace").rstrip()
    if not text.endswith(")") or text.count("(") != text.count(")"):
        raise EOFError("the text ends before the TIN does: its parentheses do not close "
                       "(truncated?)")  # fmt: skip


def _read_with(reader: Any, path: Path, fmt: str) -> Any:
    """``reader`` (a meshio reader) on ``path``, through :class:`_EndGuard` where it loops."""
    if fmt == "wkt":
        _check_wkt(path)
    mode = _LOOPS_AT_END.get(fmt)
    if mode is None:
        return reader(str(path))
    with open(path, mode) as raw:
        return reader(_EndGuard(raw))



# -- reading ----------------------------------------------------------------------------
def read(
    path: str | os.PathLike, file_format: str | None = None, dim: int | None = None
) -> TriMesh | TetMesh:
    """Read a triangle or tetrahedral mesh from any file meshio reads (see :mod:`tripart.io`).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    file_format : str, optional
        A meshio format; default from the extension (``.msh``: Gmsh, then ANSYS).
    dim : {None, 2, 3}, optional
        ``None`` drops an all-zero third coordinate; ``3`` keeps three coordinates; ``2``
        requires the third to be zero.

    Returns
    -------
    TriMesh or TetMesh
        The triangles, lines, point, cell, line and field data; a
        :class:`~tripart.TetMesh` when the file has tetrahedra (its triangles are the
        faces, with their data as ``face_data``; see :mod:`tripart.io.tets`).

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    ValueError
        Naming the file and the problem (unknown format, unreadable, no triangles, an
        invalid mesh).

    Examples
    --------
    >>> import os, tempfile, tripart
    >>> path = os.path.join(tempfile.mkdtemp(), "pentagon.vtu")
    >>> _ = tripart.io.write(tripart.examples.example("pentagon"), path)
    >>> mesh = tripart.io.read(path)
    >>> mesh.points.shape, mesh.triangles.shape, mesh.lines.shape
    ((14, 2), (12, 3), (14, 2))
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such file: {str(path)!r}")
    readers = _maps()[0]
    candidates = [file_format] if file_format else formats(path)
    errors = []
    for fmt in candidates:
        if fmt not in readers:
            raise ValueError(f"unknown mesh format {fmt!r}; known: {', '.join(sorted(readers))}")
        try:
            with _meshio_messages():
                fast = _vtu.read(str(path)) if fmt == "vtu" else None  # raw appended data
                m = fast if fast is not None else _read_with(readers[fmt], path, fmt)
            break
        except Exception as exc:  # noqa: BLE001 -- meshio raises many types on bad files
            why = " ".join(str(exc).split()) or f"not a readable {fmt} file"  # one line
            errors.append(f"as {fmt}: {why} ({type(exc).__name__})")
    else:
        raise ValueError(f"cannot read {str(path)!r} " + "; ".join(errors))
    entities = _gmsh_entities.read_entities(path) if fmt == "gmsh" else None
    try:
        return _from_meshio(m, dim, entities)
    except ValueError as exc:
        raise ValueError(f"{str(path)!r}: {exc}") from None


def _concat(blocks: list[int], data: Mapping[str, list], n: int, what: str) -> dict:
    """Per-block data of ``blocks`` concatenated; keys not given for all ``n`` blocks
    (meshio's Gmsh 4.1 reader skips blocks without a physical tag) are dropped."""
    out = {}
    for key, per_block in data.items():
        if len(per_block) != n:
            warnings.warn(
                f"{what} {key!r} is not given for every block; it is dropped", stacklevel=4
            )
            continue
        arrays = [np.asarray(per_block[i]) for i in blocks]
        if len({a.shape[1:] for a in arrays}) > 1:
            warnings.warn(f"{what} {key!r} has different shapes per block; dropped", stacklevel=4)
            continue
        out[key] = np.concatenate(arrays)
    return out


def from_meshio(m: meshio.Mesh, dim: int | None = None) -> TriMesh | TetMesh:
    """A :class:`~tripart.TriMesh` from a ``meshio.Mesh``, as :func:`read` builds it.

    Parameters
    ----------
    m : meshio.Mesh
        The mesh: its triangle and line blocks are kept.
    dim : {None, 2, 3}, optional
        As in :func:`read`.

    Returns
    -------
    TriMesh or TetMesh
        The mesh with its data (a TetMesh when ``m`` has tetrahedra); ``ValueError`` if
        it has no triangles or tetrahedra, or is invalid.
    """
    return _from_meshio(m, dim, None)


def _tagged(conn: np.ndarray, data: dict, merge: bool) -> tuple[np.ndarray, dict]:
    """Cells given once per physical group merged (``merge``: not needed for Gmsh 4.1,
    whose entities hold all their groups); further-group keys a kind lacks dropped."""
    if merge:
        conn, data = _gmsh.merge_duplicates(conn, data)
    extra = _gmsh.extra_tags(data).values()
    return conn, {k: v for k, v in data.items() if k not in extra or np.any(v)}


def _from_meshio(
    m: meshio.Mesh, dim: int | None, entities: dict | None
) -> TriMesh | TetMesh:
    types = [c.type for c in m.cells]
    if "tetra" in types:
        return _tets.from_meshio(m, entities)
    tri_blocks = [i for i, t in enumerate(types) if t == "triangle"]
    line_blocks = [i for i, t in enumerate(types) if t == "line"]
    if not tri_blocks:
        found = ", ".join(f"{t} ({n})" for t, n in _counts(m).items()) or "no cells at all"
        raise ValueError(f"no triangle cells; found {found}")
    dropped = {t: n for t, n in _counts(m).items() if t not in ("triangle", "line")}
    if dropped:
        names = ", ".join(f"{n} {t}" for t, n in dropped.items())
        warnings.warn(f"cells other than triangles and lines are dropped: {names}", stacklevel=3)
    points = np.asarray(m.points, dtype=np.float64)
    if points.ndim == 2 and points.shape[1] == 3 and dim != 3:
        if not np.any(points[:, 2]):
            points = points[:, :2]
        elif dim == 2:
            raise ValueError("dim=2 asked for, but the points have non-zero z coordinates")
    tags = _gmsh.aligned_tags(m, entities)
    triangles, cell_data = _tagged(
        np.concatenate([m.cells[i].data for i in tri_blocks]),
        _concat(tri_blocks, tags, len(types), "cell data"), entities is None,
    )
    lines, line_data = np.empty((0, 2), dtype=np.int64), dict[str, np.ndarray]()
    if line_blocks:
        lines, line_data = _tagged(
            np.concatenate([m.cells[i].data for i in line_blocks]),
            _concat(line_blocks, tags, len(types), "line data"), entities is None,
        )
    mesh = TriMesh(
        points, triangles,
        point_data={k: v for k, v in m.point_data.items() if k != "gmsh:dim_tags"},
        cell_data=cell_data, lines=lines, line_data=line_data, field_data=dict(m.field_data),
    )  # fmt: skip
    _celldata.warn_facet_keys(cell_data)
    return _skfem.decode(mesh)


def _counts(m: meshio.Mesh) -> dict[str, int]:
    out: dict[str, int] = {}
    for c in m.cells:
        out[c.type] = out.get(c.type, 0) + len(c.data)
    return out
