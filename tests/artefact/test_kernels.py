"""A notebook kernel that dies as it starts (a port taken by another process) is started once
more, and only then (sfaloc.artefact.kernels: the runbook's papermill and make test's nbmake)."""
import socket

import nbformat
import pytest
from nbclient.client import NotebookClient
from nbclient.exceptions import CellExecutionError
from nbformat.v4 import new_code_cell, new_notebook

from sfaloc.artefact import kernels


def _notebook(source: str):
    nb = new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [new_code_cell(source)]
    return nb


@pytest.fixture
def managers(monkeypatch):
    """The kernel managers the test's clients make, the first told to bind a TCP port this test
    holds (what a port another process took in between looks like to the kernel: it dies); and
    the retry installed for this test only (the other tests' clients stay as they are)."""
    for name, fn in kernels.PATCHES.items():
        monkeypatch.setattr(NotebookClient, name, fn)
    made, make = [], NotebookClient.create_kernel_manager
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()

        def create(self):
            km = make(self)
            if not made:  # a port of its own choice, not one from jupyter_client's port cache
                km.cache_ports, km.shell_port = False, held.getsockname()[1]
            made.append(km)
            return km

        monkeypatch.setattr(NotebookClient, "create_kernel_manager", create)
        yield made


def test_a_kernel_that_dies_starting_is_started_once_more_and_the_notebook_runs(managers):
    nb = NotebookClient(_notebook("print(6 * 7)"), timeout=60, kernel_name="python3").execute()
    assert len(managers) == 2 and managers[0].shell_port != managers[1].shell_port
    assert nb.cells[0].outputs[0]["text"].strip() == "42"


def test_the_runbooks_papermill_starts_it_once_more_too(managers, tmp_path):
    import papermill

    nbformat.write(_notebook("print(6 * 7)"), tmp_path / "in.ipynb")
    papermill.execute_notebook(str(tmp_path / "in.ipynb"), str(tmp_path / "out.ipynb"), kernel_name="python3",
                               progress_bar=False)
    assert len(managers) == 2
    assert nbformat.read(tmp_path / "out.ipynb", as_version=4).cells[0].outputs[0]["text"].strip() == "42"


def test_a_failing_cell_is_not_run_again(managers, tmp_path):
    marks = tmp_path / "runs"
    source = f"open({str(marks)!r}, 'a').write('x')\nraise ValueError('a bug')"
    with pytest.raises(CellExecutionError, match="a bug"):
        NotebookClient(_notebook(source), timeout=60, kernel_name="python3").execute()
    assert len(managers) == 2 and marks.read_text() == "x"  # the second kernel ran the cell, once
