"""Figures and tables: byte-identical reruns, both formats, provenance recorded."""
import json

import matplotlib.pyplot as plt
import numpy as np
import pytest

from sfaloc.artefact import plotting, tables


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


def test_a_notebook_shows_the_saved_png_once_at_the_inline_size(out, monkeypatch):
    """Under matplotlib's inline backend the cell shows the file just saved (not a third drawing of
    the figure), as wide as the inline backend would show the figure, and the figure is closed so
    that the backend does not show it again; under any other backend nothing is shown."""
    import matplotlib
    import IPython.display

    shown = []
    monkeypatch.setattr(IPython.display, "display", lambda obj: shown.append(obj))
    fig = _fig()
    png, _ = plotting.save_figure(fig, "fig-x", "quick")  # this test process: no inline backend
    assert shown == [] and plt.fignum_exists(fig.number)

    monkeypatch.setattr(matplotlib, "get_backend", lambda: "module://matplotlib_inline.backend_inline")
    fig = _fig()
    png, _ = plotting.save_figure(fig, "fig-y", "quick")
    assert len(shown) == 1 and shown[0].data == png.read_bytes()
    saved_width = int.from_bytes(png.read_bytes()[16:20], "big")  # at savefig.dpi, 150
    assert shown[0].width == round(saved_width * 100 / 150)  # the inline backend's figure.dpi, 100
    assert not plt.fignum_exists(fig.number)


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
    ns = {"profile": "quick", "seed": 0, "n_samples": 4000, "out": "", "unrelated": 5}
    assert plotting.set_context("02-sfa", ns) == out  # the profile's own parameters: its folder
    plotting.save_table([{"a": 1}], "table-02-x", "quick")
    prov = json.loads((out / "provenance-02-sfa.json").read_text())
    assert prov["parameters"]["seed"] == 0 and "unrelated" not in prov["parameters"]
    assert prov["files"] == ["table-02-x.csv", "table-02-x.md"] and prov["adhoc"] is False
    assert prov["packages"]["numpy"] == np.__version__
    plotting._CONTEXT.clear()


def test_csv_quotes_a_field_with_a_comma(out):
    csv_path, md = plotting.save_table([{"comparison": "same place, other heading", "d": 1.0}], "table-c", "quick")
    import csv

    rows = list(csv.reader(csv_path.open()))
    assert rows == [["comparison", "d"], ["same place, other heading", "1.000"]]
    bar, _ = plotting.save_table([{"a|b": "x|y"}], "table-bar", "quick")
    assert "a\\|b" in (out / "table-bar.md").read_text()  # a pipe would end the Markdown cell


def test_adhoc_run_never_touches_the_profile_folder(out, tmp_path, monkeypatch):
    import sfaloc.paths

    monkeypatch.setattr(sfaloc.paths, "BUILD", tmp_path / "build")
    # Other parameters than params/quick.yaml gives: files go to build/adhoc/<profile>/<notebook>/.
    folder = plotting.set_context("02-sfa", {"profile": "quick", "seed": 3, "n_samples": 4000, "out": ""})
    assert folder == tmp_path / "build" / "adhoc" / "quick" / "02-sfa"
    plotting.save_table([{"a": 1}], "table-02-x", "quick")
    assert (folder / "table-02-x.csv").exists() and not (out / "table-02-x.csv").exists()
    assert json.loads((folder / "provenance-02-sfa.json").read_text())["adhoc"] is True
    # ...or to the folder named by `out`.
    mine = tmp_path / "mine"
    assert plotting.set_context("02-sfa", {"profile": "quick", "seed": 3, "n_samples": 4000, "out": str(mine)}) == mine
    plotting.save_figure(_fig(), "fig-02-x", "quick")
    assert (mine / "fig-02-x.png").exists() and not (out / "fig-02-x.png").exists()
    # A profile's own folder is refused for other parameters.
    with pytest.raises(ValueError, match="only that profile's own"):
        plotting.set_context("02-sfa", {"profile": "quick", "seed": 3, "n_samples": 4000, "out": str(out)})
    plotting._CONTEXT.clear()


