"""The shape commands: chain, closure, sweep, regions (through ``main``)."""

from __future__ import annotations

import json

import pytest

from tripart.cli import main

PNG = b"\x89PNG\r\n\x1a\n"
REF = ["--vertices", "0", "0", "1", "0", "0.1", "0.05"]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("command", ["chain", "closure", "sweep", "regions"])
def test_help(capsys, command):
    code, out, _ = run(capsys, command, "--help")
    assert code == 0 and "--json" in out


def test_chain_table_and_json(capsys):
    code, out, _ = run(capsys, "chain", *REF, "--scheme", "4t-le")
    assert code == 0
    assert "dissimilar triangles: 8" in out
    assert "146.310    29.745     3.945" in out
    code, out, _ = run(capsys, "chain", *REF, "--scheme", "7t-le", "--json")
    d = json.loads(out)
    assert set(d) == {"scheme", "sequence", "distinct", "cycle_start"}
    assert d["scheme"] == "7t-le" and d["distinct"] == 6 and d["cycle_start"] == 4
    assert [round(x, 3) for x in d["sequence"][1]] == [146.310, 26.565, 7.125]
    assert len(d["sequence"]) == 7


def test_chain_triangle_inputs_agree(capsys):
    outs = []
    for tri in (
        REF,
        ["--apex", "0.1", "0.05"],
        ["--angles", "3.17983", "150.25512", "26.56505"],  # any order
        ["--vertices", "5", "5", "5", "-5", "4.5", "4.0"],  # the same triangle moved
    ):
        code, out, _ = run(capsys, "chain", *tri, "--scheme", "7t-le", "--json")
        assert code == 0
        outs.append(json.loads(out)["distinct"])
    assert outs == [6, 6, 6, 6]


def test_chain_plot(capsys, tmp_path):
    f = tmp_path / "chain.png"
    code, _, _ = run(
        capsys, "chain", "--apex", "0.1", "0.05", "--scheme", "4t-le", "--plot", str(f)
    )
    assert code == 0 and f.read_bytes()[:8] == PNG
    assert [p.name for p in tmp_path.iterdir()] == ["chain.png"]  # no temporary left


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["chain", "--angles", "90", "45", "44", "--scheme", "7t-le"], 2, "misses 180"),
        (["chain", "--angles", "190", "-5", "-5", "--scheme", "7t-le"], 2, "positive"),
        (["chain", "--vertices", "0", "0", "1", "1", "2", "2", "--scheme", "7t-le"], 1, "degenerate"),
        (["chain", "--apex", "0.3", "0", "--scheme", "4t-le"], 1, "degenerate"),
        (["chain", "--scheme", "7t-le"], 2, "required"),
        (["chain", "--apex", "0.1", "0.1", "--angles", "60", "60", "60", "--scheme", "7t-le"], 2,
         "not allowed"),
        (["chain", "--apex", "0.1", "0.1", "--scheme", "9t-similar"], 2, "invalid choice"),
        (["chain", "--apex", "0.001", "0.001", "--scheme", "4t-le", "--max-steps", "3"], 1,
         "max-steps"),
        (["sweep", "--scheme", "7t-le", "--resolution", "0"], 2, "at least 1"),
        (["regions", "--samples", "0"], 2, "at least 1"),
    ],
)  # fmt: skip
def test_errors_are_one_line(capsys, argv, code, message):
    got, _out, err = run(capsys, *argv)
    assert got == code
    assert message in err
    assert "Traceback" not in err
    if code == 1:
        assert err.count("\n") == 1


def test_closure(capsys):
    code, out, _ = run(capsys, "closure", *REF, "--scheme", "4t-le")
    assert code == 0 and "classes: 8" in out
    code, out, _ = run(capsys, "closure", *REF, "--scheme", "7t-le", "--json")
    d = json.loads(out)
    assert d["complete"] and d["size"] == len(d["classes"]) == 33
    code, out, err = run(capsys, "closure", *REF, "--scheme", "3t-trisect", "--cap", "10")
    assert code == 0 and "incomplete" in out and "cap" in err


def test_sweep(capsys, tmp_path):
    code, out, _ = run(capsys, "sweep", "--scheme", "7t-le", "--resolution", "30")
    assert code == 0 and "max dissimilar" in out
    code, out, _ = run(capsys, "sweep", "--scheme", "4t-le", "--resolution", "30", "--json")
    d = json.loads(out)
    assert set(d) == {
        "scheme", "apexes", "distinct_histogram", "max_distinct",
        "min_best_cycle_min_angle", "min_worst_cycle_min_angle",
    }  # fmt: skip
    assert d["scheme"] == "4t-le" and sum(d["distinct_histogram"].values()) == d["apexes"]
    f = tmp_path / "sweep.png"
    code, _, _ = run(capsys, "sweep", "--scheme", "7t-le", "--resolution", "30", "--plot", str(f))
    assert code == 0 and f.read_bytes()[:8] == PNG


def test_regions(capsys, tmp_path):
    code, out, _ = run(capsys, "regions", "--samples", "20000")
    assert code == 0 and "pi/16 - 1/8" in out
    f = tmp_path / "regions.png"
    argv = ["regions", "--samples", "20000", "--json", "--plot", str(f), "--resolution", "40"]
    code, out, _ = run(capsys, *argv)
    d = json.loads(out)
    for key in ("half_diagram_area", "rr_area_exact", "rr_area_mc", "rr_fraction"):
        assert isinstance(d[key], float)
    assert set(d["tn1_smallest_angle_share"]) == {"P1", "P2", "R1"}
    assert abs(d["rr_area_mc"] - d["rr_area_exact"]) < 4 * d["rr_area_mc_se"]
    assert f.read_bytes()[:8] == PNG
