"""The memory guard: predict the peak memory of a job from its actual arrays, and the
memory it may use (``/proc/meminfo`` and the cgroup limits of containers).

**Prediction.** A refinement's output sizes (points, triangles, lines) follow from
the scheme's tables level by level (:func:`predict_counts`); its bytes from the
mesh's actual arrays, every point, cell and line data array with its dtype
(:func:`mesh_bytes`). The peak is the larger of two phases, each measured:

- refining: the output arrays, the previous level's mesh, and
  ``REFINE_BYTES_PER_TRIANGLE`` of working arrays (labelling, edge numbering,
  parent map, checks) per output triangle;
- after refining: the output mesh and its parent map, plus the larger of the
  quality summary (``SUMMARY_BYTES``) and the writer's own copies,
  ``WRITER_FACTORS[format] = (bytes per value, constant bytes)`` where *values*
  counts every number written (coordinates padded to 3-D, connectivity, data).

The factors are measured, not guessed: ``benchmarks/memory_factors.py`` measures
the peak of live memory (tracemalloc, which numpy reports its arrays to) per phase
and format and prints these tables; re-run it after a writer changes. A
prediction is a bound, so each factor is the largest measured one. Live memory,
not RSS: what the allocator keeps after a free is already counted as used (in
``MemAvailable`` and in the cgroup's usage) and is reused, so the live peak is
what must still fit.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .mesh import TriMesh
from .partitions import Scheme, get_scheme

#: working arrays of one refinement level beyond the output and the level's input, by
#: dimension: (bytes per output triangle, constant bytes), measured by
#: benchmarks/memory_factors.py (9.1 and 25.7 MiB for 59,682 and 417,774 triangles
#: in 2-D, 56.4 MiB for 768,320 in 3-D)
REFINE_BYTES = {2: (50.1, 7.64e6), 3: (70.4, 7.64e6)}

#: writer copies: format -> (bytes per value written, constant bytes), measured by
#: benchmarks/memory_factors.py. Entries marked "live" are live-memory peaks of the
#: write alone (``--writers``); the others were measured from the peak RSS of the
#: whole command, which also counts refinement and freed memory kept by the
#: allocator: upper bounds, re-measure them with ``--writers``. Formats not listed
#: use DEFAULT_WRITER_FACTOR.
WRITER_FACTORS: dict[str, tuple[float, float]] = {
    "abaqus": (37.4, 2e06),  # peaks 22, 113, 224 MiB
    # ansys: cannot write a mesh with lines and data (meshio): not measured
    "avsucd": (37.9, 2e06),  # peaks 23, 116, 227 MiB
    "cgns": (36.4, 4.13e06),  # peaks 26, 116, 224 MiB
    "dolfin-xml": (76.5, 2e06),  # peaks 42, 251, 454 MiB
    # exodus: cannot write a mesh with lines and data (meshio): not measured
    # flac3d: cannot write a mesh with lines and data (meshio): not measured
    "gmsh": (41.6, 4.37e06),  # peaks 29, 186, 296 MiB
    "gmsh22": (30.6, 4.28e06),  # peaks 23, 124, 218 MiB
    # h5m: cannot write a mesh with lines and data (meshio): not measured
    "hmf": (36.4, 5.16e06),  # peaks 27, 116, 224 MiB
    "mdpa": (28.3, 5.6e06),  # peaks 23, 116, 205 MiB
    "med": (30.6, 7.98e06),  # peaks 26, 116, 210 MiB
    "medit": (28.3, 5.55e06),  # peaks 23, 116, 205 MiB
    # nastran: cannot write a mesh with lines and data (meshio): not measured
    "netgen": (29.0, 4.89e06),  # peaks 23, 116, 207 MiB
    "neuroglancer": (36.8, 2e06),  # peaks 23, 110, 219 MiB
    "obj": (0.0, 7.72e6),  # live: writes 6, 0, 6 MiB
    "off": (26.5, 5.69e06),  # peaks 22, 132, 212 MiB
    "permas": (31.6, 3.04e06),  # peaks 22, 112, 209 MiB
    "ply": (40.3, 2e06),  # peaks 22, 110, 227 MiB
    "stl": (26.3, 1e6),  # live: writes 85, 147, 85 MiB
    # su2: cannot write a mesh with lines and data (meshio): not measured
    # svg: cannot write a mesh with lines and data (meshio): not measured
    # tecplot: cannot write a mesh with lines and data (meshio): not measured
    # tetgen: cannot write a mesh with lines and data (meshio): not measured
    # ugrid: cannot write a mesh with lines and data (meshio): not measured
    "vtk": (39.6, 2e06),  # peaks 22, 113, 228 MiB
    "vtk42": (38.2, 2e06),  # peaks 22, 109, 221 MiB
    "vtk51": (38.7, 2e06),  # peaks 22, 110, 223 MiB
    "vtu": (10.8, 1.26e7),  # live: writes 50, 75, 51 MiB
    "wkt": (34.9, 2e06),  # peaks 22, 110, 214 MiB
    "xdmf": (0.0, 2.96e7),  # live: writes 27, 10 MiB
}
DEFAULT_WRITER_FACTOR = (80.0, 10e6)  # above every measured one

#: the quality summary printed after refining, by dimension: (bytes per triangle,
#: constant bytes), measured (12.8 and 56.0 MiB for 59,682 and 417,774 triangles in
#: 2-D, 133.0 MiB for 768,320 in 3-D)
SUMMARY_BYTES = {2: (130.3, 8e6), 3: (179.1, 8e6)}


@dataclass(frozen=True)
class Counts:
    """Sizes of a mesh: points, triangles, lines, unique edges (an upper bound)."""

    points: int
    triangles: int
    lines: int
    edges: int


@dataclass(frozen=True)
class Prediction:
    """Predicted peak bytes of a job beyond what the process already holds."""

    peak: int
    refine: int
    write: int
    output: Counts

    def format(self) -> str:
        return f"{self.peak / 2**30:.2f} GiB"


def predict_counts(mesh: TriMesh, scheme: str | Scheme, levels: int, soup: bool = False) -> Counts:
    """Output sizes of ``levels`` levels of global refinement, upper bounds (exact for
    single-table schemes on manifold meshes)."""
    s = get_scheme(scheme)
    k = s.edge_division
    c = max(t.n_children for t in s.tables)
    interior = max(len(t.interior_nodes) for t in s.tables)
    nodes = max(len(t.names) for t in s.tables)
    n, m, lines = mesh.n_points, mesh.n_triangles, len(mesh.lines)
    e = len(mesh.edges)  # computed once, cached: refinement needs it anyway
    for _ in range(int(levels)):
        if soup:
            n, e, lines = n + m * (nodes - 3), 3 * m * c, 0
        else:
            n = n + e * (k - 1) + m * interior
            e = k * e + m * (3 * c - 3 * k) // 2
            lines = lines * k
        m = m * c
    return Counts(n, m, lines, e)


def _row_bytes(data: Mapping[str, np.ndarray], floats_only: bool = False) -> int:
    """Bytes per row of a set of data arrays (``floats_only``: what refinement keeps)."""
    out = 0
    for arr in data.values():
        if floats_only and not np.issubdtype(arr.dtype, np.inexact):
            continue
        out += arr.dtype.itemsize * int(np.prod(arr.shape[1:], dtype=np.int64))
    return out


def _row_values(data: Mapping[str, np.ndarray]) -> int:
    return sum(int(np.prod(a.shape[1:], dtype=np.int64)) for a in data.values())


def mesh_bytes(mesh: TriMesh, counts: Counts | None = None) -> int:
    """Bytes of the arrays of ``mesh``, or of a mesh like it with ``counts``' sizes."""
    c = counts or Counts(mesh.n_points, mesh.n_triangles, len(mesh.lines), 0)
    return (
        c.points * (8 * mesh.dim + _row_bytes(mesh.point_data, floats_only=True))
        + c.triangles * (24 + _row_bytes(mesh.cell_data))
        + c.lines * (16 + _row_bytes(mesh.line_data))
    )