# --- the notebooks' figure functions: each returns a Figure with the expected panels ------------
from types import SimpleNamespace

from matplotlib.figure import Figure


def _route(n=24):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([6 * np.cos(a), 6 * np.sin(a)])


def _result(method, n, rng, n_img=24):
    true = _route(n_img)
    pred = true + rng.normal(0, 0.5, true.shape)
    errors = np.linalg.norm(pred - true, axis=1)
    return SimpleNamespace(method=method, train=tuple(range(n)), true=true, pred=pred, errors=errors,
                           mean=float(errors.mean()))


def _done(fig):
    """Every figure a plotting function draws is one a reader can read: a title, labelled axes
    (with units where they have them), a key for several named lines, a labelled colour bar."""
    assert isinstance(fig, Figure)
    assert plotting.figure_problems(fig) == []
    plt.close(fig)


def test_every_figure_function_is_drawn_and_checked_here():
    """A test per figure: each public function of plotting that returns a figure is called in this
    module (and so passes through _done's readability check). A new figure without a test fails."""
    import inspect
    import re

    drawers = {n for n, f in inspect.getmembers(plotting, inspect.isfunction)
               if not n.startswith("_") and f.__module__ == plotting.__name__
               and "Figure" in str(inspect.signature(f).return_annotation)}
    assert len(drawers) > 20
    called = set(re.findall(r"plotting\.(\w+)\(", open(__file__).read()))
    assert sorted(drawers - called) == []


def test_dataset_overview_and_distance_histograms(rng):
    panos = [rng.integers(0, 255, (6, 60, 3), dtype=np.uint8) for _ in range(3)]
    fig = plotting.dataset_overview(np.zeros((10, 10, 3), np.uint8), (-10, 10, -10, 10), _route(), 3,
                                    np.zeros((8, 8, 3), np.uint8), panos, [0, 1, 2])
    assert len(fig.axes) == 3 + len(panos)
    assert [a.get_ylabel() for a in fig.axes[3:]] == ["cond. 0", "cond. 1", "cond. 2"]
    _done(fig)
    fig = plotting.distance_histograms(rng.random(50), 3 + rng.random(30), 0.25)
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["neighbouring poses (0.25 m)", "same pose, other condition"]
    _done(fig)


def test_toy_signal_and_linear_vs_quadratic_sfa():
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    fig = plotting.toy_signal(t, np.column_stack([np.sin(t), np.cos(11 * t)]))
    assert len(fig.axes) == 3
    _done(fig)
    fig = plotting.linear_vs_quadratic_sfa(t, np.cos(11 * t), -np.sqrt(2) * np.sin(t), 121.0, 1.0)
    assert len(fig.axes) == 2 and all(len(a.lines) == 2 for a in fig.axes)  # output and the source
    # The source is drawn with the output's sign.
    assert np.allclose(fig.axes[1].lines[1].get_ydata(), -np.sqrt(2) * np.sin(t))
    _done(fig)


def test_hierarchy_diagram_has_a_panel_per_layer():
    from sfaloc.sfa.hierarchy import HierarchyConfig

    cfg = HierarchyConfig()
    fig = plotting.hierarchy_diagram(cfg)
    assert len(fig.axes) == len(cfg.grids()) + 1
    assert fig.axes[-1].get_title().endswith(f"-> {cfg.output_dim} slowest outputs")
    _done(fig)


