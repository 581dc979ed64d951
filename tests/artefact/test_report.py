"""The claims verdicts are computed from result files: each rule gives the verdict it promises, and
weak evidence (errors a quarter of chance cannot bound, no control) is never "supported".
The HTML report built from a build folder is self-contained: every link and image resolves."""
import base64
import json
import sys
from pathlib import Path

import nbformat
import pytest
from bs4 import BeautifulSoup
from nbformat import v4

from sfaloc.artefact import report
from sfaloc.localization.analysis import paired_comparison
from sfaloc.localization.summary import IncrementalSummary
from sfaloc.artefact.claims import C2_CONTROL, C5_X86, _incremental_claims, seeds_check, timing_claim
from sfaloc.artefact.report import build_report, check_report

CHANCE = 7.0
SPREAD = (-0.1, 0.0, 0.1, 0.05, -0.05)  # five splits around each mean


def splits(mean: float, spread=SPREAD) -> dict:
    """``{str(repeat): error}``: one mean error per split, around ``mean``."""
    return {str(r): mean + d for r, d in enumerate(spread)}


def summary(fp: dict, concat: float | None = None, hier: dict | None = None, control: tuple | None = (1.0, 6.0),
            extra: dict | None = None) -> dict:
    """A results-06 summary: Fourier-position around ``fp`` ({n: metres}) on five splits, the
    concatenated control around ``concat`` at the largest n, the hierarchical model around ``hier``
    and the same-condition control ``(same, unseen)`` at n = 1 (``None``: no control)."""
    ns = sorted(fp)
    last = ns[-1]
    per = {"fourier-position": {str(n): splits(v) for n, v in fp.items()}}
    if hier:
        per["hierarchical-position"] = {str(n): splits(v) for n, v in hier.items()}
    for m, by_n in (extra or {}).items():
        per[m] = {str(n): splits(v) for n, v in by_n.items()}
    comparisons = []
    if concat is not None:
        per["fourier-concatenated"] = {str(last): splits(concat, SPREAD[::-1])}
        comparisons.append(paired_comparison("fourier-position", "fourier-concatenated",
                                             list(per["fourier-position"][str(last)].values()),
                                             list(per["fourier-concatenated"][str(last)].values()), last))
    if control is not None:
        same, unseen = control
        comparisons.append(paired_comparison(*C2_CONTROL, list(splits(unseen).values()), list(splits(same).values()), 1))
    means = {m: {n: sum(v.values()) / len(v) for n, v in by_n.items()} for m, by_n in per.items()}
    return {"ns": ns, "chance_m": CHANCE, "mean_error_m": means, "per_split_m": per, "comparisons": comparisons}


def claims(s: dict) -> dict:
    return {c: (v, e) for c, v, e in _incremental_claims(IncrementalSummary.from_dict(s))}


def verdicts(s: dict) -> dict:
    return {c: v for c, (v, _) in claims(s).items()}


def test_all_supported_when_errors_fall_reordering_wins_and_the_control_holds():
    v = verdicts(summary({1: 6.0, 5: 3.0, 9: 1.0}, concat=2.5, hier={1: 5.0, 9: 1.2}))
    assert v == {"C1": "supported", "C2": "supported", "C3": "supported", "C4": "supported"}


def test_weak_evidence_is_not_supported():
    """3.5 m errors (half of chance) and no controls: nothing is "supported"."""
    v = verdicts(summary({1: 6.0, 5: 3.5}, concat=None, hier={5: 3.5}, control=None))
    assert "supported" not in v.values()
    assert v["C1"] == "partly supported" and v["C4"] == "partly supported"  # below chance, not to a quarter of it
    assert v["C2"] == "not testable here"  # no same-condition control
    assert v["C3"] == "partly supported"  # a falling error, but no concatenated control


