"""Remove outputs, execution counts and papermill metadata from notebooks, in place.

    .venv/bin/python tools/strip_notebooks.py notebooks/*.ipynb

Notebooks are committed clean; executed copies are build artefacts under build/.
"""
import sys

import nbformat

for path in sys.argv[1:]:
    nb = nbformat.read(path, as_version=4)
    nb.metadata.pop("papermill", None)
    nb.metadata.pop("widgets", None)
    for cell in nb.cells:
        cell.metadata.pop("papermill", None)
        cell.metadata.pop("execution", None)
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    nbformat.write(nb, path)
