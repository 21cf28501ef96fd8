"""The README's code runs, its commands work, and its lists match the registries."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from tripart import SCHEMES
from tripart.cli import main
from tripart.examples import EXAMPLES

ROOT = Path(__file__).parent.parent
README = (ROOT / "README.md").read_text()


def blocks(language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", README, flags=re.DOTALL | re.MULTILINE)


def section(title: str) -> str:
    match = re.search(rf"^## {title}\n(.*?)(?=^## |\Z)", README, flags=re.DOTALL | re.MULTILINE)
    assert match, f"README has no section {title!r}"
    return match.group(1)


def test_python_blocks_run(tmp_path, monkeypatch, capsys):
    code = blocks("python")
    assert code, "README has no python block"
    monkeypatch.chdir(tmp_path)
    for source in code:
        exec(compile(source, "README.md", "exec"), {"__name__": "readme"})  # noqa: S102
    assert "588 triangles" in capsys.readouterr().out


def test_quick_start_commands(tmp_path, monkeypatch, capsys):
    install_and_refine, install_and_test = blocks("bash")[:2]
    assert install_and_test.strip() == 'pip install ".[test]" && python -m pytest'
    first, _, command = install_and_refine.strip().partition(" && ")
    assert first == "pip install ."
    argv = shlex.split(command)
    assert argv[:2] == ["tripart", "refine"] and "--example" in argv and "pentagon" in argv
    monkeypatch.chdir(tmp_path)
    assert main(argv[1:]) == 0
    out = capsys.readouterr().out
    output = argv[argv.index("-o") + 1]
    assert (tmp_path / output).is_file()
    # the numbers the README quotes
    assert "12 triangles, eta mean 0.26" in out and "588 triangles, eta mean 0.45" in out


def test_ci_runs_the_readme_test_command():
    script = (ROOT / ".ci" / "run").read_text()
    assert "set -euo pipefail" in script
    assert 'pip install ".[test]"' in script
    assert re.search(r"^\s*python -m pytest\b", script, flags=re.MULTILINE)


def test_scheme_table_matches_the_registry():
    rows = re.findall(
        r"^\| `([^`]+)` \| ([0-9-]+) \| (yes|soup only) \|", section("Schemes"), re.MULTILINE
    )
    assert [name for name, _, _ in rows] == list(SCHEMES)
    for name, kids, conforming in rows:
        s = SCHEMES[name]
        assert (conforming == "yes") == s.conforming
        lo, _, hi = kids.partition("-")
        assert (int(lo), int(hi or lo)) == (s.min_children, s.max_children)


def test_cli_section_lists_the_commands_and_examples():
    text = section("Command line")
    for command in ("refine", "quality", "schemes", "examples"):
        assert f"`tripart {command}" in text
    for name in EXAMPLES:
        assert f"`{name}`" in text


@pytest.mark.parametrize("title", ["Shape analysis", "Local refinement", "The refinement study"])
def test_sections_for_later_work_exist(title):
    assert section(title).strip()
