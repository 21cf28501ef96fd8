"""The README and the user guide: their Python blocks run, their commands parse and (on
built-in data) run and print what the pages quote, their lists match the registries,
and their links, figures, scripts and test files exist."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import re
import shlex
from pathlib import Path

import pytest

from tripart.partitions import TRI_SCHEMES as SCHEMES  # the triangle schemes: SCHEMES.of_dim(2)
from tripart.cli import build_parser, main
from tripart.examples import EXAMPLES, example
from tripart.quality import summary
from tripart.shapes import HALF_DIAGRAM_AREA, RR_AREA, sweep
from tripart.study.run import run_study

ROOT = Path(__file__).parent.parent
README = ROOT / "README.md"
GUIDE = sorted((ROOT / "docs" / "guide").glob("*.md"))
PAGES = [README, *GUIDE, ROOT / "docs" / "benchmarks.md", ROOT / "docs" / "reliability.md"]
#: pages whose code is run: the README and the user guide
RUN = [README, *GUIDE]
#: pages other branches write at the same time; a link to one is checked once it exists
PENDING = {ROOT / "docs" / "memory.md"}
#: a placeholder is marked by a trailing comment naming what the reader supplies
PLACEHOLDER = re.compile(r"\byours?\b")


def text(page: Path) -> str:
    return page.read_text()


def name(page: Path) -> str:
    return str(page.relative_to(ROOT))


def fenced(page: Path, language: str) -> list[str]:
    return re.findall(rf"^```{language}\n(.*?)^```", text(page), flags=re.DOTALL | re.MULTILINE)


def section(page: Path, title: str) -> str:
    match = re.search(rf"^## {title}\n(.*?)(?=^## |\Z)", text(page), flags=re.DOTALL | re.MULTILINE)
    assert match, f"{name(page)} has no section {title!r}"
    return match.group(1)


def shell_lines(page: Path) -> list[tuple[str, str]]:
    """Every command of the page's bash blocks, as (command, trailing comment)."""
    out = []
    for block in fenced(page, "bash"):
        for line in block.splitlines():
            command, _, comment = line.partition("  #")
            for part in command.split(" && "):
                if part.strip():
                    out.append((part.strip(), comment))
    return out


def tripart_commands(pages=PAGES) -> list[tuple[Path, list[str], str]]:
    return [
        (page, shlex.split(command)[1:], comment)
        for page in pages
        for command, comment in shell_lines(page)
        if command.startswith("tripart ")
    ]


def on_built_in_data(argv: list[str]) -> bool:
    """A command that needs no file of the reader's (the paper report is left to
    tests/test_paper.py, which runs it small)."""
    args = build_parser().parse_args(argv)
    return args.command != "paper" and getattr(args, "input", None) is None


def ids(cases) -> list[str]:
    return [f"{name(page)}: {' '.join(argv)}" for page, argv, _ in cases]


COMMANDS = tripart_commands()
BUILT_IN = [c for c in tripart_commands(RUN) if on_built_in_data(c[1])]


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> dict[str, str]:
    """Run every command on built-in data once, in one folder: the standard output of each."""
    folder = tmp_path_factory.mktemp("commands")
    out: dict[str, str] = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(folder)
        for _, argv, _ in BUILT_IN:
            with contextlib.redirect_stdout(io.StringIO()) as printed:
                code = main(argv)
            assert code == 0, f"tripart {' '.join(argv)} exited with {code}"
            out[" ".join(argv)] = printed.getvalue()
    out["folder"] = str(folder)
    return out


@pytest.mark.parametrize("page", [p for p in RUN if fenced(p, "python")], ids=name)
def test_python_blocks_run(page, tmp_path, monkeypatch, capsys):
    code = fenced(page, "python")
    monkeypatch.chdir(tmp_path)
    for source in code:
        exec(compile(source, name(page), "exec"), {"__name__": "docs"})  # noqa: S102
    if page == README:
        assert "588 triangles" in capsys.readouterr().out


@pytest.mark.parametrize(("page", "argv", "comment"), COMMANDS, ids=ids(COMMANDS))
def test_every_command_parses(page, argv, comment):
    """Every `tripart` command the pages show is a valid command line."""
    args = build_parser().parse_args(argv)
    if getattr(args, "input", None) is not None:  # a file the reader brings
        assert PLACEHOLDER.search(comment), (
            f"{name(page)}: 'tripart {' '.join(argv)}' names a file of the reader's "
            f"without a comment marking the placeholder"
        )


