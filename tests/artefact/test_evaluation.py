"""The evaluator's page (ARTIFACT.md, sfaloc.artefact.evaluation): a row per claim, commands that
exist, values and tolerances read from the run's tables, costs from the run's step records."""
import re
import subprocess
from pathlib import Path

import pytest

from sfaloc.artefact import evaluation, steps
from sfaloc.artefact.claims import CLAIMS

ROOT = Path(__file__).resolve().parents[2]


def test_every_claim_has_a_row_on_both_experiments_but_the_years_timing():
    have = {(r.claim, r.experiment) for r in evaluation.ROWS}
    assert {(c, "lighting") for c, _ in CLAIMS} <= have
    assert {(c, "year") for c, _ in CLAIMS if c != "C5"} <= have


def _page_rows():
    text = (ROOT / "ARTIFACT.md").read_text()
    block = text.split("<!-- artifact:start -->", 1)[1].split("<!-- artifact:end -->", 1)[0]
    return [l for l in block.splitlines() if re.match(r"\| C\d \|", l)]


def test_the_committed_page_has_a_row_per_claim_and_its_commands_exist():
    rows = _page_rows()
    assert {(r.split("|")[1].strip(), r.split("|")[2].strip()) for r in rows} == \
        {(r.claim, r.experiment) for r in evaluation.ROWS}, "run `make readme` after `make reproduce`"
    targets = {t for r in rows for t in re.findall(r"`make ([^`]+)`", r)}
    assert targets
    for t in sorted(targets):
        plan = subprocess.run(["make", "-n", t], cwd=ROOT, capture_output=True, text=True)
        assert plan.returncode == 0, f"ARTIFACT.md names `make {t}`, which make does not know: {plan.stderr}"


def test_the_page_fits_two_printed_pages():
    assert len((ROOT / "ARTIFACT.md").read_text().splitlines()) <= 110


def _figures(tmp_path, c1=0.87, ci=0.12):
    (tmp_path / "table-06-error-per-n.csv").write_text(
        "n_train_conditions,fourier-position mean_m,fourier-position ci95_m\n"
        f"1,5.0,1.0\n9,{c1},{ci}\n2,3.0,1.0\n")
    return tmp_path


def test_the_expected_value_is_the_largest_ns_and_its_tolerance_the_comparisons(tmp_path):
    row = evaluation.ROWS[0]
    value, spread = evaluation.expected(row, _figures(tmp_path))
    assert (value, spread) == (0.87, 0.12)
    # the larger of 0.05, 5 % of the value and half the spread
    assert evaluation.tolerance(value, spread) == pytest.approx(0.06)
    assert evaluation.tolerance(10.0, 0.0) == pytest.approx(0.5)
    assert evaluation.tolerance(0.1, None) == pytest.approx(0.05)


def test_a_missing_table_is_named(tmp_path):
    with pytest.raises(ValueError, match="table-06-error-per-n.csv is missing"):
        evaluation.expected(evaluation.ROWS[0], tmp_path)


def test_costs_come_from_the_step_records(tmp_path, monkeypatch):
    monkeypatch.setattr(steps, "BUILD", tmp_path)
    steps.write_record("paper", "06-incremental", 600.0, 2048.0)
    steps.write_record("paper", "08-dataset-seeds", 300.0, 1024.0)
    steps.write_record("paper", "chain", 3000.0, 2048.0)
    rec = steps.read_records("paper")
    assert evaluation._cost(("06-incremental", "08-dataset-seeds"), rec) == "15.0 min, 2.0 GB"
    assert "not measured" in evaluation._cost(("09-year",), rec)
    assert "50 min from start to end" in evaluation.whole_run(rec)


def test_verdicts_are_read_per_experiment():
    md = ("| claim | verdict | evidence |\n|---|---|---|\n| C1: x | **supported** | e |\n\n"
          "### The same claims on the year outdoors (notebook 09)\n\n| C1: x | **partly supported** | e |\n")
    assert evaluation.verdicts(md) == {("C1", "lighting"): "supported", ("C1", "year"): "partly supported"}


def test_the_readmes_runtime_sentence_is_the_measured_chain(tmp_path, monkeypatch):
    monkeypatch.setattr(steps, "BUILD", tmp_path)
    assert evaluation.runtime_sentence({}) == ""
    steps.write_record("paper", "dataset", 900.0, 3000.0)
    steps.write_record("paper", "chain", 2700.0, 3000.0)
    text = evaluation.runtime_sentence(steps.read_records("paper"))
    assert text.startswith("Its last run took 45 min on ") and "15 min of it the dataset step" in text
    assert "2.9 GB" in text
    # a later run that found the dataset rendered: its time does not hold the earlier render's
    import os
    import time

    long_ago = time.time() - 3 * 3600
    os.utime(steps.steps_dir("paper") / "dataset.json", (long_ago, long_ago))
    steps.write_record("paper", "chain", 960.0, 3000.0)
    text = evaluation.runtime_sentence(steps.read_records("paper"))
    assert text.startswith("Its last run took 16 min on ") and "the dataset already rendered" in text
    assert "of it the dataset step" not in text
    assert "the dataset was already rendered (in 15.0 min, by an earlier run)" in evaluation.whole_run(
        steps.read_records("paper"))
