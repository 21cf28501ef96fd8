"""Partitioned output of block refinement: ``.vtu`` pieces and their ``.pvtu`` index.

Layout for ``OUT.pvtu``: the pieces ``OUT/OUT_0000.vtu`` ... in a folder
named after the index, each with point data ``global_id`` (int64) and cell
data ``parent`` (the input triangle) next to the input's data. Shared points
appear in every piece that uses them, with the same ``global_id``.

Line cells (the input's boundary lines, split) follow the triangles of a
piece, with their data and ``parent``: the input line they lie in (all the
segments of a line are in one piece, in order, so that is their order too).
As in :func:`tripart.io.write`, every cell has every key: a key that only
triangles (or only lines) have is filled with 0 or NaN on the other kind. The
index says which keys are whose, in a comment that VTK readers skip, so
:func:`read_pieces` gives back the cell data and line data of
:func:`tripart.refine` exactly.

Atomic: pieces are written (each to a temporary name, then renamed) into a
temporary folder beside the output; only when every piece is there is the
folder renamed to ``OUT/`` and the index written (temporary file, then
rename). A failed or interrupted run removes the temporary folder, so no index
ever names a missing piece and nothing is left behind.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .atomic import remove_stale, temp_prefix, write_text_atomic
from .xmltext import quoteattr
from ..core.mesh import TriMesh

#: VTK names of the numpy types the pieces hold
_VTK_TYPES = {
    "float64": "Float64", "float32": "Float32", "int64": "Int64", "int32": "Int32",
    "int16": "Int16", "int8": "Int8", "uint64": "UInt64", "uint32": "UInt32",
    "uint16": "UInt16", "uint8": "UInt8",
}  # fmt: skip


#: the comment of the index naming the cell data keys of triangles and of lines (JSON, with
#: every ``-`` escaped, as a comment holds no ``--``)
_NOTE = "tripart cell data keys:"
_DASH = "\\u002d"


def piece_name(stem: str, index: int) -> str:
    return f"{stem}_{index:04d}.vtu"


def _fill(like: np.ndarray, n: int) -> np.ndarray:
    value = np.nan if np.issubdtype(like.dtype, np.inexact) else 0
    return np.full((n,) + like.shape[1:], value, dtype=like.dtype)


def write_piece(
    path: str | os.PathLike,
    points: np.ndarray,
    triangles: np.ndarray,
    point_data: Mapping[str, np.ndarray],
    cell_data: Mapping[str, np.ndarray],
    lines: np.ndarray | None = None,
    line_data: Mapping[str, np.ndarray] | None = None,
) -> int:
    """Write one piece (binary ``.vtu``, uncompressed) atomically; returns its size in bytes.

    ``line_data`` (``None``: no lines in the output) gives every key of the lines, so
    that every piece has the same arrays, with or without lines of its own."""
    path = Path(path)
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    triangles = np.asarray(triangles)
    cells, data = [("triangle", triangles)], {k: [np.asarray(v)] for k, v in cell_data.items()}
    if line_data is not None:
        lines = np.empty((0, 2), dtype=np.int64) if lines is None else np.asarray(lines)
        n, k = len(triangles), len(lines)
        for key, val in line_data.items():
            val = np.asarray(val)
            if key not in data:
                data[key] = [_fill(val, n)]
            elif data[key][0].dtype != val.dtype:  # one type over the cells of a piece
                kind = np.result_type(data[key][0], val)
                data[key], val = [data[key][0].astype(kind)], val.astype(kind)
            data[key].append(val)
        for blocks in data.values():
            if len(blocks) == 1:
                blocks.append(_fill(blocks[0], k))
        if k:
            cells.append(("line", lines))
        else:
            data = {key: blocks[:1] for key, blocks in data.items()}
    import meshio

    m = meshio.Mesh(pts, cells, point_data=dict(point_data), cell_data=data)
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
    sources: list[str], point_data: Mapping[str, np.ndarray], cell_data: Mapping[str, np.ndarray],
    line_data: Mapping[str, np.ndarray] | None = None,
) -> str:  # fmt: skip
    """The ``.pvtu`` XML naming ``sources`` (paths relative to the index), with the data
    arrays of the pieces (one row of each is enough: names, types, components) and,
    with ``line_data``, the comment that says which cell data keys are the lines'."""
    pieces = "".join(f"    <Piece Source={quoteattr(s)}/>\n" for s in sources)
    cells = dict(cell_data)
    note = ""
    if line_data:
        for key, val in line_data.items():
            tri = cells.setdefault(key, val)
            cells[key] = tri.astype(np.result_type(tri, val))
        keys = json.dumps({"triangle": list(cell_data), "line": list(line_data)})
        note = f"    <!-- {_NOTE} {keys.replace('-', _DASH)} -->\n"
    return (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="PUnstructuredGrid" version="0.1" byte_order="LittleEndian">\n'
        '  <PUnstructuredGrid GhostLevel="0">\n'
        f"    <PPointData>\n{_arrays(point_data)}    </PPointData>\n"
        f"{note}    <PCellData>\n{_arrays(cells)}    </PCellData>\n"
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
            remove_stale(parent)  # what killed runs left (see tripart.io.atomic)
            self.folder = Path(tempfile.mkdtemp(prefix=f"{temp_prefix()}{self.stem}.",
                                                suffix=".tmp", dir=parent))  # fmt: skip
        except OSError as exc:
            raise PermissionError(f"cannot write in {str(parent)!r}: {exc.strerror}") from None
        os.chmod(self.folder, 0o777 & ~_umask())

    def piece(self, i: int) -> Path:
        return self.folder / piece_name(self.stem, i)

    def commit(
        self, n_pieces: int, point_data: Mapping, cell_data: Mapping,
        line_data: Mapping | None = None,
    ) -> Path:  # fmt: skip
        """Move the pieces into place and write the index naming them."""
        names = [piece_name(self.stem, i) for i in range(n_pieces)]
        missing = [n for n in names if not (self.folder / n).is_file()]
        if missing:
            raise RuntimeError(f"{len(missing)} pieces were not written (first: {missing[0]})")
        with contextlib.suppress(FileNotFoundError):
            self.index.unlink()  # the old index first: it never names a missing piece
        old = None
        if self.final.exists():
            old = self.final.with_name(f"{temp_prefix()}old-{self.stem}")
            os.replace(self.final, old)
        os.replace(self.folder, self.final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        text = index_text([f"{self.stem}/{n}" for n in names], point_data, cell_data, line_data)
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


def cell_keys(index: str | os.PathLike) -> dict[str, list[str]] | None:
    """``{"triangle": keys, "line": keys}`` from the comment of an index with lines, else
    ``None`` (every cell data key is the triangles')."""
    text = Path(index).read_text(encoding="utf-8")
    found = re.search(rf"<!-- {re.escape(_NOTE)} (.*?) -->", text)
    return None if found is None else json.loads(found[1])


def read_pieces(index: str | os.PathLike) -> TriMesh:
    """Merge the pieces of a ``.pvtu`` index back into one :class:`~tripart.TriMesh`.

    Points are merged by their ``global_id`` and put at that row (so the result numbers its
    points like :func:`tripart.refine`), triangles are concatenated piece by piece, lines in
    the order of their ``parent`` (input line); point data (``global_id`` dropped), cell data
    (``parent`` kept) and line data (``parent`` dropped) are carried. For meshes that fit in
    memory.

    Parameters
    ----------
    index : str or os.PathLike
        The ``.pvtu`` index written by :func:`tripart.refine_blocks`.

    Returns
    -------
    TriMesh
        The merged mesh.

    Raises
    ------
    FileNotFoundError
        If the index or a piece it names is missing.
    ValueError
        For a piece without ``global_id`` or ids that do not cover ``0 .. n-1``.

    Examples
    --------
    >>> import os, tempfile, numpy as np, tripart
    >>> out = os.path.join(tempfile.mkdtemp(), "out.pvtu")
    >>> mesh = tripart.examples.example("pentagon")
    >>> _ = tripart.refine_blocks(mesh, "7t-le", 1, 3, out)
    >>> merged = tripart.io.read_pieces(out)
    >>> merged.points.shape, np.array_equal(merged.points, tripart.refine(mesh).mesh.points)
    ((64, 2), True)
    """
    index = Path(index)
    if not index.is_file():
        raise FileNotFoundError(f"no such file: {str(index)!r}")
    import meshio

    keys = cell_keys(index)
    parts = []
    for src in piece_sources(index):
        if not src.is_file():
            raise FileNotFoundError(f"{str(index)!r} names a missing piece {str(src)!r}")
        m = meshio.read(str(src), file_format="vtu")
        if "global_id" not in m.point_data:
            raise ValueError(f"piece {str(src)!r} has no point data 'global_id'")
        kinds = {t: [i for i, c in enumerate(m.cells) if c.type == t] for t in ("triangle", "line")}
        got = {}
        for kind, blocks in kinds.items():
            wanted = m.cell_data if keys is None else keys[kind]
            cells_of = [m.cells[i].data for i in blocks]
            got[kind] = (
                np.concatenate(cells_of) if cells_of
                else np.empty((0, 3 if kind == "triangle" else 2), dtype=np.int64),
                {k: np.concatenate([m.cell_data[k][i] for i in blocks]) for k in wanted
                 if blocks and k in m.cell_data},
            )  # fmt: skip
        parts.append((m.points, dict(m.point_data), got))
    n = 1 + max((int(p[1]["global_id"].max()) for p in parts if len(p[0])), default=-1)
    dim = 3 if any(len(p[0]) and np.any(p[0][:, 2] != 0) for p in parts) else 2
    points = np.full((n, dim), np.nan)
    seen = np.zeros(n, dtype=bool)
    pdata: dict[str, np.ndarray] = {}
    conn: dict[str, list] = {"triangle": [], "line": []}
    data: dict[str, dict[str, list]] = {"triangle": {}, "line": {}}
    for pts, pd, got in parts:
        gid = pd.pop("global_id").astype(np.int64)
        points[gid] = pts[:, :dim]
        seen[gid] = True
        for k, v in pd.items():
            if k not in pdata:
                pdata[k] = np.zeros((n,) + v.shape[1:], dtype=v.dtype)
            pdata[k][gid] = v
        for kind, (c, cd) in got.items():
            conn[kind].append(gid[c])
            for k, v in cd.items():
                data[kind].setdefault(k, []).append(v)
    if not seen.all():
        raise ValueError(f"{str(index)!r}: global ids do not cover 0 .. {n - 1}")
    triangles = np.concatenate(conn["triangle"]) if parts else np.empty((0, 3), dtype=np.int64)
    cells = {k: np.concatenate(v) for k, v in data["triangle"].items()}
    lines = np.concatenate(conn["line"]) if parts else np.empty((0, 2), dtype=np.int64)
    line_data = {k: np.concatenate(v) for k, v in data["line"].items()}
    if keys is not None:
        order = np.argsort(line_data.pop("parent", np.arange(len(lines))), kind="stable")
        lines = lines[order]
        line_data = {k: v[order] for k, v in line_data.items()}
        for k in keys["line"]:
            if k != "parent" and k not in line_data:  # no piece has lines
                like = cells.get(k, np.zeros(0))
                line_data[k] = np.zeros((0,) + like.shape[1:], like.dtype)
    return TriMesh(points, triangles, pdata, cells, lines, line_data)
