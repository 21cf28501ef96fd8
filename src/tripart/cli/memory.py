"""The memory guard: a bound on a job's peak resident memory (RSS, what the system counts
against a limit), ``BASELINE + input bytes + FACTORS[phase] x output bytes``, and the
memory the process may use (docs/memory.md). The bytes are the exact ones of the mesh
arrays; each factor is a ratio measured by ``benchmarks/memory_check.py``, rounded up
with a margin: nothing is fitted. Re-run the script after the engine or a writer changes.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.mesh import TriMesh
from ..core.tetmesh import TetMesh
from ..partitions import Scheme, get_scheme

#: peak RSS of the smallest commands (the interpreter, its imports, the threads' first
#: buffers): ``benchmarks/memory_check.py``'s tiny jobs, 72.3 to 73.5 MiB, rounded up
BASELINE = 80 * 2**20
#: peak RSS beyond BASELINE and the input, per byte of output, by phase: the largest
#: ratio of the runs of ``benchmarks/memory_check.py`` on 2026-12-20 (in brackets, with
#: the job that set it), times 1.10, rounded up to 0.25 (docs/memory.md). A phase's
#: peak counts what the phases before it left resident.
FACTORS = {
    "refine": 4.0,  # global refinement, every level (3.47, 3d-3e5-stl: one level)
    "binary": 5.75,  # writing vtu (and .pvtu pieces), vtk, gmsh, ply (5.01, 2d-1e5-vtu)
    "stl": 12.0,  # writing stl: each triangle's corners copied, a normal each (10.75, 3d-3e5-stl)
    "hdf5": 3.25,  # writing xdmf, h5m, hmf, med, cgns, exodus (2.86, 2d-1e5-xdmf)
    "text": 20.0,  # writing XML and ASCII formats (18.06, 2d-3e4-dolfin)
    "readback": 21.5,  # writing, then reading back to check (19.41, 2d-2e4-dolfin)
    "local": 11.0,  # a --local run on input and output bytes, write included (9.99, 3d-1e5-local)
}
BINARY = {"vtu", "vtk", "vtk42", "vtk51", "gmsh", "gmsh22", "ply", "neuroglancer"}
HDF5 = {"xdmf", "h5m", "hmf", "med", "cgns", "exodus"}
STUDY = 11.0  # tripart study / paper, per output byte of the largest level (9.93)
#: ``tripart sweep`` / ``regions``, beyond BASELINE: bytes per grid cell (73.88, sweep-800;
#: with --plot, beyond PLOT: 299.29, sweep-400-plot; 143.41, regions-400-plot), regions
#: without a map (47.0 MiB, regions) and importing matplotlib for a plot (54.2 MiB,
#: sweep-20-plot); as FACTORS, per cell rounded up to 1 B, constants to 1 MiB
SWEEP, SWEEP_PLOT, REGIONS, REGIONS_PLOT = 82.0, 330.0, 52 * 2**20, 158.0
PLOT = 60 * 2**20
#: the way out of a refusal of ``tripart refine``
REFUSAL = "nothing written; refine in pieces with --blocks B, or run anyway with --force"


def writer_class(file_format: str | None, counts: Counts | TetCounts | None = None) -> str:
    """The factor of writing ``file_format``: ``binary``, ``stl``, ``hdf5`` or ``text``
    (XML, ASCII and any format not named); ``readback`` when :func:`tripart.io.write_files`
    reads an output of ``counts`` back to check it."""
    from ..io.adapters import READ_BACK_MAX, STORES

    fmt = file_format or ""
    if counts and fmt not in STORES and counts.cells <= READ_BACK_MAX:
        return "readback"
    return ("binary" if fmt in BINARY else "stl" if fmt == "stl"
            else "hdf5" if fmt in HDF5 else "text")  # fmt: skip


@dataclass(frozen=True)
class Counts:
    """Sizes of a mesh: points, triangles, lines, unique edges."""

    points: int
    triangles: int
    lines: int
    edges: int = 0

    @property
    def cells(self) -> int:
        """Cells of the file: triangles and lines."""
        return self.triangles + self.lines


@dataclass(frozen=True)
class TetCounts:
    """Sizes of a tetrahedral mesh: points, tetrahedra, tagged faces, unique edges and
    unique triangles of the tetrahedra (``None`` where not counted)."""

    points: int
    tets: int
    faces: int
    edges: int | None = None
    triangles: int | None = None

    @property
    def cells(self) -> int:
        """Cells of the file: tetrahedra and faces."""
        return self.tets + self.faces


@dataclass(frozen=True)
class Prediction:
    """Predicted peak RSS of a job, in bytes, and the output it was priced from."""

    peak: int
    output: Counts | TetCounts


def predict_counts(mesh: TriMesh, scheme: str | Scheme, levels: int, soup: bool = False) -> Counts:
    """Output sizes of ``levels`` levels of global refinement, by the tables (exact for
    schemes whose tables agree in children and points; else upper bounds)."""
    s = get_scheme(scheme, dim=2)
    k = 1 if soup else s.edge_division
    c = max(t.n_children for t in s.tables)
    interior = max(len(t.interior_nodes) for t in s.tables)
    nodes = max(len(t.names) for t in s.tables)
    n, m, lines, e = mesh.n_points, mesh.n_triangles, len(mesh.lines), len(mesh.edges)
    for _ in range(int(levels)):
        if soup:
            n, e, lines = n + m * (nodes - 3), 3 * m * c, 0
        else:
            n, e = n + e * (k - 1) + m * interior, k * e + m * (3 * c - 3 * k) // 2
            lines *= k
        m = m * c
    return Counts(n, m, lines, e)


def index_bytes(counts: Counts) -> int:
    """4 when the refined mesh's ids fit int32 (``refinement.uniform.index_dtype``), else 8."""
    largest = max(counts.points, counts.triangles, counts.edges)
    return 4 if largest < np.iinfo(np.int32).max else 8


