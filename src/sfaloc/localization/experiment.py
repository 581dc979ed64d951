"""The paper's experiment: train on n conditions, test on the unseen condition n+1.

One function, :func:`run_method`, composes the steps of the data flow for one method and one
split — features -> training sequence -> model -> outputs of the training images ->
regression -> predictions on the test recording -> errors — and caches its result under
``data/cache/<profile>/`` keyed by a hash of everything that decides it (method, split,
parameters, the dataset's manifest checksum and the source of the modules involved). A figure
notebook therefore re-runs in seconds, and a change of any input recomputes.

Methods: :data:`METHODS`, the names of :data:`sfaloc.localization.methods.METHODS`, where each
one is declared as an object (what it trains, what it reads, the order of its training sequence,
whether its settings are chosen, its readout); the report's legend says them in words
(:mod:`sfaloc.artefact.glossary`). The paper's are ``fourier-position`` (Fourier features +
two-step SFA on the position-reordered sequence) and ``hierarchical-position`` (the network on raw
panoramas); the others are controls and baselines.
"""
from __future__ import annotations

import contextvars
import hashlib
import json
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from sfaloc import atomic
from sfaloc.cache import DAMAGED, closure_identity, code_identity, digest, discard_damaged
from sfaloc.numerics import configuration_key
from sfaloc.localization.analysis import incremental_splits
from sfaloc.localization.methods import INPUTS, method_names, method_of
from sfaloc.localization.readout import bounded_answers
from sfaloc.paths import cache_dir

METHODS = method_names()
# What a cached result depends on in code is derived from the import graph (sfaloc.cache.import_closure),
# not kept by hand: everything this module imports, and the dataset's own code (Dataset.odometry, whose
# drift sweep draws through world/dataset/spec.py and world/trajectory.py). A trained model and its
# outputs depend on less: the model path's modules, without the readouts and the selection.
_RESULT_ENTRIES = ("sfaloc.localization.experiment", "sfaloc.world.dataset.store")
_MODEL_ENTRIES = ("sfaloc.localization.reorder", "sfaloc.localization.fourier", "sfaloc.sfa", "sfaloc.sfa.hierarchy",
                  "sfaloc.world.dataset.store")


#: Characters of a code identity at the start of a cache file's name (after the method): what
#: :func:`prune_cache` reads to tell the entries today's code can reach from the others.
CODE_PREFIX = 10

#: The Fourier model's second step (:attr:`ModelParams.expansion`).
EXPANSIONS = ("quadratic", "none")


@dataclass(frozen=True)
class ModelParams:
    """Parameters of the models (the paper's values where stated, else our defaults).

    Attributes:
        linear_dim: output of the first, linear SFA step (paper: 450 -> 20).
        output_dim: slow features used for regression (paper: 8).
        n_rows, n_coeffs: Fourier features per panorama: rows after area-resizing, and
            magnitudes per row (paper: lowest 15 components; 30 x 15 = 450 is our reading).
        tolerance: position-matching radius in metres.
        n_rotations: circularly shifted copies of each panorama for the hierarchical model's
            "simulated rotation" (1 = none).
        hier_noise: additive noise std inside hierarchical nodes.
        interleave: train on the even frames of the training recordings and test on the odd
            frames of the test recording, so that no test image was taken at a training pose
            (the paper's protocol, ``False``, tests at exactly the training poses, which the
            simulation repeats in every recording; ours, to see which methods interpolate).
        odometry_level: ``None`` joins the recordings by the odometry the dataset stores; a level
            (0 exact, 1 :data:`sfaloc.world.trajectory.WHEEL_ERRORS`, ...) draws the same
            recordings' odometry at that error level instead (a drift sweep without rendering;
            :meth:`sfaloc.world.dataset.Dataset.odometry`).
        readout: how the model outputs become positions (:data:`sfaloc.localization.readout.READOUTS`):
            ``"linear"`` the paper's least squares; ``"quadratic"``, ``"rbf"``, ``"codebook"``,
            ``"knn"`` ours, beyond the paper. For the SFA models and PCA; the nearest-neighbour map
            has none.
        expansion: the Fourier model's second step: ``"quadratic"`` the paper's (linear SFA to
            ``linear_dim``, then quadratic SFA to ``output_dim``); ``"none"`` one linear SFA step
            straight to ``output_dim`` (an ablation of ours: what the nonlinearity buys).
        normalise: divide every panorama row by its mean brightness before any method sees it
            (:func:`sfaloc.localization.fourier.normalise_row_brightness`; an ablation of ours:
            what a one-line invariance buys, against what SFA learns).
        readout_options: the readout's own parameters, ``(name, value)`` pairs for
            :func:`sfaloc.localization.readout.make_readout` (empty: its defaults).
        nn_k: the nearest-neighbour map's answer is the mean position of this many nearest
            training views (1: the raw map's one view).
        hog_bands: horizontal bands of the gradient-histogram descriptor of ``nn-hog-selected``
            (:func:`sfaloc.localization.hog.hog_features`; the other methods do not read it).
        select: choose ``readout_options`` (or the map's ``nn_k`` and ``normalise``) on the
            training conditions before training (:func:`sfaloc.localization.selection.choose`),
            wherever the method has a setting to choose; what was chosen, and the validation
            scores, are in :attr:`RunResult.extra` ``["selection"]``. ``False``: use the given
            ``readout_options`` as they are (a sensitivity table, or the selection's own folds).

    Every method's answers are kept inside the robot's known area
    (:data:`sfaloc.world.trajectory.AREA_SIZE`, :func:`sfaloc.localization.readout.bound_to_area`);
    :attr:`RunResult.outside_m` says by how much each raw answer was outside it.
    """

    linear_dim: int = 20
    output_dim: int = 8
    n_rows: int = 30
    n_coeffs: int = 15
    tolerance: float = 0.25
    n_rotations: int = 1
    hier_noise: float = 0.05
    interleave: bool = False
    odometry_level: float | None = None
    readout: str = "linear"
    expansion: str = "quadratic"
    normalise: bool = False
    readout_options: tuple = ()
    nn_k: int = 1
    hog_bands: int = 15
    select: bool = True

    def __post_init__(self):
        from sfaloc.localization.readout import READOUTS

        if self.readout not in READOUTS:
            raise ValueError(f"unknown readout {self.readout!r}; choose one of {', '.join(READOUTS)}")
        if self.expansion not in EXPANSIONS:
            raise ValueError(f"unknown expansion {self.expansion!r}; choose one of {', '.join(EXPANSIONS)}")
        if not isinstance(self.normalise, bool):
            raise ValueError(f"normalise must be True or False, got {self.normalise!r}")
        if not isinstance(self.select, bool):
            raise ValueError(f"select must be True or False, got {self.select!r}")
        if isinstance(self.nn_k, bool) or not isinstance(self.nn_k, int) or self.nn_k < 1:
            raise ValueError(f"nn_k must be a positive integer, got {self.nn_k!r}")
        if isinstance(self.hog_bands, bool) or not isinstance(self.hog_bands, int) or self.hog_bands < 1:
            raise ValueError(f"hog_bands must be a positive integer, got {self.hog_bands!r}")
        opts = self.readout_options.items() if isinstance(self.readout_options, dict) else self.readout_options
        try:
            opts = tuple(sorted((str(k), v) for k, v in opts))
        except (TypeError, ValueError):
            raise ValueError(f"readout_options must be (name, value) pairs, got {self.readout_options!r}") from None
        object.__setattr__(self, "readout_options", opts)  # one canonical form: sorted pairs (the cache key)

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


