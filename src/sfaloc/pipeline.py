"""Localization of one omnidirectional image, end to end, as a robot would run it.

A trained model + its regression become a :class:`Localizer`: ``localize(omni) -> (x, y)``
runs unwrap -> features -> SFA -> regression on one image in memory. It is what the paper's
ARM argument (Sec. V) is about, and what notebook 07 times stage by stage.

The stages are exactly those of the dataset and the experiment (``unwrap.to_grey`` then
``unwrap.unwrap``, ``fourier.fourier_features``, the model's ``transform``, the
regression's ``predict``), so a localizer gives the same positions as the experiment
(tests/test_pipeline.py checks it on the quick dataset).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .unwrap import UnwrapMaps, make_unwrap_maps, to_grey, unwrap


@dataclass
class Localizer:
    """A trained model and regression, ready to localize single images.

    Attributes:
        kind: ``"fourier"`` (features + two-step SFA) or ``"hierarchical"`` (raw panorama).
        model: a fitted :class:`sfaloc.sfa.TwoStepSFA` or :class:`sfaloc.hierarchy.HierarchicalSFA`.
        regressor: a fitted :class:`sfaloc.regression.LinearRegressor`.
        maps: unwrap maps for the omnidirectional image size.
    """

    kind: str
    model: object
    regressor: object
    maps: UnwrapMaps
    n_rows: int = 30
    n_coeffs: int = 15

    STAGES = ("unwrap", "features", "sfa", "regression")

    def _stages(self, omni: np.ndarray):
        from .fourier import fourier_features

        pano = unwrap(to_grey(omni), self.maps)
        yield "unwrap", pano
        feat = fourier_features(pano, self.n_rows, self.n_coeffs) if self.kind == "fourier" else pano[None]
        yield "features", feat
        s = self.model.transform(feat)
        yield "sfa", s
        yield "regression", self.regressor.predict(s)

    def localize(self, omni: np.ndarray) -> np.ndarray:
        """(2,) predicted (x, y) in metres of one (R, R, 3) uint8 omnidirectional image."""
        out = None
        for _, out in self._stages(omni):
            pass
        return out[0]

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


def make_localizer(kind: str, model, regressor, omni_size: int, n_rows: int = 30, n_coeffs: int = 15) -> Localizer:
    """A :class:`Localizer` for omnidirectional images of ``omni_size`` px."""
    if kind not in ("fourier", "hierarchical"):
        raise ValueError(f"kind must be 'fourier' or 'hierarchical', got {kind!r}")
    return Localizer(kind, model, regressor, make_unwrap_maps(omni_size), n_rows, n_coeffs)
