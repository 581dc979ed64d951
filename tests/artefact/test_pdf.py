"""The report's PDF (sfaloc.artefact.pdf): built offline by Typst, every figure in it, numbered,
the claims referring to their evidence, and text never read as markup."""
import re

import numpy as np
import pytest

from sfaloc.artefact import pdf


@pytest.fixture
def report(tmp_path):
    """A report folder with two figures of known sizes, a table and a claims file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = tmp_path / "figures"
    figs.mkdir()
    sizes = {}
    for name, (w, h) in (("fig-06-error-vs-conditions", (5, 3)), ("fig-09-error_in *date* order", (4, 4))):
        fig, ax = plt.subplots(figsize=(w, h))
        ax.plot(np.arange(3))
        fig.savefig(figs / f"{name}.png", dpi=50)
        plt.close(fig)
        sizes[name] = (w * 50, h * 50)
    (figs / "table-06-comparisons.md").write_text("| a | b | diff_m |\n|---|---|---|\n| x_1 | #y | -0.73 |\n")
    claims = ("# Claims\n\n| claim | verdict | evidence |\n|---|---|---|\n"
              "| C1: Localization from a single image. | **supported** | 0.87 m [a_b] $x$ |\n")
    return tmp_path, sizes, claims


def test_every_figure_is_in_the_pdf_and_the_claims_refer_to_their_evidence(report):
    folder, sizes, claims = report
    out = pdf.build_pdf(folder, claims, "A title with * and _", "An intro #not-code", "From a run.",
                        {"fig-06-error-vs-conditions": "Error against n"}, {"06": "06 - The experiment"},
                        {"fig-06-error-vs-conditions": "06-experiment.html#cell-id=ab12",
                         "table-06-comparisons": "06-experiment.html#cell-id=cd34"})
    data = out.read_bytes()
    assert data.startswith(b"%PDF")
    for name, (w, h) in sizes.items():  # each figure's image, by its pixel size
        assert re.search(rb"/Width\s*%d\s*/Height\s*%d" % (w, h), data), f"{name} is not in the PDF"
    source = (folder / "report.typ").read_text()
    assert "@fig-06-error-vs-conditions" in source and "<fig-06-error-vs-conditions>" in source
    assert "<table-06-comparisons>" in source  # C1's table, printed and labelled
    assert '"Error against n. Notebook 06 - The experiment; file figures/fig-06-error-vs-conditions.png"' in source
    # each caption links to the cell of the HTML report that made it; one without a known cell does not
    assert source.count('#link("06-experiment.html#cell-id=ab12")') == 1
    assert source.count('#link("06-experiment.html#cell-id=cd34")') == 1
    assert source.count("#link(") == 2
    assert b"06-experiment.html#cell-id=ab12" in data  # a link annotation in the PDF itself


def test_a_wide_table_shows_its_first_columns_and_says_so(report):
    folder, _, claims = report
    wide = "| " + " | ".join(f"c{i}" for i in range(12)) + " |\n|" + "---|" * 12 + "\n| " + " | ".join("1" * 12) + " |\n"
    (folder / "figures" / "table-06-comparisons.md").write_text(wide)
    pdf.build_pdf(folder, claims, "t", "i", "p", {}, {})
    source = (folder / "report.typ").read_text()
    assert f"the first {pdf.MAX_COLUMNS} columns; all of them in figures/table-06-comparisons.csv" in source


def test_every_method_and_readout_name_is_glossed_in_the_report_and_the_pdf(report):
    from sfaloc.artefact import glossary
    from sfaloc.localization.experiment import METHODS
    from sfaloc.localization.readout import READOUTS

    assert set(glossary.METHODS) == set(METHODS)
    assert set(glossary.READOUTS) == set(READOUTS) - {"linear"}  # linear: the paper's, the default
    folder, _, claims = report
    pdf.build_pdf(folder, claims, "t", "i", "p", {}, {})
    assert 'raw("nn-fourier-selected")' in (folder / "report.typ").read_text()


def test_a_damaged_figure_is_named(report):
    folder, _, claims = report
    (folder / "figures" / "fig-06-error-vs-conditions.png").write_bytes(b"\x89PNG\r\n\x1a\nbroken")
    with pytest.raises(ValueError, match="fig-06-error-vs-conditions.png is not a readable PNG.*notebook 06"):
        pdf.build_pdf(folder, claims, "t", "i", "p", {}, {})
    assert not (folder / "report.pdf").exists()


def test_the_pdf_ends_with_the_repository_s_bibliography_and_cites_the_paper(report, monkeypatch, tmp_path):
    import json

    import typst

    folder, _, claims = report
    out = pdf.build_pdf(folder, claims, "t", "i", "p", {}, {})  # Typst refuses a citation its .bib lacks
    assert out.read_bytes().startswith(b"%PDF")
    source = (folder / "report.typ").read_text()
    assert f"@{pdf.PAPER_KEY}]" in source
    assert (folder / "references.bib").read_text() == pdf.BIBLIOGRAPHY.read_text()
    (bib,) = json.loads(typst.query(str(folder / "report.typ"), "bibliography", root=str(folder)))
    assert bib["full"] is True and bib["title"]["text"] == "References"
    # without its bibliography the PDF is not made, and the message says how to get it back
    monkeypatch.setattr(pdf, "BIBLIOGRAPHY", tmp_path / "gone.bib")
    (folder / "report.pdf").unlink()
    with pytest.raises(ValueError, match="bibliography .* is missing; restore it"):
        pdf.build_pdf(folder, claims, "t", "i", "p", {}, {})
    assert not (folder / "report.pdf").exists()