@dataclass
class RunResult:
    """Outcome of one method on one split.

    Attributes:
        method, train, test: what was run (``train``: recording indices, in training order).
        pred, true: (N, 2) predicted and true positions of the test recording, metres.
        errors: (N,) Euclidean errors, metres.
        train_outputs, test_outputs: (N_train, k) / (N, k) model outputs (slow features, or
            for the baselines the PCA components; empty for nearest neighbour).
        train_positions: (N_train, 2) true positions of the training images.
        delta: (k,) Delta values of the training outputs in training order (SFA only).
        seconds: training time (fresh computation; from the cache it is the stored value).
        train_conditions: (N_train,) the recording each training image came from, in training order.
        in_sample_errors: (N_train,) errors of the same model on its own training images, metres
            (what the readout loses, beside what the unseen condition costs: :attr:`errors`).
        novelty: (N,) per test image, how far what the method reads of it (SFA outputs, PCA
            components, or the features for nearest neighbour) lies from the nearest training
            image's, in units of their typical spacing (:func:`sfaloc.localization.readout.novelty`;
            about 1 for an image like those trained on).
        outside_m: (N,) how far each raw answer lay outside the area before it was bounded
            into it, metres (0 inside). ``pred`` is the bounded answer.
        model_path: where the trained SFA model is cached (``None`` for the baselines or
            without the cache); :meth:`load_model` reads it.
    """

    method: str
    train: tuple
    test: int
    pred: np.ndarray
    true: np.ndarray
    errors: np.ndarray
    train_outputs: np.ndarray
    test_outputs: np.ndarray
    train_positions: np.ndarray
    delta: np.ndarray
    seconds: float
    in_sample_errors: np.ndarray = field(default_factory=lambda: np.zeros(0))
    train_conditions: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    novelty: np.ndarray = field(default_factory=lambda: np.zeros(0))
    outside_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    extra: dict = field(default_factory=dict)
    model: object = None
    model_path: str | None = None

    def load_model(self):
        """The trained SFA model (from memory, or from the cache file)."""
        if self.model is None and self.model_path is not None:
            from sfaloc.sfa import load_model

            self.model = load_model(self.model_path)
        if self.model is None:
            raise ValueError(f"{self.method} has no SFA model to load")
        return self.model

    @property
    def mean(self) -> float:
        return float(np.mean(self.errors))

    @property
    def median(self) -> float:
        return float(np.median(self.errors))

    @property
    def p95(self) -> float:
        """95th percentile of the test errors, metres."""
        return float(np.percentile(self.errors, 95))

    @property
    def in_sample_mean(self) -> float:
        """Mean error on the model's own training images, metres."""
        return float(np.mean(self.in_sample_errors))


def code_hash(method: str, readout: bool = True) -> str:
    """Code identity of what ``method``'s result depends on (:func:`sfaloc.cache.closure_identity`:
    every module its path imports, comments and docstrings aside).

    ``readout=False``: of the cached model and its outputs, which depend on neither the readouts
    nor the selection (a change of a readout or of how settings are chosen re-reads the stored
    outputs; it trains nothing again): the model path's import closure and this module.

    Inside one call of :func:`run_method` or :func:`run_incremental` (:func:`_one_code_identity`)
    each of the two is computed once, at its first use.
    """
    fixed = _CODE_IDENTITY.get()
    if fixed is not None and readout in fixed:
        return fixed[readout]
    if readout:
        out = closure_identity(*_RESULT_ENTRIES)
    else:
        out = digest([closure_identity(*_MODEL_ENTRIES), code_identity("sfaloc.localization.experiment")])
    if fixed is not None:
        fixed[readout] = out
    return out


# code_hash's answers during the outermost run_method or run_incremental call (None outside one)
_CODE_IDENTITY: contextvars.ContextVar[dict | None] = contextvars.ContextVar("code_identity", default=None)


@contextmanager
def _one_code_identity():
    """One code identity for every key made inside the block, and the files of the import closure
    read once for it (a run of notebook 09 on quick makes ~560 keys, its nested runs included).
    An edit to the code made while a call runs is seen by the next call, as before; the keys of
    one call all name the code it started with. Nested blocks share the outermost one's."""
    if _CODE_IDENTITY.get() is not None:
        yield
        return
    token = _CODE_IDENTITY.set({})
    try:
        yield
    finally:
        _CODE_IDENTITY.reset(token)