@pytest.mark.parametrize(("page", "argv", "comment"), BUILT_IN, ids=ids(BUILT_IN))
def test_commands_on_built_in_data_run(page, argv, comment, outputs):
    assert " ".join(argv) in outputs


def test_the_first_command_installs_and_refines(outputs):
    first, second = shell_lines(README)[:2]
    assert first[0] == "pip install ."
    argv = shlex.split(second[0])
    assert argv[:2] == ["tripart", "refine"] and argv[argv.index("--example") + 1] == "pentagon"
    out = outputs[" ".join(argv[1:])]
    assert (Path(outputs["folder"]) / argv[argv.index("-o") + 1]).is_file()
    # the numbers the README quotes
    assert "12 triangles, eta mean 0.26" in out and "588 triangles, eta mean 0.45" in out
    quoted = section(README, "Refine a mesh")
    assert "12 triangles with mean eta 0.26 become\n588 with mean eta 0.45" in quoted


def test_quoted_wrote_lines_are_what_the_commands_print(outputs):
    printed = "\n".join(outputs.values())
    for page in RUN:
        for block in fenced(page, "text"):
            for line in block.splitlines():
                if line.startswith("wrote:"):
                    assert line in printed, f"{name(page)} quotes a line no command prints"


def test_local_rounds_print_their_statistics(outputs):
    (argv,) = [a for a in outputs if "--local" in a]
    assert "round 3: marked" in outputs[argv]


def test_study_command_writes_its_table(outputs):
    (argv,) = [a for a in outputs if a.startswith("study")]
    assert "mesh: pentagon" in outputs[argv]
    assert (Path(outputs["folder"]) / "study" / "pentagon-study.csv").is_file()


def test_paper_and_test_commands():
    paper = [argv for page, argv, _ in COMMANDS if page == README and argv[0] == "paper"]
    assert paper == [["paper", "-o", "report"]]
    args = build_parser().parse_args(paper[0])  # the defaults: tests/test_paper.py runs it small
    assert args.output == "report" and not args.quick and args.triangle is None
    tests = section(README, "Run the tests")
    (block,) = re.findall(r"^```bash\n(.*?)^```", tests, flags=re.DOTALL | re.MULTILINE)
    assert block.strip() == 'pip install ".[test]" && python -m pytest'
    # the suite's time is quoted as measured: a count, a time and a date
    assert re.search(r"\d+ tests took \d+ min \d+ s .*\(\d{4}-\d\d-\d\d\)", " ".join(tests.split()))


def test_the_readme_command_on_your_file_runs_once_the_file_is_there(tmp_path, monkeypatch,
                                                                     capsys):  # fmt: skip
    """``tripart refine mesh.msh ...  # mesh.msh: your file`` runs as written once a
    file of that name is there: the pentagon as a Gmsh file, with its boundary groups."""
    import tripart

    (argv,) = [a for p, a, _ in COMMANDS if p == README and a[0] == "refine"
               and not on_built_in_data(a)]  # fmt: skip
    args = build_parser().parse_args(argv)
    monkeypatch.chdir(tmp_path)
    mesh = example("pentagon")
    tripart.io.write(mesh, args.input)
    assert main(argv) == 0
    assert f"wrote:   {args.output} (" in capsys.readouterr().out
    fine = tripart.io.read(args.output)
    assert fine.n_triangles == mesh.n_triangles * 7**args.levels  # 7T-LE, the default
    assert len(fine.lines) == len(mesh.lines) * 3**args.levels  # each edge in three a level


