"""The claims file's second table: C1-C4 on the year outdoors, from notebook 09's
``results-09-year.json`` (an :class:`IncrementalSummary`, as notebook 06 writes), below the
lighting experiment's table, which it leaves as it was; and the README tools still read it."""
import json
from pathlib import Path

import pytest
from bench_inputs import write_bench  # tests/bench_inputs.py
from tools_loader import load_tool as load_tools_module  # tests/tools_loader.py

from sfaloc.artefact.claims import C2_CONTROL, CLAIMS, YEAR_HEADING, claims_markdown
from sfaloc.localization.analysis import paired_comparison
from sfaloc.localization.summary import IncrementalSummary

ROOT = Path(__file__).resolve().parents[2]
CHANCE = 6.0
# Per starting date (3 cyclic rotations of the visit order): the mean error of each method at n.
FP = {1: [5.1, 4.9, 5.0], 2: [3.1, 2.9, 3.0], 3: [1.1, 0.9, 1.0]}
CONCAT = {3: [2.0, 2.1, 1.9]}
HIER = {1: [4.1, 3.9, 4.0], 2: [1.1, 0.9, 1.0]}  # not run at the last n
SAME = [1.0, 1.1, 0.9]  # the same-condition control at n = 1 (unseen: FP[1])


def mean(v):
    return sum(v) / len(v)


def per_split(by_n: dict) -> dict:
    return {str(n): {str(r): e for r, e in enumerate(v)} for n, v in by_n.items()}


def year_summary(concat=CONCAT, hier=HIER) -> IncrementalSummary:
    """A small results-09 summary: n = 1..3, Fourier-position 5.0 -> 1.0 m (chance 6.0 m)."""
    ns = [1, 2, 3]
    runs = {"fourier-position": FP, "fourier-concatenated": concat, **({"hierarchical-position": hier} if hier else {})}
    comparisons = [paired_comparison("fourier-position", "fourier-concatenated", FP[3], concat[3], 3),
                   paired_comparison(*C2_CONTROL, FP[1], SAME, 1)]
    return IncrementalSummary(ns=ns, chance_m=CHANCE, comparisons=comparisons,
                              mean_error_m={m: {str(n): mean(v) for n, v in r.items()} for m, r in runs.items()},
                              per_split_m={m: per_split(r) for m, r in runs.items()},
                              dataset="year-test", n_repeats=3, profile="quick")


def lighting_summary() -> dict:
    """A results-06 summary whose verdicts differ from the year's (C1 only partly supported)."""
    fp = {1: [6.0, 6.1, 5.9], 5: [4.0, 4.1, 3.9]}
    return IncrementalSummary(ns=[1, 5], chance_m=7.0, mean_error_m={"fourier-position": {"1": 6.0, "5": 4.0}},
                              per_split_m={"fourier-position": per_split(fp)}, comparisons=[]).to_dict()


@pytest.fixture
def figures(tmp_path):
    """A figures folder with notebook 06's and notebook 09's result files."""
    folder = tmp_path / "figures"
    folder.mkdir()
    (folder / "results-06-incremental.json").write_text(json.dumps(lighting_summary()))
    (folder / "results-09-year.json").write_text(json.dumps(year_summary().to_dict()))
    return folder


def tables(md: str) -> tuple[dict, dict]:
    """The lighting and the year table of a claims file: {claim id: (verdict, evidence)}."""
    before, after = md.split(YEAR_HEADING + "\n", 1)

    def rows(text):
        out = {}
        for line in text.splitlines():
            if line.startswith("| C"):
                claim, verdict, evidence = (c.strip() for c in line.strip("|").split(" | "))
                out[claim.split(":")[0]] = (verdict, evidence)
        return out

    return rows(before), rows(after)