# the cache entries this thread computes now (their locks, _computing): a nested call for one of
# them must not wait for itself
_COMPUTING: contextvars.ContextVar[frozenset] = contextvars.ContextVar("computing", default=frozenset())


@contextmanager
def _computing(path: Path | None):
    """Hold the lock of the cache entry ``path`` (None: no cache, no lock) while this process
    computes it, so that another process (a second notebook, a student copy, ``make -j``) that
    wants the same entry waits for it and then reads it, instead of computing it beside it.

    The lock is a dot file beside the entry (:func:`sfaloc.atomic.exclusive_lock`, waiting; the
    kernel drops it when its holder ends, however it ends). Whoever waits says so in one line.
    Locks are taken from the outside in (a choice, then a result, then its model), never the
    other way round, so two processes never wait for each other. Where the folder's file system
    has no locks the entry is computed without one, as before (its writes are atomic)."""
    if path is None or path in _COMPUTING.get():
        yield
        return
    from sfaloc.paths import shown
    from sfaloc.progress import note

    def waiting(pid):
        note(f"waiting for process {pid if pid is not None else '(starting)'}, which computes {shown(path)}")

    with ExitStack() as held:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            held.enter_context(atomic.exclusive_lock(path.with_name(f".{path.name}.lock"), wait=True,
                                                     on_wait=waiting))
        except OSError:  # no flock here (some network file systems): computed unlocked
            pass
        token = _COMPUTING.set(_COMPUTING.get() | {path})
        try:
            yield
        finally:
            _COMPUTING.reset(token)


def dataset_checksum(ds) -> str:
    """A short identity of a loaded dataset: SHA-256 of its manifest's checksums."""
    return hashlib.sha256(json.dumps(ds.manifest["checksums"], sort_keys=True).encode()).hexdigest()


_FEATURES: dict = {}  # (dataset name, kind, its parameters) -> {recording's identity: its features}
_FEATURES_KEPT = 8  # a map's selection tries up to three descriptors' features on one dataset


def recording_checksum(ds, r: int) -> str:
    """A short identity of recording ``r`` of a loaded dataset, of what its model inputs are made
    from: its file's checksum in the manifest (where the manifest names no such file, the
    dataset's checksum and ``r``)."""
    return ds.manifest["checksums"].get(f"recording-{r:02d}.npz") or f"{dataset_checksum(ds)}:{r}"


def panorama_inputs(panoramas: np.ndarray, kind: str, params: ModelParams) -> np.ndarray:
    """The inputs of kind ``kind`` (a method's :attr:`~sfaloc.localization.methods.Method.inputs`) of grey ``panoramas (N, H, W)``: Fourier
    features ``(N, n_rows * n_coeffs)``, gradient histograms ``(N, hog_bands * N_BINS)`` or the
    panoramas themselves; with ``params.normalise`` their rows are divided by their mean
    brightness first (float32 panoramas for the raw kind). The one place where a method's inputs
    are made, for a dataset's recordings (:func:`model_inputs`) and for new views
    (:mod:`sfaloc.localization.probe`) alike."""
    from sfaloc.localization.fourier import fourier_features

    if kind == "hog":
        return hog_inputs(panoramas, params, (params.hog_bands,))[params.hog_bands]
    p = _normalised(panoramas, params)
    if kind == "fourier":
        return fourier_features(p, n_rows=params.n_rows, n_coeffs=params.n_coeffs)
    if kind == "raw":
        return p
    raise ValueError(f"unknown input kind {kind!r}; kinds: {', '.join(INPUTS)}")


def hog_inputs(panoramas: np.ndarray, params: ModelParams, bands: tuple) -> dict:
    """:func:`panorama_inputs` of kind ``"hog"`` for each band count of ``bands`` (``params``'
    ``hog_bands`` aside): ``{bands: (N, bands * N_BINS)}``, from one pass over the gradients
    (:func:`sfaloc.localization.hog.hog_features_by_bands`)."""
    from sfaloc.localization.hog import hog_features_by_bands

    return hog_features_by_bands(_normalised(panoramas, params), bands)


def _normalised(panoramas: np.ndarray, params: ModelParams) -> np.ndarray:
    """What every kind of input is made from: ``panoramas``, with ``params.normalise`` each row
    divided by its mean brightness (:func:`sfaloc.localization.fourier.normalise_row_brightness`)."""
    from sfaloc.localization.fourier import normalise_row_brightness

    return normalise_row_brightness(panoramas) if params.normalise else panoramas


def recording_inputs(ds, r: int, kind: str, params: ModelParams) -> np.ndarray:
    """The model inputs of kind ``kind`` (``"fourier"``, ``"hog"`` or ``"raw"``:
    :func:`panorama_inputs`) of recording ``r`` of ``ds``: ``(N_r, d)`` (raw: its ``(N_r, 60,
    600)`` panoramas).

    Features are computed once per process and recording, when a run first needs them, and
    shared (read-only) by every run on it: notebook 06 makes hundreds of runs on the same ten
    recordings, and computing their features was most of each fast run's time. So a run makes
    the features of its own recordings only (a validation fold's, not the test recording's), and
    a dataset that differs from another in one recording shares the others' features.
    """
    panoramas = ds.recordings[r].panoramas
    if kind == "raw":
        return panorama_inputs(panoramas, kind, params)
    own = (params.n_rows, params.n_coeffs) if kind == "fourier" else (params.hog_bands,)
    one = recording_checksum(ds, r)
    feats = _kept(ds, kind, own, params.normalise).get(one)
    if feats is not None:
        return feats
    if kind == "hog":
        # The gradients are most of the descriptor's time and do not depend on its bands: every
        # band count a selection tries (hog.BAND_CHOICES) is made in the same pass.
        from sfaloc.localization.hog import BAND_CHOICES

        bands = tuple(dict.fromkeys((params.hog_bands, *BAND_CHOICES)))
        made = {(b,): f for b, f in hog_inputs(panoramas, params, bands).items()}
    else:
        made = {own: panorama_inputs(panoramas, kind, params)}
    for variant, f in made.items():
        f.flags.writeable = False
        _kept(ds, kind, variant, params.normalise)[one] = f
    return made[own]


