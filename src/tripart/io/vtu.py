"""A fast VTU writer: binary appended data, raw or compressed in blocks on threads.

meshio's VTU writer base64-encodes every array and compresses it with zlib's
default level in 32 KiB blocks on one core; on a mesh of millions of triangles
that is most of the time of ``tripart refine``. This writer writes the same
``meshio.Mesh`` (same arrays, names, cell types and order) as VTK XML
``UnstructuredGrid`` with ``<AppendedData encoding="raw">``: each array is a
``UInt64`` byte count and its bytes (``compression="none"``), or VTK's blocked
compressed layout (``zlib`` or ``lzma``, the compressors meshio and ParaView both
read), compressed in blocks on threads (both compressors release the GIL).
Connectivity and offsets are ``Int32`` when every index fits.

It handles meshes of ``triangle``, ``line`` and ``tetra`` blocks (what :func:`tripart.io.write`
produces); other meshes go to meshio's writer.
"""

from __future__ import annotations

import lzma
import sys
import zlib
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import BinaryIO

import meshio
import numpy as np

from ..core import threads as _threads
from .xmltext import quoteattr

#: VTK cell type numbers of the cells this writer handles
VTK_TYPES = {"line": 3, "triangle": 5, "tetra": 10}
#: nodes per cell of each VTK cell type number
_WIDTHS = {3: 2, 5: 3, 10: 4}
#: compressors by name: (VTK name, function of (bytes, level), default level, levels)
COMPRESSORS: dict[str, tuple[str, Callable[[bytes, int], bytes], int, range]] = {
    "zlib": ("vtkZLibDataCompressor", lambda b, lvl: zlib.compress(b, lvl), 1, range(0, 10)),
    "lzma": ("vtkLZMADataCompressor", lambda b, lvl: lzma.compress(b, preset=lvl), 1, range(0, 10)),
}
#: uncompressed bytes per compressed block
BLOCK = 1 << 20
_NUMPY_TO_VTK = {
    np.dtype(t): n
    for t, n in [
        (np.float32, "Float32"), (np.float64, "Float64"), (np.int8, "Int8"),
        (np.int16, "Int16"), (np.int32, "Int32"), (np.int64, "Int64"),
        (np.uint8, "UInt8"), (np.uint16, "UInt16"), (np.uint32, "UInt32"),
        (np.uint64, "UInt64"),
    ]
}  # fmt: skip


def parse_compression(text: str) -> tuple[str, int | None]:
    """``"none"``, ``"zlib"``, ``"zlib:6"``, ``"lzma"``, ``"lzma:9"`` (any case) to
    ``(name, level)``; ``ValueError`` naming the choices otherwise."""
    name, colon, level = str(text).strip().lower().partition(":")
    choices = "none, zlib[:0-9], lzma[:0-9]"
    if name == "none" and not colon:
        return "none", None
    if name not in COMPRESSORS:
        raise ValueError(f"unknown compression {text!r}; choices: {choices}")
    default, levels = COMPRESSORS[name][2], COMPRESSORS[name][3]
    if not colon:
        return name, default
    if not level.isdigit() or int(level) not in levels:
        raise ValueError(f"bad compression level in {text!r}; choices: {choices}")
    return name, int(level)


def supports(m: meshio.Mesh) -> bool:
    """Whether this writer handles ``m`` (triangle, line and tetra blocks, plain arrays)."""
    arrays = [*m.point_data.values(), *(b for v in m.cell_data.values() for b in v)]
    return (
        all(c.type in VTK_TYPES for c in m.cells)
        and not m.point_sets
        and not m.cell_sets
        and all(np.asarray(a).dtype in _NUMPY_TO_VTK for a in arrays)
    )