def _row_bytes(data: Mapping[str, np.ndarray], floats_only: bool = False) -> int:
    """Bytes per row of data arrays (``floats_only``: the point data refinement keeps)."""
    return sum(a.dtype.itemsize * int(np.prod(a.shape[1:], dtype=np.int64)) for a in data.values()
               if not floats_only or np.issubdtype(a.dtype, np.inexact))  # fmt: skip


def mesh_bytes(mesh: TriMesh, counts: Counts | None = None, index: int | None = None) -> int:
    """Bytes of the arrays of ``mesh`` (points, triangles, lines, every data array), or of
    a refinement of it with ``counts``' sizes and ``index`` bytes per triangle corner."""
    if counts is None:
        arrays = [mesh.points, mesh.triangles, mesh.lines, *mesh.point_data.values(),
                  *mesh.cell_data.values(), *mesh.line_data.values()]  # fmt: skip
        return sum(np.asarray(a).nbytes for a in arrays)
    per_index = mesh.triangles.dtype.itemsize if index is None else index
    return (counts.points * (8 * mesh.dim + _row_bytes(mesh.point_data, floats_only=True))
            + counts.triangles * (3 * per_index + _row_bytes(mesh.cell_data))
            + counts.lines * (16 + _row_bytes(mesh.line_data)))  # fmt: skip


def _bound(inputs: int, *phases: tuple[str, int]) -> int:
    """BASELINE + ``inputs`` + the largest ``FACTORS[phase] x bytes`` (``a+b``: a phase
    in which both run at once, the sum of their factors)."""
    return int(BASELINE + inputs + max(sum(FACTORS[n] for n in name.split("+")) * size
                                       for name, size in phases))  # fmt: skip


def predict_refine(
    mesh: TriMesh, scheme: str | Scheme, levels: int, file_format: str | None, soup: bool = False
) -> Prediction:
    """Peak RSS of refining ``mesh`` globally and writing it as ``file_format``."""
    out = predict_counts(mesh, scheme, levels, soup)
    size = mesh_bytes(mesh, out, index_bytes(out) if levels else None)
    refine = size if levels else 0
    return Prediction(_bound(mesh_bytes(mesh), ("refine", refine),
                             (writer_class(file_format, out), size)), out)  # fmt: skip


def predict_local(source: TriMesh, mesh: TriMesh, out: Counts, fmt: str | None) -> Prediction:
    """Peak RSS of a ``--local`` round on ``mesh``, the leaves of a hierarchy over
    ``source``, to sizes ``out`` (and its write as ``fmt``): priced on both meshes."""
    inputs, size = mesh_bytes(source), mesh_bytes(mesh, out, 8)  # the leaves: int64 ids
    write = (writer_class(fmt, out), size) if fmt else ("local", 0)
    return Prediction(_bound(inputs, ("local", inputs + size), write), out)