def _kept(ds, kind: str, own: tuple, normalise: bool) -> dict:
    """The features kept of ``ds``'s recordings for one kind and setting: {recording's identity:
    features} (at most :data:`_FEATURES_KEPT` settings, the oldest dropped first)."""
    key = (ds.name, kind, own, normalise)
    kept = _FEATURES.get(key)
    if kept is None:
        while len(_FEATURES) >= _FEATURES_KEPT:
            _FEATURES.pop(next(iter(_FEATURES)))
        kept = _FEATURES[key] = {}
    return kept


def model_inputs(ds, kind: str, params: ModelParams) -> list[np.ndarray]:
    """Per-recording model inputs of ``kind``, in recording order: :func:`recording_inputs` of
    every recording of ``ds``."""
    return [recording_inputs(ds, r, kind, params) for r in range(len(ds.recordings))]


def make_model(kind: str, params: ModelParams, seed: int = 0):
    """An unfitted SFA model of ``kind`` (``"fourier"``: the two-step model on Fourier features,
    or one linear step with ``params.expansion == "none"``; ``"hierarchical"``: the network on
    raw panoramas) with ``params``."""
    if kind == "fourier":
        from sfaloc.sfa import LinearSFA, TwoStepSFA

        if params.expansion == "none":
            return LinearSFA(output_dim=params.output_dim)
        return TwoStepSFA(linear_dim=params.linear_dim, output_dim=params.output_dim)
    if kind == "hierarchical":
        from sfaloc.sfa.hierarchy import HierarchicalSFA, HierarchyConfig

        cfg = HierarchyConfig(output_dim=params.output_dim, noise_std=params.hier_noise, n_rotations=params.n_rotations)
        return HierarchicalSFA(cfg, seed=seed)
    raise ValueError(f"no SFA model of kind {kind!r}; kinds: fourier, hierarchical")


def _model_outputs(kind: str, params: ModelParams, seed: int, chunks, test_x, stored):
    """The SFA model of ``kind`` fitted on ``chunks`` and its outputs: ``(model, model_path, delta,
    train_out, test_out, seconds)``.

    ``stored``: ``(model_path, outputs_path)`` of the cache, or None. A model and its outputs do
    not depend on the readout, so every readout of one model shares them: they are read from the
    cache when there, else fitted and written (model first, then the outputs, each atomically, so
    that an outputs file always has its model).
    """
    with _computing(stored[1] if stored is not None else None):
        if stored is not None and stored[0].exists() and stored[1].exists():
            try:
                with np.load(stored[1], allow_pickle=False) as z:
                    out = (z["delta"], z["train_outputs"], z["test_outputs"], float(z["seconds"]),
                           [str(u) for u in z["underdetermined"]])
                return (None, str(stored[0])) + out
            except DAMAGED as err:
                discard_damaged(stored[1], err)  # fit again
        t0 = time.perf_counter()
        model, underdetermined = _fit_quietly(make_model(kind, params, seed), chunks)
        seconds = time.perf_counter() - t0
        delta = np.asarray(model.delta_)
        train_out = np.concatenate([model.transform(c) for c in chunks])
        test_out = model.transform(test_x)
        model_path = None
        if stored is not None:
            model.save(stored[0])
            atomic.write_npz(stored[1], delta=delta, train_outputs=train_out, test_outputs=test_out,
                             seconds=np.array(seconds), underdetermined=np.array(underdetermined, dtype=str))
            model_path = str(stored[0])
        return model, model_path, delta, train_out, test_out, seconds, underdetermined


def _fit_quietly(model, chunks):
    """``model.fit(chunks)`` and the SFA steps of it that were underdetermined (fewer training
    images than inputs), as short texts (``"100 samples of 150 input dimensions"``, one per kind).

    That a fit is underdetermined is a fact about the run, not a fault: it is kept with the result
    (:attr:`RunResult.extra` ``["underdetermined"]``) and said in a sentence by the notebooks
    (:func:`underdetermined_summary`), instead of a warning per fit on the page. Other warnings
    pass through.
    """
    import re
    import warnings

    from sfaloc.sfa import UnderdeterminedWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.fit(chunks)
    found = set()
    for w in caught:
        if issubclass(w.category, UnderdeterminedWarning):
            m = re.search(r"on (\d+ samples of \d+ input dimensions)", str(w.message))
            found.add(m.group(1) if m else str(w.message).split(":")[0])
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return model, sorted(found)


def underdetermined_summary(results) -> str:
    """One sentence on the fits among ``results`` (RunResults, or a dict of them) whose SFA was
    underdetermined (fewer training images than inputs: the solver whitens over the directions
    above its rank threshold and regularises, notebook 02); empty when none was."""
    runs = list(results.values()) if isinstance(results, dict) else list(results)
    hit = [r for r in runs if isinstance(r.extra, dict) and r.extra.get("underdetermined")]
    if not hit:
        return ""
    ns = sorted({len(r.train) for r in hit})
    example = hit[0].extra["underdetermined"][0]
    return (f"{len(hit)} of {len(runs)} runs trained an underdetermined SFA step (fewer training images than "
            f"inputs, e.g. {example}; at n = {', '.join(map(str, ns))}): the solver whitens over the directions "
            "above its rank threshold and regularises them (notebook 02), so these models fit their training "
            "sequence and may generalise less well.")


