"""Figure and table output shared by all notebooks: one function each, deterministic bytes."""
from __future__ import annotations

import csv
import json
import io
import math
import os
from pathlib import Path
from typing import Mapping, Sequence

# No backend is forced here: in a notebook kernel matplotlib's inline backend shows every figure
# under its cell (JupyterLab, papermill's executed copies, the report; a saved one as its PNG,
# save_figure); elsewhere (tests, scripts without a display) matplotlib falls back to a
# non-interactive backend by itself.
import matplotlib.pyplot as plt
import numpy as np

from sfaloc import atomic
# The readers of what this module writes live in sfaloc.artefact.tables, without matplotlib.
from sfaloc.artefact.tables import parse_tables
from sfaloc.localization.methods import find
from sfaloc.paths import figures_dir

# Fixed metadata so that re-running a notebook gives byte-identical PNG/PDF files.
_PNG_META = {"Software": None}
_PDF_META = {"Creator": None, "Producer": None, "CreationDate": None}

plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 150, "font.size": 9})

# Provenance of the files a notebook writes: set once per notebook by :func:`set_context`.
_CONTEXT: dict = {}

#: Colour and line style of each experiment method, the same in every figure.
METHOD_STYLES = {"fourier-position": ("C0", "-o"), "fourier-concatenated": ("C1", "--s"),
                 "fourier-shuffled": ("C7", ":x"), "hierarchical-position": ("C2", "-^"),
                 "hierarchical-concatenated": ("C8", "--^"), "nn-fourier": ("C3", "-.d"),
                 "nn-fourier-selected": ("firebrick", "-.p"), "nn-hog-selected": ("darkgoldenrod", "-.h"),
                 "pca-fourier": ("C4", "-.v")}
#: A method with another readout than the paper's linear one is named ``<method>+<readout>``
#: (notebook 09): the method's marker, drawn solid in the readout's colour.
READOUT_COLOURS = {"rbf": "C9", "knn": "C5", "quadratic": "C6", "codebook": "k"}  # black: C0-C9 are all taken


def method_style(name: str) -> tuple[str, str]:
    """(colour, matplotlib format) of a method of the experiment, or of ``<method>+<readout>``."""
    if name in METHOD_STYLES:
        return METHOD_STYLES[name]
    base, _, readout = name.partition("+")
    if base in METHOD_STYLES and readout == "linear":  # the paper's readout, named explicitly
        return METHOD_STYLES[base]
    if base in METHOD_STYLES and readout in READOUT_COLOURS:
        return READOUT_COLOURS[readout], "-" + METHOD_STYLES[base][1][-1]
    return "k", "-o"


def output_dir() -> Path:
    """The folder the current notebook writes its figures and tables to (see :func:`set_context`)."""
    if not _CONTEXT:
        raise RuntimeError("call set_context(...) first")
    return _CONTEXT["_out"]


def set_context(notebook: str, namespace: dict, dataset=None, reads: Sequence[Path] = ()) -> Path:
    """Record which notebook, parameters and dataset the following saved files come from, and
    decide where they go. Returns that folder.

    ``namespace``: the notebook's ``globals()``; the values of the names declared in its
    ``parameters`` cell are taken from it. ``dataset``: the loaded dataset, if any, or a list
    of them (each one's manifest checksum is recorded). ``reads``: files the notebook only reads
    (their checksums are recorded). ``provenance-<notebook>.json`` is written at once and updated by
    every :func:`save_figure` / :func:`save_table` / :func:`save_json`: parameters, seeds, dataset
    checksum, package versions, the files read and written.

    Where the files go: a run with exactly the parameters its profile gives it (``make``, or a
    reader running the notebook on its defaults) writes to the profile's folder
    (:func:`sfaloc.paths.figures_dir`), which ``make`` keeps up to date. Any other run is *ad hoc*
    and never touches it: its files go to the parameter ``out`` if the notebook declares one and it
    is set, else to ``build/adhoc/<profile>/<notebook>/``.
    """
    from sfaloc.cache import git_revision
    from sfaloc.localization.experiment import dataset_checksum
    from sfaloc.paths import BUILD, ROOT, check_profile, profiles, shown
    from sfaloc.artefact.runbook import profile_parameters

    profile = check_profile(namespace["profile"])
    expected = profile_parameters(notebook, profile)
    params = {k: namespace[k] for k in expected if k in namespace}
    differs = sorted(k for k in params if k != "out" and params[k] != expected[k])
    canonical = figures_dir(profile)
    out = str(params.get("out") or "")
    if out:
        folder = Path(out) if Path(out).is_absolute() else ROOT / out
        if not differs and folder.resolve() == canonical.resolve():
            pass  # the profile's own run, named explicitly
        elif folder.resolve() in {figures_dir(p).resolve() for p in profiles()}:
            raise ValueError(f"out={out!r} is the figures folder of a profile, which only that profile's own "
                             "parameters may write (make keeps it up to date); choose another folder, e.g. "
                             f"build/adhoc/{notebook}")
    elif differs:
        folder = BUILD / "adhoc" / profile / notebook
    else:
        folder = canonical
    folder.mkdir(parents=True, exist_ok=True)
    if differs:
        print(f"ad-hoc run: {', '.join(differs)} differ from params/{profile}.yaml, so this run's figures and "
              f"tables go to {shown(folder)}/ (the profile's {shown(canonical)}/ is left untouched)")

    def info(d):
        return {"name": d.name, "checksum": dataset_checksum(d), "spec": d.spec.to_dict()}

    if dataset is None:
        ds_info = None
    elif isinstance(dataset, (list, tuple)):  # a notebook working on several datasets
        ds_info = [info(d) for d in dataset]
    else:
        ds_info = info(dataset)
    read = {shown(p): atomic.sha256(p)
            for p in reads if Path(p).exists()}
    _CONTEXT.clear()
    _CONTEXT.update(notebook=notebook, parameters=params, adhoc=bool(differs), dataset=ds_info, reads=read,
                    packages=atomic.package_versions(), machine=machine(), source=git_revision(), files=[], _out=folder, _profile=profile)
    _record([], profile)
    return folder


def machine() -> dict:
    """The machine and numeric configuration a result was computed with: CPU, BLAS libraries
    with their kernel family and threads, numpy/scipy and numpy's SIMD (:func:`sfaloc.numerics.describe`),
    and the CPU kernel Cycles renders with (``cycles``)."""
    from sfaloc.numerics import describe
    from sfaloc.world.render import cycles_capabilities

    return {**describe(), "cycles": cycles_capabilities()}


def provenance_sentence(record: dict, code: str = "{}") -> str:
    """Which run a figures folder comes from, in one sentence (``record``: :func:`sfaloc.artefact.tables.provenance_record`):
    its commit, if every notebook ran at the same one, and its CPU. ``code`` formats the commit
    (``"`{}`"`` for Markdown)."""
    src, machine = record.get("source") or {}, record.get("machine") or {}
    cpu = f" on {machine['cpu']}" if machine.get("cpu") else ""
    if not src.get("commit"):
        return f"From notebooks run at more than one commit{cpu}."
    dirty = " (uncommitted changes)" if src.get("dirty") else ""
    return f"From the run of commit {code.format(src['commit'][:10])}{dirty}{cpu}."


def _folder(profile: str) -> Path:
    """Where files of ``profile`` go now: the context's folder when one is set for it."""
    if _CONTEXT and _CONTEXT.get("_profile") == profile:
        return _CONTEXT["_out"]
    return figures_dir(profile)


def _record(paths: list[Path], profile: str) -> None:
    if not _CONTEXT:
        return
    for p in paths:
        if p.name not in _CONTEXT["files"]:
            _CONTEXT["files"].append(p.name)
    _CONTEXT["files"].sort()
    public = {k: v for k, v in _CONTEXT.items() if not k.startswith("_")}
    atomic.write_json(_folder(profile) / f"provenance-{_CONTEXT['notebook']}.json", public)