def test_training_sequence_orderings_and_learned_slowness(rng):
    from sfaloc.localization.reorder import SequenceLabels

    images = [rng.integers(0, 255, (6, 60, 3), dtype=np.uint8) for _ in range(5)]
    fig = plotting.training_sequence(images, [0, 0, 1, 1, 2], [0, 1, 0, 1, 0])
    assert len(fig.axes) == 5 and fig.axes[2].get_ylabel() == "t=2: pos 1, cond 0"
    _done(fig)
    lab = SequenceLabels(recording=np.array([0, 1, 0, 1]), position=np.array([0, 0, 1, 1]), chunk=np.array([0, 0, 1, 1]))
    fig = plotting.orderings({"position": lab, "concatenated": lab, "shuffled": lab})
    assert len(fig.axes) == 6  # each panel with its twin axis for the condition
    assert len(fig.axes[0].lines) == 2  # the positions and one seam
    _done(fig)
    k = 8
    learned = {o: (np.linspace(0.01, 1, k), rng.random(k), rng.random(k)) for o in ("position", "shuffled")}
    fig = plotting.learned_slowness(learned)
    assert len(fig.axes) == 3 and len(fig.axes[0].lines) == 3 and len(fig.axes[1].lines) == 2
    _done(fig)


def test_fourier_features_figure_and_heading_invariance(rng):
    grey = [rng.integers(0, 255, (60, 600)) for _ in range(2)]
    fig = plotting.fourier_features_figure(grey, [g[::2, ::2] for g in grey], [rng.random((30, 15))] * 2, (5, 55))
    assert len(fig.axes) == 6 and fig.axes[3].get_ylabel() == "pose 55"
    _done(fig)
    fig = plotting.heading_invariance(rng.random(20) * 5, rng.random(20), rng.random(7))
    (ax,) = fig.axes
    assert len(ax.lines) == 2 and len(ax.lines[1].get_xdata()) == 7
    _done(fig)


def test_firing_maps_own_scale_or_shared_scale_with_colour_bar(rng):
    xy = _route()
    s = rng.normal(size=(len(xy), 8))
    fig = plotting.firing_maps(xy, s, ncols=4, deltas=np.arange(8) / 10, title="one model")
    assert len(fig.axes) == 8 and fig.axes[5].get_title() == "s6  (Delta 0.500)"
    assert fig.axes[0].collections[0].get_clim() == (s[:, 0].min(), s[:, 0].max())  # its own scale
    _done(fig)
    fig = plotting.firing_maps(xy, [s, 2 * s], row_labels=["rotations 1", "rotations 4"], vlim=2.5, marker_size=6,
                               colorbar_label="output")
    assert len(fig.axes) == 2 * 8 + 1  # two rows of panels and the colour bar
    assert fig.axes[8].get_ylabel() == "rotations 4" and fig.axes[8].get_title() == ""
    assert fig.axes[9].collections[0].get_clim() == (-2.5, 2.5) and fig.axes[-1].get_ylabel() == "output"
    # the two rows of square panels stand together: the gap between them well under a panel's height
    fig.canvas.draw()
    top, bottom = fig.axes[0].get_position(), fig.axes[8].get_position()
    assert top.y0 - bottom.y1 < 0.5 * top.height, (top, bottom)
    _done(fig)


def test_position_vs_orientation_stacks_two_bars_per_output(rng):
    fig = plotting.position_vs_orientation({1: (rng.random(8) / 2, rng.random(8) / 2), 4: (rng.random(8) / 2, rng.random(8) / 2)})
    (ax,) = fig.axes
    assert len(ax.patches) == 4 * 8 and len(ax.get_legend().get_texts()) == 4
    _done(fig)


def test_error_vs_conditions_band_or_lines(rng):
    errors = {"fourier-position": {1: rng.random(3), 2: rng.random(3), 3: rng.random(3)},
              "hierarchical-position": {1: rng.random(3), 3: rng.random(3)}}  # not run at n = 2
    fig = plotting.error_vs_conditions(errors, 4.0, title="band")
    (ax,) = fig.axes
    assert len(ax.lines) == 2 + 1 and len(ax.collections) == 2  # a mean line and a band per method, chance
    assert ax.get_ylim() == (0, 1.6 * 4.0) and list(ax.get_xticks()) == [1, 2, 3]
    assert list(ax.lines[1].get_xdata()) == [1, 3]
    assert ax.get_legend().get_texts()[-1].get_text() == "chance (centroid)"
    _done(fig)
    worlds = {"fourier-position": {1: rng.random(2), 2: rng.random(2)}, "nn-fourier": {1: rng.random(2), 2: rng.random(2)}}
    fig = plotting.error_vs_conditions(worlds, [3.0, 5.0], spread="lines", label_suffix=" (mean of 2 worlds)",
                                       title="lines")
    (ax,) = fig.axes
    assert len(ax.lines) == 2 * (2 + 1) + 1 and not ax.collections  # per method: two worlds and the mean
    assert ax.lines[-1].get_ydata()[0] == 4.0 and ax.get_ylim() == (0, 1.6 * 5.0)  # chance: mean; clip: largest
    assert ax.get_legend().get_texts()[0].get_text() == "fourier-position (mean of 2 worlds)"
    _done(fig)
    with pytest.raises(ValueError):
        plotting.error_vs_conditions(worlds, 3.0, spread="dots")


