"""The student copies keep every cell but blank exactly the solution cells."""
import nbformat
import pytest

from sfaloc.paths import NOTEBOOKS
from sfaloc.student import PROMPT, write_student_copies

NOTEBOOK_FILES = sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb"))


@pytest.mark.parametrize("nb", NOTEBOOK_FILES, ids=lambda p: p.name)
def test_every_notebook_has_a_checked_exercise(nb):
    data = nbformat.read(nb, as_version=4)
    idx = [i for i, c in enumerate(data.cells) if "solution" in c.metadata.get("tags", [])]
    assert idx, f"{nb.name} has no cell tagged 'solution'"
    # The answer is checked by a cell: the solution itself or a later check cell.
    assert any("assert" in c.source for c in data.cells[idx[0]:] if c.cell_type == "code"), \
        f"{nb.name}: no cell checks the exercise's answer"


def test_student_copies_in_sync(tmp_path):
    written = write_student_copies(tmp_path)
    assert [p.name for p in written] == [p.name for p in NOTEBOOK_FILES]
    for src, dst in zip(NOTEBOOK_FILES, written):
        a, b = nbformat.read(src, as_version=4), nbformat.read(dst, as_version=4)
        assert len(a.cells) == len(b.cells)
        for ca, cb in zip(a.cells, b.cells):
            if "solution" in ca.metadata.get("tags", []):
                assert cb.source == PROMPT and "assert" not in cb.source
            else:
                assert ca.source == cb.source and ca.cell_type == cb.cell_type