def _has_text_ticks(axis) -> bool:
    """Whether an axis is labelled by its ticks (names of categories, dates), not by numbers."""
    texts = [t.get_text().replace("\u2212", "-") for t in axis.get_ticklabels() if t.get_text()]
    return any(not _is_number(t) for t in texts)


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def figure_problems(fig: "plt.Figure") -> list[str]:
    """What a reader would miss in ``fig``: a title (the figure's or its panels'), the axis labels
    of every panel that plots data, and a key where a panel draws several named lines.

    A panel that shows a picture (``imshow``: a panorama, a top view) needs no axis labels, nor
    does an axis without a scale (no tick labels: a diagram); an axis labelled by its ticks' names
    (methods, dates) or shared with a labelled panel's counts as labelled; a key anywhere in the
    figure serves every panel whose named lines it lists; a colour bar needs a label. Returns one
    text per problem (empty: none)."""
    out = []
    titled = fig._suptitle is not None and fig._suptitle.get_text()
    titled = titled or any(a.get_title(loc) for a in fig.axes for loc in ("left", "center", "right"))
    if not titled:
        out.append("no title")
    keyed = {t.get_text() for leg in list(fig.legends) + [a.get_legend() for a in fig.axes] if leg is not None
             for t in leg.get_texts()}
    for i, ax in enumerate(fig.axes):
        if not ax.get_visible() or not ax.axison:
            continue
        name = f"panel {i}" + (f" ({ax.get_title()})" if ax.get_title() else "")
        if hasattr(ax, "_colorbar"):
            if not (ax.get_ylabel() or ax.get_xlabel()):
                out.append(f"{name}: a colour bar without a label")
            continue
        if ax.images or not (ax.lines or ax.collections or ax.patches):
            continue  # a picture, or an empty panel
        for which, axis, shared in (("x", ax.xaxis, ax.get_shared_x_axes()), ("y", ax.yaxis, ax.get_shared_y_axes())):
            labels = [getattr(o, f"get_{which}label")() for o in shared.get_siblings(ax)]  # ax's own among them
            if any(labels) or _has_text_ticks(axis):
                continue
            if not len(axis.get_ticklocs()) or not any(t.get_visible() and t.get_text() for t in axis.get_ticklabels()):
                continue  # no scale on it (a diagram, or a small multiple whose scale a neighbour gives)
            out.append(f"{name}: no {which} label")
        named = {str(a.get_label()) for a in list(ax.lines) + list(ax.collections)
                 if not str(a.get_label()).startswith("_")}
        if len(named) > 1 and not named <= keyed:
            out.append(f"{name}: {len(named)} named lines and no key")
    return out


def save_figure(fig: "plt.Figure", name: str, profile: str) -> list[Path]:
    """Save ``fig`` as ``<name>.png`` and ``<name>.pdf`` in the profile's figures folder.

    ``name`` should say what the figure shows and start with the notebook number, e.g.
    ``fig-06-error-vs-conditions``. Files are written atomically. Returns both paths. In a
    notebook the saved PNG is what the cell shows (:func:`_show_saved`). What a
    reader would miss in it (:func:`figure_problems`) is kept in the notebook's provenance file
    (``figure_problems``: empty when nothing), which the reader checks read (``tests/executed``).
    """
    os.environ.setdefault("SOURCE_DATE_EPOCH", "1572825600")
    out = _folder(profile)
    paths = []
    for ext, meta in (("png", _PNG_META), ("pdf", _PDF_META)):
        path = out / f"{name}.{ext}"
        with atomic.atomic_path(path) as tmp:
            fig.savefig(tmp, metadata=meta, bbox_inches="tight")
        paths.append(path)
    if _CONTEXT:
        kept = _CONTEXT.setdefault("figure_problems", {})
        kept.pop(name, None)
        problems = figure_problems(fig)
        if problems:
            kept[name] = problems
    _record(paths, profile)
    _show_saved(fig, paths[0])
    return paths


def _show_saved(fig: "plt.Figure", png: Path) -> None:
    """In a notebook (matplotlib's inline backend), show the PNG just saved under the cell, at the
    size the inline backend gives a figure, and close ``fig``.

    The inline backend would otherwise draw the figure once more at the end of the cell (with its
    own pass for the tight box), a third of what saving it costs; and the reader sees the file
    that ``figures/`` holds, at ``savefig.dpi`` rather than ``figure.dpi``. Elsewhere (scripts,
    tests, another backend) nothing is shown and ``fig`` stays open."""
    import matplotlib

    if "inline" not in matplotlib.get_backend():
        return
    from IPython.display import Image, display

    data = png.read_bytes()
    width_px = int.from_bytes(data[16:20], "big")  # the PNG header (IHDR): width, then height
    saved_dpi = plt.rcParams["savefig.dpi"]
    scale = 1.0 if saved_dpi == "figure" else fig.dpi / float(saved_dpi)
    display(Image(data=data, format="png", width=max(1, round(width_px * scale))))
    plt.close(fig)


def save_json(obj: dict, name: str, profile: str) -> Path:
    """Save a machine-readable result ``<name>.json`` (key-sorted) in the figures folder."""
    path = atomic.write_json(_folder(profile) / f"{name}.json", obj)
    _record([path], profile)
    return path


def save_table(rows: Sequence[dict], name: str, profile: str, floatfmt: str = "{:.3f}", show: bool = True) -> list[Path]:
    """Save a list of row dicts as ``<name>.csv`` and ``<name>.md`` (a Markdown table).

    Columns are taken from the first row in order. Floats are formatted with ``floatfmt``
    in both files so that the two agree. A NaN float means "not measured" (e.g. a method run
    only at some n): an empty CSV field and a dash in Markdown. ``show``: in a notebook, also
    display the table (rendered Markdown) under the cell. Returns both paths.
    """
    if not rows:
        raise ValueError(f"table {name!r} has no rows")
    cols = list(rows[0])

    def fmt(v, missing):
        if isinstance(v, float):
            return missing if math.isnan(v) else floatfmt.format(v)
        return str(v)

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")  # quotes a field holding a comma or quote
    writer.writerow(cols)
    writer.writerows([fmt(r[c], "") for c in cols] for r in rows)

    md = markdown_table(cols, [[fmt(r[c], "—") for c in cols] for r in rows])
    out = _folder(profile)
    paths = [atomic.write_text(out / f"{name}.csv", buf.getvalue()), atomic.write_text(out / f"{name}.md", md)]
    _record(paths, profile)
    if show:
        show_markdown(split_wide(md))
    return paths


#: A table wider than this many columns is shown in parts (the file keeps it whole).
WIDE_COLUMNS = 10


def split_wide(md: str, max_columns: int = WIDE_COLUMNS) -> str:
    """``md`` (a Markdown table, as :func:`save_table` writes it) for reading: a table of more
    than ``max_columns`` columns becomes several, each with the key columns first (the fewest
    leading columns whose values tell the rows apart, at most 3) and the next ``max_columns - key``
    of the others (an even number of them when the others are, so that a mean and its interval stay
    side by side), each part saying which columns it shows. Anything else is returned as it is."""
    tables = parse_tables(md)
    if len(tables) != 1 or len(tables[0].header) <= max_columns \
            or any(len(r) != len(tables[0].header) for r in tables[0].rows):
        return md
    header, body = tables[0].header, tables[0].rows
    width = len(header)
    key = next((k for k in (1, 2, 3) if len({tuple(r[:k]) for r in body}) == len(body)), 1)
    step = max(1, max_columns - key)
    if (width - key) % 2 == 0 and step > 1:
        step -= step % 2  # columns that come in pairs (a mean and its interval) stay together
    parts = []
    for start in range(key, width, step):
        cols = list(range(key)) + list(range(start, min(start + step, width)))
        head = "*Columns " + f"{start + 1}-{min(start + step, width)} of {width}" + (
            f" (with the first {key})*" if key > 1 else " (with the first)*")
        parts.append(head + "\n\n" + markdown_table([header[c] for c in cols], [[r[c] for c in cols] for r in body]))
    return "\n\n".join(p.rstrip("\n") for p in parts) + "\n"


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """The Markdown table of ``header`` and ``rows`` of cell strings, as :func:`save_table` writes
    one (a ``|`` inside a cell escaped)."""
    def line(cells):
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(header), "|" + "---|" * len(header)] + [line(r) for r in rows]) + "\n"


def show_markdown(text: str) -> None:
    """Display ``text`` as rendered Markdown when running in a notebook kernel; print it elsewhere."""
    try:
        from IPython import get_ipython

        kernel = getattr(get_ipython(), "kernel", None)
    except ImportError:
        kernel = None
    if kernel is None:
        print(text)
        return
    from IPython.display import Markdown, display

    display(Markdown(text))