def test_the_year_gets_its_own_verdicts_below_the_lighting_table(figures):
    md = claims_markdown("quick", figures)
    lighting, year = tables(md)
    assert {c: v for c, (v, _) in year.items()} == {"C1": "**supported**", "C2": "**supported**",
                                                     "C3": "**supported**", "C4": "**supported**"}
    assert year["C1"][1].startswith("fourier-position on the unseen condition at n=3: 1.00 m (95 % CI 0.75 to 1.25, 3 splits)")
    assert "5.00 m on an unseen condition vs 1.00 m on the training condition" in year["C2"][1]
    assert "error slope -2.000 m per added condition over n=1..3" in year["C3"][1]
    assert "1.00 vs 2.00 m (difference -1.00 m" in year["C3"][1] and "fourier-position better" in year["C3"][1]
    # The hierarchical model was run at n = 1 and 2 only: judged at its largest n.
    assert year["C4"] == ("**supported**", "hierarchical model on raw panoramas at n=2 (the largest n it was run at), "
                                           "the paper's linear readout: 1.00 m (95 % CI 0.75 to 1.25, 3 splits)")
    # The lighting table is notebook 06's, C5 included, and the year's numbers are not in it.
    assert list(lighting) == [c for c, _ in CLAIMS]
    assert lighting["C1"][0] == "**partly supported**" and "4.00 m (95 % CI" in lighting["C1"][1]
    assert lighting["C2"][0] == "**not testable here**"
    assert lighting["C5"][0] == "**not testable here**"
    assert "lighting" not in md
    assert "notebooks 06, 07, 08 and 09" in md and "Rules, fixed before any run" in md
    intro = md.split(YEAR_HEADING + "\n\n", 1)[1].splitlines()[0]
    assert "(dataset `year-test`)" in intro and "(n = 1 to 3)" in intro and "3 starting dates" in intro


def test_the_year_verdicts_follow_its_comparisons(figures):
    # The concatenated control clearly ahead: C3 holds only in part; no hierarchical model: C4 untestable.
    worse = {3: [0.5, 0.6, 0.4]}
    (figures / "results-09-year.json").write_text(json.dumps(year_summary(concat=worse, hier=None).to_dict()))
    _, year = tables(claims_markdown("quick", figures))
    assert year["C3"][0] == "**partly supported**"
    assert "fourier-concatenated better" in year["C3"][1]
    assert year["C4"] == ("**not testable here**", "hierarchical-position not run")
    assert year["C1"][0] == "**supported**"


def test_a_missing_year_file_makes_its_claims_not_testable(figures):
    (figures / "results-09-year.json").unlink()
    md = claims_markdown("quick", figures)
    lighting, year = tables(md)
    assert year == {c: ("**not testable here**", "results-09-year.json missing (run notebook 09)")
                    for c in ("C1", "C2", "C3", "C4")}
    assert lighting["C1"][0] == "**partly supported**"
    assert "Not run for this profile yet." in md


@pytest.mark.parametrize("text, match", [
    ('{"ns": [1, 2, 3], "chance_m": 6.0,', r"results-09-year\.json is damaged \(not valid JSON"),
    ("[1, 2, 3]", r"results-09-year\.json holds a JSON list"),
    (json.dumps({k: v for k, v in year_summary().to_dict().items() if k != "ns"}),
     r"results-09-year\.json has no 'ns': not what notebook 09-year writes"),
    (json.dumps({**year_summary().to_dict(), "ns": [3, 1]}), r"results-09-year\.json ns must be an ascending"),
])
def test_a_damaged_year_file_names_itself_and_how_to_remake_it(figures, text, match):
    (figures / "results-09-year.json").write_text(text)
    with pytest.raises(ValueError, match=match) as err:
        claims_markdown("quick", figures)
    assert "run notebook 09-year again (delete build/quick/09-year.ipynb" in str(err.value)


def load_tool(name: str):
    return load_tools_module(name, alias=f"{name}_for_year_tests")