def predict_blocks(mesh: TriMesh, plan: object, at_once: int, out: str | os.PathLike) -> Prediction:
    """Peak RSS of ``refine --blocks`` by ``plan`` to ``out`` (``.pvtu``: binary pieces;
    ``.xdmf``: HDF5): ``at_once`` times the largest block's output (XDMF: plus every
    line, gathered), at refinement's and the writer's factors together."""
    from ..refinement.blocks.distributed import piece_sizes

    n_points, n_tri = piece_sizes(mesh, plan)  # type: ignore[arg-type]
    scheme = get_scheme(plan.scheme, dim=2)  # type: ignore[attr-defined]
    k = scheme.edge_division ** plan.levels  # type: ignore[attr-defined, union-attr]
    n_lines = k * np.array([len(x) for x in plan.lines] if plan.lines  # type: ignore[attr-defined]
                           else [0] * len(n_tri))  # fmt: skip
    per_point, per_tri, per_line = (mesh_bytes(mesh, Counts(*map(int, e)), 4) for e in np.eye(3))
    block = n_points * per_point + n_tri * per_tri + n_lines * per_line
    i = int(np.argmax(block))
    kind = "hdf5" if Path(out).suffix == ".xdmf" else "binary"
    size = int(at_once) * int(block[i]) + (int(n_lines.sum()) * per_line if kind == "hdf5" else 0)
    peak = _bound(mesh_bytes(mesh), ("refine+" + kind, size))
    return Prediction(peak, Counts(int(n_points[i]), int(n_tri[i]), int(n_lines[i])))


def predict_tet_counts(mesh: TetMesh, levels: int, topology: bool = True) -> TetCounts:
    """Output sizes of ``levels`` levels of 8T refinement (8T-LE or red), exact: every
    edge gives a point and two edges, every triangle 4 triangles and 3 inner edges,
    every tetrahedron 8 tetrahedra, 8 inner triangles and 1 inner edge.

    The input's unique triangles (a sort of its tetrahedra's faces) enter the points
    only from the second level on; with ``topology=False`` one level is counted
    without them, and the output's ``edges`` and ``triangles`` are left ``None`` (the
    memory prices use points, tetrahedra and faces only)."""
    if levels == 1 and not topology:  # one level needs the input's edges, not its faces
        return TetCounts(mesh.n_points + len(mesh.edges), 8 * mesh.n_tets, 4 * len(mesh.faces))
    n, t, k, e, f = mesh.n_points, mesh.n_tets, len(mesh.faces), len(mesh.edges), mesh.n_faces
    for _ in range(int(levels)):
        n, e, f, t, k = n + e, 2 * e + 3 * f + t, 4 * f + 8 * t, 8 * t, 4 * k
    return TetCounts(n, t, k, e, f)


def tet_bytes(mesh: TetMesh, counts: TetCounts | None = None) -> int:
    """Bytes of the arrays of ``mesh``, or of its refinement to ``counts``' sizes (int64
    ids, as refinement makes them; point data interpolated, cell and face data inherited)."""
    if counts is None:
        arrays = [mesh.points, mesh.tets, mesh.faces, *mesh.point_data.values(),
                  *mesh.cell_data.values(), *mesh.face_data.values()]  # fmt: skip
        return sum(np.asarray(a).nbytes for a in arrays)
    return (counts.points * (24 + _row_bytes(mesh.point_data, floats_only=True))
            + counts.tets * (32 + _row_bytes(mesh.cell_data))
            + counts.faces * (24 + _row_bytes(mesh.face_data)))  # fmt: skip


def predict_tet_refine(mesh: TetMesh, levels: int, file_format: str | None) -> Prediction:
    """Peak RSS of refining the tetrahedra of ``mesh`` and writing them as ``file_format``,
    at refinement's and the writer's factors (1.13 to 2.38 times the measured peak of
    eight jobs on 2026-12-20, docs/memory.md)."""
    out = predict_tet_counts(mesh, levels, topology=False)  # the prices need no faces
    size = tet_bytes(mesh, out)
    return Prediction(_bound(tet_bytes(mesh), ("refine", size if levels else 0),
                             (writer_class(file_format, out), size)), out)  # fmt: skip


