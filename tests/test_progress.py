"""Progress on stderr: a bar that moves within long phases on a terminal (seconds in the
phase; bytes written so far in the write, whatever the format), one line per phase and no
carriage return off a terminal, nothing with ``--quiet``; ``tripart paper`` the same.

The terminal is faked (``sys.stderr.isatty``), the bar's interval made short
(``Phases.tick``), and a slow write is a writer that waits for the bar's next updates
(``Phases.ticked``) once its bytes are on disk: no big file, no timing that can fail.
"""

from __future__ import annotations

import importlib
import json
import sys

import pytest

from tripart import io
from tripart.cli import _progress, main
from tripart.cli import paper as paper_cli
from tripart.cli._progress import Phases, human_bytes
from tripart.io import atomic


def fake_terminal(monkeypatch) -> list[Phases]:
    """stderr is a terminal; the bar updates every 5 ms; returns the list in which every
    Phases made is kept. (Called in the test: in a fixture, the stderr patched would
    not be the one the test's capture uses.)"""
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    monkeypatch.setattr(_progress, "TICK", 0.005)
    made: list[Phases] = []
    init = Phases.__init__

    def keep(self, *args, **kwargs):
        init(self, *args, **kwargs)
        made.append(self)

    monkeypatch.setattr(Phases, "__init__", keep)
    return made


def wait_for_ticks(phases: Phases, n: int = 2) -> None:
    """Until the bar has been updated ``n`` more times (the first may have read the
    state before the caller's last change); fails after 10 s without an update."""
    for _ in range(n):
        phases.ticked.clear()
        assert phases.ticked.wait(10), "the bar did not move"


def run(capsys, *argv):
    code = main(list(map(str, argv)))
    out, err = capsys.readouterr()
    return code, out, err


# -- the mechanism --------------------------------------------------------------------------
def test_bar_shows_seconds_and_the_bytes_of_the_temporaries(tmp_path, capsys, monkeypatch):
    fake_terminal(monkeypatch)
    phases = Phases("t", total=1)
    with phases.phase("write", watch=lambda: atomic.temp_bytes(tmp_path)) as info:
        with atomic.atomic_path(tmp_path / "a.bin") as tmp:
            (tmp_path / "other.bin").write_bytes(b"x" * 5000)  # not a temporary: not counted
            tmp.write_bytes(b"x" * 3000)
            wait_for_ticks(phases)
        info.append("done")
    phases.close()
    err = capsys.readouterr().err
    assert "t: write" in err and " s in this phase, 2.9 KiB so far" in err  # 3000 / 1024
    assert "7.8 KiB" not in err and "tripart t: write: done (" in err


def test_off_a_terminal_one_line_per_phase_as_it_ends(capsys, monkeypatch):
    monkeypatch.setattr(_progress, "TICK", 0.001)
    phases = Phases("t", total=2)
    for name in ("read", "write"):
        with phases.phase(name, watch=lambda: 1) as info:
            phases.ticked.wait(0.05)  # no bar, no thread: nothing ticks
            info.append(f"{name} details")
    phases.close()
    err = capsys.readouterr().err
    assert not phases.ticked.is_set() and "\r" not in err and "so far" not in err
    lines = err.splitlines()
    assert [line.rsplit(" (", 1)[0] for line in lines] == [
        "tripart t: read: read details", "tripart t: write: write details"]  # fmt: skip
    assert all(line.endswith(" s)") for line in lines)


# -- tripart refine -------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "module", "files"),
                         [("d.vtu", "vtu", ["d.vtu"]), ("d.xdmf", "xdmf", ["d.xdmf", "d.h5"])])  # fmt: skip
def test_refine_bar_moves_within_the_write(tmp_path, capsys, monkeypatch, name, module,
                                           files):  # fmt: skip
    """The writer, once its bytes are on disk, waits for the bar: the bar then shows
    them, the size the files have once renamed (both files of an XDMF)."""
    made = fake_terminal(monkeypatch)
    mod = importlib.import_module(f"tripart.io.{module}")
    real = mod.write

    def slow(*args, **kwargs):
        real(*args, **kwargs)
        for a in args:
            if hasattr(a, "flush"):
                a.flush()
        wait_for_ticks(made[-1])

    monkeypatch.setattr(mod, "write", slow)
    code, out, err = run(capsys, "refine", "--example", "disk", "-o", tmp_path / name)
    assert code == 0, err
    size = sum((tmp_path / f).stat().st_size for f in files)
    assert "refine: write" in err and f"{human_bytes(size)} so far" in err
    assert "refine: quality summary" in err  # a step of its own on the bar
    assert "tripart refine: write: " in err and "wrote:" in out


