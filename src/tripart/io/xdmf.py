"""XDMF 3 output (an ``.xdmf`` XML file and its ``.h5`` data), written like every file.

meshio's XDMF writer opens the ``.h5`` beside the ``.xdmf`` it is given and
never closes it: the file is closed whenever Python frees the writer, where an
error (a full disk) is lost, or crashes the interpreter at exit. This writer
makes the same layout that meshio writes and reads (``Geometry`` ``XY``/``XYZ``,
one ``Triangle`` topology or a ``Mixed`` one with lines, ``Attribute`` per point
and cell data array, datasets ``data0, data1, ...``), writes both files under
temporary names, flushes and closes the ``.h5`` explicitly so that every error
is raised, and refers to the ``.h5`` by the name it will have after the rename.
"""

from __future__ import annotations

from html import escape
from pathlib import Path

import meshio
import numpy as np

from .xmltext import quoteattr

#: XDMF mixed-topology cell numbers (a line is followed by its node count, 2)
_MIXED = {"line": 2, "triangle": 4, "tetra": 6}
_SINGLE = {"line": "Polyline", "triangle": "Triangle", "tetra": "Tetrahedron"}


def _dtype(a: np.ndarray) -> str:
    kind = {"f": "Float", "i": "Int", "u": "UInt", "b": "UChar"}[a.dtype.kind]
    if a.dtype.kind == "b" or (kind == "Int" and a.dtype.itemsize == 1):
        kind = "Char" if a.dtype.kind == "i" else "UChar"
    return f'DataType="{kind}" Precision="{a.dtype.itemsize}"'


def _attribute_type(a: np.ndarray) -> str:
    if a.ndim == 1 or (a.ndim == 2 and a.shape[1] == 1):
        return "Scalar"
    if a.ndim == 2 and a.shape[1] in (2, 3):
        return "Vector"
    if a.ndim == 2 and a.shape[1] == 9:
        return "Tensor"
    if a.ndim == 2 and a.shape[1] == 6:
        return "Tensor6"
    return "Matrix"


def supports(m: meshio.Mesh) -> bool:
    """Whether this writer handles ``m``: triangle, line and tetra blocks, numeric data."""
    arrays = [*m.point_data.values(), *(b for v in m.cell_data.values() for b in v)]
    return all(c.type in _MIXED for c in m.cells) and all(
        np.asarray(a).dtype.kind in "fiub" for a in arrays
    )


def write(
    xdmf_tmp: Path, h5_tmp: Path, h5_name: str, m: meshio.Mesh,
    compression: str = "none", level: int | None = None,
) -> None:  # fmt: skip
    """Write ``m`` as XDMF to ``xdmf_tmp`` with its data in ``h5_tmp``; the XML
    refers to the data as ``h5_name`` (the ``.h5``'s final name)."""
    import h5py

    opts = {} if compression == "none" else {"compression": "gzip", "compression_opts": level}
    items: list[str] = []

    with h5py.File(h5_tmp, "w") as h5:

        def item(a: np.ndarray) -> str:
            name = f"data{len(h5)}"
            a = np.ascontiguousarray(a)
            h5.create_dataset(name, data=a, **(opts if a.size else {}))
            dims = " ".join(map(str, a.shape))
            return (
                f'<DataItem {_dtype(a)} Dimensions="{dims}" Format="HDF">'
                f"{escape(h5_name, quote=False)}:/{name}</DataItem>"
            )

        points = np.asarray(m.points)
        kind = "XYZ"[: points.shape[1]]
        items.append(f'<Geometry GeometryType="{kind}">{item(points)}</Geometry>')
        if len(m.cells) == 1:
            c = m.cells[0]
            items.append(
                f'<Topology TopologyType="{_SINGLE[c.type]}" NumberOfElements="{len(c.data)}" '
                f'NodesPerElement="{c.data.shape[1]}">{item(c.data)}</Topology>'
            )
        elif m.cells:
            rows = []
            for c in m.cells:
                lead = [_MIXED[c.type]] + ([2] if c.type == "line" else [])
                head = np.broadcast_to(np.array(lead, dtype=c.data.dtype), (len(c.data), len(lead)))
                rows.append(np.hstack([head, c.data]).ravel())
            n = sum(len(c.data) for c in m.cells)
            items.append(
                f'<Topology TopologyType="Mixed" NumberOfElements="{n}">'
                f"{item(np.concatenate(rows))}</Topology>"
            )
        for name, data in m.point_data.items():
            data = np.asarray(data)
            items.append(
                f'<Attribute Name={quoteattr(name)} AttributeType="{_attribute_type(data)}" '
                f'Center="Node">{item(data)}</Attribute>'
            )
        for name, blocks in m.cell_data.items():
            data = np.concatenate([np.asarray(b) for b in blocks])
            items.append(
                f'<Attribute Name={quoteattr(name)} AttributeType="{_attribute_type(data)}" '
                f'Center="Cell">{item(data)}</Attribute>'
            )
        h5.flush()  # raises on a full disk, unlike a close when Python frees the file
    xml = (
        '<?xml version="1.0"?>\n<Xdmf Version="3.0"><Domain><Grid Name="Grid">\n'
        + "\n".join(items)
        + "\n</Grid></Domain></Xdmf>\n"
    )
    with open(xdmf_tmp, "w", encoding="utf-8") as f:
        f.write(xml)
