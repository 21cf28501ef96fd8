"""``tripart paper``: a complete report whose every reference exists and whose texts
state the numbers of the run."""

from __future__ import annotations

import contextlib
import errno
import json
import re

import numpy as np
import pytest

from tripart.paper.document import Document, referenced_files
from tripart.cli import main
from tripart.paper.tables import paper_data, printed_apex
from tripart.partitions import CONFORMING
from tripart.paper.report import DEFAULT_TRIANGLES, parse_triangle

#: the smallest settings; figures as drafts (what they show is tested where they are drawn)
TINY = ["--quick", "--resolution", "16", "--samples", "2000", "--levels", "1", "--draft"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    # what an earlier run left: a figure this run does not write, and a user's own file
    (out / "old-figure.png").write_bytes(b"png")
    (out / "notes.txt").write_text("mine")
    (out / "report.json").write_text(json.dumps({"files": ["old-figure.png", "../x.png"]}))
    code = main(["paper", "-o", str(out), *TINY, "--triangle", "120,40,20"])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def data(report):
    return json.loads((report / "report.json").read_text())


def test_every_referenced_file_exists_and_every_figure_is_shown(report, data):
    html = (report / "report.html").read_text()
    md = (report / "report.md").read_text()
    for text in (html, md):
        targets = referenced_files(text)
        assert targets and all((report / t).is_file() for t in targets)
    pngs = {p.name for p in report.glob("*.png")}
    assert pngs and pngs == {t for t in referenced_files(md) if t.endswith(".png")}
    assert set(re.findall(r'alt="Figure \d+: ([^"]+)"', html)) == pngs  # embedded, one each
    for name in ("report.json", "chains.csv", "sweep.csv", "regions.json", "pentagon-study.csv",
                 "delaunay-study.json", "stretched-study.csv"):  # fmt: skip
        assert name in referenced_files(html)
    assert not [p for p in report.iterdir() if p.name.startswith(".")]  # no staging left
    assert set(data["files"]) == {p.name for p in report.iterdir()} - {"notes.txt"}


def test_rerun_removes_the_last_runs_files_and_nothing_else(report):
    assert not (report / "old-figure.png").exists()
    assert (report / "notes.txt").read_text() == "mine"


def test_html_is_self_contained(report):
    html = (report / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<style>" in html
    assert "<script" not in html and "<link" not in html
    assert not re.search(r'(?:src|href)="(?:https?:)?//', html)
    imgs = re.findall(r'<img src="([^"]+)"', html)
    assert imgs and all(src.startswith("data:image/png;base64,") for src in imgs)
    assert len(imgs) == html.count("<figure>") == len(list(report.glob("*.png")))
    for anchor in ("paper", "paper-tables", "gallery", "paper-figures", "chains", "sweeps",
                   "regions", "claims", "slips", "study", "cost", "fem", "verdicts", "data"):  # fmt: skip
        assert f'id="{anchor}"' in html and f'href="#{anchor}"' in html  # contents link
    for mesh in ("delaunay", "pentagon", "stretched"):
        assert f'id="study-{mesh}"' in html


def test_report_opens_with_the_reference_and_names_the_papers_items(report):
    md = (report / "report.md").read_text()
    first = md.split("\n\n")[1]  # the paragraph under the title
    assert first.startswith("Reproduces A. Márquez, A. Moreno-González, Á. Plaza, J. P. Suárez")
    assert first.endswith("The figures are drafts (`--draft`): low resolution, not laid out.")
    intro = md[: md.index("## Tables 1-2")]
    assert "Finite Elements in Analysis and Design 44 (2008) 748-758" in intro
    for item in ("Tables 1-2", "R_R", "R_N", "region I", "tn1", "t1", "7T-D", "7T-LE", "4T-LE",
                 "class A"):  # fmt: skip
        assert item in md, item
    cited = set()
    for span in re.findall(r"Figs?\. ((?:\d+(?:\([a-z]\))?(?:-\d+)?(?:, | and )?)+)", md):
        for a, b in re.findall(r"(\d+)(?:\([a-z]\))?(?:-(\d+))?", span):
            cited |= set(range(int(a), int(b or a) + 1))
    assert {3, 5, 6, 7, 11, 12, 13, 15, 16, 17, 18, 19, 20, 21, 22} <= cited
    assert md.count("extension") >= 5
    for png in ("fig3-iterated", "fig5-construction", "fig7-induced-3t-le",
                "fig11-3t-le-in-diagram", "fig4-16-angles", "fig17-test-1",
                "fig18-trajectories", "flat-apex-chains", "7t-le-vs-7t-d", "fem-errors",
                "gallery-obtuse", "chain-1", "sweep", "regions", "pentagon-classes",
                "stretched-meshes"):  # fmt: skip
        assert f"]({png}.png)" in md
    captions = re.findall(r"^\*Figure (\d+)\.\* (.+)$", md, flags=re.MULTILINE)
    assert [int(n) for n, _ in captions] == list(range(1, len(captions) + 1))
    assert all(len(text) > 60 for _, text in captions)


def test_paper_tables_json(data):
    tables = data["paper_tables"]
    assert [(t["test"], t["scheme"]) for t in tables] == [
        (i, s) for i in (1, 2, 3, 4) for s in ("4t-le", "7t-le")]
    printed = {(t["test"], s): v["rows"] for t in paper_data()["tests"]
               for s, v in t["schemes"].items()}  # fmt: skip
    for t in tables:
        assert set(t) == {"test", "scheme", "input_angles", "rows"}
        rows, paper = t["rows"], printed[(t["test"], t["scheme"])]
        assert t["input_angles"] == [float(x) for x in paper[0]]
        assert len(rows) >= len(paper)
        for k, r in enumerate(rows):
            assert set(r) == {"paper", "computed", "difference", "range"}
            assert r["paper"] == ([float(x) for x in paper[k]] if k < len(paper) else None)
            assert len(r["computed"]) == 3 and len(r["range"]) == 3
            assert all(len(lohi) == 2 and lohi[0] <= lohi[1] for lohi in r["range"])


def test_fem_json(data):
    fem = data["fem"]
    assert isinstance(fem["problem"], str) and "Laplace" in fem["problem"]
    assert set(fem["schemes"]) == set(CONFORMING)
    for s in fem["schemes"].values():
        assert {"dofs", "l2", "h1", "l2_rate", "h1_rate"} <= set(s)
        assert len(s["dofs"]) == len(s["l2"]) == len(s["h1"]) >= 3
        assert s["l2_rate"] > 0 and s["h1_rate"] > 0  # positive exponents
    assert 0.4 < fem["predicted_7t_le_h1_rate"] < 0.5


def test_texts_state_the_numbers_of_the_run(report, data):
    md = (report / "report.md").read_text()
    assert data["settings"]["resolution"] == 16 and data["settings"]["levels"] == 1
    pent = data["study"]["pentagon"]["schemes"]
    e0, e1 = pent["7t-le"][0]["mean_eta"], pent["7t-le"][1]["mean_eta"]
    assert f"`7t-le` takes the mean eta from {e0:.2f} to {e1:.2f} in 1 level" in md
    s7 = data["sweeps"]["7t-le"]
    assert f"7T-LE needs at most {s7['max_distinct']}" in md
    reg = data["regions"]
    assert f"{reg['rr_area_mc']:.5f} +- {reg['rr_area_mc_se']:.5f}" in md
    assert "2000 samples" in md.replace(",", "")
    areas = data["slips"]["areas"]["computed"]
    assert f"A(R_N) = A(H) - A(R_R) = {areas['R_N']:.5f}" in md and "0.6486" in md
    red = data["fem"]["schemes"]["4t-similar"]
    assert f"H1 rate {red['h1_rate']:.3f}" in md
    grid = data["claims"]["grid"]
    assert [g["resolution"] for g in grid] == [30, 60, 120]  # --quick
    assert data["study"]["delaunay"]["7t-le_equals_7t-d"] is True
    assert data["study"]["stretched"]["7t-le_equals_7t-d"] is False


def test_triangle_option_replaces_the_defaults(data, report):
    assert [c["label"] for c in data["chains"]] == ["the triangle with angles 120,40,20"]
    ch = data["chains"][0]["chains"]["7t-le"]
    assert ch["sequence"][0] == pytest.approx([120, 40, 20])
    assert [p.name for p in report.glob("chain-*.png")] == ["chain-1.png"]
    rows = (report / "chains.csv").read_text().splitlines()
    assert rows[0] == "triangle,scheme,iteration,gamma,beta,alpha,in_cycle"
    assert {r.split(",")[1] for r in rows[1:]} == {"4t-le", "7t-le"}


def test_default_chain_triangles_are_the_papers_tests():
    tests = paper_data()["tests"]
    assert len(DEFAULT_TRIANGLES) == len(tests) == 4
    for (label, p), t in zip(DEFAULT_TRIANGLES, tests, strict=True):
        assert f"test {t['test']}" in label
        assert p == pytest.approx(printed_apex(t["input_angles"]))


def _full_disk_after(monkeypatch, calls: int) -> None:
    """Make the ``calls``-th figure written fail as on a full disk."""
    import tripart.analysis.plot_base as plot  # where save_figure is

    real, count = plot.atomic_path, [0]

    @contextlib.contextmanager
    def failing(path):
        count[0] += 1
        if count[0] >= calls:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        with real(path) as tmp:
            yield tmp

    monkeypatch.setattr(plot, "atomic_path", failing)


def test_full_disk_removes_a_new_folder(tmp_path, monkeypatch, capsys):
    _full_disk_after(monkeypatch, 1)
    out = tmp_path / "new" / "report"
    assert main(["paper", "-o", str(out), *TINY]) == 1
    err = capsys.readouterr().err  # the lines of the steps done, then the error
    phase = re.compile(r"tripart paper: [\w-]+: step \d+/\d+ \(\d+\.\d\d s\)$")
    errors = [line for line in err.splitlines() if not phase.match(line)]
    assert len(errors) == 1 and "No space left on device" in errors[0], err
    assert not out.exists() and (tmp_path / "new").is_dir()


def test_full_disk_leaves_an_existing_folder_as_it_was(tmp_path, monkeypatch, capsys):
    out = tmp_path / "report"
    out.mkdir()
    (out / "report.json").write_text('{"files": ["a.png"]}')
    (out / "a.png").write_bytes(b"old")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    _full_disk_after(monkeypatch, 1)
    assert main(["paper", "-o", str(out), *TINY]) == 1
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing half-written


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["paper", *TINY], "the following arguments are required: -o/--output"),
     (["paper", "-o", "r", "--triangle", "120,40"], "expected three angles G,B,A"),
     (["paper", "-o", "r", "--triangle", "120,40,x"], "expected three angles G,B,A"),
     (["paper", "-o", "r", "--triangle", "100,50,20"], "sum to 170 degrees"),
     (["paper", "-o", "r", "--triangle", "190,-5,-5"], "must be positive"),
     (["paper", "-o", "r", "--resolution", "0"], "must be at least 1")],
)  # fmt: skip
def test_errors_are_one_line(capsys, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and message in err
    assert not (tmp_path / "r").exists()


def test_parse_triangle():
    label, p = parse_triangle("90, 60, 30")
    assert label == "the triangle with angles 90, 60, 30"
    assert p == pytest.approx([0.25, 3**0.5 / 4])


def test_document_renders_tables_links_and_code():
    doc = Document("T")
    doc.h2("One", "one")
    doc.p("a `b` <c>")
    doc.table(["x|y", "z"], [["1", "2"]])
    doc.figure("f.png", "caption")
    doc.links([("data", "d.csv")])
    md, html = doc.markdown(), doc.html()
    assert '<a href="f.png"><img src="f.png"' in html  # not embedded without a folder
    assert "| x\\|y | z |\n|---|---|\n| 1 | 2 |" in md and "![Figure 1](f.png)" in md
    assert "a <code>b</code> &lt;c&gt;" in html and '<h2 id="one">One</h2>' in html
    assert referenced_files(md) == ["f.png", "d.csv"]
    assert referenced_files(html) == ["f.png", "d.csv"]
    assert referenced_files('<a href="#x"></a> <img src="https://e.org/i.png">') == []


def test_the_guide_page_numbers_about_the_paper():
    """The numbers of docs/guide/paper.md that tests/test_readme.py does not check."""
    from pathlib import Path

    from tripart.study.fem import predicted_h1_rate
    from tripart.shapes import exact_areas, sweep

    root = Path(__file__).parent.parent
    quick = " ".join((root / "docs" / "guide" / "paper.md").read_text().split())
    assert f"the computed area is {exact_areas()['R_N']:.4f}" in quick and "0.6486" in quick
    assert f"predicts N^-{predicted_h1_rate([1 / 9] * 5 + [2 / 9] * 2):.3f}" in quick
    s7 = sweep("7t-le", 1000)
    s4 = sweep("4t-le", 1000)
    assert f"at 1000 x 1000 they are {s7.distinct.max()} and {s4.distinct.max()}" in quick
    assert "Finite Elements in Analysis and Design 44 (2008) 748-758" in quick
    assert "Finite Elements in Analysis and Design 44 (2008) 748-758" in " ".join(
        (root / "README.md").read_text().split()
    )


def test_every_qualitative_claim_has_a_verdict_that_follows_the_data(report, data):
    from tripart.paper.verdicts import VERDICTS

    md = (report / "report.md").read_text()
    items = data["verdicts"]
    assert len(items) >= 15 and all(i["verdict"] in VERDICTS and i["evidence"] for i in items)
    section = md[md.index("## Every qualitative claim"):md.index("## Data files")]
    assert all(i["claim"] in section and f"**{i['verdict']}**" in section for i in items)
    got = {i["claim"]: i["verdict"] for i in items}
    same = data["study"]["delaunay"]["7t-le_equals_7t-d"]
    assert got["7T-LE and 7T-D are equivalent on the good mesh"] == ("holds" if same else
                                                                      "does not hold")
    assert got["7T-LE costs O(N), 7T-D O(N log N)"] == data["cost"]["verdict"]


def test_study_meshes_are_called_tripart_s_and_the_comparison_qualitative(report):
    md = (report / "report.md").read_text()
    assert "The paper's good-quality mesh" not in md
    assert "The paper's poor-quality pentagonal mesh" not in md
    for mesh in ("delaunay", "pentagon"):
        part = md[md.index(f"### The {mesh} mesh"):]
        intro = part.split("\n\n")[1]
        assert intro.startswith("tripart's") and "qualitative" in intro
    for fig in ("Fig. 21", "Fig. 22"):
        assert f"As the paper's {fig}, on tripart's mesh." in md


def test_fem_conclusion_rests_on_every_pair_of_schemes(report, data):
    from tripart.paper.fem import concordance

    fem = data["fem"]
    eta = {s: v["mean_eta"][-1] for s, v in fem["schemes"].items()}
    c = concordance(eta, fem["h1_error_at_equal_dofs"])
    assert fem["eta_error_concordance"]["against"] == [list(p) for p in c["against"]]
    md = (report / "report.md").read_text()
    assert f"Of the {c['pairs']} pairs of schemes, {c['agree']} have" in md
    assert "also has the smaller error at equal N" not in md
    second = fem["second_mesh"]
    assert f"7T-LE's H1 error is {second['ratio']:.2f} times red refinement's" in md


def test_data_files_are_said_to_lie_beside_the_page(report):
    html = (report / "report.html").read_text()
    part = html[html.index('id="data"'):]
    assert "beside" in part and "report.json" in part


def test_fem_shows_one_more_level_and_fits_it(report, data):
    from tripart.study.fem import fitted_rate

    seven, extra = data["fem"]["schemes"]["7t-le"], data["fem"]["one_more_level_7t_le"]
    assert extra["level"] == len(seven["dofs"]) + 1 and extra["dofs"] > 6 * seven["dofs"][-1]
    want = fitted_rate([*seven["dofs"], extra["dofs"]], [*seven["h1"], extra["h1"]])
    assert extra["rate"] == want
    assert f"is {want:.3f}, against {seven['h1_rate']:.3f}" in (report / "report.md").read_text()


def test_cost_section_states_its_numbers_and_the_rules_conclusion(report, data):
    from tripart.paper import complexity as pc

    cost = data["cost"]
    n = cost["triangles"]
    assert len(n) == data["settings"]["complexity_levels"] >= 2
    assert n == [7 * i for i in cost["inputs"]] and n == sorted(n)
    for s in pc.SERIES:
        t = np.array(cost["seconds"][s])
        assert t.shape == (cost["rounds"], len(n)) and np.all(t > 0)
    assert all(f[-1] == 0 and f[0] > 0 for f in cost["flips"])  # the stretched mesh flips
    md = (report / "report.md").read_text()
    section = md[md.index("## The cost of 7T-LE"):md.index("## Beyond the paper")]
    assert "![Figure" in section and "(cost.png)" in section and (report / "cost.png").is_file()
    assert "`time.process_time`" in section and f"{cost['rounds']} rounds" in section
    assert "vary from run to run" in section
    summary = pc.summary(cost)  # the conclusion recomputed from the times by the rule
    for s in pc.SERIES:
        t = summary[s]["trend"]
        assert t == cost["summary"][s]["trend"]
        assert f"{s}: slope {t['slope']:+.3f}" in section
        assert f"its time per triangle {pc.CLASSES[t['class']]}: {pc.MEANING[t['class']]}" \
            in section  # fmt: skip
        for k in range(len(n)):
            assert f"{1e6 * summary[s]['median'][k]:.3f} [" in section
    verdict, why = pc.verdict(summary)
    assert cost["verdict"] == verdict and f"**{verdict}** ({why})" in section