def test_c1_needs_the_interval_below_a_quarter_of_chance_and_names_the_map():
    wide = summary({1: 6.0, 9: 1.5}, concat=2.5)
    wide["per_split_m"]["fourier-position"]["9"] = {"0": 0.2, "1": 3.0, "2": 0.3, "3": 2.5, "4": 1.5}
    assert verdicts(wide)["C1"] == "partly supported"  # the mean is below 1.75 m, its interval is not
    s = summary({1: 6.0, 9: 1.0}, concat=2.5, extra={"nn-fourier": {9: 0.5}})
    verdict, evidence = claims(s)["C1"]
    assert verdict == "supported"
    assert "against the raw map (nn-fourier, 0.50 m)" in evidence and "nn-fourier better" in evidence
    # the selected maps are named where they were run, each of them (and then not the raw map)
    s = summary({1: 6.0, 9: 1.0}, concat=2.5, extra={"nn-fourier": {9: 0.5}, "nn-fourier-selected": {9: 0.3}})
    assert "against the selected Fourier map (nn-fourier-selected, 0.30 m)" in claims(s)["C1"][1]
    s = summary({1: 6.0, 9: 1.0}, concat=2.5, extra={"nn-fourier": {9: 0.5}, "nn-fourier-selected": {9: 0.3},
                                                      "nn-hog-selected": {9: 0.2}})
    evidence = claims(s)["C1"][1]
    assert "against the selected Fourier map (nn-fourier-selected, 0.30 m)" in evidence
    assert "against the selected gradient-histogram map (nn-hog-selected, 0.20 m)" in evidence
    assert "raw map" not in evidence
    assert verdicts(summary({1: 6.0, 9: 7.5}))["C1"] == "not supported"


def test_c2_needs_the_unseen_condition_worse_than_the_same_one():
    assert verdicts(summary({1: 6.0, 9: 1.0}, control=(1.0, 6.0)))["C2"] == "supported"
    verdict, evidence = claims(summary({1: 6.0, 9: 1.0}, control=(3.0, 3.0)))["C2"]
    assert verdict == "not supported" and "6.00" not in evidence and "3.00 m on an unseen condition" in evidence


def test_c3_needs_both_the_control_and_the_trend():
    assert verdicts(summary({1: 6.0, 5: 3.0, 9: 1.0}, concat=0.5))["C3"] == "partly supported"  # concatenated better
    verdict, evidence = claims(summary({1: 6.0, 5: 3.0, 9: 1.0}, concat=0.5))["C3"]
    assert "fourier-concatenated better" in evidence and "error slope -0.625 m per added condition" in evidence
    flat = summary({1: 2.0, 9: 2.0}, concat=4.0)
    flat["per_split_m"]["fourier-position"]["9"] = splits(2.0, (0.5, -0.5, 0.4, -0.4, 0.0))
    assert verdicts(flat)["C3"] == "partly supported"  # beats concatenation, but no trend
    assert verdicts(summary({1: 2.0, 9: 2.0}, concat=2.0))["C3"] == "not supported"


def test_c4_is_judged_with_the_paper_readout_and_with_ours_on_the_same_splits():
    base = summary({1: 6.0, 5: 1.0}, hier={1: 5.0, 5: 0.8 * CHANCE},
                   extra={"hierarchical-position+codebook": {5: 0.2}, "nn-fourier": {5: 0.1}})
    verdict, evidence = claims(base)["C4"]
    assert verdict == "partly supported" and evidence.endswith("only with a readout beyond the paper")
    assert "with our codebook readout 0.20 m" in evidence and "2.0x the error of nn-fourier on the same 5 splits" in evidence
    base["per_split_m"]["hierarchical-position"]["5"] = splits(1.0)  # the paper's model localizes too
    assert verdicts(base)["C4"] == "supported"
    base["per_split_m"]["hierarchical-position"]["5"] = splits(0.9 * CHANCE)
    base["per_split_m"]["hierarchical-position+codebook"]["5"] = splits(1.1 * CHANCE)
    assert verdicts(base)["C4"] == "partly supported"  # the paper's model below chance only
    base["per_split_m"]["hierarchical-position"]["5"] = splits(1.2 * CHANCE)
    assert verdicts(base)["C4"] == "not supported"
    assert verdicts(summary({1: 6.0, 5: 1.0}))["C4"] == "not testable here"


def test_no_results_is_not_testable():
    empty = {"ns": [], "chance_m": 7.0, "mean_error_m": {}, "comparisons": []}
    assert set(verdicts(empty).values()) == {"not testable here"}
    assert timing_claim(None)[1] == "not testable here"