# --- the notebooks' figures -------------------------------------------------------------------
# One function per kind of figure: it takes data the notebook has computed (arrays, dicts, the
# package's dataclasses), draws, and returns the Figure. Nothing is read, written or computed
# beyond what drawing needs; the notebook saves the figure with save_figure(fig, "fig-NN-...").
# Figures are created through pyplot and left open, so that a notebook cell shows them.


def dataset_overview(top: np.ndarray, extent: Sequence[float], route: np.ndarray, frame: int, omni: np.ndarray,
                     panoramas: Sequence[np.ndarray], conditions: Sequence[int]) -> "plt.Figure":
    """The dataset at a glance (the paper's Fig. 2 analogue, notebook 01).

    ``top``: (H, W, 3) uint8 top view of the scene; ``extent``: its (xmin, xmax, ymin, ymax) in
    metres. ``route``: (P, 2) positions of the route [m] (a closed loop). ``frame``: the route
    index marked by the red dot. ``omni``: (R, R, 3) uint8 omnidirectional view at ``frame``.
    ``panoramas``: (60, 600, 3) uint8 RGB panoramas of ``frame``, one per condition (the first is
    also shown large); ``conditions``: the recording index of each, for the row labels.
    """
    fig = plt.figure(figsize=(10, 7.5))
    gs = fig.add_gridspec(3, 2, width_ratios=[1, 1.6])
    ax = fig.add_subplot(gs[0:2, 0])
    ax.imshow(top, extent=extent, origin="upper")
    ax.plot(*np.vstack([route, route[:1]]).T, "-", color="yellow", lw=1.5)
    ax.plot(*route[frame], "o", color="red")
    ax.set(xlim=(-10, 10), ylim=(-10, 10), xlabel="x [m]", ylabel="y [m]", title="(a) route over the scene (top view)")
    ax = fig.add_subplot(gs[2, 0])
    ax.imshow(omni)
    ax.set(title="(b) omnidirectional view at the red dot"); ax.axis("off")
    ax = fig.add_subplot(gs[0, 1])
    ax.imshow(panoramas[0], aspect="auto")
    ax.set(title="(c) its 600 x 60 panorama (column 0 = heading)"); ax.axis("off")
    sub = gs[1:, 1].subgridspec(len(panoramas), 1)
    for k, (pano, cond) in enumerate(zip(panoramas, conditions)):
        ax = fig.add_subplot(sub[k])
        ax.imshow(pano, aspect="auto")
        ax.set_ylabel(f"cond. {cond}", rotation=0, ha="right", va="center"); ax.set_xticks([]); ax.set_yticks([])
        if k == 0:
            ax.set_title("(d) the same place under different conditions")
    fig.tight_layout()
    return fig


def distance_histograms(neighbours: np.ndarray, other_condition: np.ndarray, spacing: float) -> "plt.Figure":
    """Histograms of two kinds of feature distance (notebook 01): ``neighbours`` (M,) between
    neighbouring poses of one condition, ``other_condition`` (K,) between the same pose under two
    conditions (both unitless feature distances); ``spacing``: the distance of neighbouring poses
    [m], for the legend."""
    fig, ax = plt.subplots(figsize=(5, 3))
    bins = np.linspace(0, max(neighbours.max(), other_condition.max()), 40)
    ax.hist(neighbours, bins, alpha=0.6, label=f"neighbouring poses ({spacing:.2f} m)")
    ax.hist(other_condition, bins, alpha=0.6, label="same pose, other condition")
    ax.set(xlabel="Fourier feature distance", ylabel="pairs",
           title="Neighbouring places under one condition vs one place under two"); ax.legend()
    return fig


def toy_signal(t: np.ndarray, x: np.ndarray) -> "plt.Figure":
    """The two-dimensional toy input of notebook 02: ``t`` (T,) time, ``x`` (T, 2) the signal;
    each component over time, and the trajectory in input space."""
    fig, ax = plt.subplots(1, 3, figsize=(10, 2.4))
    ax[0].plot(t, x[:, 0], lw=0.7); ax[0].set(title="$x_1$ over time", xlabel="t", ylabel="$x_1$")
    ax[1].plot(t, x[:, 1], lw=0.7); ax[1].set(title="$x_2$ over time", xlabel="t", ylabel="$x_2$")
    ax[2].plot(x[:, 1], x[:, 0], lw=0.5); ax[2].set(title="trajectory in input space", xlabel="$x_2$", ylabel="$x_1$")
    fig.tight_layout()
    return fig


def linear_vs_quadratic_sfa(t: np.ndarray, y_linear: np.ndarray, y_quadratic: np.ndarray,
                            delta_linear: float, delta_quadratic: float) -> "plt.Figure":
    """The slowest output of linear and of quadratic SFA on the toy signal (notebook 02), each with
    the hidden slow source sqrt(2) sin t (sign matched to the output). ``t`` (T,) time; ``y_*``
    (T,) the slowest output (unit variance); ``delta_*`` its Delta value."""
    fig, ax = plt.subplots(1, 2, figsize=(9, 2.6), sharey=True)
    ax[0].plot(t, y_linear, lw=0.7); ax[0].set_title(f"linear SFA, slowest output ($\\Delta$={delta_linear:.2g})")
    ax[1].plot(t, y_quadratic, lw=0.7); ax[1].set_title(f"quadratic SFA, slowest output ($\\Delta$={delta_quadratic:.2g})")
    for a, y in zip(ax, (y_linear, y_quadratic)):
        sign = np.sign(np.corrcoef(y, np.sin(t))[0, 1])
        a.plot(t, sign * np.sqrt(2) * np.sin(t), "k--", lw=0.8, label=r"$\sqrt{2}\,\sin t$")
        a.set_xlabel("t")
    ax[0].set_ylabel("output (unit variance)")
    ax[1].legend(loc="upper right")
    fig.tight_layout()
    return fig


def hierarchy_diagram(cfg) -> "plt.Figure":
    """The hierarchical network of a :class:`sfaloc.sfa.hierarchy.HierarchyConfig` (notebook 02): the
    input panorama with the layer-1 receptive fields (a few highlighted, one wrapping around the
    360-degree edge), then one panel per layer with its grid of nodes and, in red, two
    neighbouring receptive fields of the next layer. Sizes in pixels and nodes."""
    grids = cfg.grids()
    fig, axes = plt.subplots(len(grids) + 1, 1, figsize=(10, 7),
                             gridspec_kw={"height_ratios": [3] + [1.3] * len(grids)})
    H, W = cfg.image_shape
    ax = axes[0]
    ax.set_xlim(0, W); ax.set_ylim(H, 0); ax.set_aspect("equal")
    ax.set(xlabel="azimuth [px]", ylabel="elevation [px]")
    ax.set_title(f"input panorama {W} x {H} px with layer-1 fields {cfg.fields[0][1]}x{cfg.fields[0][0]} px, "
                 f"stride {cfg.strides[0][1]}x{cfg.strides[0][0]} ({grids[0][1]} x {grids[0][0]} nodes)")
    (fh, fw), (sh, sw) = cfg.fields[0], cfg.strides[0]
    for i in range(grids[0][0]):
        for j in range(grids[0][1]):
            hl = (i == 2 and j in (4, 5)) or (i == 3 and j == 4) or (j == grids[0][1] - 1 and i == 0)
            ax.add_patch(plt.Rectangle((j * sw, i * sh), fw, fh, fill=False, lw=1.6 if hl else 0.2,
                                       ec="C3" if hl else "0.6"))
            if j == grids[0][1] - 1 and i == 0:  # the wrapped field: its right part continues at x=0
                ax.add_patch(plt.Rectangle((0, i * sh), fw - sw, fh, fill=False, lw=1.6, ec="C3", ls="--"))
    for li, g in enumerate(grids):
        ax = axes[li + 1]
        nr, nc = g
        ax.set_xlim(-0.5, nc - 0.5); ax.set_ylim(nr - 0.5, -0.5)
        ax.scatter(*np.meshgrid(np.arange(nc), np.arange(nr)), s=8, c="C0")
        ax.set_xticks([]); ax.set_yticks([])
        last = li + 1 == len(grids)
        nxt = (f" -> {cfg.output_dim} slowest outputs" if last else
               f"; layer {li + 2} fields {cfg.fields[li + 1][1]}x{cfg.fields[li + 1][0]}, "
               f"stride {cfg.strides[li + 1][1]}x{cfg.strides[li + 1][0]}")
        ax.set_title(f"layer {li + 1}: {nc} x {nr} nodes x {cfg.output_dim if last else cfg.node_dim} outputs{nxt}",
                     fontsize=8)
        if not last:
            (fh2, fw2), (sh2, sw2) = cfg.fields[li + 1], cfg.strides[li + 1]
            for j0 in (0, sw2):
                ax.add_patch(plt.Rectangle((j0 - 0.4, -0.4), fw2 - 0.2, fh2 - 0.2, fill=False, ec="C3", lw=1.2))
    fig.tight_layout()
    return fig


