"""``tripart refine --local``: every marking path, statistics, tags kept, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tripart import io
from tripart.cli import main

DATA = Path(__file__).parent / "data"


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def interior_edges_shared_twice(mesh) -> bool:
    count = np.bincount(mesh.triangle_edges.ravel())
    return count.max() <= 2


@pytest.mark.parametrize("family", ["trisect", "bisect"])
def test_mark_box_rounds(tmp_path, capsys, family):
    out = tmp_path / "sq.vtu"
    code, text, err = run(
        ["refine", "--example", "square", "-o", out, "--local", "--family", family,
         "--mark-box", 0, 0, 0.3, 0.3, "--rounds", 2],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    assert "round 1: marked" in text and "round 2: marked" in text
    mesh = io.read(out)
    assert mesh.n_triangles > 128
    assert interior_edges_shared_twice(mesh)
    # refinement stayed near the box: the far corner keeps its 8 original triangles
    c = mesh.xyz.mean(axis=1)
    far = (c[:, 0] > 0.75) & (c[:, 1] > 0.75)
    assert far.sum() == 8
    np.testing.assert_allclose(mesh.areas[far], 1 / 128)


def test_mark_cells_by_name_keeps_gmsh_groups(tmp_path, capsys):
    out = tmp_path / "s.msh"
    code, _text, err = run(
        ["refine", DATA / "square41.msh", "-o", out, "--local", "--mark-cells", "domain",
         "--family", "bisect", "--rounds", 2],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    mesh = io.read(out)
    assert mesh.n_triangles == 4 * 4 * 4  # every triangle tagged: all refined, twice
    assert set(mesh.field_data) == {"wall", "inlet", "domain"}
    assert set(np.unique(mesh.line_data["gmsh:physical"])) == {1, 2}
    assert set(np.unique(mesh.cell_data["gmsh:physical"])) == {3}
    assert len(mesh.lines) == 4 * 4  # each of the 4 boundary lines split in 2, twice


def test_mark_file_refines_descendants(tmp_path, capsys):
    marks = tmp_path / "marks.txt"
    marks.write_text("# two triangles\n0\n\n5\n")
    out = tmp_path / "d.vtu"
    code, text, err = run(
        ["refine", "--example", "disk", "-o", out, "--local", "--mark-file", marks,
         "--rounds", 2],
        capsys,
    )  # fmt: skip
    assert code == 0, err
    assert "round 1: marked 2," in text
    assert "round 2: marked 14," in text  # the 7 children of each marked triangle
    assert interior_edges_shared_twice(io.read(out))


@pytest.mark.parametrize(
    "extra, code, message",
    [
        (["--local"], 2, "needs one of --mark-box"),
        (["--mark-box", 0, 0, 1, 1], 2, "need --local"),
        (["--local", "--mark-box", 1, 1, 0, 0], 2, "XMIN <= XMAX"),
        (["--local", "--mark-box", 0, 0, 1, 1, "--soup"], 2, "do not apply"),
        (["--local", "--mark-cells", "7"], 1, "--tag-key"),
        (["--local", "--mark-cells", "7", "--tag-key", "x"], 1, "no cell data"),
        (["--local", "--mark-file", "missing.txt"], 1, "cannot read the mark file"),
        (["--local", "--mark-box", 0, 0, 1, 1, "--rounds", 3, "--max-triangles", 300], 1,
         "over the limit of --max-triangles 300"),
    ],
)  # fmt: skip
def test_errors(tmp_path, capsys, extra, code, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "o.vtu"
    got, _text, err = run(["refine", "--example", "disk", "-o", out, *extra], capsys)
    assert got == code
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_bad_mark_file_line(tmp_path, capsys):
    marks = tmp_path / "m.txt"
    marks.write_text("0\n99999\n")
    code, text, err = run(
        ["refine", "--example", "disk", "-o", tmp_path / "o.vtu", "--local", "--mark-file", marks],
        capsys,
    )  # fmt: skip
    assert code == 1
    assert "line 2" in err and "out of range" in err
    assert text == ""  # nothing printed before the error


def test_mark_box_six_numbers_on_triangles_is_a_usage_error(tmp_path, capsys):
    code, _, err = run(["refine", "--example", "square", "-o", tmp_path / "o.vtu", "--local",
                        "--mark-box", 0, 0, 0, 1, 1, 1], capsys)  # fmt: skip
    assert code == 2 and "needs 4 numbers (XMIN YMIN XMAX YMAX), got 6" in err
