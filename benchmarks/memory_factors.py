"""Measure the memory guard's factors: peak RSS of refinement and of every writer.

Each measurement runs in a fresh subprocess: read a mesh with point, cell and line
data, then measure the peak of live memory with tracemalloc (numpy reports its
arrays to it) over one phase. Live memory, not RSS: memory the allocator keeps
after a free is already counted as used and is reused, so the live peak is what
the guard must find room for.

    python benchmarks/memory_factors.py              # every writer, prints the table
    python benchmarks/memory_factors.py vtu gmsh     # some writers
    python benchmarks/memory_factors.py --check vtu  # prediction vs the whole CLI run
    python benchmarks/memory_factors.py --shapes     # sweep and regions
    python benchmarks/memory_factors.py --writers    # only the writers (faster)

The printed ``WRITER_FACTORS`` / ``REFINE_BYTES_PER_TRIANGLE`` go into
``src/tripart/_memory.py``; re-run after a writer changes (e.g. ASCII to binary).
Linux only. Keep other big jobs off the machine while it runs: RSS is per process,
but a swapping machine distorts nothing except the time.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src"


def rss() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS")


def hwm() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError("no VmHWM")


def reset_peak() -> int:
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    return rss()


def make_mesh(kind: str, size: int):
    """A mesh with data arrays: the ``delaunay`` (2-D) or ``sphere`` (3-D) example
    refined ``size`` levels, with float point data (scalar and vector), integer and
    float cell data, line data."""
    import numpy as np

    import tripart
    from tripart.examples import example

    base = example("delaunay" if kind == "2d" else "sphere")
    mesh = tripart.refine(base, "7t-le", levels=size).mesh
    p = mesh.points
    mesh = mesh.with_point_data(u=np.sin(p[:, 0]), grad=np.c_[p, p[:, :1]][:, :3].copy())
    m = mesh.n_triangles
    return mesh.with_cell_data(region=np.arange(m, dtype=np.int32) % 5, q=np.ones(m))


def child(argv: list[str]) -> None:
    """In the subprocess: read ``src``, then measure with tracemalloc (numpy reports its
    arrays to it) the peak of ``tripart refine`` (``cli``), of a ``--local`` round
    (``local``), or of each phase alone (``phases``: refine, quality summary, write)."""
    phase, src, fmt, levels, out = argv
    sys.path.insert(0, str(SRC))
    import tracemalloc

    import numpy as np

    import tripart
    import tripart.cli.refine as cli_refine
    from tripart import _memory, io
    from tripart.cli import main
    from tripart.quality import summary

    io._maps()
    mesh = io.read(src)
    scheme, lv = "7t-le", int(levels)
    pred = _memory.predict_refine(mesh, scheme, lv, fmt)
    res = {"predicted_peak": pred.peak, "triangles": pred.output.triangles,
           "out_bytes": _memory.mesh_bytes(mesh, pred.output),
           "values": _memory.values_written(mesh, pred.output)}  # fmt: skip
    cli_refine.load_input = lambda args: (mesh, src)
    tracemalloc.start()

    def peak(fn) -> int:
        base = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        fn()
        return tracemalloc.get_traced_memory()[1] - base

    if phase == "local":
        marked = np.ones(mesh.n_triangles, dtype=bool)
        counts = _memory.local_round_counts(mesh, marked, "trisect")
        res["predicted_peak"] = _memory.predict_local(mesh, counts, fmt).peak
        box = ["-1000000000", "-1000000000", "1000000000", "1000000000"]
        argv = ["refine", src, "-o", out, "--local", "--mark-box", *box, "-f", fmt]
        res["measured"] = peak(lambda: res.setdefault("code", main(argv)))
    elif phase == "cli":
        argv = ["refine", src, "-o", out, "-l", levels, "-f", fmt, "-s", scheme]
        res["measured"] = peak(lambda: res.setdefault("code", main(argv)))
    else:
        r = {}
        res["refine"] = peak(lambda: r.setdefault("r", tripart.refine(mesh, scheme, levels=lv)))
        outm = r["r"].mesh
        res["summary"] = peak(lambda: summary(outm))
        try:
            res["write"] = peak(lambda: io.write(out, outm, file_format=fmt))
        except Exception as exc:  # noqa: BLE001 - reported
            res["error"] = f"{type(exc).__name__}: {exc}"[:200]
    print(json.dumps(res))


def writers_child(argv: list[str]) -> None:
    """In the subprocess: refine ``src`` once, then the tracemalloc peak of writing it in
    each format, one after the other (each write's peak measured alone)."""
    import tracemalloc

    sys.path.insert(0, str(SRC))
    import tripart
    from tripart import _memory, io

    src, formats = argv[0], argv[1:]
    io._maps()
    mesh = io.read(src)
    out = tripart.refine(mesh, "7t-le").mesh
    counts = _memory.predict_counts(mesh, "7t-le", 1)
    res = {"values": _memory.values_written(mesh, counts), "write": {}}
    tracemalloc.start()
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in formats:
            ext = {"gmsh22": "msh", "gmsh": "msh", "vtk42": "vtk", "vtk51": "vtk"}.get(fmt, fmt)
            base = tracemalloc.get_traced_memory()[0]
            tracemalloc.reset_peak()
            try:
                io.write(Path(tmp) / f"out.{ext}", out, file_format=fmt)
            except Exception as exc:  # noqa: BLE001 - a format that cannot write this mesh
                print(f"# {fmt}: {type(exc).__name__}", file=sys.stderr)
            else:
                res["write"][fmt] = tracemalloc.get_traced_memory()[1] - base
    print(json.dumps(res))


def writers(formats: list[str], tmp: Path) -> None:
    """Print WRITER_FACTORS: per format, slope and constant over three meshes."""
    srcs = [make_input(tmp, "2d", 2), make_input(tmp, "3d", 3), make_input(tmp, "2d", 2, "b")]
    cmd = [sys.executable, __file__, "--writers-child"]
    procs = [subprocess.Popen([*cmd, s, *formats], stdout=subprocess.PIPE, text=True) for s in srcs]
    runs = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    print("WRITER_FACTORS = {")
    for fmt in formats:
        got = [(r["values"], r["write"][fmt]) for r in runs if fmt in r["write"]]
        if len(got) < 2:
            print(f"    # {fmt}: cannot write a mesh with lines and data")
            continue
        per = max((b[1] - a[1]) / (b[0] - a[0]) for a in got for b in got if b[0] > a[0])
        per = max(per, 0.0)
        const = max(0.0, *(w - per * v for v, w in got))
        mib = ", ".join(f"{w / 2**20:.0f}" for _, w in got)
        print(f'    "{fmt}": ({per * 1.03:.1f}, {const + 1e6:.3g}),  # writes {mib} MiB')
    print("}")


def shape_child(argv: list[str]) -> None:
    """In the subprocess: the tracemalloc peak of ``tripart ARGV...`` (shape commands)."""
    import contextlib
    import io as _stdio
    import tracemalloc

    sys.path.insert(0, str(SRC))
    import matplotlib.pyplot  # noqa: F401 - imported before measuring, as the figures need it

    from tripart.cli import main

    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    with contextlib.redirect_stdout(_stdio.StringIO()):
        code = main(argv)
    print(json.dumps({"code": code, "measured": tracemalloc.get_traced_memory()[1] - base}))


def measure_shape(argv: list[str]) -> dict:
    cmd = [sys.executable, __file__, "--shape-child", *argv]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    return json.loads(res.stdout.strip().splitlines()[-1])


def shapes(tmp: Path) -> None:
    """Print the shape-analysis factors: two grid sizes per command."""
    png = str(tmp / "f.png")
    cases = {
        "SWEEP_BYTES": ["sweep", "--scheme", "7t-le"],
        "SWEEP_PLOT_BYTES": ["sweep", "--scheme", "7t-le", "--plot", png],
        "REGIONS_PLOT_BYTES": ["regions", "--samples", "1000", "--plot", png],
    }
    for name, argv in cases.items():
        a, b = (measure_shape([*argv, "--resolution", str(n)])["measured"] for n in (700, 1400))
        per = (b - a) / (1400**2 - 700**2)
        print(f"{name} = ({per * 1.03:.1f}, {max(0.0, a - per * 700**2) + 2e6:.3g})")
    mc = max(measure_shape(["regions", "--samples", str(n)])["measured"] for n in (10**5, 10**7))
    print(f"REGIONS_BYTES = (0.0, {mc * 1.05:.3g})")


def make_input(folder: Path, kind: str, size: int, mix: str = "a") -> str:
    """Write a test mesh with data arrays (``mix`` a or b) and return its file name."""
    import numpy as np

    sys.path.insert(0, str(SRC))
    from tripart import io

    mesh = make_mesh(kind, size)
    if mix == "b":  # other data: a float32 vector point field and one float cell field
        p = mesh.points
        mesh = type(mesh)(
            p, mesh.triangles, {"v": np.c_[p, p][:, :4].astype(np.float32)},
            {"w": np.zeros((mesh.n_triangles, 2))}, mesh.lines, mesh.line_data,
        )  # fmt: skip
    path = folder / f"in-{kind}-{size}-{mix}.vtu"
    io.write(path, mesh)
    return str(path)


def measure(phase: str, src: str, fmt: str, levels: int = 1) -> dict:
    ext = {"gmsh22": "msh", "gmsh": "msh", "vtk42": "vtk", "vtk51": "vtk"}.get(fmt, fmt)
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / f"out.{ext}")
        cmd = [sys.executable, __file__, "--child", phase, src, fmt, str(levels), out]
        res = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=tmp)
    if res.returncode != 0:
        return {"error": (res.stderr.strip().splitlines() or ["failed"])[-1]}
    got = json.loads(res.stdout.strip().splitlines()[-1])
    if got.get("code", 0) != 0:
        got["error"] = (res.stderr.strip().splitlines() or ["failed"])[-1]
    return got


