"""What a localizer costs against the size of its map: memory and time per frame.

A robot that keeps learning adds recordings. The nearest-neighbour map stores every training
view's features, so its memory and its search time per frame grow with them; an SFA model with a
fixed-size readout (linear, RBF, codebook) has a size fixed by its parameters, whatever the
number of recordings it was trained on. :func:`localization_cost` measures both, for 1..N
training recordings of one dataset, in one run (so the ratios are comparable; absolute times
depend on the machine).

Measured per method and number of training recordings n (recordings 0..n-1, the paper's
natural order, test recording n):

- ``model_bytes``: bytes of every array the method must keep to localize (SFA model +
  readout; for the map: the training features and positions);
- ``seconds_per_frame``: median time to turn one frame's features into a position (the stages
  after the features: SFA + readout, or the map's search), one frame at a time as on the robot;
  the unwrap and the features cost the same for every Fourier-based method (notebook 07 times them);
- ``mean_m``: the run's mean error on the unseen recording (from
  :func:`sfaloc.localization.experiment.run_method`, cached).
"""
from __future__ import annotations

import time

import numpy as np

from sfaloc.localization.experiment import ModelParams, recording_inputs, run_method
from sfaloc.localization.readout import make_readout

__all__ = ["localization_cost", "time_per_frame"]


def time_per_frame(localize, frames: np.ndarray, repeats: int = 3) -> float:
    """Median seconds of ``localize(frame)`` over the rows of ``frames`` (``(M, d)``), ``repeats`` passes."""
    frames = np.asarray(frames)
    if frames.ndim != 2 or len(frames) == 0:
        raise ValueError(f"frames must be a non-empty (M, d) array, got shape {frames.shape}")
    times = []
    for _ in range(int(repeats)):
        for f in frames:
            t = time.perf_counter()
            localize(f)
            times.append(time.perf_counter() - t)
    return float(np.median(times))


def localization_cost(ds, ns, readouts=("linear", "rbf", "codebook", "knn"), params: ModelParams = ModelParams(),
                      frames: int = 100, repeats: int = 3, profile: str = "quick", seed: int = 0) -> list[dict]:
    """Memory and time per frame of the Fourier SFA model (with each readout) and of the map.

    Args:
        ds: a loaded dataset (:class:`sfaloc.world.dataset.Dataset`).
        ns: numbers of training recordings, each in ``1..len(ds.recordings) - 1``.
        readouts: readouts of the SFA model (:data:`sfaloc.localization.readout.READOUTS`).
        params: the models' parameters (``params.readout`` is replaced by each of ``readouts``).
        frames: test frames timed (the first ``frames`` of the test recording).
        repeats: timing passes over them.
    Returns:
        rows of ``method`` (``fourier-position+<readout>`` or ``nn-fourier``), ``n``,
        ``train_images``, ``stores_training``, ``model_bytes``, ``seconds_per_frame``, ``mean_m``.
    """
    from dataclasses import replace

    from sfaloc.localization.probe import training_map

    n_rec = len(ds.recordings)
    ns = [int(n) for n in ns]
    if not ns or any(not 1 <= n < n_rec for n in ns):
        raise ValueError(f"ns must be numbers of training recordings in 1..{n_rec - 1}, got {ns}")
    if frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    rows = []
    for n in ns:
        train, test = tuple(range(n)), n
        test_x = recording_inputs(ds, test, "fourier", params)[:frames]
        for name in readouts:
            res = run_method("fourier-position", ds, train, test, params=replace(params, readout=name), seed=seed,
                             profile=profile)
            model = res.load_model()
            # the run's readout, fitted again on the run's outputs (deterministic: the same answers)
            readout = make_readout(name).fit(res.train_outputs, res.train_positions)
            rows.append({"method": f"fourier-position+{name}", "n": n, "train_images": len(res.train_positions),
                         "stores_training": bool(type(readout).stores_training),
                         "model_bytes": int(model.nbytes + readout.nbytes),
                         "seconds_per_frame": time_per_frame(lambda f: readout.predict(model.transform_one(f)[None]),
                                                             test_x, repeats),
                         "mean_m": res.mean})
        res = run_method("nn-fourier", ds, train, test, params=replace(params, readout="linear"), seed=seed,
                         profile=profile)
        nn, train_x = training_map(ds, train, params)
        rows.append({"method": "nn-fourier", "n": n, "train_images": len(train_x), "stores_training": True,
                     "model_bytes": int(nn.train_features_.nbytes + nn.train_xy_.nbytes),
                     "seconds_per_frame": time_per_frame(lambda f: nn.predict(f[None]), test_x, repeats),
                     "mean_m": res.mean})
    return rows
