"""Localization of one omnidirectional image, end to end, as a robot would run it.

A trained model + its regression become a :class:`Localizer`: ``localize(omni) -> (x, y)``
runs unwrap -> features -> SFA -> regression on one image in memory. It is what the paper's
ARM argument (Sec. V) is about, and what notebook 07 times stage by stage.

**Hierarchical model**: exactly the experiment's stages (``unwrap.to_grey`` then
``unwrap.unwrap`` into the 600 x 60 panorama, the model's ``transform``, the regression's
``predict``), so it gives the experiment's positions. Like the experiment
(:func:`sfaloc.localization.readout.bounded_answers`), both kinds keep an answer inside the
robot's known area: a raw answer outside it is moved to the nearest point of the area.

**Fourier model**: the features only need the 300 x 30 grey panorama that
:func:`sfaloc.localization.fourier.fourier_features` makes by averaging 2 x 2 blocks of the 600 x 60 one.
The robot path unwraps the colour image *straight into* 300 x 30 (a quarter of the remap's
work, and grey conversion of 9 000 instead of 90 000 pixels; fewer ``n_rows`` are then
area-averaged from these 30 as the features do), takes the row magnitudes in float32 and runs
the model's :meth:`~sfaloc.sfa.TwoStepSFA.transform_one`. Its sample points are
the centres of the 2 x 2 blocks (shifted by half a 600-px column, which changes phases only, not
magnitudes), so its features are the experiment's up to the difference between one bilinear
sample and the mean of four (about 0.5 % of the feature norm on the paper's renders). That is
our choice for the robot, made for speed; its effect on the positions is measured, not assumed:
:func:`prediction_agreement` (reported by notebook 07 and checked in tests/localization/test_localizer.py).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from sfaloc.localization.fourier import dft_basis, row_magnitudes
from sfaloc.localization.readout import bound_to_area
from sfaloc.world.trajectory import AREA_SIZE
from sfaloc.world.unwrap import PANO_HEIGHT, UnwrapMaps, make_unwrap_maps, to_grey, unwrap


@dataclass
class Localizer:
    """A trained model and regression, ready to localize single images.

    Attributes:
        kind: ``"fourier"`` (features + two-step SFA) or ``"hierarchical"`` (raw panorama).
        model: a fitted :class:`sfaloc.sfa.TwoStepSFA` or :class:`sfaloc.sfa.hierarchy.HierarchicalSFA`.
        regressor: a fitted :class:`sfaloc.localization.regression.LinearRegressor`.
        maps: unwrap maps for the omnidirectional image size: into the 600 x 60 panorama
            (hierarchical) or straight into the ``n_cols`` x 30 grid from which the Fourier
            features' ``n_rows`` are taken (fourier).
        basis: fourier only: (n_cols, 2 n_coeffs) float32 DFT basis of the kept frequencies.
    """

    kind: str
    model: object
    regressor: object
    maps: UnwrapMaps
    basis: np.ndarray | None = None
    feature_shape: tuple | None = None  # fourier only: (n_rows, n_cols) of the reduced panorama

    STAGES = ("unwrap", "features", "sfa", "regression")

    def _stages(self, omni: np.ndarray):
        omni = np.asarray(omni)
        _prefetch(omni)
        if self.kind == "fourier":
            small = to_grey(unwrap(omni, self.maps))  # (H/2, n_cols) uint8
            if small.shape != self.feature_shape:  # fewer rows than H/2: average them as the features do
                small = cv2.resize(small, self.feature_shape[::-1], interpolation=cv2.INTER_AREA)
            yield "unwrap", small
            # float32 product (faster than float64: make bench), float64 out: the SFA weights are
            # float64 and a mixed-dtype product would skip BLAS.
            feat = row_magnitudes(small.astype(np.float32), self.basis).astype(np.float64).ravel()
            yield "features", feat
            s = self.model.transform_one(feat)
            yield "sfa", s
            yield "regression", bound_to_area(self.regressor.predict_one(s)[None], AREA_SIZE / 2)[0]
        else:
            pano = unwrap(to_grey(omni), self.maps)
            yield "unwrap", pano
            yield "features", pano  # the hierarchical model's input is the panorama itself
            s = self.model.transform(pano[None])
            yield "sfa", s
            yield "regression", bound_to_area(self.regressor.predict(s), AREA_SIZE / 2)[0]

    def localize(self, omni: np.ndarray) -> np.ndarray:
        """(2,) predicted (x, y) in metres of one (R, R, 3) uint8 omnidirectional image."""
        out = None
        for _, out in self._stages(omni):
            pass
        return out

    def localize_many(self, omni_images) -> np.ndarray:
        """(N, 2) predicted positions of an iterable of omnidirectional images, one at a time."""
        return np.array([self.localize(o) for o in omni_images]).reshape(-1, 2)

    def time_stages(self, omni_images, repeats: int = 3) -> dict:
        """Median seconds per image of each stage (and ``total``) over the images, ``repeats`` times."""
        times = {k: [] for k in self.STAGES}
        for _ in range(repeats):
            for img in omni_images:
                t = time.perf_counter()
                for name, _ in self._stages(img):
                    now = time.perf_counter()
                    times[name].append(now - t)
                    t = now
        med = {k: float(np.median(v)) for k, v in times.items()}
        med["total"] = float(sum(med.values()))
        return med


def _prefetch(img: np.ndarray) -> None:
    """Read one byte per 64-byte cache line of ``img``, in address order.

    A fresh camera frame is not in cache. Read in address order, the hardware prefetcher
    streams it in; remap's ring-shaped reads would otherwise wait on the cache misses one by
    one (notebook 07 times the unwrap stage).
    """
    if img.flags.c_contiguous:
        img.reshape(-1)[::64].max()


def make_localizer(kind: str, model, regressor, omni_size: int, n_rows: int = 30, n_coeffs: int = 15,
                   n_cols: int = 300, include_dc: bool = True) -> Localizer:
    """A :class:`Localizer` for omnidirectional images of ``omni_size`` px.

    ``n_rows``, ``n_coeffs``, ``n_cols``, ``include_dc``: the Fourier features the model was
    trained on (:func:`sfaloc.localization.fourier.fourier_features`); ignored for the hierarchical model.
    """
    if kind == "fourier":
        if not 1 <= n_rows <= PANO_HEIGHT // 2:
            raise ValueError(f"n_rows must be in 1..{PANO_HEIGHT // 2} for the robot path, got {n_rows}")
        maps = make_unwrap_maps(omni_size, pano_width=n_cols, pano_height=PANO_HEIGHT // 2)
        basis = dft_basis(n_cols, 0 if include_dc else 1, n_coeffs).astype(np.float32)
        return Localizer(kind, model, regressor, maps, basis, (n_rows, n_cols))
    if kind == "hierarchical":
        return Localizer(kind, model, regressor, make_unwrap_maps(omni_size))
    raise ValueError(f"kind must be 'fourier' or 'hierarchical', got {kind!r}")


def prediction_agreement(pred_robot: np.ndarray, pred_experiment: np.ndarray, true_xy: np.ndarray) -> dict:
    """How far the robot path's positions are from the experiment's, on the same images.

    All arrays (N, 2) in metres. Returns the median and maximum distance between the two
    predictions and the mean localization error of each.
    """
    from sfaloc.localization.regression import localization_errors

    d = localization_errors(pred_robot, pred_experiment)
    return {"median_diff_m": float(np.median(d)), "max_diff_m": float(d.max()),
            "mean_error_robot_m": float(localization_errors(pred_robot, true_xy).mean()),
            "mean_error_experiment_m": float(localization_errors(pred_experiment, true_xy).mean())}