def test_predicted_vs_true_and_error_maps(rng):
    methods, ns = ["fourier-position", "hierarchical-position"], (1, 3)
    results = {(m, 0, n): _result(m, n, rng) for m in methods for n in ns}
    fig = plotting.predicted_vs_true(results, methods, ns)
    assert len(fig.axes) == 4 and fig.axes[1].get_title().startswith("fourier-position, n=3: mean")
    assert fig.axes[0].get_legend() is not None and fig.axes[1].get_legend() is None
    _done(fig)
    fig = plotting.error_maps(results, methods, 3)
    assert len(fig.axes) == 2 + 1  # two maps and the colour bar
    vmax = max(results[(m, 0, 3)].errors.max() for m in methods)
    assert all(a.collections[0].get_clim() == (0, vmax) for a in fig.axes[:2])
    # the right map's labels and ticks keep clear of the left map's frame (a tenth of an inch at
    # least; its own y label used to touch it)
    renderer = fig.canvas.get_renderer()
    left, right = fig.axes[:2]
    gap = right.get_tightbbox(renderer).x0 - left.get_window_extent(renderer).x1
    assert gap >= 0.1 * fig.dpi, gap
    assert left.get_ylabel() == "y [m]" and all(a.get_xlabel() == "x [m]" for a in (left, right))
    _done(fig)


def test_timing_bars_and_world_views(rng):
    def model():
        return {"stages": {k: rng.random() / 1e3 for k in ("unwrap", "features", "sfa", "regression", "total")},
                "train_s": rng.random()}

    runs = {t: {"fourier": model(), "hierarchical": model(), "n_train_images": 200} for t in (1, 2)}
    fig = plotting.timing_bars(runs)
    assert len(fig.axes) == 2 and len(fig.axes[0].patches) == 4 * 4 and len(fig.axes[1].patches) == 4
    assert fig.axes[1].get_title() == "training on 200 images"
    # side by side, not stacked (on a log axis a stacked segment's height is not its share): every
    # bar stands on the axis and is as tall as its stage's time
    stages = [1e3 * runs[t][m]["stages"][k] for k in ("unwrap", "features", "sfa", "regression")
              for t in runs for m in ("fourier", "hierarchical")]
    bars = fig.axes[0].patches
    assert all(b.get_y() == 0 for b in bars)
    assert [b.get_height() for b in bars] == pytest.approx(stages)
    # every stage is above the log axis' bottom, so it is seen; a line marks each frame's total
    assert fig.axes[0].get_ylim()[0] < min(stages)
    (total,) = fig.axes[0].collections
    assert total.get_label() == "total per frame" and len(total.get_segments()) == 4
    _done(fig)
    fig = plotting.world_views({1: np.zeros((8, 8, 3), np.uint8), 2: np.ones((8, 8, 3), np.uint8)})
    assert [a.get_title() for a in fig.axes] == ["seed 1", "seed 2"]
    _done(fig)


