"""Settings chosen inside the training conditions: never with the test condition.

Several methods have a setting that someone has to choose: the codebook readout's number of
prototypes and neighbours, the RBF readout's ridge, the kNN readout's k, the maps' number of
neighbours and whether their features are brightness-normalised, the gradient-histogram map's
number of bands. :func:`choose` chooses each one the
same way, for our methods and the baselines alike, from the split's ``n`` training conditions only:

1. hold out one training condition ``v`` (up to :data:`MAX_FOLDS` of them, spread evenly over the
   training order), train the method with every candidate setting on the other ``n - 1``
   conditions (in their training order) and measure its mean error on ``v``;
2. choose the candidate with the smallest mean error over the held-out conditions (ties: the one
   listed first, the grid's default);
3. the caller trains on all ``n`` conditions with that setting and tests once on the unseen one.

The runs are made by what the caller passes (:func:`sfaloc.localization.experiment.run_method`,
which calls :func:`choose` wherever a method has a setting to choose, and
:func:`sfaloc.localization.experiment.validation_errors`, which scores a fold's candidates from one
trained model), so that this module stays below the experiment. A fold's score is exactly the mean
error of the whole run that the candidate would make (tested); only what the score does not need
is left out (novelty, errors on the training images), which made the selection's folds most of the
time of notebooks 06, 09 and 10.

With one training condition there is nothing to hold out: the grid's first candidate (our
default, declared before any run) is used, and the choice says so.

One exception, stated: the hierarchical network is not trained again per fold (each training
takes tens of seconds and the folds would multiply the notebook's time several times over). For
it the held-out condition is held out of the *readout* only: the readout is fitted on the network's
outputs of the other training conditions and scored on the held-out condition's outputs, of a
network that was trained on all ``n``. Its validation errors are therefore optimistic, and are
reported as such.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from sfaloc.localization.hog import BAND_CHOICES
from sfaloc.localization.methods import method_of

#: At most this many training conditions are held out in turn (evenly spread over the order).
MAX_FOLDS = 3

#: The candidates of each chosen setting: ``{(kind, readout): [ModelParams field values]}``. The
#: first candidate is the default, used where nothing can be held out; a readout's own parameters are
#: ``readout_options`` (:func:`sfaloc.localization.readout.make_readout`).
_READOUT_GRIDS = {
    "codebook": [{"n_centres": c, "k": k} for c, k in ((500, 3), (500, 1), (200, 3), (200, 1))],
    "rbf": [{"alpha": a} for a in (1e-3, 1e-4, 1e-2)],
    "knn": [{"k": k} for k in (5, 1, 3, 10)],
    "quadratic": [{"alpha": a} for a in (1e-6, 1e-3)],
}
#: The map's candidates: neighbours averaged, and raw or row-normalised magnitudes.
MAP_GRID = [{"nn_k": k, "normalise": nm} for nm in (False, True) for k in (1, 3, 5)]
#: The gradient-histogram map's: the same, and the descriptor's horizontal bands
#: (:data:`sfaloc.localization.hog.BAND_CHOICES`: 15 of 4 rows first, our default; 6 of 10 rows;
#: 30 of 2 rows).
HOG_GRID = [{"hog_bands": b, **c} for b in BAND_CHOICES for c in MAP_GRID]
#: The grid of a map whose settings are chosen, by what it reads (Method.inputs).
_MAP_GRIDS = {"fourier": MAP_GRID, "hog": HOG_GRID}


def grid(method: str, readout: str) -> list[dict]:
    """The candidates (ModelParams field values) :func:`choose` tries for ``method`` read out by
    ``readout``; empty when nothing is chosen (the paper's linear readout, the raw map)."""
    m = method_of(method)
    if m.is_map:
        return [dict(c) for c in _MAP_GRIDS[m.inputs]] if m.selects else []
    return [{"readout_options": tuple(sorted(c.items()))} for c in _READOUT_GRIDS.get(readout, [])]


def folds(train: tuple) -> list[int]:
    """The training conditions held out in turn: up to :data:`MAX_FOLDS`, evenly spread over the
    training order (all of them for ``n <= MAX_FOLDS``; none for ``n = 1``)."""
    n = len(train)
    if n < 2:
        return []
    if n <= MAX_FOLDS:
        return list(train)
    return [train[int(round(i * (n - 1) / (MAX_FOLDS - 1)))] for i in range(MAX_FOLDS)]


def describe_candidate(c: dict) -> str:
    """A candidate in words: ``"n_centres=500, k=3"``."""
    items = list(c.get("readout_options", ())) + [(k, v) for k, v in c.items() if k != "readout_options"]
    return ", ".join(f"{k}={v}" for k, v in items)


def choose(method: str, ds, train, params, run, validate, seed: int = 0, profile: str = "quick",
           test: int | None = None, use_cache: bool = True) -> dict | None:
    """Choose ``method``'s setting (with ``params.readout``) on the training conditions ``train``.

    ``run``: ``run(method, ds, train, test, params, seed, profile, use_cache) -> RunResult``, as
    :func:`sfaloc.localization.experiment.run_method` (the hierarchical network's readout-only
    folds read its outputs). ``validate``: ``validate(method, ds, train, held, candidates, params,
    seed, profile, use_cache) -> [mean error per candidate]``, as
    :func:`sfaloc.localization.experiment.validation_errors`, which scores one fold's candidates
    (each score the mean error of the whole run that candidate would make).

    ``test``: the split's test recording, used for one thing only: the hierarchical network's
    model trained on all of ``train`` is the split's own (cached) one, whose training outputs do
    not depend on the test images. Nothing of the test recording is scored.

    Returns ``None`` when the method has nothing to choose (:func:`grid`), else
    ``{"chosen": candidate, "chosen_text", "scores": [{"candidate", "validation_mean_m"}],
    "held_out": [conditions], "how": text}``; the candidate is a dict of ModelParams values.
    """
    cands = grid(method, params.readout)
    if not cands:
        return None
    train = tuple(int(t) for t in train)
    held = folds(train)
    base = replace(params, select=False)
    if not held:
        return {"chosen": cands[0], "chosen_text": describe_candidate(cands[0]), "scores": [], "held_out": [],
                "how": "one training condition: nothing to hold out, the default"}
    kind = method_of(method).family
    if kind == "hierarchical":
        errs = [_readout_only(method, ds, train, held, replace(base, **c), run, seed, profile, test, use_cache)
                for c in cands]
    else:  # errs[candidate][fold]
        errs = np.array([validate(method, ds, tuple(t for t in train if t != v), v, cands, base, seed, profile,
                                  use_cache) for v in held]).T.tolist()
    scores = [{"candidate": describe_candidate(c), "validation_mean_m": float(np.mean(e))} for c, e in zip(cands, errs)]
    best = int(np.argmin([s["validation_mean_m"] for s in scores]))  # first of equals: the default
    how = ("held out of the readout only (the network trained on all n)" if kind == "hierarchical"
           else "trained on the other training conditions")
    return {"chosen": cands[best], "chosen_text": describe_candidate(cands[best]), "scores": scores,
            "held_out": held, "how": how}


def _readout_only(method, ds, train, held, params, run, seed, profile, test, use_cache) -> list[float]:
    """Mean errors on each held-out training condition of ``params``' readout fitted on the other
    conditions' outputs of ``method``'s model trained on all of ``train`` (answers kept inside the
    area, as every run's are)."""
    from sfaloc.localization.readout import bounded_answers, make_readout
    from sfaloc.localization.regression import localization_errors

    # The model trained on all n: the split's own (its training outputs do not depend on the test recording).
    other = test if test is not None else next(r for r in range(len(ds.recordings)) if r not in train)
    res = run(method, ds, train, other, replace(params, readout="linear", readout_options=()), seed, profile, use_cache)
    cond = res.train_conditions
    errs = []
    for v in held:
        fit, val = cond != v, cond == v
        ro = make_readout(params.readout, **dict(params.readout_options)).fit(res.train_outputs[fit],
                                                                             res.train_positions[fit])
        pred, _ = bounded_answers(ro.predict(res.train_outputs[val]))
        errs.append(float(localization_errors(pred, res.train_positions[val]).mean()))
    return errs


def selection_rows(results: dict) -> list[dict]:
    """One row per run that chose a setting: ``results`` as ``{(name, repeat, n): RunResult}``
    (:func:`sfaloc.localization.experiment.run_incremental`). Columns: ``method``, ``n``, ``repeat``,
    ``train``, ``test``, ``held_out``, ``chosen``, ``how`` and ``validation`` (every candidate's
    mean error on the held-out training conditions, metres, in the grid's order)."""
    rows = []
    for (name, rep, n), res in sorted(results.items(), key=lambda kv: (kv[0][0], kv[0][2], kv[0][1])):
        sel = res.extra.get("selection") if isinstance(res.extra, dict) else None
        if not sel:
            continue
        rows.append({"method": name, "n": int(n), "repeat": int(rep), "train": " ".join(map(str, res.train)),
                     "test": int(res.test), "held_out": " ".join(map(str, sel["held_out"])) or "none",
                     "chosen": sel["chosen_text"], "how": sel["how"],
                     "validation": "; ".join(f"{s['candidate']}: {s['validation_mean_m']:.3f}" for s in sel["scores"])
                     or "none"})
    return rows


def chosen_counts(rows: list[dict]) -> list[dict]:
    """How often each setting was chosen, per method and n (rows of :func:`selection_rows`)."""
    counts: dict = {}
    for r in rows:
        key = (r["method"], r["n"], r["chosen"])
        counts[key] = counts.get(key, 0) + 1
    return [{"method": m, "n": n, "chosen": c, "splits": k} for (m, n, c), k in sorted(counts.items())]
