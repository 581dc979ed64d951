"""Figures and tables: byte-identical reruns, both formats, provenance recorded."""
import json

import matplotlib.pyplot as plt
import numpy as np
import pytest

from sfaloc import plotting


@pytest.fixture
def out(tmp_path, monkeypatch):
    monkeypatch.setattr(plotting, "figures_dir", lambda profile: tmp_path)
    return tmp_path


def _fig():
    fig, ax = plt.subplots()
    ax.plot(np.arange(5), np.arange(5) ** 2)
    return fig


def test_figures_are_byte_identical_across_saves(out):
    a = [p.read_bytes() for p in plotting.save_figure(_fig(), "fig-x", "quick")]
    b = [p.read_bytes() for p in plotting.save_figure(_fig(), "fig-x", "quick")]
    assert a == b and a[0][:8] == b"\x89PNG\r\n\x1a\n" and a[1][:4] == b"%PDF"


def test_table_csv_and_markdown_agree(out):
    rows = [{"n": 1, "err": 1.23456}, {"n": 2, "err": 0.5}]
    csv, md = plotting.save_table(rows, "table-x", "quick", floatfmt="{:.2f}")
    assert csv.read_text() == "n,err\n1,1.23\n2,0.50\n"
    assert "| 1 | 1.23 |" in md.read_text()
    with pytest.raises(ValueError):
        plotting.save_table([], "table-empty", "quick")


def test_a_value_not_measured_is_blank_not_nan(out):
    rows = [{"n": 1, "err": 1.0}, {"n": 2, "err": float("nan")}]
    csv, md = plotting.save_table(rows, "table-gap", "quick", floatfmt="{:.2f}")
    assert csv.read_text() == "n,err\n1,1.00\n2,\n"
    assert "| 2 | — |" in md.read_text() and "nan" not in md.read_text()


def test_provenance_records_parameters_and_files(out):
    ns = {"profile": "quick", "seed": 0, "n_samples": 2000, "unrelated": 5}
    plotting.set_context("02-sfa", ns)
    plotting.save_table([{"a": 1}], "table-02-x", "quick")
    prov = json.loads((out / "provenance-02-sfa.json").read_text())
    assert prov["parameters"]["seed"] == 0 and "unrelated" not in prov["parameters"]
    assert prov["files"] == ["table-02-x.csv", "table-02-x.md"]
    assert prov["packages"]["numpy"] == np.__version__
    plotting._CONTEXT.clear()
