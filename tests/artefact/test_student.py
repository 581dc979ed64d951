"""The student copies keep every cell but blank exactly the solution cells; each exercise has a
check cell that answers "not yet" while its answers are missing. (tests/executed/ checks the
executed student copies.)"""

import nbformat
import pytest

from sfaloc.paths import NOTEBOOKS
from sfaloc.artefact.student import PROMPT, answer_names, check_exercise, checked_answers, prompt, write_student_copies

NOTEBOOK_FILES = sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb"))


@pytest.mark.parametrize("nb", NOTEBOOK_FILES, ids=lambda p: p.name)
def test_every_solution_sets_answers_that_an_untagged_cell_checks(nb):
    data = nbformat.read(nb, as_version=4)
    idx = [i for i, c in enumerate(data.cells) if "solution" in c.metadata.get("tags", [])]
    assert idx, f"{nb.name} has no cell tagged 'solution'"
    for i in idx:
        sol = data.cells[i]
        assert "assert" not in sol.source and "check_exercise" not in sol.source, \
            f"{nb.name}: the check is inside solution cell {i}, so the student copy loses it"
        after = next(c for c in data.cells[i + 1:] if c.cell_type == "code")
        assert "solution" not in after.metadata.get("tags", []) and "check_exercise(" in after.source, \
            f"{nb.name}: solution cell {i} is not followed by a check cell"
        # The answers the check takes are the ones the solution sets.
        args = checked_answers(after.source)
        assert args and args & set(answer_names(sol.source)), f"{nb.name}: the check takes none of {answer_names(sol.source)}"


def test_student_copies_in_sync(tmp_path):
    written = write_student_copies(tmp_path)
    assert [p.name for p in written] == [p.name for p in NOTEBOOK_FILES]
    for src, dst in zip(NOTEBOOK_FILES, written):
        a, b = nbformat.read(src, as_version=4), nbformat.read(dst, as_version=4)
        assert len(a.cells) == len(b.cells)
        for ca, cb in zip(a.cells, b.cells):
            if "solution" in ca.metadata.get("tags", []):
                assert cb.source.startswith(PROMPT) and "# set: " in cb.source, cb.source
                assert not answer_names(cb.source), "the student copy must not hold the answers"
            else:
                assert ca.source == cb.source and ca.cell_type == cb.cell_type


def test_prompt_names_only_the_checked_answers():
    sol = "loop = 3.0\npredicted = loop / 2\n"
    check = "def check(predicted):\n    assert predicted > 0\ncheck_exercise(1, globals(), check)\n"
    assert prompt(sol, check) == PROMPT + "# set: predicted\n"
    assert prompt(sol) == PROMPT + "# set: loop, predicted\n"


def test_check_exercise_not_yet_correct_and_wrong(capsys):
    def check(answer):
        assert answer == 4, "Delta of an alternating signal is 4"

    check_exercise(2, {}, check)
    assert "Exercise 2: not yet - set answer" in capsys.readouterr().out
    check_exercise(2, {"answer": 4}, check)
    assert "Exercise 2: correct" in capsys.readouterr().out
    with pytest.raises(AssertionError, match="Exercise 2: not yet - Delta of an alternating"):
        check_exercise(2, {"answer": 2}, check)


def test_student_copies_sweep_stale_temporaries_and_refuse_a_file(tmp_path):
    import subprocess
    import sys

    from sfaloc import atomic

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    (tmp_path / f".02-sfa.abcd1234.{dead}.tmp.ipynb").write_text("{")  # a run killed mid-write
    written = write_student_copies(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)
    with pytest.raises(atomic.TargetError, match="is a file, not a folder"):
        write_student_copies(written[0])
    with pytest.raises(atomic.TargetError, match="is a file, not a folder"):
        write_student_copies(written[0] / "sub")