def test_year_figures_one_row_per_visit_and_their_input_checks(rng):
    panos = [rng.integers(0, 255, (6, 60, 3), dtype=np.uint8) for _ in range(4)]
    fig = plotting.panorama_strip(panos, [f"visit {k}" for k in range(4)])
    assert len(fig.axes) == 4 and fig.axes[2].get_ylabel() == "visit 2"
    _done(fig)
    with pytest.raises(ValueError, match="one label per panorama"):
        plotting.panorama_strip(panos, ["a"])
    paths = [rng.normal(0, 5, (30, 2)) for _ in range(2)]
    fig = plotting.year_routes(np.zeros((8, 8, 3)), [-9, 9, -9, 9], paths, [p + 0.1 for p in paths], ["a", "b"])
    assert len(fig.axes) == 2 and len(fig.axes[1].lines) == 2 * 3  # true, odometry and its end per drive
    _done(fig)
    fig = plotting.matching_quality(["visit 0", "visit 1", "visit 2"], [0.1, 0.1, 0.2], [0.3, 0.5, 1.5],
                                    [1.0, 0.9, 0.4], tolerance=0.5)
    assert [round(p.get_height(), 6) for p in fig.axes[1].patches] == [100, 90, 40]  # per cent
    _done(fig)
    fig = plotting.drift_sweep([0, 1, 2], [0.1, 0.4, 0.9], {"fourier-position": [1.0, 1.5, 2.5],
                                                             "hierarchical-position": [2.0, 2.5, 3.0]}, chance=7.0)
    assert len(fig.axes[1].lines) == 2 + 1 and fig.axes[1].get_ylim() == (0, 1.2 * 7.0)
    _done(fig)


def test_worst_views_three_panoramas_a_row_with_captions(rng):
    imgs = [rng.integers(0, 255, (6, 60, 3), dtype=np.uint8) for _ in range(2)]
    labels = [("test 0", "place 0", "pred 0"), ("test 1", "place 1", "pred 1")]
    fig = plotting.worst_views(imgs, imgs, imgs, labels, title="worst")
    assert len(fig.axes) == 6
    assert [a.get_xlabel() for a in fig.axes[3:]] == list(labels[1])
    assert fig.axes[0].get_title() == "test view" and fig.axes[3].get_title() == ""
    _done(fig)
    with pytest.raises(ValueError, match="as many test views"):
        plotting.worst_views(imgs, imgs[:1], imgs, labels)


def test_invariance_vs_n_plots_the_index_and_both_fractions():
    index = {"fourier-position": {1: {"index": 2.0, "place_fraction": 0.2, "condition_fraction": 0.4},
                                  3: {"index": 0.1, "place_fraction": 0.8, "condition_fraction": 0.08}}}
    fig = plotting.invariance_vs_n(index)
    (line,) = fig.axes[0].lines
    assert list(line.get_ydata()) == [2.0, 0.1]
    assert [list(l.get_ydata()) for l in fig.axes[1].lines] == [[0.2, 0.8], [0.4, 0.08]]
    _done(fig)


def test_error_by_visit_marks_the_hard_visits():
    fig = plotting.error_by_visit(["2019-04-01", "2019-12-01", "2020-01-10"],
                                  {"fourier-position": [1.0, 2.0, 3.0], "nn-fourier": [0.5, float("nan"), 8.0]},
                                  chance=7.0, marks=["", "fog", "snow"])
    ax = fig.axes[0]
    assert len(ax.patches) == 2  # a grey band behind each hard visit
    assert [t.get_text() for t in ax.get_xticklabels()] == ["2019-04-01", "2019-12-01\nfog", "2020-01-10\nsnow"]
    assert ax.get_ylim() == (0, 1.6 * 7.0)
    _done(fig)


def test_a_readout_variant_is_drawn_in_its_readouts_colour_with_its_methods_marker():
    assert plotting.method_style("fourier-position") == plotting.METHOD_STYLES["fourier-position"]
    assert plotting.method_style("fourier-position+rbf") == (plotting.READOUT_COLOURS["rbf"], "-o")
    assert plotting.method_style("hierarchical-position+rbf") == (plotting.READOUT_COLOURS["rbf"], "-^")
    assert plotting.method_style("something-else") == ("k", "-o")


