"""`make test`'s notebook runs start a kernel once more when it dies starting (a port taken by
another process), and only then (tests/nbmake_kernel_retry.py)."""
import socket

import pytest
from nbclient.client import NotebookClient
from nbclient.exceptions import CellExecutionError
from nbformat.v4 import new_code_cell, new_notebook

import nbmake_kernel_retry  # tests/nbmake_kernel_retry.py: the plugin under test


def _notebook(source: str):
    nb = new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [new_code_cell(source)]
    return nb


@pytest.fixture(autouse=True)
def _retrying(monkeypatch):
    """The plugin's patches for this test only (the other tests' clients stay as they are)."""
    for name, fn in nbmake_kernel_retry.PATCHES.items():
        monkeypatch.setattr(NotebookClient, name, fn)


@pytest.fixture
def taken_port():
    """A TCP port of 127.0.0.1 held by this test: a kernel told to bind it dies as it starts."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


def _client(nb, taken: int, managers: list) -> NotebookClient:
    """A client whose first kernel manager gives its kernel the taken port (what a port another
    process took in between looks like to the kernel); the managers it makes go to ``managers``."""
    client = NotebookClient(nb, timeout=60, kernel_name="python3", startup_timeout=60)
    make = client.create_kernel_manager

    def create():
        km = make()
        if not managers:  # a port of its own choice, not one from jupyter_client's port cache
            km.cache_ports, km.shell_port = False, taken
        managers.append(km)
        return km

    client.create_kernel_manager = create
    return client


def test_a_kernel_that_dies_starting_is_started_once_more_and_the_notebook_runs(taken_port):
    managers = []
    nb = _client(_notebook("print(6 * 7)"), taken_port, managers).execute()
    assert len(managers) == 2 and managers[1].shell_port != taken_port
    assert nb.cells[0].outputs[0]["text"].strip() == "42"


def test_a_failing_cell_is_not_run_again(taken_port, tmp_path):
    managers, marks = [], tmp_path / "runs"
    source = f"open({str(marks)!r}, 'a').write('x')\nraise ValueError('a bug')"
    with pytest.raises(CellExecutionError, match="a bug"):
        _client(_notebook(source), taken_port, managers).execute()
    assert len(managers) == 2 and marks.read_text() == "x"  # the second kernel ran the cell, once
