"""tools/noise_change.py: the published statement of what renderer version 3's own sampling noise
per recording moved is what the kept version-2 tables and the kept version-3 tables give."""
import csv

from tests.tools_loader import load_tool

tool = load_tool("noise_change")


def _write(folder, table, n_col, rows):
    folder.mkdir(parents=True, exist_ok=True)
    with (folder / f"{table}.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def test_the_block_in_docs_is_current():
    assert tool.main(["--check"]) == 0


def test_a_moved_method_a_new_one_and_the_largest_n(tmp_path):
    old, new = tmp_path / "old", tmp_path / "new"
    for folder, values in ((old, {"a mean_m": "1.00", "a ci95_m": "0.30"}),
                           (new, {"a mean_m": "1.25", "a ci95_m": "0.20", "b mean_m": "0.50", "b ci95_m": "0.10"})):
        _write(folder, "table-06-error-per-n", "n_train_conditions",
               [{"n_train_conditions": "1", **{k: "9" for k in values}}, {"n_train_conditions": "2", **values}])
        _write(folder, "table-09-error-per-n", "n_train_visits",
               [{"n_train_visits": "3", **{k.replace("ci95", "std"): v for k, v in values.items()}}])
    lines = tool.block(old, new)
    assert "| `a` | 1.00 | 1.25 | +0.25 | 0.20 |" in lines  # at the largest n (2), not n = 1
    assert "| `b` | — | 0.50 | — | 0.10 |" in lines  # only today's run has it
    assert any("n = 3" in ln for ln in lines)