def values_written(mesh: TriMesh, counts: Counts) -> int:
    """Numbers a writer writes: coordinates padded to 3-D, connectivity, every data value."""
    pd = {k: v for k, v in mesh.point_data.items() if np.issubdtype(v.dtype, np.inexact)}
    return (
        counts.points * (3 + _row_values(pd))
        + counts.triangles * (3 + _row_values(mesh.cell_data))
        + counts.lines * (2 + _row_values(mesh.line_data))
    )


def writer_bytes(mesh: TriMesh, counts: Counts, file_format: str | None) -> int:
    """The writer's own copies (:data:`WRITER_FACTORS`) for an output of ``counts``."""
    per, const = WRITER_FACTORS.get(file_format or "", DEFAULT_WRITER_FACTOR)
    return int(per * values_written(mesh, counts) + const)


def predict_refine(
    mesh: TriMesh, scheme: str | Scheme, levels: int, file_format: str | None, soup: bool = False
) -> Prediction:
    """Peak bytes of refining ``mesh`` globally and writing the result as ``file_format``."""
    out = predict_counts(mesh, scheme, levels, soup)
    out_bytes = mesh_bytes(mesh, out)
    prev = predict_counts(mesh, scheme, levels - 1, soup) if levels >= 2 else None
    prev_bytes = mesh_bytes(mesh, prev) if prev else 0
    per, const = REFINE_BYTES[mesh.dim]
    refine = out_bytes + prev_bytes + int(per * out.triangles + const)
    write = out_bytes + 8 * out.triangles + _after(mesh, out, file_format)
    return Prediction(max(refine, write), refine, write, out)