def training_sequence(images: Sequence[np.ndarray], positions: Sequence[int], conditions: Sequence[int],
                      title: str = "position-reordered training sequence (paper Fig. 1): all conditions at a "
                                   "place, then the next place") -> "plt.Figure":
    """The first elements of a training sequence, one panorama per row (notebook 03, the paper's
    Fig. 1 analogue). ``images``: (k,) of (60, 600, 3) uint8 RGB panoramas in sequence order;
    ``positions``: (k,) the reference position index of each; ``conditions``: (k,) its recording."""
    k = len(images)
    fig, axes = plt.subplots(k, 1, figsize=(7, 0.55 * k + 0.6), squeeze=False)
    axes = axes[:, 0]
    for i, (img, pos, cond) in enumerate(zip(images, positions, conditions)):
        axes[i].imshow(img, aspect="auto")
        axes[i].set_xticks([]); axes[i].set_yticks([])
        axes[i].set_ylabel(f"t={i}: pos {pos}, cond {cond}", rotation=0, ha="right", va="center", fontsize=7)
    axes[0].set_title(title, fontsize=8)
    return fig


def orderings(labels: Mapping[str, object]) -> "plt.Figure":
    """Where each image sits in each ordering of the training sequence (notebook 03): one panel per
    ordering, position index (left axis) and condition (right axis) against the sequence element,
    dashed lines at the seams between chunks. ``labels``: ordering name -> its
    :class:`sfaloc.localization.reorder.SequenceLabels` (``position``, ``recording``, ``chunk``: (L,) ints)."""
    fig, axes = plt.subplots(1, len(labels), figsize=(11, 3), sharey=False, squeeze=False)
    for ax, (o, lab) in zip(axes[0], labels.items()):
        t = np.arange(len(lab.position))
        ax.plot(t, lab.position, ",", color="C0")
        ax2 = ax.twinx()
        ax2.plot(t, lab.recording, ".", ms=1, color="C3")
        for s in np.flatnonzero(np.diff(lab.chunk)) + 0.5:
            ax.axvline(s, color="k", lw=0.6, ls="--")
        ax.set(title=o, xlabel="sequence element (time)")
        ax.set_ylabel("position index", color="C0"); ax2.set_ylabel("condition", color="C3")
    fig.suptitle("Where each image sits in the three orderings (dashed: seams, no derivative across)", fontsize=9)
    fig.tight_layout()
    return fig


def learned_slowness(learned: Mapping[str, tuple]) -> "plt.Figure":
    """What SFA learns from each ordering (notebook 03): per output j, its Delta on the training
    sequence (log scale, with the white-noise value 2) and the fractions of its variance explained
    by position and by condition. ``learned``: ordering name -> (delta (k,), position fraction
    (k,), condition fraction (k,)), fractions in [0, 1]."""
    fig, axes = plt.subplots(1, 3, figsize=(11, 3))
    for o, (delta, pv, cv) in learned.items():
        j = np.arange(1, len(delta) + 1)
        axes[0].plot(j, delta, "o-", label=o)
        axes[1].plot(j, pv, "o-", label=o)
        axes[2].plot(j, cv, "o-", label=o)
    axes[0].axhline(2, color="k", ls="--", lw=0.8, label="white noise (Delta = 2)")
    axes[0].set(yscale="log", xlabel="output j", ylabel="Delta on the training sequence", title="slowness")
    axes[1].set(xlabel="output j", ylabel="variance fraction", ylim=(0, 1), title="explained by position")
    axes[2].set(xlabel="output j", ylabel="variance fraction", ylim=(0, 1), title="explained by condition")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def fourier_features_figure(panoramas: Sequence[np.ndarray], small: Sequence[np.ndarray],
                            spectra: Sequence[np.ndarray], frames: Sequence[int]) -> "plt.Figure":
    """How the Fourier features are made (notebook 04), one row per pose: the (60, 600) grey
    panorama, its (30, 300) area-averaged copy, and its (30, 15) row-wise |FFT| magnitudes 0..14
    (shown as log(1 + |FFT|)). ``frames``: the route index of each pose, for the row labels."""
    fig, axes = plt.subplots(len(panoramas), 3, figsize=(11, 3.6), gridspec_kw={"width_ratios": [3, 3, 1.2]},
                             squeeze=False)
    for i, (f, pano, sm, spec) in enumerate(zip(frames, panoramas, small, spectra)):
        axes[i, 0].imshow(pano, cmap="gray", aspect="auto"); axes[i, 0].set_ylabel(f"pose {f}")
        axes[i, 1].imshow(sm, cmap="gray", aspect="auto")
        axes[i, 2].imshow(np.log1p(spec), aspect="auto", cmap="magma")
        for a in axes[i]:
            a.set_xticks([]); a.set_yticks([])
    axes[0, 0].set_title("600 x 60 grey panorama"); axes[0, 1].set_title("300 x 30 (area average)")
    axes[0, 2].set_title("|FFT| per row, 0..14")
    fig.tight_layout()
    return fig


def heading_invariance(distance_m: np.ndarray, place_distance: np.ndarray, heading_distance: np.ndarray) -> "plt.Figure":
    """Feature distance to one place (notebook 04): ``place_distance`` (P,) of each route image
    against its distance ``distance_m`` (P,) from the place [m], and ``heading_distance`` (H,) of
    views at the place itself under other headings (drawn at 0 m)."""
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    ax.plot(distance_m, place_distance, ".", ms=4, label="route images vs the place (route heading)")
    ax.plot(np.zeros(len(heading_distance)), heading_distance, "r_", ms=14, mew=2, label="same place, other headings")
    ax.set(xlabel="distance from the place [m]", ylabel="Fourier feature distance", xlim=(-0.3, None),
           title="One place at other headings, against other places")
    ax.legend(fontsize=7)
    return fig