def _arrays(m: meshio.Mesh) -> Iterator[tuple[str, str, np.ndarray]]:
    """(section, name, array) in file order."""
    points = np.asarray(m.points, dtype=np.float64)
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    yield "Points", "Points", points
    conn = [np.asarray(c.data) for c in m.cells]
    n_cells = sum(len(c) for c in conn)
    n_index = sum(c.size for c in conn)
    wide = max(n_index, len(points)) >= 2**31 - 1
    index = np.int64 if wide else np.int32
    yield "Cells", "connectivity", np.concatenate([c.ravel() for c in conn]).astype(index)
    sizes = np.repeat([c.shape[1] for c in conn], [len(c) for c in conn]).astype(index)
    yield "Cells", "offsets", np.cumsum(sizes, dtype=index)
    types = np.repeat([VTK_TYPES[c.type] for c in m.cells], [len(c) for c in conn])
    yield "Cells", "types", types.astype(np.uint8)
    for name, data in m.point_data.items():
        yield "PointData", name, np.asarray(data)
    for name, blocks in m.cell_data.items():
        yield "CellData", name, np.concatenate([np.asarray(b) for b in blocks])
    assert n_cells == len(types)


def _payload(data: np.ndarray, compression: str, level: int | None, pool) -> list:
    """The appended bytes of one array: header and body, as buffers to write."""
    flat = np.ascontiguousarray(data).reshape(-1)
    # numpy types ndarray as a Buffer (__buffer__) only for Python >= 3.12
    raw = memoryview(flat).cast("B")  # type: ignore[arg-type]
    if compression == "none":
        return [np.array([raw.nbytes], dtype=np.uint64).tobytes(), raw]
    fn, default = COMPRESSORS[compression][1], COMPRESSORS[compression][2]
    lvl = default if level is None else level
    chunks = [raw[i : i + BLOCK] for i in range(0, raw.nbytes, BLOCK)] or [raw]
    packed = list(pool.map(lambda b: fn(b, lvl), chunks))
    last = chunks[-1].nbytes
    header = np.array([len(chunks), BLOCK, last, *map(len, packed)], dtype=np.uint64)
    return [header.tobytes(), *packed]


def write(
    f: BinaryIO, m: meshio.Mesh, compression: str = "none", level: int | None = None
) -> None:
    """Write ``m`` (see :func:`supports`) as VTU to the open binary file ``f``."""
    order = "LittleEndian" if sys.byteorder == "little" else "BigEndian"
    compressor = f' compressor="{COMPRESSORS[compression][0]}"' if compression != "none" else ""
    n_cells = sum(len(c.data) for c in m.cells)
    sections: dict[str, list[str]] = {"Points": [], "Cells": [], "PointData": [], "CellData": []}
    bodies, offset = [], 0
    workers = _threads.default_workers(sum(np.asarray(c.data).size for c in m.cells))
    with ThreadPoolExecutor(max(1, workers)) as pool:
        for section, name, data in _arrays(m):
            parts = _payload(data, compression, level, pool)
            comps = f' NumberOfComponents="{data.shape[1]}"' if data.ndim == 2 else ""
            sections[section].append(
                f'<DataArray type="{_NUMPY_TO_VTK[data.dtype]}" Name={quoteattr(name)}'
                f'{comps} format="appended" offset="{offset}"/>'
            )
            offset += sum(memoryview(p).nbytes for p in parts)
            bodies.append(parts)
    xml = [
        '<?xml version="1.0"?>',
        f'<VTKFile type="UnstructuredGrid" version="1.0" byte_order="{order}" '
        f'header_type="UInt64"{compressor}>',
        "<!-- written by tripart -->",
        "<UnstructuredGrid>",
        f'<Piece NumberOfPoints="{len(m.points)}" NumberOfCells="{n_cells}">',
    ]
    for section, arrays in sections.items():
        if arrays or section in ("Points", "Cells"):
            xml += [f"<{section}>", *arrays, f"</{section}>"]
    xml += ["</Piece>", "</UnstructuredGrid>", '<AppendedData encoding="raw">', "_"]
    f.write("\n".join(xml).encode())
    for parts in bodies:
        for p in parts:
            f.write(p)
    f.write(b"\n</AppendedData>\n</VTKFile>\n")


# -- reading what this writer (or VTK) writes as raw appended data ---------------------
_VTK_TO_NUMPY = {n: t for t, n in _NUMPY_TO_VTK.items()}
_CELL_TYPES = {v: k for k, v in VTK_TYPES.items()}