def _after(mesh: TriMesh, out: Counts, file_format: str | None) -> int:
    """What runs on the output once it exists: the quality summary, then the writer."""
    per, const = SUMMARY_BYTES[mesh.dim]
    return int(max(per * out.triangles + const, writer_bytes(mesh, out, file_format)))


def local_round_counts(mesh: TriMesh, marked: np.ndarray, family: str) -> Counts:
    """Exact output sizes of one local refinement round, from the closure alone (the
    labelling and the edges are cached on ``mesh``, so the round reuses them)."""
    from .adaptive import PATTERN_TABLES, longest_edge_closure, marked_mask
    from .global_refinement import label

    n_div, by_code = PATTERN_TABLES[family]
    lab = label(mesh)
    split = np.zeros(len(mesh.edges), dtype=bool)
    split[lab.edges[marked_mask(mesh, marked)].ravel()] = True
    longest_edge_closure(lab.edges, split)
    s = split[lab.edges]
    code = s[:, 0] + 2 * s[:, 1].astype(np.int8) + 4 * s[:, 2].astype(np.int8)
    kids = np.ones(8, dtype=np.int64)
    for c, t in by_code.items():
        kids[c] = t.n_children
    n_split = int(split.sum())
    m_out = int(kids[code].sum())
    lines = len(mesh.lines) + (n_div - 1) * len(mesh.lines)  # bound: every line on a split edge
    return Counts(mesh.n_points + n_split * (n_div - 1), m_out, lines, 0)


def predict_local(mesh: TriMesh, out: Counts, file_format: str | None = None) -> Prediction:
    """Peak bytes of one local refinement round of ``mesh`` with output sizes ``out``
    (:func:`local_round_counts`), and of writing the result as ``file_format`` (if given)."""
    out_bytes = mesh_bytes(mesh, out)
    per, const = REFINE_BYTES[mesh.dim]
    refine = out_bytes + int(per * out.triangles + const)
    write = 0
    if file_format is not None:
        write = out_bytes + 8 * out.triangles + _after(mesh, out, file_format)
    return Prediction(max(refine, write), refine, write, out)


#: shape analysis, (bytes per grid cell, constant bytes), measured by
#: ``benchmarks/memory_factors.py --shapes`` through the commands: a sweep of an
#: N x N grid, the same with --plot (both schemes swept, three images), the regions
#: Monte Carlo (chunked: independent of --samples) and its --plot map (after it)
SWEEP_BYTES = (60.0, 18e6)
SWEEP_PLOT_BYTES = (310.0, 16e6)
REGIONS_BYTES = (0.0, 50e6)
REGIONS_PLOT_BYTES = (172.0, 3e6)