def firing_maps(xy: np.ndarray, outputs, n_outputs: int = 8, ncols: int | None = None, deltas=None,
                row_labels: Sequence[str] | None = None, vlim: float | None = None, colorbar_label: str = "",
                marker_size: float = 16, figsize: tuple | None = None, title: str = "") -> "plt.Figure":
    """Spatial firing maps (notebooks 04, 05): each panel colours the route by one slow output.

    ``xy``: (N, 2) positions of the test images [m]. ``outputs``: (N, k) outputs of one model, or
    a list of such arrays, one per model; the first ``n_outputs`` outputs of each are drawn, in
    rows of ``ncols`` panels (default: one row per model). The first model's panels are titled
    s1, s2, ..., with ``deltas`` ((k,) its Delta values) in the titles when given; ``row_labels``:
    one label per model, left of its first panel.

    Colour scale: ``vlim=None`` gives every panel its own (the output's range); a number gives all
    panels the same -vlim..vlim (SFA outputs have unit variance in training, e.g. 2.5) and adds
    one colour bar labelled ``colorbar_label``. ``figsize`` defaults to 1.75 x 2.1 inches a panel
    (1.75 x 1.6 with the colour bar, whose constrained layout packs the square panels' rows).
    """
    models = [outputs] if isinstance(outputs, np.ndarray) and outputs.ndim == 2 else list(outputs)
    ncols = ncols or n_outputs
    per_model = -(-n_outputs // ncols)
    nrows = len(models) * per_model
    if figsize is None:
        figsize = (1.75 * ncols, (2.1 if vlim is None else 1.6) * nrows + 0.6)
    # with one colour bar the constrained layout makes room for it beside the panels (tight_layout
    # would not) and keeps the rows of square panels together, not a panel's height apart
    fig, axes = plt.subplots(nrows, ncols, figsize=figsize, squeeze=False,
                             layout=None if vlim is None else "constrained")
    scale = {} if vlim is None else {"vmin": -vlim, "vmax": vlim}
    for i, out in enumerate(models):
        for j in range(n_outputs):
            ax = axes[i * per_model + j // ncols, j % ncols]
            sc = ax.scatter(*xy.T, c=out[:, j], cmap="RdBu_r", s=marker_size, **scale)
            ax.set(aspect="equal", xticks=[], yticks=[])
            if i == 0:
                ax.set_title(f"s{j + 1}" if deltas is None else f"s{j + 1}  (Delta {deltas[j]:.3f})")
        for j in range(n_outputs, per_model * ncols):  # panels left over in the model's last row
            axes[i * per_model + j // ncols, j % ncols].axis("off")
        if row_labels is not None:
            axes[i * per_model, 0].set_ylabel(row_labels[i])
    if title:
        fig.suptitle(title, fontsize=9)
    if vlim is None:
        fig.tight_layout()
    else:
        fig.colorbar(sc, ax=axes.ravel().tolist(), label=colorbar_label, shrink=0.8)
    return fig


def position_vs_orientation(fractions: Mapping[int, tuple]) -> "plt.Figure":
    """Variance of each slow output explained by position and by orientation, stacked, one bar per
    network side by side (notebook 05). ``fractions``: number of simulated rotations ->
    (position fraction (k,), orientation fraction (k,)), fractions in [0, 1]."""
    fig, ax = plt.subplots(figsize=(6, 3))
    w = 0.76 / len(fractions)  # the networks' bars share 0.76 of each output's slot, centred on it
    for k, (rot, (pv, ov)) in enumerate(fractions.items()):
        j = np.arange(1, len(pv) + 1) + (k - (len(fractions) - 1) / 2) * w
        ax.bar(j, pv, w, label=f"position, rotations {rot}", color=f"C{2 * k}")
        ax.bar(j, ov, w, bottom=pv, label=f"orientation, rotations {rot}", color=f"C{2 * k + 1}")
    ax.set(xlabel="output j", ylabel="variance fraction", ylim=(0, 1.05),
           title="Variance of each output explained by position and by orientation")
    ax.legend(fontsize=7)
    return fig


#: The paper's rows (its models and their controls); every other row is ours or a baseline.
PAPER_ROWS = ("fourier-position", "fourier-concatenated", "fourier-shuffled", "hierarchical-position",
              "hierarchical-concatenated")


def paper_and_ours(methods: Sequence[str]) -> list[tuple[str, list[str]]]:
    """Two panels for :func:`error_vs_conditions`: the paper's models and controls
    (:data:`PAPER_ROWS`), then ours and the baselines with the paper's fast model repeated as the
    reference line (a panel with nothing in it is left out)."""
    paper = [m for m in methods if m in PAPER_ROWS]
    ours = [m for m in methods if m not in PAPER_ROWS]
    if ours and "fourier-position" in methods:
        ours = ["fourier-position"] + ours
    return [(t, ms) for t, ms in (("the paper's models and controls", paper), ("ours and the baselines", ours)) if ms]


def error_vs_conditions(errors: Mapping[str, Mapping[int, np.ndarray]], chance, spread: str = "band",
                        title: str = "", label_suffix: str = "",
                        panels: Sequence[tuple[str, Sequence[str]]] | None = None) -> "plt.Figure":
    """Mean localization error against the number of training conditions, one line per method
    (notebooks 06, 08, 09; colours and markers from :func:`method_style`).

    ``errors``: method -> {n: (r,) mean test errors [m] of its r runs at n (condition orders, or
    worlds)}; a method may lack some n. ``spread``: ``"band"`` shades min..max over the runs,
    ``"ci"`` the 95 % Student-t interval of the mean (:func:`sfaloc.localization.analysis.t_interval`),
    ``"lines"`` draws each run as a thin line (the r runs must be in the same order at every n).
    ``chance``: the chance level [m], or one per world: the dashed line is at their mean. The y
    axis is clipped at 1.6 x the (largest) chance level: a model worse than that is off the top.
    ``panels``: ``[(panel title, [methods])]`` side by side with one y axis (e.g.
    :func:`paper_and_ours`), so that fewer lines and bands share a panel; ``None``: one panel of
    every method. Each panel's key (labels: method + ``label_suffix``) lies inside it.
    """
    from sfaloc.localization.analysis import t_interval

    if spread not in ("band", "ci", "lines"):
        raise ValueError(f"spread must be 'band', 'ci' or 'lines', got {spread!r}")
    levels = np.atleast_1d(np.asarray(chance, dtype=float))
    ns = sorted({n for per_n in errors.values() for n in per_n})
    groups = [("", list(errors))] if panels is None else [(t, [m for m in ms if m in errors]) for t, ms in panels]
    fig, axes = plt.subplots(1, len(groups), figsize=(6.5 if len(groups) == 1 else 5.6 * len(groups), 4),
                             sharey=True, squeeze=False)
    for ax, (panel_title, methods) in zip(axes[0], groups):
        for m in methods:
            per_n = errors[m]
            col, st = method_style(m)
            have = [n for n in ns if n in per_n]
            runs = [np.asarray(per_n[n], dtype=float) for n in have]
            mean = [float(v.mean()) for v in runs]
            if spread == "lines":
                for k in range(len(runs[0])):
                    ax.plot(have, [v[k] for v in runs], "-", color=col, lw=0.7, alpha=0.5)
            ax.plot(have, mean, st, color=col, label=m + label_suffix)
            if spread == "band":
                ax.fill_between(have, [v.min() for v in runs], [v.max() for v in runs], color=col, alpha=0.15)
            elif spread == "ci":
                iv = [t_interval(v) if v.size > 1 else (v.mean(), v.mean(), v.mean()) for v in runs]
                ax.fill_between(have, [lo for _, lo, _ in iv], [hi for _, _, hi in iv], color=col, alpha=0.15)
        ax.axhline(levels.mean(), color="k", lw=0.8, ls="--", label="chance (centroid)")
        ax.set(xlabel="training conditions n (test on condition n+1)", xticks=ns, ylim=(0, 1.6 * levels.max()),
               title=panel_title or title)
        if panels is None:
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        else:
            ax.legend(fontsize=7, loc="upper right", framealpha=0.9)
    axes[0][0].set_ylabel("mean localization error [m]")
    if panels is not None and title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def comparison_intervals(rows: Sequence[Mapping], title: str = "") -> "plt.Figure":
    """Paired differences with their intervals, one row per comparison (notebooks 06 and 09).

    ``rows``: :func:`sfaloc.localization.analysis.paired_comparison` rows (``a``, ``b``, ``diff_m``,
    ``ci_low_m``, ``ci_high_m``, ``margin_m``, ``splits``, ``better``). Each is drawn as its mean
    difference a - b [m] with the interval as a bar: left of zero ``a`` errs less. The shaded band
    is the equivalence margin; the colour says the word: blue ``a`` better, red ``b`` better, green
    equivalent, grey not distinguishable. The x axis is linear inside +-0.1 m and logarithmic
    beyond, so that a 2 cm difference and a 2 m one both show.
    """
    from sfaloc.localization.analysis import better_side, is_equivalent

    rows = list(rows)
    if not rows:
        raise ValueError("no comparisons to draw")
    fig, ax = plt.subplots(figsize=(9, 0.36 * len(rows) + 1.3))
    margin = max(float(r["margin_m"]) for r in rows)
    ax.axvspan(-margin, margin, color="0.9", zorder=0)
    ax.axvline(0, color="k", lw=0.8)
    for i, r in enumerate(rows):
        side = better_side(r)
        colour = {"a": "C0", "b": "C3"}.get(side, "C2" if is_equivalent(r) else "0.5")
        lo, hi = r["ci_low_m"], r["ci_high_m"]
        if np.isfinite(lo) and np.isfinite(hi):
            ax.plot([lo, hi], [i, i], "-", color=colour, lw=2)
        ax.plot(r["diff_m"], i, "o", color=colour)
    ax.set_yticks(range(len(rows)), [f"{r['a']}  -  {r['b']}  ({r['splits']})" for r in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("symlog", linthresh=0.1, linscale=2.0)
    ax.set(xlabel=f"a - b [m], mean over splits with its 95 % interval (left of 0: a errs less; "
                  f"grey: margin +-{margin:g} m)", title=title)
    ax.tick_params(axis="x", labelsize=8)
    fig.tight_layout()
    return fig


def predicted_vs_true(results: Mapping[tuple, object], methods: Sequence[str], ns: Sequence[int],
                      repeat: int = 0) -> "plt.Figure":
    """Predicted against true positions on the test condition, one row per method and one column
    per number of training conditions (notebook 06): the true route in grey, the predictions as
    dots, and red segments from true to predicted position for about 40 images.

    ``results``: (method, repeat, n) -> :class:`sfaloc.localization.experiment.RunResult` (``true``, ``pred``:
    (N, 2) positions [m]), as :func:`sfaloc.localization.experiment.run_incremental` returns them.
    """
    fig, axes = plt.subplots(len(methods), len(ns), figsize=(3.5 * len(ns), 3.4 * len(methods)), squeeze=False)
    for i, m in enumerate(methods):
        for j, n in enumerate(ns):
            res = results[(m, repeat, n)]
            ax = axes[i, j]
            ax.plot(*np.vstack([res.true, res.true[:1]]).T, "-", color="0.6", lw=1, label="true route")
            ax.plot(res.pred[:, 0], res.pred[:, 1], ".", ms=3, color=method_style(m)[0], label="predicted")
            every = max(1, len(res.true) // 40)
            for a, b in zip(res.true[::every], res.pred[::every]):
                ax.plot([a[0], b[0]], [a[1], b[1]], "-", color="r", lw=0.4)
            ax.set(aspect="equal", xlim=(-9, 9), ylim=(-9, 9), title=f"{m}, n={n}: mean {res.mean:.2f} m",
                   xlabel="x [m]", ylabel="y [m]")
            if i == 0 and j == 0:
                ax.plot([], [], "-", color="r", lw=0.4, label=f"error (one image in {every})" if every > 1 else "error")
                ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def error_maps(results: Mapping[tuple, object], methods: Sequence[str], n: int, repeat: int = 0) -> "plt.Figure":
    """Localization error over the route, one panel per method (notebook 06): each test image's
    true position coloured by its error [m], one colour scale 0..largest error for all panels.
    ``results``: (method, repeat, n) -> :class:`sfaloc.localization.experiment.RunResult` (``true`` (N, 2) [m],
    ``errors`` (N,) [m])."""
    # One y axis for the row (the panels are the same place): its label and ticks on the first
    # panel only, so that none stands in the gap against the panel before it.
    fig, axes = plt.subplots(1, len(methods), figsize=(4.2 * len(methods), 3.6), squeeze=False, sharey=True)
    vmax = max(results[(m, repeat, n)].errors.max() for m in methods)
    for ax, m in zip(axes[0], methods):
        res = results[(m, repeat, n)]
        sc = ax.scatter(res.true[:, 0], res.true[:, 1], c=res.errors, s=14, cmap="viridis", vmin=0, vmax=vmax)
        ax.set(aspect="equal", xlim=(-8, 8), ylim=(-8, 8), title=f"{m}, n={n}", xlabel="x [m]")
    axes[0][0].set_ylabel("y [m]")
    fig.colorbar(sc, ax=axes[0].tolist(), label="error [m]")
    return fig


def timing_bars(runs: Mapping[int, dict]) -> "plt.Figure":
    """Computation time of both models (notebook 07): per-frame time of each stage and training
    time, one group of bars per model and thread count, log scale. ``runs``: thread count -> the
    dict :func:`sfaloc.localization.timing.measure_in_subprocess` returns
    (``runs[t][model]["stages"][stage]`` in s per frame, ``runs[t][model]["train_s"]`` in s,
    ``runs[t]["n_train_images"]``).

    The stages stand side by side, not stacked: on a log axis a stacked segment's height is not
    its share of the bar (the hierarchical model's unwrap, 1 % of its frame, would look like a
    fifth of it). A black line over each group marks its frame's total."""
    threads = list(runs)
    models = ("fourier", "hierarchical")
    stages = ("unwrap", "features", "sfa", "regression")
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    groups = [(t, m) for t in threads for m in models]
    labels = [f"{m}\n{t} thr." for t, m in groups]
    x = np.arange(len(groups))
    width = 0.8 / len(stages)
    for i, k in enumerate(stages):
        vals = np.array([1e3 * runs[t][m]["stages"][k] for t, m in groups])
        axes[0].bar(x + (i - (len(stages) - 1) / 2) * width, vals, width, label=k, color=f"C{i}")
    totals = np.array([1e3 * runs[t][m]["stages"]["total"] for t, m in groups])
    axes[0].hlines(totals, x - 0.45, x + 0.45, colors="k", linewidth=1.2, label="total per frame")
    every = np.array([1e3 * runs[t][m]["stages"][k] for t, m in groups for k in stages])
    axes[0].set(yscale="log", ylabel="time per frame [ms]", title="localizing one image, each stage")
    # a log axis starts above zero: below the shortest stage, or its bar would lie under the axis,
    # unseen; and it ends two decades over the longest frame, room for the key above the bars
    positive = (every > 0).any() and (totals > 0).any()
    axes[0].set_ylim(bottom=0.3 * every[every > 0].min() if positive else None,
                     top=100 * totals.max() if positive else None)
    axes[0].set_xticks(x, labels)
    axes[0].legend(fontsize=7, ncol=3, loc="upper left")
    axes[1].bar(labels, [runs[t][m]["train_s"] for t, m in groups], color="C5")
    axes[1].set(yscale="log", ylabel="training time [s]", title=f"training on {runs[threads[0]]['n_train_images']} images")
    fig.tight_layout()
    return fig


def world_views(views: Mapping[int, np.ndarray]) -> "plt.Figure":
    """One image per rendered world side by side (notebook 08). ``views``: dataset seed ->
    (R, R, 3) uint8 omnidirectional image."""
    fig, axes = plt.subplots(1, len(views), figsize=(2.6 * len(views), 2.8), squeeze=False)
    for ax, (s, img) in zip(axes[0], views.items()):
        ax.imshow(img)
        ax.set(title=f"seed {s}", xticks=[], yticks=[])
    fig.tight_layout()
    return fig


def panorama_strip(panoramas: Sequence[np.ndarray], labels: Sequence[str],
                   title: str = "One place across the year") -> "plt.Figure":
    """Panoramas one above the other, each with its label: the same place on every visit of the
    year in date order (notebook 09; the analogue of the paper's Fig. 2d), or one view of every
    test set (notebook 11). ``panoramas``: (60, 600, 3) uint8 RGB each; ``labels``: one line per
    row (e.g. date, time, sky)."""
    if len(panoramas) != len(labels) or not len(panoramas):
        raise ValueError(f"need one label per panorama, got {len(panoramas)} panoramas and {len(labels)} labels")
    fig, axes = plt.subplots(len(panoramas), 1, figsize=(7.0, 0.78 * len(panoramas) + 0.5), squeeze=False)
    for ax, img, label in zip(axes[:, 0], panoramas, labels):
        ax.imshow(img, aspect="auto")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_ylabel(label, rotation=0, ha="right", va="center", fontsize=7)
    axes[0, 0].set_title(title)
    fig.tight_layout(h_pad=0.2)
    return fig


def year_routes(top: np.ndarray, extent: Sequence[float], paths: Sequence[np.ndarray], odometry: Sequence[np.ndarray],
                labels: Sequence[str]) -> "plt.Figure":
    """Each recording's own path and what its odometry believes (notebook 09): left, the true
    paths over the top view; right, true (solid) against odometry (dashed) of the same drives.

    ``top``/``extent`` as :func:`dataset_overview`; ``paths``, ``odometry``: (N_k, 2) true and
    odometry positions [m] of each shown recording; ``labels``: one per recording."""
    if not (len(paths) == len(odometry) == len(labels)) or not len(paths):
        raise ValueError(f"need as many paths, odometries and labels: {len(paths)}, {len(odometry)}, {len(labels)}")
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8))
    ax = axes[0]
    ax.imshow(top, extent=extent, origin="upper")
    for k, p in enumerate(paths):
        ax.plot(*np.vstack([p, p[:1]]).T, "-", color=f"C{k}", lw=1.0)
    ax.plot(*paths[0][0], "s", color="white", ms=6, mec="k", label="charging station (start)")
    ax.set(xlim=(-9, 9), ylim=(-9, 9), xlabel="x [m]", ylabel="y [m]", title="(a) the true paths of the shown drives")
    ax.legend(fontsize=7, loc="lower right")
    ax = axes[1]
    for k, (p, o, lab) in enumerate(zip(paths, odometry, labels)):
        ax.plot(*p.T, "-", color=f"C{k}", lw=1.0, label=f"{lab}: true")
        ax.plot(*o.T, "--", color=f"C{k}", lw=1.0, label=f"{lab}: odometry")
        ax.plot(*o[-1], "x", color=f"C{k}")
    ax.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title="(b) true path against wheel odometry (x: its end)")
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    return fig


def matching_quality(labels: Sequence[str], exact: np.ndarray, drifting: np.ndarray, matched: np.ndarray,
                     tolerance: float) -> "plt.Figure":
    """How far apart the places are that the odometry joins, per recording (notebook 09).

    ``exact``, ``drifting``: (V,) mean true distance [m] between each reference pose and the pose
    joined to it with exact and with the recording's own drifting odometry; ``matched``: (V,)
    fraction of reference poses that found a partner within ``tolerance`` [m]."""
    exact, drifting, matched = (np.asarray(a, dtype=float) for a in (exact, drifting, matched))
    x = np.arange(len(labels))
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    axes[0].bar(x - 0.2, exact, 0.4, color="0.6", label="exact odometry (the paths' own offset)")
    axes[0].bar(x + 0.2, drifting, 0.4, color="C3", label="the recording's drifting odometry")
    axes[0].set(ylabel="true distance of\njoined poses [m]", title="Correspondences from odometry, against the truth")
    axes[0].legend(fontsize=7)
    axes[1].bar(x, 100 * matched, 0.6, color="C0")
    axes[1].set(ylabel=f"joined within\n{tolerance:g} m [%]", ylim=(0, 105))
    axes[1].set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
    fig.tight_layout()
    return fig


def drift_sweep(levels: Sequence[float], joined_m: Sequence[float], errors: Mapping[str, Sequence[float]],
                chance: float) -> "plt.Figure":
    """Matching error against localization error over odometry drift levels (notebook 09).

    ``levels``: drift levels (0 exact, 1 the dataset's, ...); ``joined_m``: mean true distance [m]
    of the joined poses at each level; ``errors``: method -> mean localization error [m] at each
    level; ``chance``: the chance level [m] (dashed)."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    axes[0].plot(levels, joined_m, "-o", color="C3")
    axes[0].set(xlabel="odometry drift level (1 = the dataset's)", ylabel="mean true distance of joined poses [m]",
                title="(a) what the matching joins")
    for m, e in errors.items():
        col, st = method_style(m)
        axes[1].plot(levels, e, st, color=col, label=m)
    axes[1].axhline(chance, color="k", lw=0.8, ls="--", label="chance (centroid)")
    axes[1].set(xlabel="odometry drift level (1 = the dataset's)", ylabel="mean localization error [m]",
                title="(b) what it costs the localizer", ylim=(0, 1.2 * chance))
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    return fig


def worst_views(test: Sequence[np.ndarray], at_place: Sequence[np.ndarray], at_prediction: Sequence[np.ndarray],
                labels: Sequence[Sequence[str]], title: str = "The worst test views") -> "plt.Figure":
    """The test views a localizer places worst, each beside two training views (notebook 09):
    the training view nearest to the test view's true position (what it should have recognised)
    and the one nearest to where the model placed it (what it took the view for).

    ``test``, ``at_place``, ``at_prediction``: (60, 600, 3) uint8 RGB panoramas, one per row;
    ``labels``: one (test, at place, at prediction) triple of captions per row."""
    if not (len(test) == len(at_place) == len(at_prediction) == len(labels)) or not len(test):
        raise ValueError(f"need as many test views, training views and labels: {len(test)}, {len(at_place)}, "
                         f"{len(at_prediction)}, {len(labels)}")
    fig, axes = plt.subplots(len(test), 3, figsize=(13, 0.95 * len(test) + 0.7), squeeze=False)
    heads = ("test view", "training view nearest its true place", "training view nearest where it was placed")
    for i, row in enumerate(zip(test, at_place, at_prediction)):
        for j, img in enumerate(row):
            ax = axes[i, j]
            ax.imshow(img, aspect="auto")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_xlabel(labels[i][j], fontsize=7, labelpad=1)
            if i == 0:
                ax.set_title(heads[j], fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout(h_pad=0.3)
    return fig


def invariance_vs_n(index: Mapping[str, Mapping[int, dict]]) -> "plt.Figure":
    """How the learned outputs' dependence on the condition develops with training (notebook 09).

    ``index``: method -> {n: :func:`sfaloc.localization.experiment.invariance_index` dict
    (``index``, ``place_fraction``, ``condition_fraction``)}. Left, the index (between-condition
    over between-place variance, lower: more invariant); right, the two variance fractions (by place
    and by visit, i.e. condition)."""
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for m, per_n in index.items():
        col, st = method_style(m)
        ns = sorted(per_n)
        axes[0].plot(ns, [per_n[n]["index"] for n in ns], st, color=col, label=m)
        axes[1].plot(ns, [per_n[n]["place_fraction"] for n in ns], st, color=col, label=f"{m}: place")
        axes[1].plot(ns, [per_n[n]["condition_fraction"] for n in ns], ":", marker=st[-1], color=col, mfc="none",
                     label=f"{m}: visit")
    for ax in axes:
        ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))
    axes[0].set(xlabel="training visits n", ylabel="between-condition / between-place variance",
                title="(a) invariance index (lower: more invariant)", ylim=(0, None))
    axes[1].set(xlabel="training visits n", ylabel="fraction of output variance", ylim=(0, 1),
                title="(b) variance explained by place and by visit")
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    return fig


def error_by_visit(labels: Sequence[str], errors: Mapping[str, Sequence[float]], chance: float,
                   marks: Sequence[str] = ()) -> "plt.Figure":
    """Mean error on each test visit of the year, in date order, one line per method (notebook 09).

    ``labels``: one per visit (its date); ``errors``: method -> (V,) mean error [m] on each visit
    (nan where a method has no run testing on it); ``marks``: per visit, a short note of what makes
    it hard (``"fog"``, ``"snow"``, ...; empty: none), written under the axis; ``chance``: the
    chance level [m] (dashed). The y axis stops at 1.6 x chance."""
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(10, 4))
    for m, e in errors.items():
        col, st = method_style(m)
        ax.plot(x, np.asarray(e, dtype=float), st, color=col, label=m, ms=4)
    ax.axhline(chance, color="k", lw=0.8, ls="--", label="chance (centroid)")
    for k, note in enumerate(marks or ()):
        if note:
            ax.axvspan(k - 0.4, k + 0.4, color="0.85", zorder=0)
    ticks = [f"{lab}\n{note}" if note else lab for lab, note in zip(labels, marks or [""] * len(labels))]
    ax.set_xticks(x, ticks, rotation=90, fontsize=6)
    ax.set(ylabel="mean error on the visit [m]", ylim=(0, 1.6 * chance),
           title="Error on each test visit of the year (grey: fog, snow or wet ground)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    return fig


# --- notebook 10: the readout question ---------------------------------------------------------


def outputs_along_route(arc: np.ndarray, outputs: np.ndarray, condition: np.ndarray, n_outputs: int = 4,
                        title: str = "", unseen: int | None = None) -> "plt.Figure":
    """The first ``n_outputs`` slow outputs of training images against their place along the route.

    ``arc``: (N,) place of each image as the fraction of the loop from its start (0..1);
    ``outputs``: (N, k) model outputs; ``condition``: (N,) int, the recording each image is from
    (one colour each; ``unseen``, the test recording, in black). Where the colours lie on one
    curve the output ignores the condition; the curves' shapes (sines and cosines of the loop
    phase, for a loop) are what a readout must read."""
    fig, axes = plt.subplots(n_outputs, 1, figsize=(8, 1.3 * n_outputs + 0.6), sharex=True, squeeze=False)
    order = np.argsort(arc, kind="stable")
    for j, ax in enumerate(axes[:, 0]):
        for c in np.unique(condition):
            sel = order[condition[order] == c]
            test = unseen is not None and int(c) == int(unseen)
            ax.plot(arc[sel], outputs[sel, j], "x" if test else ".", ms=2.5 if test else 1.5,
                    color="k" if test else f"C{int(c) % 10}",
                    label=f"condition {int(c) + 1}" + (" (unseen)" if test else ""), zorder=3 if test else 2)
        ax.set_ylabel(f"s{j + 1}")
    axes[-1, 0].set_xlabel("place along the route (fraction of the loop from the start)")
    axes[0, 0].legend(fontsize=6, ncol=6, markerscale=4, loc="lower left", bbox_to_anchor=(0.0, 1.0),
                      borderaxespad=0.2, frameon=False)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def output_space(outputs: np.ndarray, arc: np.ndarray, pairs=((0, 1), (0, 2), (1, 2))) -> "plt.Figure":
    """Scatter plots of pairs of slow outputs, each image coloured by its place along the route.

    ``outputs``: (N, k); ``arc``: (N,) fraction of the loop (a cyclic colour map: the start and
    the end of the loop, the same place, have the same colour). A loop in the outputs that does not
    cross itself can be unrolled by a readout; a linear one can only project it."""
    fig, axes = plt.subplots(1, len(pairs), figsize=(3.6 * len(pairs) + 1.0, 3.4), squeeze=False,
                             gridspec_kw={"wspace": 0.45})
    for ax, (a, b) in zip(axes[0], pairs):
        sc = ax.scatter(outputs[:, a], outputs[:, b], c=arc, cmap="twilight", s=2, vmin=0, vmax=1)
        ax.set(xlabel=f"s{a + 1}", ylabel=f"s{b + 1}", aspect="equal")
    fig.suptitle("The training views' slow outputs, coloured by their place along the route")
    fig.colorbar(sc, ax=axes.ravel().tolist(), label="place along the route (fraction of the loop)", shrink=0.8)
    return fig


def readout_answers(route_xy: np.ndarray, true_xy: np.ndarray, answers: Mapping[str, np.ndarray],
                    half: float = 7.5) -> "plt.Figure":
    """Where each readout places the test images, over the area (one panel per readout).

    ``route_xy``: (M, 2) the route [m] (grey); ``true_xy``: (N, 2) true positions of the test
    images; ``answers``: name -> (N, 2) predicted positions [m]. Each answer is joined to its true
    position by a thin line, coloured by the place along the route (the colour bar: the fraction of
    the route from its start); titles give the mean error. Axes in metres, the area's centre at 0."""
    import matplotlib as mpl

    names = list(answers)
    fig, axes = plt.subplots(1, len(names), figsize=(2.9 * len(names) + 0.8, 3.5), squeeze=False, sharey=True)
    cmap = plt.get_cmap("twilight")
    col = cmap(np.linspace(0, 1, len(true_xy), endpoint=False))
    for ax, name in zip(axes[0], names):
        p = np.asarray(answers[name])
        ax.plot(*route_xy.T, color="0.75", lw=3, zorder=0, label="the route")
        for t, q, c in zip(true_xy, p, col):
            ax.plot([t[0], q[0]], [t[1], q[1]], color=c, lw=0.5)
        ax.scatter(*p.T, c=col, s=3, zorder=3)
        err = float(np.mean(np.hypot(*(p - true_xy).T)))
        ax.set(xlim=(-half, half), ylim=(-half, half), aspect="equal", xlabel="x [m]",
               title=f"{name}\nmean error {err:.2f} m")
        ax.tick_params(labelsize=7)
    axes[0][0].set_ylabel("y [m]")
    fig.suptitle("Where each readout places the unseen condition's views (dot: its answer; line: to the true place)",
                 fontsize=9)
    fig.tight_layout()
    bar = fig.colorbar(mpl.cm.ScalarMappable(norm=mpl.colors.Normalize(0, 1), cmap=cmap), ax=list(axes[0]),
                       fraction=0.02, pad=0.01)
    bar.set_label("true place: fraction of the route", fontsize=7)
    return fig


def in_sample_vs_unseen(rows: Sequence[Mapping], reference: float | None = None) -> "plt.Figure":
    """Mean error on the training images (in-sample) and on the unseen condition, per model.

    ``rows``: dicts with ``label``, ``in_sample_mean_m``, ``mean_m`` (metres). ``reference``: the
    raw map's unseen error [m] (a dashed line). Log scale: the errors span decades;
    an error below 1 mm (a readout that stores its training images answers them exactly) is
    drawn at 1 mm."""
    floor = 1e-3
    labels = [r["label"] for r in rows]
    y = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(7, 0.32 * len(rows) + 1.2))
    ax.barh(y - 0.2, [max(r["in_sample_mean_m"], floor) for r in rows], 0.4, color="0.6",
            label="its own training images")
    ax.barh(y + 0.2, [max(r["mean_m"], floor) for r in rows], 0.4, color="C0", label="the unseen condition")
    if reference is not None:
        ax.axvline(reference, color="C3", ls="--", lw=1, label=f"the raw map, unseen ({reference:.2f} m)")
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlim(left=floor / 1.5)
    ax.set_xlabel("mean localization error [m] (log scale; below 1 mm drawn at 1 mm)")
    ax.set_title("Error on the model's own training images and on the unseen condition", pad=16)
    # above the bars, under the title: inside the axes the key would hide the last rows' bars
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, frameon=False,
              borderaxespad=0.2)
    fig.tight_layout()
    return fig