def test_the_readme_shows_both_tables_and_compare_still_matches_the_claims(figures, tmp_path):
    """tools/update_readme.py copies claims.md (less its title) into the README; tools/compare_results.py
    reads the lighting table and the year table under the claims caption, each equal to the file's."""
    update_readme, compare_results = load_tool("update_readme"), load_tool("compare_results")
    from sfaloc.profiles import dataset_fields

    bench, docs = tmp_path / "bench", tmp_path / "docs"
    bench.mkdir()
    table = "| n | mean_m |\n|---|---|\n| 1 | 2.00 |\n"
    for name, _ in update_readme.TABLES + update_readme.YEAR_TABLES + update_readme.BEYOND_TABLES:
        (figures / name).write_text(table)
    for f in update_readme.FIGURES:
        (figures / f).write_bytes(b"png")
    stages = {"unwrap": 1e-4, "features": 4e-5, "sfa": 3e-5, "regression": 6e-6, "total": 1.9e-4}
    (figures / "results-07-timing.json").write_text(json.dumps({"threads": 1, "runs": {"1": {"fourier": {"stages": stages}}},
                                                                   "exec_ratio": 80.0, "train_ratio": 90.0,
                                                                   "fourier_per_frame_ms": 0.2}))
    write_bench(bench, int(dataset_fields("paper")[1]["spp"]))
    readme = tmp_path / "README.md"
    readme.write_text("\n".join(["# Project", "", "## Results", "", update_readme.START, "", update_readme.END, ""]))
    docs.mkdir()
    (docs / update_readme.RESULTS_DOC).write_text("\n".join(["# Results", "", update_readme.START, update_readme.END, ""]))
    (docs / update_readme.PERF_DOC).write_text("\n".join(["# Perf", "", update_readme.PERF_START, update_readme.PERF_END]))
    claims = claims_markdown("paper", figures)
    (figures / "claims.md").write_text(claims)
    _, texts = update_readme.prepare(figures, bench, readme, docs)
    for text in (texts[readme], texts[docs / update_readme.RESULTS_DOC]):  # the README's headline and the results
        section = text.split(update_readme.START, 1)[1].split(update_readme.END, 1)[0]
        assert claims.split("\n", 2)[2].strip() in section  # all of claims.md but its title
        assert section.index("| C5:") < section.index(YEAR_HEADING) < section.rindex("| C4:")
        assert section.count("| claim | verdict | evidence |") == 2
    assert "| what | measured | goal |" in texts[docs / update_readme.PERF_DOC]
    # the results document's claims block is the figures file's two tables, as tools/compare_results.py reads them
    shown = {name: tables for name, _, tables in compare_results.readme_blocks(text)}["claims.md"]
    written = compare_results.parse_tables((figures / "claims.md").read_text())
    assert len(shown) == len(written) == 2
    results = [compare_results.compare_tables("claims.md", "claims", a, b) for a, b in zip(shown, written)]
    assert all(r.agrees for r in results) and results[0].rows_compared == len(CLAIMS)


def test_the_report_index_shows_both_claims_tables(figures, tmp_path):
    import nbformat
    from bs4 import BeautifulSoup
    from nbformat import v4

    from sfaloc.artefact.report import build_report, check_report

    build = tmp_path / "build"
    build.mkdir()
    nbformat.write(v4.new_notebook(cells=[v4.new_markdown_cell("# 00 — Overview\n\n## A section")]),
                   build / "00-overview.ipynb")
    index = build_report("quick", build=build, figures=figures)
    soup = BeautifulSoup(index.read_text(encoding="utf-8"), "html.parser")
    tables = soup.find_all("table", class_="claims")
    assert len(tables) == 2
    assert "C5:" in tables[0].get_text() and "C5:" not in tables[1].get_text()
    assert "at n=2 (the largest n it was run at)" in tables[1].get_text()
    assert "the largest n it was run at" not in tables[0].get_text()
    heading = soup.find("h3", string=YEAR_HEADING.lstrip("# "))
    assert heading is not None and heading.find_previous("h2").get("id") == "claims"
    assert (figures / "claims.md").read_text(encoding="utf-8") == claims_markdown("quick", figures)
    assert check_report(index.parent) == []