def test_the_commands_in_the_readme_text_run():
    """Every ``tripart ...`` in the README's text (not a block) runs, ``COMMAND`` taken
    as each command, and prints what the text says; the only ones that do not run
    are a command's bare name (``tripart refine``), which needs its arguments."""
    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    spans = re.findall(r"`(tripart [^`]*)`", text(README))
    assert {"tripart examples", "tripart schemes", "tripart COMMAND --help"} <= set(spans)
    for span in spans:
        words = shlex.split(span)[1:]
        for argv in ([[c if w == "COMMAND" else w for w in words] for c in sub.choices]
                     if "COMMAND" in words else [words]):  # fmt: skip
            with contextlib.redirect_stdout(io.StringIO()) as printed, \
                    contextlib.redirect_stderr(io.StringIO()):  # fmt: skip
                code = main(argv)
            if code != 0:
                assert len(argv) == 1 and argv[0] in sub.choices, f"{span!r} does not run"
                continue
            out = printed.getvalue()
            if argv == ["schemes"]:  # "prints this list from the registry"
                assert all(re.search(rf"^{re.escape(n)} ", out, re.MULTILINE) for n in SCHEMES)
            if argv == ["examples"]:  # "lists the built-in meshes"
                assert all(re.search(rf"^{n} ", out, re.MULTILINE) for n in EXAMPLES)
            if "--help" in argv:
                assert out.startswith(f"usage: tripart {argv[0]}"), span


def test_the_test_options_the_readme_names():
    """``python -m pytest -n 0`` for one worker (two by default), CI's ``mypy src/tripart``."""
    tomllib = pytest.importorskip("tomllib")
    options = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"][
        "ini_options"]["addopts"].split()  # fmt: skip
    assert options[options.index("-n") + 1] == "2"
    tests = section(README, "Run the tests")
    assert "two\nworker processes (`python -m pytest -n 0` for one)" in tests
    assert "CI also runs `mypy src/tripart`" in tests
    assert re.search(r"^mypy src/tripart$", (ROOT / ".ci" / "run").read_text(), re.MULTILINE)


def test_the_test_extra_is_what_the_readme_says():
    tomllib = pytest.importorskip("tomllib")
    extra = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]["test"]
    names = [re.match(r"[A-Za-z0-9_.\-]+(\[[^\]]*\])?", r).group(0) for r in extra]
    said = section(README, "Run the tests").replace("\n", " ")
    listed = re.search(r"pulls in (.*?)(?:: |\.)", said).group(1)
    assert sorted(n.strip() for n in re.split(r",| and ", listed) if n.strip()) == sorted(names)


def test_ci_runs_the_readme_test_command():
    script = (ROOT / ".ci" / "run").read_text()
    assert "set -euo pipefail" in script
    extras = re.search(r'^pip install "\.\[([\w,]+)\]"', script, flags=re.MULTILINE)
    assert extras and {"test", "docs"} <= set(extras.group(1).split(","))
    assert re.search(r"^\s*python -m pytest\b", script, flags=re.MULTILINE)
    assert re.search(r"^sphinx-build -W --keep-going -b html docs ", script, flags=re.MULTILINE)


def test_readme_is_short_and_starts_with_what_tripart_is():
    lines = text(README).splitlines()
    assert len(lines) <= 250
    assert lines[0] == "# tripart" and lines[2].startswith("tripart refines triangle meshes")


def test_quoted_numbers():
    """The numbers the guide states about the study, the sweep, the regions and the meshes."""
    paper = text(ROOT / "docs" / "guide" / "paper.md").replace("\n", " ")
    study = run_study(example("pentagon"), ["4t-le", "7t-le", "4t-similar", "9t-similar"],
                      levels=3)  # fmt: skip
    base = study.levels["7t-le"][0]
    assert f"{100 * base.class_area['C']:.0f}% of its area in class C" in paper
    e = {s: rows[3] for s, rows in study.levels.items()}
    assert f"raise the mean eta from {base.mean_eta:.2f} to {e['7t-le'].mean_eta:.2f}" in paper
    assert f"leave {100 * e['7t-le'].class_area['C']:.0f}% of the area" in paper
    assert (
        f"4T-LE reaches {e['4t-le'].mean_eta:.2f} and leaves "
        f"{100 * e['4t-le'].class_area['C']:.0f}%" in paper
    )
    for s in ("4t-similar", "9t-similar"):  # "nothing changes"
        assert e[s].mean_eta == pytest.approx(base.mean_eta, rel=1e-12)
    s7 = sweep("7t-le", 300)
    s4 = sweep("4t-le", 300)
    assert f"at most {s7.distinct.max()} dissimilar" in paper
    assert f"never below {s7.worst_cycle_min_angle.min():.0f} degrees" in paper
    assert s7.worst_cycle_min_angle.min() >= 30 - 1e-9
    assert f"up to {s4.distinct.max()} steps" in paper
    assert f"falls to {s4.worst_cycle_min_angle.min():.2f} degrees" in paper
    shapes = text(ROOT / "docs" / "guide" / "shapes.md").replace("\n", " ")
    assert (
        f"as pi/16 - 1/8 = {RR_AREA:.4f}, {100 * RR_AREA / HALF_DIAGRAM_AREA:.1f}% of H" in shapes
    )
    good = summary(example("delaunay"))
    assert f"({good.triangles} triangles, mean eta {good.mean_eta:.2f}" in paper


