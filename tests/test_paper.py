"""``tripart paper``: a complete report whose every reference exists and whose texts
state the numbers of the run."""

from __future__ import annotations

import json
import re

import pytest

from tripart._document import Document, referenced_files
from tripart.cli import main
from tripart.report import parse_triangle

TINY = ["--quick", "--resolution", "16", "--samples", "2000", "--levels", "1"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    code = main(["paper", "-o", str(out), *TINY, "--triangle", "120,40,20"])
    assert code == 0
    return out


def test_every_referenced_file_exists_and_every_figure_is_shown(report):
    html = (report / "report.html").read_text()
    md = (report / "report.md").read_text()
    for text in (html, md):
        targets = referenced_files(text)
        assert targets and all((report / t).is_file() for t in targets)
    pngs = {p.name for p in report.glob("*.png")}
    assert pngs and pngs <= set(referenced_files(html)) and pngs <= set(referenced_files(md))
    for data in ("report.json", "chains.csv", "sweep.csv", "regions.json", "pentagon-study.csv",
                 "delaunay-study.json"):  # fmt: skip
        assert data in referenced_files(html)
    assert not [p for p in report.iterdir() if p.name.startswith(".")]  # no temporary files


def test_html_is_self_contained(report):
    html = (report / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<style>" in html
    assert "<script" not in html and "<link" not in html
    assert not re.search(r'(?:src|href)="(?:https?:)?//', html)
    assert html.count("<table>") >= 6 and html.count("<figure>") == len(list(report.glob("*.png")))
    for anchor in ("gallery", "chains", "sweeps", "regions", "study", "data"):
        assert f'id="{anchor}"' in html and f'href="#{anchor}"' in html  # contents link
    assert 'id="study-delaunay"' in html and 'id="study-pentagon"' in html


def test_sections_and_figures(report):
    md = (report / "report.md").read_text()
    for title in ("## Partitions", "## Chains of dissimilar triangles",
                  "## Sweeps over the geometric diagram", "## Regions of the diagram",
                  "## The refinement study", "### The delaunay mesh", "### The pentagon mesh"):  # fmt: skip
        assert title in md
    for png in ("gallery-obtuse", "gallery-acute", "chain-1", "sweep", "sweep-worst-angle",
                "regions", "pentagon-mean-eta", "pentagon-classes", "delaunay-meshes"):  # fmt: skip
        assert f"]({png}.png)" in md
    # every figure has a caption of its own
    captions = re.findall(r"^\*Figure (\d+)\.\* (.+)$", md, flags=re.MULTILINE)
    assert [int(n) for n, _ in captions] == list(range(1, len(captions) + 1))
    assert all(len(text) > 60 for _, text in captions)


def test_texts_state_the_numbers_of_the_run(report):
    data = json.loads((report / "report.json").read_text())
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


def test_triangle_option_replaces_the_defaults(report):
    data = json.loads((report / "report.json").read_text())
    assert [c["label"] for c in data["chains"]] == ["the triangle with angles 120,40,20"]
    ch = data["chains"][0]["chains"]["7t-le"]
    assert ch["sequence"][0] == pytest.approx([120, 40, 20])
    assert [p.name for p in report.glob("chain-*.png")] == ["chain-1.png"]
    rows = (report / "chains.csv").read_text().splitlines()
    assert rows[0] == "triangle,scheme,iteration,gamma,beta,alpha,in_cycle"
    assert {r.split(",")[1] for r in rows[1:]} == {"4t-le", "7t-le"}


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
    assert "| x\\|y | z |\n|---|---|\n| 1 | 2 |" in md and "![Figure 1](f.png)" in md
    assert "a <code>b</code> &lt;c&gt;" in html and '<h2 id="one">One</h2>' in html
    assert referenced_files(md) == ["f.png", "d.csv"]
    assert referenced_files(html) == ["f.png", "d.csv"]
    assert referenced_files('<a href="#x"></a> <img src="https://e.org/i.png">') == []