def cost_vs_map_size(rows: Sequence[Mapping]) -> "plt.Figure":
    """Model memory and time per frame against the number of training recordings, per method.

    ``rows``: :func:`sfaloc.localization.cost.localization_cost` rows (``method``, ``n``,
    ``model_bytes``, ``seconds_per_frame``, ``mean_m``). Three panels: bytes (log), microseconds per
    frame (log) and the mean error [m], against n."""
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    for m in dict.fromkeys(r["method"] for r in rows):
        rr = sorted((r for r in rows if r["method"] == m), key=lambda r: r["n"])
        col, st = method_style(m)
        n = [r["n"] for r in rr]
        axes[0].plot(n, [r["model_bytes"] / 1e3 for r in rr], st, color=col, label=m, ms=4)
        axes[1].plot(n, [r["seconds_per_frame"] * 1e6 for r in rr], st, color=col, ms=4)
        axes[2].plot(n, [r["mean_m"] for r in rr], st, color=col, ms=4)
    axes[0].set(yscale="log", ylabel="model size [kB] (log)", title="memory")
    axes[1].set(yscale="log", ylabel="time per frame [us] (log)", title="features -> position, one frame")
    axes[2].set(ylabel="mean error on the unseen condition [m]", title="accuracy", ylim=(0, None))
    for ax in axes:
        ax.set_xlabel("training recordings n")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