RUNS = (("2d", 1), ("2d", 2), ("3d", 3))


def main(argv: list[str]) -> None:
    if argv[:1] == ["--child"]:
        child(argv[1:])
        return
    if argv[:1] == ["--writers-child"]:
        writers_child(argv[1:])
        return
    if argv[:1] == ["--writers"]:
        sys.path.insert(0, str(SRC))
        from tripart import io

        with tempfile.TemporaryDirectory() as tmp:
            writers(argv[1:] or io.writer_names(), Path(tmp))
        return
    if argv[:1] == ["--shape-child"]:
        shape_child(argv[1:])
        return
    if argv[:1] == ["--shapes"]:
        with tempfile.TemporaryDirectory() as tmp:
            shapes(Path(tmp))
        return
    sys.path.insert(0, str(SRC))
    from tripart import io

    check = argv[:1] == ["--check"]
    formats = [a for a in argv if not a.startswith("--")] or io.writer_names()
    with tempfile.TemporaryDirectory() as tmp:
        if check:
            srcs = [make_input(Path(tmp), k, n, "b") for k, n in (("2d", 2), ("3d", 3))]
            for fmt in formats:
                for src in srcs:
                    r = measure("cli", src, fmt)
                    if "error" in r:
                        print(f"{fmt:14} {Path(src).stem}: {r['error']}")
                        continue
                    ratio = r["predicted_peak"] / max(r["measured"], 1)
                    print(f"{fmt:14} {Path(src).stem} {r['triangles']:>8} triangles: measured "
                          f"{r['measured'] / 2**20:7.1f} MiB, predicted "
                          f"{r['predicted_peak'] / 2**20:7.1f} MiB, ratio {ratio:.3f}")  # fmt: skip
            return
        srcs = [make_input(Path(tmp), k, n) for k, n in RUNS]
        srcs.append(make_input(Path(tmp), "2d", 2, "b"))
        base = [measure("phases", src, "vtu") for src in srcs[:3]]
        tri = [r["triangles"] for r in base]
        for name, key, minus in (
            ("REFINE_BYTES", "refine", True),
            ("SUMMARY_BYTES", "summary", False),
        ):
            y = [r[key] - (r["out_bytes"] if minus else 0) for r in base]
            per2 = (y[1] - y[0]) / (tri[1] - tri[0])  # 2-D: two sizes
            const = max(0.0, y[0] - per2 * tri[0], y[1] - per2 * tri[1])
            per3 = (y[2] - const) / tri[2]  # 3-D: one size, the same constant
            print(
                f"{name} = {{2: ({per2 * 1.03:.1f}, {const + 1e6:.3g}), "
                f"3: ({per3 * 1.03:.1f}, {const + 1e6:.3g})}}  # measured "
                + ", ".join(f"{v / 2**20:.1f} MiB for {t:,}" for v, t in zip(y, tri))
            )
        print("WRITER_FACTORS = {")
        for fmt in formats:
            runs = [measure("phases", src, fmt) for src in srcs]
            bad = [r for r in runs[:3] if "error" in r]
            runs = [r for r in runs if "error" not in r]  # mix b may be refused alone
            if bad:
                print(
                    f"    # {fmt}: cannot write a mesh with lines and data: {bad[0]['error'][:60]}"
                )
                continue
            res = [r["write"] for r in runs]
            val = [r["values"] for r in runs]
            per = max(0.0, *((res[i] - res[j]) / (val[i] - val[j])
                             for i, j in ((1, 0), (2, 1), (3, 0))
                             if i < len(val) and val[i] != val[j]))  # fmt: skip
            const = max(0.0, *(x - per * v for x, v in zip(res, val)))
            mib = ", ".join(f"{x / 2**20:.0f}" for x in res)
            print(f'    "{fmt}": ({per * 1.03:.1f}, {const + 1e6:.3g}),  # writes {mib} MiB')
        print("}")


if __name__ == "__main__":
    main(sys.argv[1:])