def read(path: str) -> meshio.Mesh | None:
    """A ``meshio.Mesh`` from a VTU file with raw appended data of triangles and lines,
    read with one pass over the file (meshio re-encodes such data as base64 first,
    minutes on big files); ``None`` for any other VTU file, or one this reader
    finds anything odd in (meshio reads those, and reports what is wrong)."""
    try:
        return _read(path)
    except (OSError, MemoryError):
        raise
    except Exception:  # noqa: BLE001 -- a damaged file: let meshio say what is wrong
        return None


def _read(path: str) -> meshio.Mesh | None:
    from xml.etree import ElementTree as ET

    with open(path, "rb") as f:
        head = f.read(1 << 16)
        at = head.find(b'<AppendedData encoding="raw">')
        if at < 0:
            return None
        start = head.index(b"_", at) + 1
        try:
            root = ET.fromstring(head[:at].decode() + "</VTKFile>")
        except ET.ParseError:
            return None
        f.seek(0, 2)
        size = f.tell()
    raw = np.memmap(path, dtype=np.uint8, mode="r", offset=start, shape=(size - start,))
    header = _VTK_TO_NUMPY.get(root.get("header_type", "UInt32"))
    compressor = root.get("compressor")
    unpack = {v[0]: v[1] for v in COMPRESSORS.values()}
    if root.get("byte_order", "LittleEndian") != "LittleEndian" or sys.byteorder != "little":
        return None
    if header is None or (compressor is not None and compressor not in unpack):
        return None
    piece = root.find("UnstructuredGrid/Piece")
    if piece is None:
        return None

    def array(da) -> np.ndarray:
        dtype = _VTK_TO_NUMPY[da.get("type")]
        pos = int(da.get("offset"))
        if compressor is None:
            n = int(raw[pos : pos + header.itemsize].view(header)[0])
            out = np.array(raw[pos + header.itemsize : pos + header.itemsize + n].view(dtype))
        else:
            k = int(raw[pos : pos + header.itemsize].view(header)[0])
            head = raw[pos : pos + (3 + k) * header.itemsize].view(header).astype(np.int64)
            ends = pos + (3 + k) * header.itemsize + np.cumsum(head[3:])
            begins = np.concatenate([[pos + (3 + k) * header.itemsize], ends[:-1]])
            decompress = zlib.decompress if "ZLib" in compressor else lzma.decompress
            out = np.frombuffer(
                b"".join(decompress(raw[a:b].tobytes()) for a, b in zip(begins, ends)), dtype
            )
        comps = int(da.get("NumberOfComponents", 1))
        return out.reshape(-1, comps) if da.get("NumberOfComponents") else out

    try:
        points = array(piece.find("Points/DataArray"))
        cells = {da.get("Name"): array(da) for da in piece.findall("Cells/DataArray")}
        types = cells["types"]
        if not np.isin(types, list(_CELL_TYPES)).all():
            return None
        sizes = np.diff(np.concatenate([[0], cells["offsets"]]))
        widths = np.zeros(max(_WIDTHS) + 1, np.int64)
        widths[list(_WIDTHS)] = list(_WIDTHS.values())
        if not np.array_equal(sizes, widths[types]):
            return None
        runs = np.flatnonzero(np.diff(types)) + 1
        bounds = np.concatenate([[0], runs, [len(types)]])
        blocks, conn, ends = [], cells["connectivity"].astype(np.int64), cells["offsets"]
        for a, b in zip(bounds[:-1], bounds[1:]):  # loops over blocks of one cell type
            lo = ends[a - 1] if a else 0
            width = _WIDTHS[int(types[a])]
            blocks.append((_CELL_TYPES[int(types[a])], conn[lo : ends[b - 1]].reshape(-1, width)))
        point_data = {da.get("Name"): array(da) for da in piece.findall("PointData/DataArray")}
        cell_data = {
            da.get("Name"): np.split(array(da), bounds[1:-1])
            for da in piece.findall("CellData/DataArray")
        }
    except (KeyError, TypeError, ValueError):
        return None
    return meshio.Mesh(points, blocks, point_data=point_data, cell_data=cell_data)