# --- notebook 11: harder tests ---------------------------------------------------------------------


def error_by_test_set(rows: Sequence[Mapping], methods: Sequence[str], chance: float) -> "plt.Figure":
    """Mean error of each localizer on each test set, grouped by test set (notebook 11).

    ``rows``: dicts with ``test_set``, ``method``, ``mean_m`` (metres), in the order of the test sets;
    ``methods``: the localizers, one bar each per set (the model's colour, :func:`method_style`; hatched
    with the paper's linear readout, solid with another, ``<method>+<readout>``); ``chance``:
    the chance level [m] (dashed). Log scale, from 1 cm: the errors span from centimetres to metres."""
    sets = list(dict.fromkeys(r["test_set"] for r in rows))
    k = len(methods)
    h = 0.8 / k
    fig, ax = plt.subplots(figsize=(8, 0.42 * len(sets) * max(1, k / 3) + 1.4))
    for j, m in enumerate(methods):
        vals = [next((r["mean_m"] for r in rows if r["test_set"] == s and r["method"] == m), np.nan) for s in sets]
        known = find(m)  # a label of no method: its own name, not the paper's
        base, paper = (known.base, known.is_paper_model) if known else (m, False)
        col, _ = method_style(base)  # the model's colour; the paper's linear readout hatched, ours solid
        ax.barh(np.arange(len(sets)) - 0.4 + (j + 0.5) * h, np.maximum(vals, 0.01), h, color=col,
                label=m + (" (the paper's readout)" if paper else ""), hatch="//" if paper else None,
                edgecolor="white", lw=0.3)
    ax.axvline(chance, color="k", ls="--", lw=0.8, label=f"chance ({chance:.1f} m)")
    ax.set_yticks(np.arange(len(sets)), sets, fontsize=8)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlim(0.007, None)
    ax.set_xlabel("mean localization error [m] (log scale; below 1 cm drawn at 1 cm)")
    ax.set_ylabel("test set")
    ax.set_title("Harder test sets under the unseen lighting: mean error per localizer")
    ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(1.01, 0.0), borderaxespad=0)
    fig.tight_layout()
    return fig
