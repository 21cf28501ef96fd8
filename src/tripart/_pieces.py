"""Partitioned output of block refinement: ``.vtu`` pieces and their ``.pvtu`` index.

Layout for ``OUT.pvtu``: the pieces ``OUT/OUT_0000.vtu`` ... in a folder
named after the index, each with point data ``global_id`` (int64) and cell
data ``parent`` (the input triangle) next to the input's data. Shared points
appear in every piece that uses them, with the same ``global_id``.

Atomic: pieces are written (each to a temporary name, then renamed) into a
temporary folder beside the output; only when every piece is there is the
folder renamed to ``OUT/`` and the index written (temporary file, then
rename). A failed or interrupted run removes the temporary folder, so no index
ever names a missing piece and nothing is left behind.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from xml.sax.saxutils import quoteattr

import meshio
import numpy as np

from ._files import write_text_atomic
from .mesh import TriMesh

#: VTK names of the numpy types the pieces hold
_VTK_TYPES = {
    "float64": "Float64", "float32": "Float32", "int64": "Int64", "int32": "Int32",
    "int16": "Int16", "int8": "Int8", "uint64": "UInt64", "uint32": "UInt32",
    "uint16": "UInt16", "uint8": "UInt8",
}  # fmt: skip


def piece_name(stem: str, index: int) -> str:
    return f"{stem}_{index:04d}.vtu"


def write_piece(
    path: str | os.PathLike,
    points: np.ndarray,
    triangles: np.ndarray,
    point_data: Mapping[str, np.ndarray],
    cell_data: Mapping[str, np.ndarray],
) -> int:
    """Write one piece (binary ``.vtu``, uncompressed) atomically; returns its size in bytes."""
    path = Path(path)
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    m = meshio.Mesh(
        pts, [("triangle", np.asarray(triangles))], point_data=dict(point_data),
        cell_data={k: [np.asarray(v)] for k, v in cell_data.items()},
    )  # fmt: skip
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        meshio.vtu.write(str(tmp), m, binary=True, compression=None)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path.stat().st_size


def _arrays(data: Mapping[str, np.ndarray]) -> str:
    out = []
    for key, val in data.items():
        val = np.asarray(val)
        comps = int(np.prod(val.shape[1:])) if val.ndim > 1 else 1
        vtk = _VTK_TYPES.get(val.dtype.name)
        if vtk is None:
            raise ValueError(f"data {key!r} of type {val.dtype} cannot go into a .pvtu index")
        extra = f' NumberOfComponents="{comps}"' if comps > 1 else ""
        out.append(f'      <PDataArray type="{vtk}" Name={quoteattr(key)}{extra}/>\n')
    return "".join(out)


def index_text(
    sources: list[str], point_data: Mapping[str, np.ndarray], cell_data: Mapping[str, np.ndarray]
) -> str:
    """The ``.pvtu`` XML naming ``sources`` (paths relative to the index), with the data
    arrays of the pieces (one row of each is enough: names, types, components)."""
    pieces = "".join(f"    <Piece Source={quoteattr(s)}/>\n" for s in sources)
    return (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="PUnstructuredGrid" version="0.1" byte_order="LittleEndian">\n'
        '  <PUnstructuredGrid GhostLevel="0">\n'
        f"    <PPointData>\n{_arrays(point_data)}    </PPointData>\n"
        f"    <PCellData>\n{_arrays(cell_data)}    </PCellData>\n"
        '    <PPoints>\n      <PDataArray type="Float64" NumberOfComponents="3"/>\n'
        f"    </PPoints>\n{pieces}  </PUnstructuredGrid>\n</VTKFile>\n"
    )


class PieceFolder:
    """The temporary folder pieces go to, and the final swap into place (see module doc).

    Created beside ``index`` (``OUT.pvtu``); ``folder`` is absolute, so tasks on
    other machines of a shared file system can write to it.
    """

    def __init__(self, index: str | os.PathLike):
        self.index = Path(index).absolute()
        self.stem = self.index.stem
        self.final = self.index.with_suffix("")
        parent = self.index.parent
        if not parent.is_dir():
            raise FileNotFoundError(f"output folder {str(parent)!r} does not exist")
        if self.final.exists() and not _ours(self.final, self.stem):
            raise FileExistsError(
                f"{str(self.final)!r} exists and holds other files than {self.stem}'s pieces; "
                "move it or choose another output name"
            )
        try:
            self.folder = Path(tempfile.mkdtemp(prefix=f".{self.stem}.", suffix=".tmp",
                                                dir=parent))  # fmt: skip
        except OSError as exc:
            raise PermissionError(f"cannot write in {str(parent)!r}: {exc.strerror}") from None
        os.chmod(self.folder, 0o777 & ~_umask())

    def piece(self, i: int) -> Path:
        return self.folder / piece_name(self.stem, i)

    def commit(self, n_pieces: int, point_data: Mapping, cell_data: Mapping) -> Path:
        """Move the pieces into place and write the index naming them."""
        names = [piece_name(self.stem, i) for i in range(n_pieces)]
        missing = [n for n in names if not (self.folder / n).is_file()]
        if missing:
            raise RuntimeError(f"{len(missing)} pieces were not written (first: {missing[0]})")
        with contextlib.suppress(FileNotFoundError):
            self.index.unlink()  # the old index first: it never names a missing piece
        old = None
        if self.final.exists():
            old = self.final.with_name(f".{self.stem}.old.{os.getpid()}")
            os.replace(self.final, old)
        os.replace(self.folder, self.final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        text = index_text([f"{self.stem}/{n}" for n in names], point_data, cell_data)
        return write_text_atomic(self.index, text)

    def discard(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


def _ours(folder: Path, stem: str) -> bool:
    pattern = re.compile(rf"{re.escape(stem)}_\d{{4,}}\.vtu")
    return folder.is_dir() and all(pattern.fullmatch(p.name) for p in folder.iterdir())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def piece_sources(index: str | os.PathLike) -> list[Path]:
    """The piece files an ``.pvtu`` index names, resolved beside the index."""
    index = Path(index)
    text = index.read_text(encoding="utf-8")
    sources = re.findall(r"<Piece\s+Source=\"([^\"]+)\"", text)
    if "PUnstructuredGrid" not in text or not sources:
        raise ValueError(f"{str(index)!r} is not a .pvtu index of pieces")
    return [index.parent / s for s in sources]


def read_pieces(index: str | os.PathLike) -> TriMesh:
    """Merge the pieces of a ``.pvtu`` index back into one :class:`~tripart.TriMesh`.

    Points are merged by their ``global_id`` and put at that row (so the
    result numbers its points like :func:`tripart.refine`), triangles are
    concatenated piece by piece; point data (``global_id`` dropped) and cell
    data (``parent`` kept) are carried. For meshes that fit in memory.
    Raises ``FileNotFoundError``, or ``ValueError`` for a piece without
    ``global_id`` or ids that do not cover ``0 .. n-1``.
    """
    index = Path(index)
    if not index.is_file():
        raise FileNotFoundError(f"no such file: {str(index)!r}")
    parts = []
    for src in piece_sources(index):
        if not src.is_file():
            raise FileNotFoundError(f"{str(index)!r} names a missing piece {str(src)!r}")
        m = meshio.read(str(src), file_format="vtu")
        if "global_id" not in m.point_data:
            raise ValueError(f"piece {str(src)!r} has no point data 'global_id'")
        tri = np.concatenate([c.data for c in m.cells if c.type == "triangle"])
        cdata = {k: np.concatenate(v) for k, v in m.cell_data.items()}
        parts.append((m.points, tri, dict(m.point_data), cdata))
    n = 1 + max((int(p[2]["global_id"].max()) for p in parts if len(p[0])), default=-1)
    dim = 3 if any(len(p[0]) and np.any(p[0][:, 2] != 0) for p in parts) else 2
    points = np.full((n, dim), np.nan)
    seen = np.zeros(n, dtype=bool)
    pdata: dict[str, np.ndarray] = {}
    tris, cdata = [], {}
    for pts, tri, pd, cd in parts:
        gid = pd.pop("global_id").astype(np.int64)
        points[gid] = pts[:, :dim]
        seen[gid] = True
        for k, v in pd.items():
            if k not in pdata:
                pdata[k] = np.zeros((n,) + v.shape[1:], dtype=v.dtype)
            pdata[k][gid] = v
        tris.append(gid[tri])
        for k, v in cd.items():
            cdata.setdefault(k, []).append(v)
    if not seen.all():
        raise ValueError(f"{str(index)!r}: global ids do not cover 0 .. {n - 1}")
    triangles = np.concatenate(tris) if tris else np.empty((0, 3), dtype=np.int64)
    cells = {k: np.concatenate(v) for k, v in cdata.items()}
    return TriMesh(points, triangles, pdata, cells)