def _grid(factors: tuple[float, float], resolution: int) -> int:
    return int(factors[0] * int(resolution) ** 2 + factors[1])


def predict_sweep(resolution: int, plot: bool = False) -> Prediction:
    """Peak bytes of ``tripart sweep --resolution N`` (with ``--plot``)."""
    peak = _grid(SWEEP_PLOT_BYTES if plot else SWEEP_BYTES, resolution)
    return Prediction(peak, peak, 0, Counts(0, 0, 0, 0))


def predict_regions(samples: int, resolution: int | None = None) -> Prediction:
    """Peak bytes of ``tripart regions --samples S`` (with ``--plot`` at ``resolution``)."""
    peak = _grid(REGIONS_BYTES, 0)
    if resolution is not None:
        peak = max(peak, _grid(REGIONS_PLOT_BYTES, resolution))
    return Prediction(peak, peak, 0, Counts(0, 0, 0, 0))


# -- what may be used ------------------------------------------------------------------------
def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    if not text or text == "max":
        return None
    try:
        return int(text)
    except ValueError:
        return None


def _cgroup_free(root: Path, proc: Path) -> list[tuple[int, str]]:
    """``(free bytes, file)`` of every cgroup memory limit that applies (v2 and v1)."""
    try:
        lines = (proc / "self" / "cgroup").read_text().splitlines()
    except OSError:
        lines = []
    v2, v1 = None, None
    for line in lines:
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        if parts[0] == "0" and parts[1] == "":
            v2 = parts[2]
        elif "memory" in parts[1].split(","):
            v1 = parts[2]
    found = []
    for base, rel, limit, usage in (
        (root, v2, "memory.max", "memory.current"),
        (root / "memory", v1, "memory.limit_in_bytes", "memory.usage_in_bytes"),
    ):
        if rel is None and not (base / limit).exists():
            continue
        for d in _ancestors(base, rel or "/"):
            lim, used = _read_int(d / limit), _read_int(d / usage)
            if lim is not None and lim < 2**60:  # v1 writes "no limit" as ~2^63
                found.append((max(0, lim - (used or 0)), str(d / limit)))
    return found


def _ancestors(base: Path, rel: str) -> list[Path]:
    """The cgroup directory of ``rel`` under ``base`` and its parents up to ``base``
    (``base`` itself too: in a container the own cgroup is often mounted as the root)."""
    parts = [p for p in rel.strip("/").split("/") if p]
    dirs = [base.joinpath(*parts[:i]) for i in range(len(parts), 0, -1)]
    return [d for d in dirs if d.is_dir()] + [base]


def _meminfo(proc: Path) -> int | None:
    try:
        with open(proc / "meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def available_memory(
    root: str | os.PathLike = "/sys/fs/cgroup", proc: str | os.PathLike = "/proc"
) -> tuple[int | None, str]:
    """Bytes the process may still allocate, and where that limit comes from.

    The smallest of ``MemAvailable`` in ``/proc/meminfo`` and, for every cgroup
    memory limit that applies (v2 ``memory.max`` minus ``memory.current``, v1
    ``memory.limit_in_bytes`` minus ``memory.usage_in_bytes``, the process's
    own cgroup and its parents), the limit minus the usage. ``(None, "")`` when
    nothing is known.
    """
    root, proc = Path(root), Path(proc)
    found = _cgroup_free(root, proc)
    mem = _meminfo(proc)
    if mem is not None:
        found.append((mem, str(proc / "meminfo")))
    if not found:
        try:
            return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "sysconf"
        except (AttributeError, OSError, ValueError):
            return None, ""
    return min(found)


def check_fits(prediction: Prediction, what: str, hint: str = "nothing written") -> None:
    """``MemoryError`` with one line when ``prediction`` exceeds the available memory."""
    free, source = available_memory()
    if free is not None and prediction.peak > free:
        raise MemoryError(
            f"{what} would need about {prediction.peak / 2**30:.2f} GiB at its peak, "
            f"over the {free / 2**30:.2f} GiB available ({source}); {hint}"
        )