def test_refine_on_a_terminal_quiet_and_json(tmp_path, capsys, monkeypatch):
    fake_terminal(monkeypatch)
    code, out, err = run(capsys, "refine", "--example", "disk", "-o", tmp_path / "q.vtu", "-q")
    assert (code, out, err) == (0, "", "")
    code, out, err = run(capsys, "refine", "--example", "disk", "-o", tmp_path / "j.vtu",
                         "--json")  # fmt: skip
    assert code == 0 and set(json.loads(out)["seconds"]) == {"read", "refine level 1/1", "write"}
    assert "\r" in err and "refine: write" in err  # the bar, on stderr only


def test_refine_off_a_terminal_has_no_carriage_return(tmp_path, capsys, monkeypatch):
    from tripart.cli import refine

    monkeypatch.setattr(refine, "PHASE_LINES_FROM", 0)  # phase lines on any job
    monkeypatch.setattr(_progress, "TICK", 0.001)
    code, out, err = run(capsys, "refine", "--example", "disk", "-l", "2",
                         "-o", tmp_path / "d.xdmf")  # fmt: skip
    assert code == 0 and "wrote:" in out and "\r" not in err and "so far" not in err
    assert [x.split(": ")[1] for x in err.splitlines()] == [
        "read", "refine level 1/2", "refine level 2/2", "write"]  # fmt: skip


def test_tet_refinement_moves_the_bar_per_level(tmp_path, capsys, monkeypatch):
    from tet_meshes import kuhn_cubes

    box = tmp_path / "box.vtu"
    io.write(kuhn_cubes(2), box)
    fake_terminal(monkeypatch)
    code, out, err = run(capsys, "refine", box, "--scheme", "8t-le", "-l", "2",
                         "-o", tmp_path / "fine.vtu")  # fmt: skip
    assert code == 0 and "wrote:" in out, err
    for step in ("refine: read", "refine: quality summary", "refine: refine level 1/2",
                 "refine: refine level 2/2", "refine: write"):  # fmt: skip
        assert step in err, step
    assert "tripart refine: refine level 2/2: 8t-le, 3072 tets" in err  # 48 * 8**2


# -- tripart paper --------------------------------------------------------------------------
@pytest.fixture
def fake_paper(tmp_path, monkeypatch):
    """``tripart paper`` with two steps that take no time (the phases are the CLI's)."""
    files = [tmp_path / "report.md", tmp_path / "report.html"]

    def write(folder, settings, progress):
        for step in ("tables", "fem"):
            progress(step)
        return files

    monkeypatch.setattr(paper_cli, "paper_steps", lambda settings: ["tables", "fem"])
    monkeypatch.setattr(paper_cli, "write_paper", write)
    return tmp_path / "report"


def test_paper_prints_its_phases_off_a_terminal(fake_paper, capsys):
    code, out, err = run(capsys, "paper", "-o", fake_paper, "--quick")
    assert code == 0 and "wrote:" in out and "\r" not in err
    assert [line.rsplit(" (", 1)[0] for line in err.splitlines()] == [
        "tripart paper: tables: step 1/2", "tripart paper: fem: step 2/2"]  # fmt: skip
    assert all(line.endswith(" s)") for line in err.splitlines())
    code, out, err = run(capsys, "paper", "-o", fake_paper, "--quick", "--json")
    assert code == 0 and json.loads(out)["html"].endswith("report.html")
    assert err.count("tripart paper: ") == 2


def test_paper_on_a_terminal_shows_the_bar_and_quiet_nothing(fake_paper, capsys, monkeypatch):
    fake_terminal(monkeypatch)
    code, out, err = run(capsys, "paper", "-o", fake_paper, "--quick")
    assert code == 0 and "paper: tables" in err and "2/2 phases" in err
    assert "tripart paper: fem: step 2/2" in err
    code, out, err = run(capsys, "paper", "-o", fake_paper, "--quick", "--quiet")
    assert (code, out, err) == (0, "", "")
