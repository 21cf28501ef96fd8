"""Every path of the ``tripart`` command, through ``main([...])``."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from tripart import SCHEMES
from tripart import io
from tripart.cli import COMMANDS, _common, main
from tripart.examples import EXAMPLES, example

DATA = Path(__file__).parent / "data"


def run(capsys, *argv):
    code = main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(err: str, code: int, expected: int) -> None:
    assert code == expected
    assert len(err.strip().splitlines()) == 1, err
    assert "error:" in err and "Traceback" not in err


# -- success paths ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(EXAMPLES))
def test_refine_example(tmp_path, capsys, name):
    out_file = tmp_path / f"{name}.vtu"
    code, out, err = run(capsys, "refine", "--example", name, "-o", out_file)
    assert code == 0, err
    m = example(name)
    r = io.read(out_file)
    assert r.n_triangles == 7 * m.n_triangles and r.dim == m.dim
    lines = out.splitlines()
    assert lines[2].startswith("before:  ") and f"{m.n_triangles} triangles" in lines[2]
    assert lines[3].startswith("after:   ") and f"{7 * m.n_triangles} triangles" in lines[3]
    assert f"wrote:   {out_file}" in out


def test_refine_file_with_scheme_and_levels(tmp_path, capsys):
    src = tmp_path / "in.vtu"
    io.write(example("disk"), src)
    code, out, err = run(capsys, "refine", src, "-o", tmp_path / "out.vtk", "--scheme",
                         "4t-le", "--levels", "2")  # fmt: skip
    assert code == 0, err
    assert io.read(tmp_path / "out.vtk").n_triangles == 16 * 162
    assert "4t-le, 2 level(s), conforming" in out


def test_refine_soup_accepts_the_paper_rule(tmp_path, capsys):
    code, out, err = run(capsys, "refine", "--example", "pentagon", "--scheme", "hybrid-paper",
                         "--soup", "-o", tmp_path / "soup.vtu")  # fmt: skip
    assert code == 0, err
    assert "soup" in out
    assert "line cells are dropped" in err  # the warning, as one line
    assert io.read(tmp_path / "soup.vtu").n_triangles >= 4 * 12


def test_refine_format_option(tmp_path, capsys):
    code, _, err = run(capsys, "refine", "--example", "square", "-o", tmp_path / "sq.msh",
                       "--format", "gmsh22")  # fmt: skip
    assert code == 0, err
    assert (tmp_path / "sq.msh").read_bytes().split(b"\n")[1] == b"2.2 1 8"  # binary


@pytest.mark.parametrize("name", ["square41.msh", "square22.msh"])
def test_refine_keeps_gmsh_physical_groups(tmp_path, capsys, name):
    out_file = tmp_path / "fine.msh"
    code, _, err = run(capsys, "refine", DATA / name, "--scheme", "7t-le", "-o", out_file)
    assert code == 0, err
    assert "Gmsh 2.2 instead" not in err
    assert out_file.read_bytes().split(b"\n")[1] == b"4.1 1 8"  # Gmsh 4.1 binary
    coarse, fine = io.read(DATA / "square41.msh"), io.read(out_file)
    assert {k: v.tolist() for k, v in fine.field_data.items()} == {
        k: v.tolist() for k, v in coarse.field_data.items()
    }
    assert fine.n_triangles == 28 and (fine.cell_data["gmsh:physical"] == 3).all()
    assert len(fine.lines) == 3 * len(coarse.lines)
    # each coarse boundary line is now 3 collinear segments covering it, with its tags
    for (a, b), phys, geom in zip(coarse.lines, coarse.line_data["gmsh:physical"],
                                  coarse.line_data["gmsh:geometrical"]):  # fmt: skip
        pa, pb = coarse.points[a], coarse.points[b]
        seg = fine.points[fine.lines]  # (k, 2, 2)
        d = pb - pa
        cross = d[0] * (seg[..., 1] - pa[1]) - d[1] * (seg[..., 0] - pa[0])
        t = ((seg - pa) @ d) / (d @ d)
        on = (
            (np.abs(cross) < 1e-12).all(axis=1)
            & (t > -1e-12).all(axis=1)
            & (t < 1 + 1e-12).all(axis=1)
        )
        assert on.sum() == 3
        pieces = np.sort(t[on], axis=1)
        pieces = pieces[np.argsort(pieces[:, 0])]
        np.testing.assert_allclose(pieces, [[0, 1 / 3], [1 / 3, 2 / 3], [2 / 3, 1]], atol=1e-12)
        assert (fine.line_data["gmsh:physical"][on] == phys).all()
        assert (fine.line_data["gmsh:geometrical"][on] == geom).all()


def test_refine_levels_zero_copies(tmp_path, capsys):
    code, _, _ = run(capsys, "refine", "--example", "square", "-l", "0", "-o", tmp_path / "s.vtu")
    assert code == 0 and io.read(tmp_path / "s.vtu").n_triangles == 128


def test_quality_text_and_json(tmp_path, capsys):
    code, out, _ = run(capsys, "quality", "--example", "pentagon")
    assert code == 0
    assert out.startswith("example pentagon: 14 points in 2-D, 12 triangles, eta mean 0.2645")
    io.write(example("sphere"), tmp_path / "s.obj")
    code, out, _ = run(capsys, "quality", tmp_path / "s.obj", "--json")
    assert code == 0
    record = json.loads(out)
    assert record["triangles"] == 320 and record["dim"] == 3 and record["points"] == 162
    assert set(record["class_area"]) == {"A", "B", "C"}
    assert record["source"].endswith("s.obj")


def test_schemes_lists_the_registry(capsys):
    code, out, _ = run(capsys, "schemes")
    assert code == 0
    lines = out.splitlines()
    entries = SCHEMES.entries()  # the triangle schemes, then the tetrahedron schemes
    assert [line.split()[0] for line in lines] == [s.name for s in entries]
    assert [s.name for s in entries if s.dim == 3] == ["le", "8t-le", "8t-red"]
    assert list(SCHEMES.of_dim(2)) == [s.name for s in entries if s.dim == 2]
    for line, s in zip(lines, entries, strict=True):
        assert ("conforming" in line) == s.conforming
        assert ("soup only" in line) == (not s.conforming and s.dim == 2)
        assert ("cells only" in line) == (not s.conforming and s.dim == 3)
        assert f"{'triangles' if s.dim == 2 else 'tetrahedra'} (dim {s.dim})" in line
        assert s.summary in line


def test_schemes_json_gives_the_dimension(capsys):
    code, out, _ = run(capsys, "schemes", "--json")
    assert code == 0
    records = json.loads(out)
    assert [(r["name"], r["dim"]) for r in records] == [(s.name, s.dim) for s in SCHEMES.entries()]
    by = {(r["name"], r["dim"]): r for r in records}
    assert by["8t-le", 3]["cells"] == "tetrahedra" and by["8t-le", 3]["conforming"]
    assert by["le", 3]["max_children"] == 2 and not by["le", 3]["conforming"]
    assert by["le", 2]["cells"] == "triangles" and by["7t-le", 2]["max_children"] == 7


def test_examples_lists_them(capsys):
    code, out, _ = run(capsys, "examples")
    assert code == 0
    assert [line.split()[0] for line in out.splitlines()] == list(EXAMPLES)


@pytest.mark.parametrize("command", COMMANDS)
def test_help_of_every_command(capsys, command):
    code, out, _ = run(capsys, command, "--help")
    assert code == 0 and f"tripart {command}" in out
    if command == "refine":
        assert "(default: 7t-le)" in out and "(default: 1)" in out


def test_top_level_help_and_version(capsys):
    assert run(capsys, "--help")[0] == 0
    code, out, _ = run(capsys, "--version")
    assert code == 0 and out.startswith("tripart ")


# -- usage errors: exit 2 -----------------------------------------------------------------------
USAGE = [
    ["refine", "--example", "pentagon"],  # missing -o
    ["refine", "--example", "pentagon", "-o", "X.vtu", "--scheme", "nope"],
    ["refine", "--example", "pentagon", "-o", "X.vtu", "--levels", "-1"],
    ["refine", "--example", "pentagon", "-o", "X.vtu", "--levels", "two"],
    ["refine", "--example", "pentagon", "-o", "X.vtu", "--max-triangles", "0"],
    ["refine", "--example", "pentagon", "-o", "X.vtu", "--bogus"],
    ["refine", "--example", "nope", "-o", "X.vtu"],
    ["refine", "IN.vtu", "--example", "pentagon", "-o", "X.vtu"],  # both
    ["refine", "-o", "X.vtu"],  # neither
    ["refine", "--example", "pentagon", "-o", "X.vtu", "--scheme", "hybrid-paper"],
    ["refine", "--example", "pentagon", "-o", "X.vtu", "--scheme", "le"],
    ["refine", "--example", "pentagon", "-o", "X.unknown"],
    ["refine", "--example", "pentagon", "-o", "X.vtu", "--format", "nope"],
    ["quality"],
    ["quality", "IN.vtu", "--example", "disk"],
    ["nocommand"],
    [],
]


@pytest.mark.parametrize("argv", USAGE, ids=[" ".join(a) or "empty" for a in USAGE])
def test_usage_errors(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "IN.vtu").write_text("")
    code, _, err = run(capsys, *argv)
    assert_one_line_error(err, code, 2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["IN.vtu"]


# -- data errors: exit 1 ------------------------------------------------------------------------
def data_inputs(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "garbage.vtu").write_text("this is not a mesh")
    shutil.copy(DATA / "lines_only.vtk", tmp_path / "lines.vtk")
    flat = tmp_path / "flat.off"
    flat.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n")
    return {
        "missing": tmp_path / "missing.vtu", "garbage": tmp_path / "garbage.vtu",
        "no triangles": tmp_path / "lines.vtk", "zero area": flat,
    }  # fmt: skip


@pytest.mark.parametrize("case", ["missing", "garbage", "no triangles", "zero area"])
@pytest.mark.parametrize("command", ["refine", "quality"])
def test_bad_data(tmp_path, capsys, case, command):
    src = data_inputs(tmp_path)[case]
    before = sorted(p.name for p in tmp_path.iterdir())
    argv = [command, src] + (["-o", tmp_path / "out.vtu"] if command == "refine" else [])
    code, _, err = run(capsys, *argv)
    assert_one_line_error(err, code, 1)
    words = {"missing": "no such file", "garbage": "cannot read", "no triangles": "line (2)",
             "zero area": "zero area"}  # fmt: skip
    assert words[case] in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_size_limit_from_max_triangles(tmp_path, capsys):
    code, _, err = run(capsys, "refine", "--example", "sphere", "--levels", "2",
                       "--max-triangles", "1000", "-o", tmp_path / "big.vtu")  # fmt: skip
    assert_one_line_error(err, code, 1)
    assert "15,680 triangles" in err and "--max-triangles 1,000" in err
    assert list(tmp_path.iterdir()) == []


def test_size_limit_from_memory(tmp_path, capsys, monkeypatch):
    from tripart.cli import memory as _memory

    monkeypatch.setattr(_memory, "available_memory", lambda: (10**6, "/proc/meminfo"))
    code, _, err = run(capsys, "refine", "--example", "disk", "--levels", "2",
                       "-o", tmp_path / "big.vtu")  # fmt: skip
    assert_one_line_error(err, code, 1)
    assert "GiB at its peak, over the 0.00 GiB available (/proc/meminfo)" in err
    assert list(tmp_path.iterdir()) == []


def test_available_memory_is_positive():
    mem = _common.available_memory()
    assert mem is None or mem > 0


def test_write_failure_leaves_no_output(tmp_path, capsys):
    src = tmp_path / "in.vtu"
    io.write(example("square").with_point_data(uv=np.zeros((81, 2))), src)
    code, _, err = run(capsys, "refine", src, "-o", tmp_path / "out.msh")  # 2 components: no Gmsh
    assert_one_line_error(err, code, 1)
    assert "cannot write" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.vtu"]


def test_closed_pipe_is_quiet():
    """``tripart schemes | head -1``: the reader leaves early; no error line, no traceback,
    exit 141 (128 + SIGPIPE) as other Unix tools."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")}
    r, w = os.pipe()
    os.close(r)  # the reader is gone before tripart writes
    p = subprocess.run([sys.executable, "-m", "tripart", "sweep", "--scheme", "7t-le",
                        "--resolution", "40"], stdout=w, stderr=subprocess.PIPE, env=env)  # fmt: skip
    os.close(w)
    assert p.returncode == 141 and p.stderr == b""


def test_broken_pipe_elsewhere_is_an_error(capsys, monkeypatch):
    """A broken pipe that is not standard output's is reported like any OSError."""
    from tripart.cli import schemes

    def boom(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(schemes, "run", boom)
    assert main(["schemes"]) == 1
    assert "tripart schemes: error:" in capsys.readouterr().err