def test_notebook_10_and_11_figures_draw_what_they_are_given():
    rows = [{"test_set": s, "method": m, "mean_m": v} for s, vals in (("route", (0.05, 0.9)), ("fog", (8.0, 0.004)))
            for m, v in zip(("fourier-position+codebook", "nn-fourier"), vals)]
    fig = plotting.error_by_test_set(rows, ["fourier-position+codebook", "nn-fourier"], chance=7.2)
    bars = [p for p in fig.axes[0].patches]
    assert len(bars) == 4
    assert min(b.get_width() for b in bars) == 0.01  # below 1 cm drawn at 1 cm (log axis)
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["route", "fog"]
    assert fig.axes[0].get_title() and fig.axes[0].get_ylabel() == "test set" and "[m]" in fig.axes[0].get_xlabel()
    _done(fig)
    fig = plotting.in_sample_vs_unseen([{"label": "a", "in_sample_mean_m": 1e-9, "mean_m": 0.5},
                                        {"label": "b", "in_sample_mean_m": 0.2, "mean_m": 0.3}], reference=0.07)
    assert sorted(round(p.get_width(), 6) for p in fig.axes[0].patches) == [0.001, 0.2, 0.3, 0.5]
    _done(fig)
    cost = [{"method": m, "n": n, "model_bytes": b * n if grows else b, "seconds_per_frame": 1e-4, "mean_m": 0.1}
            for m, b, grows in (("nn-fourier", 1e6, True), ("fourier-position+codebook", 1e5, False)) for n in (1, 2, 3)]
    fig = plotting.cost_vs_map_size(cost)
    lines = fig.axes[0].get_lines()
    assert len(fig.axes) == 3 and len(lines) == 2
    np.testing.assert_allclose(lines[0].get_ydata(), [1e3, 2e3, 3e3])  # kB
    _done(fig)
    arc = np.tile(np.linspace(0, 1, 20, endpoint=False), 3)
    out = np.column_stack([np.cos(2 * np.pi * arc), np.sin(2 * np.pi * arc)])
    fig = plotting.outputs_along_route(arc, out, np.repeat([0, 1, 2], 20), n_outputs=2, unseen=2, title="outputs")
    assert len(fig.axes) == 2 and len(fig.axes[0].get_lines()) == 3
    _done(fig)
    fig = plotting.output_space(np.column_stack([out, arc]), arc)
    assert len(fig.axes) == 3 + 1 and all(len(a.collections[0].get_offsets()) == 60 for a in fig.axes[:3])
    _done(fig)
    fig = plotting.readout_answers(out * 5, out * 5, {"linear": out * 4, "codebook": out * 5})
    *panels, bar = fig.axes
    assert [a.get_title().splitlines()[1] for a in panels] == ["mean error 1.00 m", "mean error 0.00 m"]
    assert [a.get_xlabel() for a in panels] == ["x [m]", "x [m]"] and panels[0].get_ylabel() == "y [m]"
    assert bar.get_ylabel() == "true place: fraction of the route" and fig._suptitle is not None
    _done(fig)


def test_comparison_intervals_colour_each_word():
    """One row per comparison, its interval as a bar, coloured by what the interval allows."""
    from matplotlib.colors import to_hex

    from sfaloc.localization.analysis import paired_comparison

    rows = [paired_comparison("a", "b", [1.0, 1.1, 0.9], [2.0, 2.1, 1.9], 9),  # a better
            paired_comparison("c", "d", [0.50, 0.51, 0.49], [0.50, 0.50, 0.51], 9),  # equivalent
            paired_comparison("e", "f", [1.0, 3.0, 0.2], [2.0, 1.0, 1.5], 9)]  # not distinguishable
    fig = plotting.comparison_intervals(rows, title="t")
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["a  -  b  (3)", "c  -  d  (3)", "e  -  f  (3)"]
    points = [l for l in ax.lines if l.get_marker() == "o"]
    assert [to_hex(l.get_color()) for l in points] == [to_hex("C0"), to_hex("C2"), to_hex("0.5")]
    assert [float(l.get_xdata()[0]) for l in points] == pytest.approx([r["diff_m"] for r in rows])
    _done(fig)
    with pytest.raises(ValueError, match="no comparisons"):
        plotting.comparison_intervals([])