def test_a_comparison_without_its_interval_is_refused():
    s = summary({1: 6.0, 9: 1.0}, concat=2.0)
    del s["comparisons"][0]["ci_low_m"]
    with pytest.raises(ValueError, match="interval"):
        IncrementalSummary.from_dict(s)


def test_timing_claim_needs_both_ratios_above_ten_and_says_it_is_x86():
    t = {"exec_ratio": 80.0, "train_ratio": 90.0, "fourier_per_frame_ms": 0.2,
         "fourier_agreement": {"median_diff_m": 0.2, "mean_error_robot_m": 0.84, "mean_error_experiment_m": 0.85}}
    cid, verdict, evidence = timing_claim(t)
    assert (cid, verdict) == ("C5", C5_X86) and "ARM" in verdict
    assert "0.84 m vs 0.85 m" in evidence
    # the ratios in words: "x86" (an 86-fold time) would read as the processor
    assert "90 times the Fourier model's training time and 80 times its execution time per frame" in evidence
    assert timing_claim(dict(t, train_ratio=86.0))[2].count("x86") == 1  # the machine's, not the ratio
    assert timing_claim(dict(t, train_ratio=5.0))[1] == "not supported"


def test_seed_worlds_downgrade_c3_unless_reordering_is_better_across_them():
    def seeds(ea, eb):
        return {"ns": [1, 9], "comparisons": [
            {**paired_comparison("fourier-position", "fourier-concatenated", ea, eb, 9),
             "a_better_in": sum(a < b for a, b in zip(ea, eb)), "worlds": len(ea)}]}

    v, ev = seeds_check("supported", "06 evidence", seeds([1.0, 1.1, 0.9], [2.0, 2.1, 1.9]))
    assert v == "supported" and "in 3 at n=9" in ev and "fourier-position better" in ev
    v, ev = seeds_check("supported", "e", seeds([1.0, 2.5, 0.9], [2.0, 2.1, 1.9]))
    assert v == "partly supported" and "not distinguishable" in ev
    v, ev = seeds_check("supported", "e", seeds([3.0, 3.1, 2.9], [2.0, 2.1, 1.9]))
    assert v == "partly supported" and "fourier-concatenated better" in ev
    assert seeds_check("not supported", "e", seeds([1.0, 1.1, 0.9], [2.0, 2.1, 1.9]))[0] == "not supported"
    assert seeds_check("supported", "e", {"ns": [1], "comparisons": []}) == ("supported", "e")


# --- the HTML report ----------------------------------------------------------------------------

# A 2 x 2 PNG.
PNG = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAIAAAACCAIAAAD91JpzAAAAFklEQVR4nGP8z8DAwMDAxMDAwMDAAAANHQEDasKb6QAAAABJRU5ErkJggg==")


def make_build(tmp_path):
    """A tiny executed build: two notebooks (the first with a PNG output and links to the second)
    and a figures folder with one figure, one table and the result files of notebooks 06 and 07."""
    build, figures = tmp_path / "build", tmp_path / "figures"
    build.mkdir()
    figures.mkdir()
    first = v4.new_notebook(cells=[
        v4.new_markdown_cell("# 00 — The first notebook\n\nThe data are in [the next one](01-data.ipynb), "
                             "its method in [its section](01-data.ipynb#The-method,-step-by-step)."),
        v4.new_markdown_cell("## A plot"),
        v4.new_code_cell("plot()", execution_count=1, outputs=[
            v4.new_output("display_data", data={"image/png": base64.b64encode(PNG).decode(), "text/plain": "<Figure>"}),
            v4.new_output("stream", name="stdout", text="{" + ", ".join(f"'key{i}': {i}.0" for i in range(60)) + "}\n")]),
    ])
    second = v4.new_notebook(cells=[
        v4.new_markdown_cell("# 01 — Data"),
        v4.new_markdown_cell("## The method, step by step\n\nBack to [the start](00-first.ipynb)."),
        v4.new_code_cell("1 + 1", execution_count=1, outputs=[v4.new_output("execute_result", data={"text/plain": "2"},
                                                                           execution_count=1)]),
        v4.new_code_cell('save_figure(fig, "fig-01-dataset-overview", profile)\nsave_table(rows, "table-01-conditions", profile)',
                         execution_count=2),
    ])
    nbformat.write(first, build / "00-first.ipynb")
    nbformat.write(second, build / "01-data.ipynb")
    (figures / "fig-01-dataset-overview.png").write_bytes(PNG)
    (figures / "table-01-conditions.md").write_text("| recording | light |\n|---|---|\n| 0 | 6.2 |\n| 1 | 3.1 |\n")
    (figures / "table-01-conditions.csv").write_text("recording,light\n0,6.2\n1,3.1\n")
    inc = summary({1: 6.0, 5: 1.0}, hier={1: 5.0, 5: 2.0})
    (figures / "results-06-incremental.json").write_text(json.dumps(inc))
    (figures / "results-07-timing.json").write_text(json.dumps(
        {"exec_ratio": 80.0, "train_ratio": 90.0, "fourier_per_frame_ms": 0.2}))
    return build, figures