def _split_data(method: str, ds, train: tuple, test: int, params: ModelParams, seed: int):
    """What ``method`` trains and is tested on in one split: ``(seq, chunks, train_pos (N, 2) m,
    train_cond (N,), test_x, true (M, 2) m)``: the training sequence, its model inputs in chunks,
    the true position and recording of every training image in training order, and the test
    recording's inputs and true positions."""
    from sfaloc.localization.reorder import build_sequence, gather

    feats = {r: recording_inputs(ds, r, method_of(method).inputs, params) for r in (*train, test)}
    tr = slice(0, None, 2) if params.interleave else slice(None)  # see ModelParams.interleave
    te = slice(1, None, 2) if params.interleave else slice(None)
    odo = [ds.odometry(r, params.odometry_level)[tr, :2] for r in train]
    # With every other pose missing the matching radius must still reach the neighbours.
    tol = params.tolerance * (2 if params.interleave else 1)
    seq = build_sequence(odo, ordering=method_of(method).ordering, tolerance=tol, seed=seed)
    local = [feats[r][tr] for r in train]
    chunks = gather(seq, local)
    train_pos = np.concatenate(gather(seq, [ds.recordings[r].poses[tr, :2] for r in train]))
    train_cond = np.concatenate(gather(seq, [np.full(len(x), r) for x, r in zip(local, train)]))
    return seq, chunks, train_pos, train_cond, feats[test][te], ds.recordings[test].poses[te, :2]


def validation_errors(method: str, ds, train, held: int, candidates: list[dict], params: ModelParams, seed: int = 0,
                      profile: str = "quick", use_cache: bool = True) -> list[float]:
    """Mean error (metres) on recording ``held`` of ``method`` trained on ``train``, once per
    candidate setting (dicts of :class:`ModelParams` values, :func:`sfaloc.localization.selection.grid`):
    the scores of one fold of :func:`sfaloc.localization.selection.choose`.

    Each score is the mean of what :func:`run_method` (``select=False``) would give with that
    candidate, computed with only what the score needs: the held-out condition's answers (no
    novelty, no errors on the training images, no result file per candidate). An SFA or PCA model
    is trained (or read from the cache) once for all the candidates, which differ only in its
    readout; a readout whose candidates differ only in what its prediction reads (the
    neighbours ``k``) is fitted once (:meth:`sfaloc.localization.readout.Readout.predicting_with`).
    The map has no model: each candidate is its nearest-neighbour answer on its own features.
    """
    from sfaloc.localization.baselines import NearestNeighbourLocalizer
    from sfaloc.localization.readout import READOUTS, make_readout
    from sfaloc.localization.regression import localization_errors

    kind = method_of(method).family
    base = replace(params, select=False)
    cands = [replace(base, **c) for c in candidates]
    errs = []
    if kind == "nn":
        for p in cands:
            _, chunks, train_pos, _, test_x, true = _split_data(method, ds, train, held, p, seed)
            nn = NearestNeighbourLocalizer(k=p.nn_k).fit(np.concatenate(chunks), train_pos)
            errs.append(float(localization_errors(bounded_answers(nn.predict(test_x))[0], true).mean()))
        return errs
    if any(replace(p, readout_options=()) != replace(base, readout_options=()) for p in cands):
        # candidates that change the model itself: one plain run each
        return [run_method(method, ds, train, held, p, seed, profile, use_cache).mean for p in cands]
    # the model's outputs (the linear readout's run: the model is cached apart from its readout)
    res = run_method(method, ds, train, held, replace(base, readout="linear", readout_options=()), seed, profile,
                     use_cache)
    fitted: dict = {}
    for p in cands:
        opts = dict(p.readout_options)
        late = {k: v for k, v in opts.items() if k in READOUTS[p.readout].predict_only}
        key = tuple(sorted((k, v) for k, v in opts.items() if k not in late))
        if key not in fitted:
            fitted[key] = make_readout(p.readout, **opts).fit(res.train_outputs, res.train_positions)
        readout = fitted[key].predicting_with(**late)
        errs.append(float(localization_errors(bounded_answers(readout.predict(res.test_outputs))[0], res.true).mean()))
    return errs


def _fit_predict(method: str, ds, train: tuple, test: int, params: ModelParams, seed: int,
                 stored=None) -> RunResult:
    from sfaloc.localization.baselines import NearestNeighbourLocalizer, PCARegressor
    from sfaloc.localization.readout import make_readout, novelty
    from sfaloc.localization.regression import localization_errors

    kind = method_of(method).family
    if kind == "nn" and params.readout != "linear":
        raise ValueError(f"{method} has no readout (it answers the position of the nearest training view); "
                         f"run it with readout='linear', got {params.readout!r}")
    seq, chunks, train_pos, train_cond, test_x, true = _split_data(method, ds, train, test, params, seed)
    t0 = time.perf_counter()
    model, model_path, delta, underdetermined = None, None, np.zeros(0), []
    if kind == "nn":
        train_x = np.concatenate(chunks)
        nn = NearestNeighbourLocalizer(k=params.nn_k).fit(train_x, train_pos)
        seconds = time.perf_counter() - t0
        raw, raw_in = nn.predict(test_x), nn.predict(train_x)
        train_out = test_out = np.zeros((0, 0))
        novel = novelty(test_x, train_x)  # nearest neighbour reads the features themselves
    else:
        if kind == "pca":
            train_x = np.concatenate(chunks)
            reader = PCARegressor(n_components=params.output_dim).fit(train_x, train_pos)
            seconds = time.perf_counter() - t0
            train_out, test_out = reader.transform(train_x), reader.transform(test_x)
        else:
            model, model_path, delta, train_out, test_out, seconds, underdetermined = _model_outputs(
                kind, params, seed, chunks, test_x, stored)
        # the linear readout of PCA's components is PCARegressor's own regression
        readout = reader.regressor_ if kind == "pca" and params.readout == "linear" else \
            make_readout(params.readout, **dict(params.readout_options)).fit(train_out, train_pos)
        raw, raw_in = readout.predict(test_out), readout.predict(train_out)
        novel = novelty(test_out, train_out)
    pred, outside = bounded_answers(raw)
    errors = localization_errors(pred, true)
    in_sample = localization_errors(bounded_answers(raw_in)[0], train_pos)
    return RunResult(method=method, train=tuple(int(t) for t in train), test=int(test), pred=pred, true=true,
                     errors=errors, train_outputs=np.asarray(train_out), test_outputs=np.asarray(test_out),
                     train_positions=train_pos, delta=delta, seconds=float(seconds), in_sample_errors=in_sample,
                     train_conditions=train_cond,
                     novelty=novel, outside_m=outside, model=model,
                     extra={"sequence": seq.summary(), "underdetermined": list(underdetermined)},
                     model_path=model_path)