def test_error_vs_conditions_in_panels_with_intervals(rng):
    errors = {m: {1: rng.random(4), 2: rng.random(4)} for m in
              ("fourier-position", "fourier-concatenated", "nn-fourier", "fourier-position+codebook")}
    panels = plotting.paper_and_ours(list(errors))
    assert panels == [("the paper's models and controls", ["fourier-position", "fourier-concatenated"]),
                      ("ours and the baselines", ["fourier-position", "nn-fourier", "fourier-position+codebook"])]
    fig = plotting.error_vs_conditions(errors, 4.0, spread="ci", title="two panels", panels=panels)
    left, right = fig.axes
    assert left.get_title() == panels[0][0] and fig._suptitle.get_text() == "two panels"
    assert len(left.collections) == 2 and len(right.collections) == 3  # a 95 % band per method
    assert left.get_ylabel() == "mean localization error [m]" and right.get_xlabel().startswith("training conditions")
    assert [t.get_text() for t in right.get_legend().get_texts()][:3] == panels[1][1]
    _done(fig)


def test_figure_problems_names_what_a_reader_would_miss():
    import matplotlib.pyplot as plt

    fig, (a, b, c) = plt.subplots(1, 3, sharey=True)
    a.plot([0, 1], [0, 1], label="one")
    a.plot([0, 1], [1, 0], label="two")
    b.bar(["fog", "snow"], [1.0, 2.0])  # named categories label the x axis
    c.imshow(np.zeros((4, 4)))  # a picture needs no axis labels
    problems = plotting.figure_problems(fig)
    # panel 1's y axis shows no scale of its own (shared: panel 0's gives it)
    assert problems == ["no title", "panel 0: no x label", "panel 0: no y label",
                        "panel 0: 2 named lines and no key"]
    fig.suptitle("errors")
    a.set_xlabel("n")
    a.set_ylabel("error [m]")  # shared: labels panel 1's y axis too
    a.legend()
    assert plotting.figure_problems(fig) == []
    fig.colorbar(c.images[0], ax=c)
    assert plotting.figure_problems(fig) == ["panel 3: a colour bar without a label"]
    plt.close(fig)
    # a key in one panel serves the others that draw the same named lines; one it lacks does not
    fig, (a, b) = plt.subplots(1, 2)
    fig.suptitle("t")
    for ax in (a, b):
        ax.plot([0, 1], label="true")
        ax.plot([1, 0], label="predicted")
        ax.set(xlabel="x [m]", ylabel="y [m]")
    a.legend()
    assert plotting.figure_problems(fig) == []
    b.plot([0, 0], label="other")
    assert plotting.figure_problems(fig) == ["panel 1: 3 named lines and no key"]
    plt.close(fig)


def test_a_wide_table_is_shown_in_parts_with_its_key_columns_and_pairs_together():
    cols = ["method", "n"] + [f"{m} {s}" for m in "abcdefg" for s in ("mean_m", "ci95_m")]
    rows = [["x", "1"] + [str(i) for i in range(14)], ["x", "2"] + [str(10 + i) for i in range(14)]]
    md = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n" + "".join(
        "| " + " | ".join(r) + " |\n" for r in rows)
    parts = [p for p in plotting.split_wide(md, max_columns=7).split("\n\n") if p.startswith("|")]
    headers = [tables.split_row(p.split("\n")[0]) for p in parts]
    # "method" alone does not tell the rows apart: "method, n" are the key, first in every part
    assert all(h[:2] == ["method", "n"] for h in headers)
    assert [h[2:] for h in headers] == [cols[2:6], cols[6:10], cols[10:14], cols[14:16]]
    assert "*Columns 3-6 of 16 (with the first 2)*" in plotting.split_wide(md, max_columns=7)
    assert tables.split_row(parts[-1].split("\n")[2]) == ["x", "1", "12", "13"]
    narrow = "| a | b |\n|---|---|\n| 1 | 2 |\n"
    assert plotting.split_wide(narrow) == narrow