def local_refs(page):
    """(attribute value, tag) of every href and src in ``page`` that is not a web link or data URI."""
    soup = BeautifulSoup(page.read_text(encoding="utf-8"), "html.parser")
    for tag in soup.find_all(True):
        for attr in ("href", "src"):
            ref = tag.get(attr)
            if ref is not None and not ref.startswith(("http:", "https:", "data:", "//", "mailto:")):
                yield ref, tag


def test_report_is_self_contained_and_links_resolve(tmp_path):
    build, figures = make_build(tmp_path)
    index = build_report("quick", build=build, figures=figures)
    folder = index.parent
    assert index == build / "report" / "index.html"
    pages = sorted(folder.glob("*.html"))
    assert [p.name for p in pages] == ["00-first.html", "01-data.html", "figures.html", "index.html"]
    ids = {p.name: {t["id"] for t in BeautifulSoup(p.read_text(), "html.parser").find_all(id=True)} for p in pages}
    for page in pages:
        for ref, tag in local_refs(page):
            path, _, anchor = ref.split("?")[0].partition("#")
            assert not path.endswith(".ipynb"), f"{page.name}: {ref}"
            target = (page.parent / path) if path else page
            assert target.is_file(), f"{page.name}: {ref} does not resolve"
            assert folder in target.resolve().parents or target.resolve().parent == folder
            if anchor and target.suffix == ".html":
                assert anchor in ids[target.name], f"{page.name}: no id {anchor!r} in {target.name}"
    soup = BeautifulSoup(index.read_text(), "html.parser")
    claims = soup.find("table", class_="claims")
    assert claims is not None and "C3" in claims.get_text() and "supported" in claims.get_text()
    assert soup.find("img", src="figures/fig-01-dataset-overview.png") is not None
    toc = [a["href"] for a in soup.select("ol.toc a")]
    assert toc[:4] == ["00-first.html", "00-first.html#A-plot", "01-data.html", "01-data.html#The-method,-step-by-step"]
    assert "00 — The first notebook" in soup.select_one("ol.toc a").get_text()
    first = BeautifulSoup((folder / "00-first.html").read_text(), "html.parser")
    assert first.find("img") is not None
    hrefs = {a["href"] for a in first.find_all("a", href=True)}
    assert {"01-data.html", "01-data.html#The-method,-step-by-step", "index.html"} <= hrefs
    assert first.find("a", rel="next")["href"] == "01-data.html" and first.find("a", rel="prev") is None
    # it works offline: MathJax from the report's own copy, nothing from a CDN
    scripts = [t["src"] for t in first.find_all("script", src=True)]
    assert scripts == ["mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe"], scripts
    for carried in ("MathJax.js", "config/TeX-AMS-MML_HTMLorMML-full.js", "config/Safe.js", "jax/input/TeX/jax.js",
                    "jax/output/HTML-CSS/autoload/mtable.js", "extensions/a11y/accessibility-menu.js", "localization/en/en.js",
                    "jax/output/HTML-CSS/fonts/STIX-Web/fontdata.js"):
        assert (folder / "mathjax" / carried).is_file(), carried
    assert not (folder / "mathjax" / "jax" / "output" / "SVG").exists()
    assert not (folder / "mathjax" / "localization" / "de").exists()
    assert list((folder / "mathjax" / "fonts" / "HTML-CSS" / "STIX-Web" / "woff").rglob("*.woff"))
    assert 'webFont: "STIX-Web"' in str(first)  # the fonts it carries
    css = " ".join(s.get_text() for s in first.find_all("style"))
    assert "overflow-x: auto" in css and "max-width: 100%" in css
    listing = BeautifulSoup((folder / "figures.html").read_text(), "html.parser")
    assert listing.find("img", src="figures/fig-01-dataset-overview.png") is not None
    assert listing.find("table") is not None and listing.find("a", href="figures/table-01-conditions.csv")
    assert (folder / "figures" / "results-06-incremental.json").is_file()
    assert (figures / "claims.md").is_file() and (folder / "figures" / "claims.md").is_file()
    # each figure and table links to the cell that made it (the loop above checked that the anchors exist)
    made = [a["href"] for a in listing.find_all("a") if a.get_text() == "the cell that made it"]
    cell = "01-data.html#cell-id=" + nbformat.read(build / "01-data.ipynb", as_version=4).cells[3].id
    assert made == [cell, cell]
    assert soup.find("figcaption").find("a")["href"] == cell  # the index's key figure too
    assert check_report(folder) == []


