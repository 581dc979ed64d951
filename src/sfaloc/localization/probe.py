"""A trained run applied to views its dataset does not hold (notebook 11's harder tests).

:func:`sfaloc.localization.experiment.run_method` trains a method and tests it on one recording.
:func:`localize_panoramas` takes the same trained run and localizes any other panoramas of the
same world (e.g. rendered beside the route, or under fog: :mod:`sfaloc.world.probes`) exactly as
the run localized its test recording: the same features, model, readout (fitted again on the
run's stored training outputs, which gives the same readout), bounding to the area and novelty.
"""
from __future__ import annotations

import numpy as np

from sfaloc.localization.experiment import ModelParams, RunResult, panorama_inputs, recording_inputs
from sfaloc.localization.methods import method_of
from sfaloc.localization.readout import bounded_answers

__all__ = ["localize_panoramas", "panoramas_of", "training_map"]


def training_map(ds, train, params: ModelParams, kind: str = "fourier"):
    """The nearest-neighbour map of recordings ``train`` of ``ds``: every view's features of
    ``kind`` (``"fourier"`` or ``"hog"``, with ``params``' settings) with its true position, as
    the ``nn-*`` run stores them (the order of the views does not change a nearest-neighbour
    answer). Returns ``(map, train_features (N, d))``: a fitted
    :class:`~sfaloc.localization.baselines.NearestNeighbourLocalizer`."""
    from sfaloc.localization.baselines import NearestNeighbourLocalizer

    train_x = np.concatenate([recording_inputs(ds, r, kind, params) for r in train])
    train_xy = np.concatenate([ds.recordings[r].poses[:, :2] for r in train])
    return NearestNeighbourLocalizer(k=params.nn_k).fit(train_x, train_xy), train_x


def panoramas_of(omni: np.ndarray) -> np.ndarray:
    """Grey 600 x 60 panoramas ``(K, 60, 600)`` uint8 of omnidirectional views ``(K, R, R, 3)``,
    made as the dataset makes its own (grey first, then unwrapped: :mod:`sfaloc.world.dataset.assemble`)."""
    from sfaloc.world.unwrap import make_unwrap_maps, to_grey, unwrap

    omni = np.asarray(omni)
    if omni.ndim != 4 or omni.shape[-1] != 3 or omni.shape[1] != omni.shape[2]:
        raise ValueError(f"omni must be (K, R, R, 3) RGB omnidirectional views, got shape {omni.shape}")
    maps = make_unwrap_maps(omni.shape[1])
    return np.stack([unwrap(to_grey(o), maps) for o in omni])


def localize_panoramas(res: RunResult, ds, panoramas: np.ndarray, params: ModelParams) -> dict:
    """Answers of the trained run ``res`` (of ``ds`` with ``params``) for ``panoramas`` ``(K, 60, 600)``.

    Methods: the SFA models (``fourier-*``, ``hierarchical-*``, with ``params.readout``) and the
    nearest-neighbour maps (``nn-fourier*``, ``nn-hog-selected``: the map is the run's training
    recordings). A setting
    the run chose on its training conditions (``res.extra["selection"]``) is applied as it was. Returns
    ``{"pred": (K, 2) metres inside the area, "outside_m": (K,), "novelty": (K,)}`` as
    :class:`RunResult` defines them.
    """
    from sfaloc.localization.readout import make_readout, novelty

    from dataclasses import replace

    sel = res.extra.get("selection") if isinstance(res.extra, dict) else None
    if sel:
        params = replace(params, select=False, **sel["chosen"])
    m = method_of(res.method)
    kind = m.family
    if kind not in ("fourier", "hierarchical", "nn"):
        raise ValueError(f"{res.method}: only the SFA models and the nearest-neighbour maps localize new views here")
    if params.interleave:
        raise ValueError("params.interleave: a run on half of each recording; use the run's own parameters "
                         "without interleave")
    pano = np.asarray(panoramas)
    if pano.ndim != 3:
        raise ValueError(f"panoramas must be (K, H, W) grey, got shape {pano.shape}")
    x = panorama_inputs(pano, m.inputs, params)
    if kind == "nn":
        nn, train_x = training_map(ds, res.train, params, m.inputs)
        raw = nn.predict(x)
        novel = novelty(x, train_x)
    else:
        out = res.load_model().transform(x)
        readout = make_readout(params.readout, **dict(params.readout_options))
        raw = readout.fit(res.train_outputs, res.train_positions).predict(out)
        novel = novelty(out, res.train_outputs)
    pred, outside = bounded_answers(raw)
    return {"pred": pred, "outside_m": outside, "novelty": novel}