def test_scheme_table_matches_the_registry():
    rows = re.findall(
        r"^\| `([^`]+)` \| ([0-9-]+) \| (yes|soup only) \|", section(README, "Schemes"),
        re.MULTILINE,
    )  # fmt: skip
    assert [name for name, _, _ in rows] == list(SCHEMES)
    for scheme, kids, conforming in rows:
        s = SCHEMES[scheme]
        assert (conforming == "yes") == s.conforming
        lo, _, hi = kids.partition("-")
        assert (int(lo), int(hi or lo)) == (s.min_children, s.max_children)


def test_cli_page_lists_every_command_and_example():
    page = text(ROOT / "docs" / "guide" / "cli.md")
    (sub,) = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    for command in sub.choices:
        assert f"`tripart {command}" in page or f"`{command}`" in page, command
    for example_name in EXAMPLES:
        assert f"`{example_name}`" in page


@pytest.mark.parametrize("page", PAGES, ids=name)
def test_links_and_figures_exist(page):
    for target in re.findall(r"\]\(([^)\s]+)\)", text(page)):
        if re.match(r"[a-z]+://", target):
            continue
        assert not target.startswith("#"), f"{name(page)}: in-page anchors do not build"
        path = (page.parent / target.partition("#")[0]).resolve()
        if path in PENDING and not path.exists():
            continue
        assert path.is_file(), f"{name(page)} links to a missing {target}"
        assert ROOT in path.parents
    for image in re.findall(r"!\[[^\]]+\]\(([^)]+)\)", text(page)):
        path = (page.parent / image).resolve()
        assert path.suffix == ".png" and path.parent == ROOT / "docs"
        assert path.stat().st_size < 200_000


def test_the_readme_performance_figures_are_on_the_benchmarks_page():
    figure = r"\d+\.\d+|\d{4}-\d\d-\d\d"
    bench = set(re.findall(figure, text(ROOT / "docs" / "benchmarks.md")))
    table = section(README, "What it is fast at")
    rows = [r for r in table.splitlines() if r.startswith("| ") and "---" not in r][1:]
    assert rows
    for row in rows:
        for number in re.findall(figure, row):
            assert number in bench, f"{number} of the README's table is not in docs/benchmarks.md"


def test_every_benchmark_script_is_on_the_benchmarks_page_with_a_rerun_command():
    bench = text(ROOT / "docs" / "benchmarks.md")
    for script in sorted((ROOT / "benchmarks").glob("bench_*.py")):
        assert f"python benchmarks/{script.name}" in bench, script.name
    for script in re.findall(r"python (benchmarks/\S+\.py)", bench):
        assert (ROOT / script).is_file()


@pytest.mark.parametrize("page", PAGES, ids=name)
def test_named_test_files_and_examples_exist(page):
    for path in set(
        re.findall(r"`((?:tests|examples|scripts|benchmarks)/[\w/.-]+\.py)`", text(page))
    ):
        assert (ROOT / path).is_file(), f"{name(page)} names a missing {path}"


@pytest.mark.parametrize("page", PAGES, ids=name)
def test_named_python_objects_exist(page):
    """Every dotted ``tripart.x.y`` the page names is a module or an attribute."""
    for dotted in set(re.findall(r"\btripart(?:\.[A-Za-z_]\w*)+", text(page))):
        parts = dotted.split(".")
        for i in range(len(parts), 0, -1):  # the longest importable prefix
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                continue
            break
        for attribute in parts[i:]:
            assert hasattr(obj, attribute), f"{name(page)} names a missing {dotted}"
            obj = getattr(obj, attribute)
