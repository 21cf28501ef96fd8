"""The tetrahedral study (``tripart study --tets``, :mod:`tripart.study.tets`): a small run."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

import tripart
from tripart.cli import main
from tripart.quality import tet_summary
from tripart.study.tets import (
    GLOBAL_SCHEMES, LOCAL, corner_marks, run_tet_study, study_meshes, write_tet_study,
)  # fmt: skip

pytest.importorskip("gmsh")


@pytest.fixture(scope="module")
def small():
    return study_meshes(good=0.5, poor=0.6)


def test_small_study(small, tmp_path):
    r = run_tet_study(levels=1, rounds=2, meshes=small)
    assert set(r.meshes) == {"cube", "slab"} and "gmsh" in r.meshes["slab"]
    for name, (mesh, _) in small.items():
        rows = {(x["scheme"], x["level"]): x for x in r.rows if x["mesh"] == name}
        assert set(rows) == {(s, lv) for s in GLOBAL_SCHEMES for lv in (0, 1)} | {
            (LOCAL, k) for k in range(3)
        }
        for s in GLOBAL_SCHEMES:  # every tet refined into 8; level 0 is the input
            assert rows[s, 1]["tets"] == 8 * mesh.n_tets
            assert rows[s, 0] == {**rows[LOCAL, 0], "scheme": s}
        # the local rows are the quality of the meshes refine_local makes
        m, root = mesh, np.arange(mesh.n_tets)
        for k in (1, 2):
            step = tripart.refine_local(m, corner_marks(m))
            m, root = step.mesh, root[step.parent]
            s = tet_summary(m.xyz)
            assert rows[LOCAL, k]["tets"] == m.n_tets > rows[LOCAL, k - 1]["tets"]
            assert rows[LOCAL, k]["min_dihedral"] == s.min_dihedral
            # the refined columns: over the tets inside input tets that were cut
            cut = np.bincount(root, minlength=mesh.n_tets) > 1
            part = tet_summary(m.xyz[cut[root]])
            assert rows[LOCAL, k]["min_eta_refined"] == part.min_eta
            assert rows[LOCAL, k]["min_dihedral_refined"] == part.min_dihedral
        assert rows[LOCAL, 0]["min_eta_refined"] is None
        for s in GLOBAL_SCHEMES:
            assert rows[s, 1]["min_eta_refined"] == rows[s, 1]["min_eta"]
        for x in rows.values():
            assert 0 < x["min_eta"] <= x["mean_eta"] <= 1
            assert 0 < x["min_dihedral"] <= x["max_dihedral"] < 180
    files = write_tet_study(r, tmp_path)
    assert [f.name for f in files] == ["tets-study.csv", "tets-study.json", "tets-quality.png"]
    table = list(csv.DictReader(io.StringIO(files[0].read_text())))
    assert len(table) == len(r.rows) == 2 * (2 * 2 + 3)
    assert json.loads(files[1].read_text())["rows"][0]["tets"] == r.rows[0]["tets"]
    assert files[2].stat().st_size > 1000


def test_corner_marks(small):
    mesh = small["cube"][0]
    near = corner_marks(mesh, radius=0.0)
    assert near.any()
    assert (np.abs(mesh.xyz[near]).sum(axis=2).min(axis=1) == 0).all()


def test_budget_note(small):
    r = run_tet_study(levels=1, rounds=1, meshes={"cube": small["cube"]}, max_tets=10)
    assert any("8t-le: stopped before level 1" in n for n in r.notes)
    assert any(f"{LOCAL}: stopped before round 1" in n for n in r.notes)


def test_cli_tets(capsys, tmp_path):
    assert main(["study", "--tets", "--levels", "1", "--json", "-o", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {x["scheme"] for x in out["rows"]} == {*GLOBAL_SCHEMES, LOCAL}
    assert (tmp_path / "tets-quality.png").exists()
    assert main(["study", "--tets", "--example", "pentagon"]) == 2
    assert "--tets makes its own meshes" in capsys.readouterr().err