def run_method(method: str, ds, train, test: int, params: ModelParams = ModelParams(), seed: int = 0,
               profile: str = "quick", use_cache: bool = True) -> RunResult:
    """Train ``method`` on recordings ``train`` of dataset ``ds`` and test on recording ``test``.

    Args:
        method: one of :data:`METHODS`.
        ds: a :class:`sfaloc.world.dataset.Dataset`.
        train: recording indices to train on (the paper: conditions 1..n).
        test: the unseen recording to test on (the paper: condition n+1).
        params: model parameters.
        seed: training seed (shuffled order, hierarchical node noise).
        profile: whose cache folder to use.
        use_cache: read/write ``data/cache/<profile>/``.
    """
    with _one_code_identity():
        return _run_method(method, ds, train, test, params, seed, profile, use_cache)


def _run_method(method: str, ds, train, test: int, params: ModelParams, seed: int, profile: str,
                use_cache: bool) -> RunResult:
    """:func:`run_method` inside its code identity (:func:`_one_code_identity`)."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    train = tuple(int(t) for t in train)
    n_rec = len(ds.recordings)
    if not train or any(not 0 <= t < n_rec for t in train) or not 0 <= test < n_rec:
        raise ValueError(f"train {train} / test {test} must be recording indices in 0..{n_rec - 1}")
    if test in train and not params.interleave:
        # With interleave the test views are the recording's odd frames, which no training view is:
        # a training condition's held-out poses (the same-condition control, same_condition_control).
        raise ValueError(f"test recording {test} is also a training recording; the paper tests on an unseen condition "
                         "(a training recording's own held-out poses need params.interleave=True)")
    if params.select:
        from sfaloc.localization.selection import choose, grid

        if not grid(method, params.readout):  # nothing to choose: the plain run (one cache entry)
            return run_method(method, ds, train, test, replace(params, select=False), seed, profile, use_cache)
        # choose the setting on the training conditions, then train on all of them and test once
        choice = _cached_choice(method, ds, train, test, params, seed, profile, use_cache)
        res = run_method(method, ds, train, test, replace(params, select=False, **choice["chosen"]), seed, profile,
                         use_cache)
        res.extra = {**res.extra, "selection": choice}
        return res
    key = {"method": method, "train": list(train), "test": int(test), "params": params.to_dict(), "seed": seed,
           "dataset": dataset_checksum(ds), "code": code_hash(method), "numerics": configuration_key()}
    path = cache_dir(profile) / f"{method}-{key['code'][:CODE_PREFIX]}-{digest(key, 20)}.npz"
    with _computing(path if use_cache else None):  # one process computes it, the others wait, then read it
        if use_cache and path.exists():
            try:
                return _load_result(path)
            except DAMAGED as err:
                discard_damaged(path, err)  # recompute
        stored = None
        if use_cache and method_of(method).is_sfa:
            # the model and its outputs, shared by every readout of it (see _model_outputs)
            no_readout = {"readout": None, "readout_options": None, "select": None}
            model_key = {**key, "params": {**params.to_dict(), **no_readout}, "code": code_hash(method, readout=False)}
            stem = f"{method}-{model_key['code'][:CODE_PREFIX]}-{digest(model_key, 20)}"
            stored = (path.with_name(stem + ".model.npz"), path.with_name(stem + ".outputs.npz"))
        res = _fit_predict(method, ds, train, test, params, seed, stored)
        # the one step that takes long enough (tens of seconds) to announce: a network fitted here (not
        # read from the cache, nor fitted by another process while this one waited for it)
        if method_of(method).family == "hierarchical" and res.model is not None:
            from sfaloc.progress import note

            note(f"trained {method} on condition(s) {list(train)} in {res.seconds:.0f} s (test: {test})")
        if use_cache:
            arrays = {k: getattr(res, k) for k in _ARRAYS}
            meta = {"method": method, "train": list(train), "test": test, "seconds": res.seconds, "extra": res.extra,
                    "key": key}
            if res.model_path is not None:
                meta["model_path"] = Path(res.model_path).name
            atomic.write_npz(path, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
        return res


def _cached_choice(method: str, ds, train: tuple, test: int, params: ModelParams, seed: int, profile: str,
                   use_cache: bool) -> dict:
    """:func:`sfaloc.localization.selection.choose`'s choice for one split, kept in the cache.

    The choice depends on the training conditions only, not on the test recording (its key has
    no test); a warm rerun reads it instead of scoring the grid again. A file that cannot be read
    as a choice is chosen again and replaced.
    """
    from sfaloc.localization.selection import choose

    key = {"choice": method, "train": list(train), "params": params.to_dict(), "seed": seed,
           "dataset": dataset_checksum(ds), "code": code_hash(method), "numerics": configuration_key()}
    path = cache_dir(profile) / f"{method}-choice-{key['code'][:CODE_PREFIX]}-{digest(key, 20)}.json"
    with _computing(path if use_cache else None):
        if use_cache and path.exists():
            try:
                choice = json.loads(path.read_text())
                if isinstance(choice, dict) and isinstance(choice.get("chosen"), dict):
                    return choice
            except DAMAGED as err:
                discard_damaged(path, err)  # choose again
        choice = choose(method, ds, train, params, run_method, validation_errors, seed, profile, test, use_cache)
        if use_cache:
            atomic.write_json(path, choice)
            choice = json.loads(path.read_text())  # one form whether read or made (tuples as lists)
        return choice


def prune_cache(profiles=None, dry_run: bool = False) -> tuple[int, int]:
    """Delete the experiment cache's entries that today's code cannot reach: every file of
    ``data/cache/<profile>/`` (every profile by default) whose name does not carry today's code
    identity of its method (a result, a choice, or a trained model and its outputs; a file of an
    older naming too). Returns ``(files, bytes)`` removed (or, with ``dry_run``, that would be)."""
    from sfaloc.paths import DATA, check_profile

    root = DATA / "cache"
    folders = [root / check_profile(p) for p in profiles] if profiles else sorted(p for p in root.glob("*") if p.is_dir())
    today = {m: {code_hash(m)[:CODE_PREFIX], code_hash(m, readout=False)[:CODE_PREFIX]} for m in METHODS}
    by_length = sorted(METHODS, key=len, reverse=True)  # "fourier-position" before "fourier"
    files = size = 0
    for folder in folders:
        for f in sorted(folder.glob("*")):
            if not f.is_file() or f.name.startswith("."):  # a run's temporary file: not ours to remove
                continue
            method = next((m for m in by_length if f.name.startswith(m + "-")), None)
            rest = f.name[len(method) + 1:] if method else ""
            rest = rest[len("choice-"):] if rest.startswith("choice-") else rest
            if method and rest[:CODE_PREFIX] in today[method] and rest[CODE_PREFIX:CODE_PREFIX + 1] == "-":
                continue
            files, size = files + 1, size + f.stat().st_size
            if not dry_run:
                f.unlink(missing_ok=True)
    return files, size


_ARRAYS = ("pred", "true", "errors", "train_outputs", "test_outputs", "train_positions", "delta",
           "in_sample_errors", "train_conditions", "novelty", "outside_m")


def _load_result(path: Path) -> RunResult:
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        arrays = {k: z[k] for k in _ARRAYS}
    model_path = str(path.with_name(meta["model_path"])) if meta.get("model_path") else None
    if model_path is not None and not Path(model_path).exists():
        raise ValueError(f"cached model {model_path} is missing")
    return RunResult(method=meta["method"], train=tuple(meta["train"]), test=meta["test"], seconds=meta["seconds"],
                     extra=meta["extra"], model_path=model_path, **arrays)


# --- the incremental protocol (its splits: sfaloc.localization.analysis) -------------------------
#: The methods that :func:`run_incremental`'s ``readouts`` read out again: the paper's two SFA models
#: (:attr:`sfaloc.localization.methods.Method.takes_readouts`).
READOUT_METHODS = tuple(name for name in METHODS if method_of(name).takes_readouts)


def method_and_readout(name: str) -> tuple[str, str]:
    """``(method, readout)`` of a row name: ``"<method>+<readout>"``, or a method (the paper's linear
    readout); :func:`sfaloc.localization.methods.method_of` says what is wrong with another name."""
    m = method_of(name)
    return m.base, m.readout


def run_incremental(ds, methods, n_repeats: int | None = None, seed: int = 0, max_n: int = 0,
                    params: ModelParams = ModelParams(), profile: str = "quick", show_progress: bool = True,
                    slow_methods=(), slow_ns=(), slow_repeats: int = 0, readouts=()):
    """Run every method on every incremental split; returns ``(rows, results)``.

    The splits are :func:`sfaloc.localization.analysis.incremental_splits`' ``n_repeats`` rotated
    orders (``None``: one per recording, leave-one-condition-out at the largest n). Repeat ``r``
    trains with seed ``seed + r`` (the shuffled control's order, the network's noise).

    ``readouts``: more readouts (names of :data:`sfaloc.localization.readout.READOUTS`, ours) of
    the methods of :data:`READOUT_METHODS` among ``methods``, run after them on the same splits:
    their rows and results are named ``<method>+<readout>`` (:func:`method_and_readout`); each
    reads the same cached model and outputs as the method's own run, so it trains nothing again.

    ``slow_methods`` (e.g. the hierarchical ones) run only for the n in ``slow_ns`` (empty:
    all) and the first ``slow_repeats`` repeats (0: all), to bound the paper profile's time.

    ``rows``: one dict per (method, repeat, n) with the split's training recordings (``train``,
    space-separated indices in training order) and test recording, the mean, median and 95th-percentile error and
    the in-sample mean error in metres, how far the furthest raw answer lay outside the area
    (``outside_max_m``, before it was bounded) and the training time; ``results``: the matching :class:`RunResult` objects, keyed
    ``(method, repeat, n)``.
    """
    from sfaloc.progress import progress

    splits = incremental_splits(len(ds.recordings), n_repeats, max_n)
    def wanted(m, s):
        if m not in slow_methods:
            return True
        return (not slow_ns or s["n"] in slow_ns) and (slow_repeats <= 0 or s["repeat"] < slow_repeats)

    jobs = [(m, "linear", s) for s in splits for m in methods if wanted(m, s)]
    for ro in readouts:
        jobs += [(m, ro, s) for s in splits for m in methods if m in READOUT_METHODS and wanted(m, s)]
    rows, results = [], {}
    it = progress(jobs, total=len(jobs), desc="incremental runs") if show_progress else jobs
    with _one_code_identity():  # one code identity for the whole batch
        for method, ro, s in it:
            name = method if ro == "linear" else f"{method}+{ro}"
            res = run_method(method, ds, s["train"], s["test"], params=replace(params, readout=ro) if ro != "linear" else params,
                             seed=seed + s["repeat"], profile=profile)
            results[(name, s["repeat"], s["n"])] = res
            rows.append({"method": name, "repeat": s["repeat"], "n": s["n"], "train": " ".join(map(str, s["train"])), "test": s["test"],
                         "mean_m": res.mean, "median_m": res.median, "p95_m": res.p95, "in_sample_m": res.in_sample_mean,
                         "outside_max_m": float(res.outside_m.max()), "train_s": res.seconds})
    return rows, results


def same_condition_control(ds, n_repeats: int | None = None, params: ModelParams = ModelParams(), seed: int = 0,
                           profile: str = "quick", method: str = "fourier-position") -> dict:
    """Does a change of condition degrade ``method``? Its same-condition control at n = 1.

    For each split at n = 1 (:func:`sfaloc.localization.analysis.incremental_splits`), ``method`` is
    trained on the even frames of the one training recording and tested on the odd frames
    (poses between the training poses, ``params.interleave``) of the unseen test recording and of
    the training recording itself. Returns ``{"unseen": [mean error per split], "same": [...],
    "splits": [...]}`` (metres), paired by split.
    """
    iparams = replace(params, interleave=True)
    splits = [s for s in incremental_splits(len(ds.recordings), n_repeats, 1) if s["n"] == 1]
    unseen, same = [], []
    for s in splits:
        unseen.append(run_method(method, ds, s["train"], s["test"], iparams, seed + s["repeat"], profile).mean)
        same.append(run_method(method, ds, s["train"], s["train"][0], iparams, seed + s["repeat"], profile).mean)
    return {"unseen": unseen, "same": same, "splits": splits}


def error_detail(results: dict, methods, n: int) -> list[dict]:
    """One row per method: its errors at ``n`` training conditions in detail, over the repeats.

    ``results``: :func:`run_incremental`'s ``{(method, repeat, n): RunResult}``. Each row has the
    mean over the repeats of the runs' mean, median and 95th-percentile test errors and of their
    mean error on the training images themselves (``in_sample_mean_m``: what the readout loses,
    without the unseen condition), the furthest any raw answer lay outside the area before it was
    bounded (``outside_max_m``), the fraction of test views whose raw answer was more than 1 m
    outside it (``far_outside_frac``), and the median novelty of the test views
    (:func:`sfaloc.localization.readout.novelty`). Metres; methods not run at ``n`` are left out.
    """
    rows = []
    for m in methods:
        runs = [r for (mm, _, nn), r in sorted(results.items(), key=lambda kv: kv[0][1]) if mm == m and nn == n]
        if not runs:
            continue
        rows.append({"method": m, "n": int(n), "repeats": len(runs),
                     "mean_m": float(np.mean([r.mean for r in runs])),
                     "median_m": float(np.mean([r.median for r in runs])),
                     "p95_m": float(np.mean([r.p95 for r in runs])),
                     "in_sample_mean_m": float(np.mean([r.in_sample_mean for r in runs])),
                     "outside_max_m": float(max(r.outside_m.max() for r in runs)),
                     "far_outside_frac": float(np.mean(np.concatenate([r.outside_m > 1.0 for r in runs]))),
                     "novelty_median": float(np.mean([np.median(r.novelty) for r in runs]))})
    return rows


def delta_of(chunks) -> np.ndarray:
    """Delta (mean squared difference per step) of standardised signals over chunks.

    ``chunks``: one (T, k) array or a list of them; no difference is taken across chunks.
    Each signal is scaled to zero mean and unit variance over all chunks first, so a white
    (shuffled) signal has Delta ~ 2 and a constant-within-chunk signal Delta 0.
    """
    chunks = [np.asarray(c, dtype=float).reshape(len(c), -1) for c in (chunks if isinstance(chunks, list) else [chunks])]
    allx = np.concatenate(chunks)
    mu, sd = allx.mean(0), allx.std(0)
    sd = np.where(sd > 0, sd, 1.0)
    diffs = np.concatenate([np.diff((c - mu) / sd, axis=0) for c in chunks if len(c) > 1])
    return np.mean(diffs ** 2, axis=0)


def variance_explained(outputs: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Fraction of each output's variance explained by a discrete label (one-way ANOVA R^2).

    ``outputs``: (N, k); ``labels``: (N,) ints (e.g. the position index or the condition).
    Returns (k,) in [0, 1]: between-group variance / total variance.
    """
    outputs = np.asarray(outputs, dtype=float)
    labels = np.asarray(labels)
    total = outputs.var(0)
    means = np.zeros_like(outputs)
    for lab in np.unique(labels):
        sel = labels == lab
        means[sel] = outputs[sel].mean(0)
    return np.where(total > 0, means.var(0) / np.where(total > 0, total, 1), 0.0)


