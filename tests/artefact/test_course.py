"""The teacher's guide is generated where it states facts about the notebooks: its exercise table
is the notebooks' (kind, answers, question), and its run-time table comes from step records."""
import json

import nbformat

from sfaloc.artefact.course import EXERCISES_END, EXERCISES_START, exercise_rows, exercises, fill_guide, time_rows
from sfaloc.paths import NOTEBOOKS, ROOT


def test_the_guide_lists_the_notebooks_exercises():
    guide = (ROOT / "docs" / "teachers.md").read_text()
    block = guide.split(EXERCISES_START)[1].split(EXERCISES_END)[0].strip().splitlines()
    assert block == exercise_rows(), "run python -m sfaloc.artefact.course to refresh docs/teachers.md"


def test_exercises_read_kind_question_and_answers():
    nb = nbformat.v4.new_notebook()
    sol = nbformat.v4.new_code_cell("ratio = 9")
    sol.metadata["tags"] = ["solution"]
    nb.cells = [nbformat.v4.new_markdown_cell("## Exercises\n\n1. *Predict, then run.* Halve it. What then?\n   More."),
                sol, nbformat.v4.new_code_cell('ex = Exercise(1, {"ratio": 9}, hints=("h",))')]
    assert exercises(nb) == [{"k": 1, "kind": "predict, then run", "question": "Halve it.", "answers": ["ratio"]}]


def test_time_rows_from_step_records(tmp_path):
    steps = tmp_path / "quick" / "steps"
    steps.mkdir(parents=True)
    names = sorted(p.stem for p in NOTEBOOKS.glob("[0-9][0-9]-*.ipynb"))
    for name in names:
        (steps / f"{name}.json").write_text(json.dumps({"wall_s": 150.0 if name == "02-sfa" else 5.0,
                                                        "peak_memory_mb": 230, "cpu": "CPU X"}))
    (steps / "dataset.json").write_text(json.dumps({"wall_s": 300.0, "peak_memory_mb": 900, "cpu": "CPU X"}))
    rows = time_rows("quick", tmp_path)
    assert "| 02-sfa | 2.5 min | 230 MB |" in rows and len(rows) == len(names) + 4
    assert rows[-1].endswith("CPU X; the datasets were rendered beforehand.")
    assert time_rows("quick", tmp_path / "none") is None
    guide = f"a\n<!-- course-times:start -->\nSTALE-TIMES\n<!-- course-times:end -->\n{EXERCISES_START}\n{EXERCISES_END}\n"
    text = fill_guide(guide, tmp_path)
    assert "| 02-sfa | 2.5 min |" in text and "STALE-TIMES" not in text
    # a notebook without a record (some run alone, not a chain): the guide keeps its table, rather
    # than getting one without it
    (steps / "11-harder-tests.json").unlink()
    assert time_rows("quick", tmp_path) is None and "STALE-TIMES" in fill_guide(guide, tmp_path)
