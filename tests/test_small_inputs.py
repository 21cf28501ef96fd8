"""Small input checks: non-finite numbers on the command line, submodules as attributes,
count arguments of the API."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tripart
from tripart import TriMesh
from tripart import refine
from tripart import refine_local_rounds
from tripart.cli import build_parser, main
from tripart.cli._numbers import finite_float

SRC = Path(tripart.__file__).parent.parent


def float_options():
    """``(command, option, nargs)`` of every option of every subcommand that takes numbers
    with a fractional part, read from the parser itself."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for name, p in sub.choices.items():
        for action in p._actions:
            assert action.type is not float, f"{name} {action.option_strings}: use finite_float"
            if action.type is finite_float:
                n = action.nargs or 1  # "+": --mark-box, 4 numbers (or 6 on tets)
                out.append((name, action.option_strings[-1], 4 if n == "+" else n))
    return out


def test_the_parser_has_float_options():
    opts = float_options()
    assert ("refine", "--mark-box", 4) in opts
    assert len({c for c, _, _ in opts}) >= 4  # refine, chain, closure, sweep, ...


@pytest.mark.parametrize(("command", "option", "nargs"), float_options())
@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "1e999", "NaN"])
def test_non_finite_numbers_are_refused(tmp_path, capsys, command, option, nargs, bad):
    values = ["0.25"] * nargs
    values[-1] = bad
    out = tmp_path / "out.vtu"
    argv = [command, option, *values]
    argv += {"refine": ["--example", "square", "--local", "-o", str(out)]}.get(command, [])
    argv += {"sweep": ["--scheme", "7t-le"]}.get(command, [])
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    if bad.startswith("-"):  # argparse takes "-inf" for an option: refused all the same
        assert any(w in err[0] for w in ("expected", "must be a finite number",
                                         "unrecognized arguments: -inf")), err  # fmt: skip
    else:
        assert "must be a finite number" in err[0] and bad in err[0], err
    assert not out.exists()


def test_mark_box_nan_marks_nothing_no_more(tmp_path, capsys):
    out = tmp_path / "o.vtu"
    code = main(["refine", "--example", "square", "--local", "--mark-box", "nan", "0", "1", "1",
                 "-o", str(out)])  # fmt: skip
    assert code == 2 and not out.exists()
    assert "--mark-box: must be a finite number, got 'nan'" in capsys.readouterr().err


def test_finite_float():
    assert finite_float("1e-3") == 1e-3
    for bad in ("x", "", "nan", "inf"):
        with pytest.raises(argparse.ArgumentTypeError):
            finite_float(bad)


def test_submodules_are_attributes_of_a_fresh_import():
    code = "import tripart\nfor n in tripart.SUBMODULES: getattr(tripart, n).__name__\n"
    code += "print(tripart.io.read.__name__, tripart.quality.__name__)"
    env = {"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"}
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=False
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["read", "tripart.analysis.quality"]
    assert set(tripart.SUBMODULES) <= set(dir(tripart))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        tripart.nope  # noqa: B018


ONE = TriMesh([[0, 0], [1, 0], [0, 1]], [[0, 1, 2]])


@pytest.mark.parametrize(
    ("kw", "error", "match"),
    [
        ({"levels": float("inf")}, ValueError, "levels must be a whole number >= 0, got inf"),
        ({"levels": float("nan")}, ValueError, "levels must be a whole number >= 0, got nan"),
        ({"levels": None}, TypeError, "levels must be a whole number >= 0, got None"),
        ({"levels": 2.5}, ValueError, "levels must be a whole number >= 0, got 2.5"),
        ({"levels": "2"}, TypeError, "levels must be a whole number >= 0, got '2'"),
        ({"levels": True}, TypeError, "levels must be a whole number >= 0, got True"),
        ({"levels": -1}, ValueError, "levels must be at least 0, got -1"),
        ({"workers": 2.7}, ValueError, "workers must be a whole number >= 1, got 2.7"),
        ({"workers": 0}, ValueError, "workers must be at least 1, got 0"),
        ({"workers": "2"}, TypeError, "workers must be a whole number >= 1, got '2'"),
    ],
)  # fmt: skip
def test_count_arguments_give_one_clear_error(kw, error, match):
    with pytest.raises(error, match=f"^{match}"):
        refine(ONE, "7t-le", **kw)


@pytest.mark.parametrize("levels", [2, 2.0, np.int64(2), np.float64(2.0)])
def test_whole_numbers_of_any_type_are_accepted(levels):
    assert refine(ONE, "7t-le", levels=levels, workers=np.int32(1)).mesh.n_triangles == 49


@pytest.mark.parametrize(
    ("rounds", "error"), [(float("inf"), ValueError), (None, TypeError), (1.5, ValueError)]
)
def test_rounds_give_one_clear_error(rounds, error):
    with pytest.raises(error, match="^rounds must be a whole number"):
        refine_local_rounds(ONE, [0], rounds=rounds)