def invariance_index(outputs: np.ndarray, place: np.ndarray, condition: np.ndarray) -> dict:
    """How much of a model's output variance follows the condition rather than the place.

    ``outputs``: (N, k) model outputs of images of several conditions; ``place``: (N,) int place
    label of each image (e.g. a bin along the route), ``condition``: (N,) int condition
    (recording) label. With :func:`variance_explained`, summed over the k outputs (each weighted
    by its variance):

    - ``place_fraction``: between-place variance / total variance,
    - ``condition_fraction``: between-condition variance / total variance,
    - ``index``: between-condition / between-place variance (0: the outputs ignore the condition;
      1: the condition moves them as much as the place does; ``inf`` when no place shows).
    """
    outputs = np.asarray(outputs, dtype=float).reshape(len(outputs), -1)
    if not (len(outputs) == len(place) == len(condition)):
        raise ValueError(f"outputs, place and condition need one row per image: {len(outputs)}, {len(place)}, "
                         f"{len(condition)}")
    var = outputs.var(0)
    total = float(var.sum())
    if total <= 0:
        raise ValueError("the outputs are constant: no variance to attribute")
    by_place = float((variance_explained(outputs, place) * var).sum())
    by_cond = float((variance_explained(outputs, condition) * var).sum())
    return {"place_fraction": by_place / total, "condition_fraction": by_cond / total,
            "index": by_cond / by_place if by_place > 0 else float("inf")}