def test_report_is_deterministic_and_drops_stale_pages(tmp_path):
    build, figures = make_build(tmp_path)
    folder = build_report("quick", build=build, figures=figures).parent
    (folder / "99-renamed.html").write_text("old")
    (folder / "figures" / "fig-99-old.png").write_bytes(PNG)
    (folder / "mathjax" / "jax" / "output" / "SVG").mkdir()
    (folder / "mathjax" / "jax" / "output" / "SVG" / "jax.js").write_text("// another MathJax's")
    first = {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}
    build_report("quick", build=build, figures=figures)
    second = {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}
    assert set(first) - set(second) == {Path("99-renamed.html"), Path("figures/fig-99-old.png"),
                                        Path("mathjax/jax/output/SVG/jax.js")}
    assert all(second[name] == first[name] for name in second)
    assert not list(folder.rglob(".*.tmp*"))  # no temporary file of the atomic writes left


def test_check_report_finds_broken_links_and_main_fails_on_them(tmp_path, monkeypatch, capsys):
    (tmp_path / "index.html").write_text(
        '<html><body><h2 id="here">x</h2><a href="#here">ok</a><a href="page.html#here">ok</a>'
        '<a href="https://example.org/">web</a><img src="data:image/png;base64,AAAA">'
        '<a href="00-x.ipynb">nb</a><a href="missing.html">gone</a><a href="page.html#nowhere">anchor</a>'
        '<img src="../outside.png"><script src="https://cdn.example.org/lib.js"></script></body></html>')
    (tmp_path / "page.html").write_text('<html><body><p id="here">target</p></body></html>')
    (tmp_path.parent / "outside.png").write_bytes(PNG)
    problems = check_report(tmp_path)
    assert len(problems) == 5, problems
    assert any("cdn.example.org" in p and "internet" in p for p in problems)
    assert any("00-x.ipynb" in p and "notebook" in p for p in problems)
    assert any("missing.html" in p for p in problems)
    assert any("'nowhere'" in p for p in problems)
    assert any("outside the report" in p for p in problems)
    assert check_report(tmp_path / "nothing") == [f"{tmp_path / 'nothing'}: no index.html"]
    monkeypatch.setattr(report, "build_report", lambda profile, build=None, figures=None, with_solutions=False: tmp_path / "index.html")
    assert report.main(["--profile", "quick"]) == 1
    assert "missing.html" in capsys.readouterr().err


def test_main_takes_the_build_and_figures_folders_and_sweeps_stale_temporaries(tmp_path):
    import subprocess
    import sys

    build, figures = make_build(tmp_path)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (build / "report").mkdir()
    stale = build / "report" / f".index.abcd1234.{dead}.tmp.html"
    stale.write_text("<html")
    assert report.main(["--profile", "quick", "--build", str(build), "--figures", str(figures)]) == 0
    assert (build / "report" / "index.html").is_file() and (figures / "claims.md").is_file()
    assert not stale.exists()