def study_budget(max_triangles: int, dim: int, available: int | None) -> int:
    """``max_triangles``, lowered so that a study's largest level fits in ``available``
    bytes (:data:`STUDY` per output byte: half a point and an int32 triangle each)."""
    if available is None:
        return max_triangles
    per_triangle = STUDY * (4 * dim + 12)
    return max(1, min(int(max_triangles), int((available - BASELINE) // per_triangle)))


def predict_sweep(resolution: int, plot: bool = False) -> Prediction:
    """Peak RSS of ``tripart sweep --resolution N`` (with ``--plot``)."""
    grid = (SWEEP_PLOT if plot else SWEEP) * resolution**2
    return Prediction(int(BASELINE + grid + (PLOT if plot else 0)), Counts(0, 0, 0))


def predict_regions(samples: int, resolution: int | None = None) -> Prediction:
    """Peak RSS of ``tripart regions`` (any ``samples``: chunked), ``--plot`` at ``resolution``."""
    grid = PLOT + REGIONS_PLOT * resolution**2 if resolution is not None else 0
    return Prediction(int(BASELINE + max(REGIONS, grid)), Counts(0, 0, 0))


# -- what may be used ------------------------------------------------------------------------
def _read_int(path: Path) -> int | None:
    try:
        return int(path.read_text())
    except (OSError, ValueError):  # missing, unreadable, or "max"
        return None


def _cgroup_free(root: Path, proc: Path) -> list[tuple[int, str]]:
    """``(free bytes, file)`` for every cgroup memory limit that applies: v2 ``memory.max``
    and ``memory.high`` less ``memory.current``, v1 ``memory.limit_in_bytes`` less
    ``memory.usage_in_bytes``, in the process's cgroup and its parents."""
    try:
        lines = [x.split(":", 2) for x in (proc / "self" / "cgroup").read_text().splitlines()]
    except OSError:
        lines = []
    v2 = next((p[2] for p in lines if len(p) == 3 and p[:2] == ["0", ""]), None)
    v1 = next((p[2] for p in lines if len(p) == 3 and "memory" in p[1].split(",")), None)
    found = []
    for base, rel, limits, usage in (
        (root, v2, ("memory.max", "memory.high"), "memory.current"),
        (root / "memory", v1, ("memory.limit_in_bytes",), "memory.usage_in_bytes"),
    ):
        if rel is None and not any((base / f).exists() for f in limits):
            continue
        parts = [p for p in (rel or "/").strip("/").split("/") if p]
        dirs = [base.joinpath(*parts[:i]) for i in range(len(parts), 0, -1)]
        for d in [d for d in dirs if d.is_dir()] + [base]:  # a container mounts its own as root
            used = _read_int(d / usage) or 0
            for name in limits:
                lim = _read_int(d / name)
                if lim is not None and lim < 2**60:  # v1 writes "no limit" as ~2^63
                    found.append((max(0, lim - used), str(d / name)))
    return found


def _kib(path: Path, key: str) -> int | None:
    """The figure of the ``key`` line of a ``/proc`` file (kB), in bytes."""
    try:
        with open(path) as f:
            return next((int(x.split()[1]) * 1024 for x in f if x.startswith(key)), None)
    except (OSError, ValueError, IndexError):
        return None


def available_memory(
    root: str | os.PathLike = "/sys/fs/cgroup", proc: str | os.PathLike = "/proc"
) -> tuple[int | None, str]:
    """Bytes the process may still use and where that comes from: the smallest of
    ``MemAvailable`` and every cgroup limit's room (:func:`_cgroup_free`), plus what the
    process already holds (the bound counts the interpreter, BASELINE, from zero).
    ``(None, "")`` when nothing is known."""
    root, proc = Path(root), Path(proc)
    found = _cgroup_free(root, proc)
    mem = _kib(proc / "meminfo", "MemAvailable:")
    if mem is not None:
        found.append((mem, str(proc / "meminfo")))
    if not found:
        try:
            found.append((os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "sysconf"))
        except (AttributeError, OSError, ValueError):
            return None, ""
    free, source = min(found)
    return free + (_kib(proc / "self" / "status", "VmRSS:") or 0), source


def check_fits(prediction: Prediction, what: str, hint: str = "nothing written",
               force: bool = False) -> dict[str, int | None]:  # fmt: skip
    """``MemoryError`` with one line when ``prediction`` exceeds the available memory
    (unless ``force``); returns the ``--json`` record of both."""
    free, source = available_memory()
    if not force and free is not None and prediction.peak > free:
        raise MemoryError(
            f"{what} would need about {prediction.peak / 2**30:.2f} GiB at its peak, "
            f"over the {free / 2**30:.2f} GiB available ({source}); {hint}"
        )
    return {"predicted_peak_bytes": prediction.peak, "available_bytes": free}
