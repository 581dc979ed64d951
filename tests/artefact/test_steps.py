"""Each step of a chain says and keeps what it cost (sfaloc.artefact.steps): the records the
evaluator's page quotes."""
import json
import subprocess
import sys

import pytest

from sfaloc.artefact import steps


@pytest.fixture
def build(tmp_path, monkeypatch):
    monkeypatch.setattr(steps, "BUILD", tmp_path)
    return tmp_path


def test_a_step_is_timed_and_its_peak_memory_kept(build, capsys):
    # a child that holds ~200 MB: the record's peak must see it
    code = "import numpy as np; a = np.ones(25_000_000); print(a.sum())"
    assert steps.main(["--profile", "quick", "--step", "dataset", "--", sys.executable, "-c", code]) == 0
    out = capsys.readouterr().out
    assert "[done] dataset (quick) in" in out and "peak memory" in out
    rec = steps.read_records("quick")["dataset"]
    assert rec["peak_memory_mb"] >= 190 and rec["wall_s"] > 0 and rec["cpu"]


def test_a_failed_step_keeps_no_record_and_passes_its_status_on(build):
    assert steps.main(["--profile", "quick", "--step", "dataset", "--", sys.executable, "-c", "raise SystemExit(3)"]) == 3
    assert steps.read_records("quick") == {}


def test_bad_calls_are_refused_with_one_line(build, capsys):
    assert steps.main(["--profile", "quick", "--step", "x"]) == 2
    assert "no command" in capsys.readouterr().err
    assert steps.main(["--profile", "nosuch", "--step", "x", "--", "true"]) == 2
    assert "nosuch" in capsys.readouterr().err


def test_a_damaged_record_is_left_out(build):
    steps.write_record("quick", "01-dataset", 12.0, 300.0)
    (steps.steps_dir("quick") / "02-sfa.json").write_text("{")
    (steps.steps_dir("quick") / "03-reordering.json").write_text(json.dumps([1, 2]))
    assert list(steps.read_records("quick")) == ["01-dataset"]