def test_a_damaged_input_writes_nothing(tmp_path):
    build, figures = make_build(tmp_path)
    (figures / "results-07-timing.json").write_text('{"exec_ratio": 80.0,')
    before = sorted(tmp_path.rglob("*"))
    with pytest.raises(ValueError, match=r"results-07-timing\.json is damaged \(not valid JSON"):
        build_report("quick", build=build, figures=figures)
    (figures / "results-07-timing.json").unlink()
    (build / "01-data.ipynb").write_text('{"cells": [')
    with pytest.raises(ValueError, match=r"notebook .*01-data\.ipynb is not valid JSON"):
        build_report("quick", build=build, figures=figures)
    assert sorted(tmp_path.rglob("*")) == [p for p in before if p.name != "results-07-timing.json"]


@pytest.mark.parametrize("change, match", [
    ({"ns": [3, 1]}, "ascending"), ({"chance_m": None}, "chance_m"), ({"mean_error_m": []}, "mean_error_m"),
    ({"comparisons": [{"a": "x", "b": "y"}]}, "older version"), ({"colour": 1}, "unknown field"),
])
def test_the_summary_type_refuses_what_notebook_06_does_not_write(change, match):
    good = {"ns": [1, 2], "chance_m": 7.0, "mean_error_m": {"m": {"1": 2.0}}, "comparisons": []}
    IncrementalSummary.from_dict(good)
    with pytest.raises(ValueError, match=match):
        IncrementalSummary.from_dict({**good, **change})
    with pytest.raises(ValueError, match="has no 'chance_m'"):
        IncrementalSummary.from_dict({k: v for k, v in good.items() if k != "chance_m"})


def test_the_summary_round_trips_through_json():
    import json

    s = IncrementalSummary(ns=[1, 3], chance_m=7.2, mean_error_m={"m": {"1": 2.0, "3": 1.0}}, comparisons=[],
                           dataset="quick", seed=4)
    assert IncrementalSummary.from_dict(json.loads(json.dumps(s.to_dict()))) == s
    assert s.mean("m", 3) == 1.0 and s.mean("m", 2) is None and s.comparison("a", "b") is None


def test_a_missing_mathjax_package_is_a_clear_error_and_nothing_is_written(tmp_path, monkeypatch):
    build, figures = make_build(tmp_path)
    monkeypatch.setitem(sys.modules, "jupyter_server_mathjax", None)  # import fails as if not installed
    with pytest.raises(ValueError, match="jupyter-server-mathjax.*make venv"):
        build_report("quick", build=build, figures=figures)
    assert not (build / "report").exists() and not (figures / "claims.md").exists()


def test_a_notebook_that_ran_without_its_results_file_is_named(tmp_path):
    # notebook 09 ran (its executed copy is there) but left no results: its claims must not go
    # quietly "not testable here"
    build, figures = make_build(tmp_path)
    nbformat.write(v4.new_notebook(cells=[v4.new_markdown_cell("# 09 — The year")]), build / "09-year.ipynb")
    with pytest.raises(ValueError, match=r"notebook 09-year ran .* but its results file .*results-09-year.json is missing"):
        build_report("quick", build=build, figures=figures)
    assert not (build / "report").exists()


def test_each_page_names_its_profile_commit_and_machine(tmp_path):
    build, figures = make_build(tmp_path)
    (figures / "provenance-00-first.json").write_text(json.dumps(
        {"notebook": "00-first", "source": {"commit": "0123456789abcdef", "dirty": False},
         "machine": {"cpu": "AMD EPYC"}}))
    folder = build_report("quick", build=build, figures=figures).parent
    first, second = (folder / "00-first.html").read_text(), (folder / "01-data.html").read_text()
    assert "Profile quick; executed at commit 0123456789 on AMD EPYC." in first
    assert "Profile quick; this notebook&#39;s provenance file is missing" in second or \
        "Profile quick; this notebook's provenance file is missing" in second
