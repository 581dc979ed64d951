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
The robot path unwraps the colour image *straight into* 300 x 30 with one ``cv2.remap`` on
fixed-point maps (a quarter of the remap's work, and grey conversion of 9 000 instead of 90 000
pixels; fewer ``n_rows`` are then area-averaged from these 30 as the features do). Its sample
points are the centres of the 2 x 2 blocks (shifted by half a 600-px column, which changes phases
only, not magnitudes), so its features are the experiment's up to the difference between one
bilinear sample and the mean of four (about 0.5 % of the feature norm on the paper's renders).
That is our choice for the robot, made for speed; its effect on the positions is measured, not
assumed: :func:`prediction_agreement` (reported by notebook 07 and checked in
tests/localization/test_localizer.py).

Per frame the Fourier path then runs a few library calls on buffers it owns
(:class:`_FourierFrame`, one per :class:`Localizer`, allocated once): the row spectra by one
``cv2.dft`` (float32, every row at once), their magnitudes at the kept frequencies by one
``np.abs`` of a complex view, the two SFA steps as two products (:meth:`~sfaloc.sfa.TwoStepSFA.folded`) and the regression as a
third. It computes what :meth:`Localizer.reference_stages` computes with the library's
per-frame functions (:func:`~sfaloc.world.unwrap.unwrap`, :func:`~sfaloc.world.unwrap.to_grey`,
:func:`~sfaloc.localization.fourier.row_magnitudes`, :meth:`~sfaloc.sfa.TwoStepSFA.transform_one`,
``predict_one``, :func:`~sfaloc.localization.readout.bound_to_area`), in another order of
rounding: the same grey bytes, features within 1e-7 of their norm, positions within about
1e-5 m (measured and tested: tests/localization/test_localizer.py), in about 0.7 of the time
per frame (``python -m sfaloc.localization.timing`` times both side by side). What is left is
mostly the remap itself and reading the frame into cache. Grey first (converting only the
rectangles that hold the band's ring, about half of a 300 px frame) and then a one-channel remap
was tried and measured slower here (80 against 75 us for the unwrap stage, one paired run; not kept):
``cv2.cvtColor`` costs about 0.5 ns a pixel, more than the colour remap saves.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from sfaloc.localization.fourier import dft_basis, row_magnitudes
from sfaloc.localization.readout import bound_to_area
from sfaloc.sfa import TwoStepSFA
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
        basis: fourier only: (n_cols, 2 n_coeffs) float32 DFT basis of the kept frequencies
            (used by :meth:`reference_stages`).
        feature_shape: fourier only: (n_rows, n_cols) of the reduced panorama.
        first_frequency: fourier only: the lowest kept frequency (0 with the DC term, else 1).

    A Fourier localizer owns its per-frame buffers: give each thread its own (copies, pickles
    and :func:`dataclasses.replace` get buffers of their own; they may share the model). The
    arrays that :meth:`stages` yields for its first three stages are those buffers, overwritten
    by the next frame; :meth:`localize` returns a new array.
    """

    kind: str
    model: object
    regressor: object
    maps: UnwrapMaps
    basis: np.ndarray | None = None
    feature_shape: tuple | None = None
    first_frequency: int = 0

    STAGES = ("unwrap", "features", "sfa", "regression")

    def __post_init__(self):
        self._frame = _FourierFrame(self) if self.kind == "fourier" else None

    # Copies and pickles leave the buffers out and build them anew: a shallow copy would share
    # them, and a deep copy or a pickle would copy each array apart, no longer views of each other.
    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_frame"}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.__post_init__()

    def stages(self, omni: np.ndarray):
        """Yield ``(stage name, its output)`` for one (R, R, 3) uint8 image, in :attr:`STAGES` order.

        Fourier: the (n_rows, n_cols) uint8 grey grid, the (n_rows * n_coeffs,) float64 features,
        the (output_dim,) slow features and the (2,) position in metres. Hierarchical: the
        (60, 600) uint8 panorama (twice: it is the model's input), the (1, output_dim) slow
        features and the position.
        """
        omni = self._check_frame(omni)
        if self._frame is not None:
            return self._frame.stages(omni)
        return self._hierarchical_stages(omni)

    def reference_stages(self, omni: np.ndarray):
        """:meth:`stages` composed of the library's per-frame functions, with their checks and
        allocations: what the fast Fourier path must equal (tests) and is timed against
        (``python -m sfaloc.localization.timing``). The hierarchical path has only this one."""
        omni = self._check_frame(omni)
        if self.kind != "fourier":
            yield from self._hierarchical_stages(omni)
            return
        _prefetch(omni)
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

    def _hierarchical_stages(self, omni: np.ndarray):
        _prefetch(omni)
        pano = unwrap(to_grey(omni), self.maps)
        yield "unwrap", pano
        yield "features", pano  # the hierarchical model's input is the panorama itself
        s = self.model.transform(pano[None])
        yield "sfa", s
        yield "regression", bound_to_area(self.regressor.predict(s), AREA_SIZE / 2)[0]

    def _check_frame(self, omni) -> np.ndarray:
        """``omni`` as a C-contiguous (R, R, 3) uint8 array, or a ``ValueError`` that says what is wrong."""
        if type(omni) is not np.ndarray:
            omni = np.asarray(omni)
        n = self.maps.omni_size
        if omni.shape != (n, n, 3) or omni.dtype != np.uint8:
            raise ValueError(f"expected a {n} x {n} RGB image as a ({n}, {n}, 3) uint8 array, got shape "
                             f"{omni.shape} and dtype {omni.dtype}")
        return omni if omni.flags.c_contiguous else np.ascontiguousarray(omni)

    def localize(self, omni: np.ndarray) -> np.ndarray:
        """(2,) predicted (x, y) in metres of one (R, R, 3) uint8 omnidirectional image."""
        out = None
        for _, out in self.stages(omni):
            pass
        return out

    def localize_many(self, omni_images) -> np.ndarray:
        """(N, 2) predicted positions of an iterable of omnidirectional images, one at a time."""
        return np.array([self.localize(o) for o in omni_images]).reshape(-1, 2)

    def time_stages(self, omni_images, repeats: int = 3, reference: bool = False) -> dict:
        """Median seconds per image of each stage (and ``total``) over the images, ``repeats`` times;
        ``reference``: of :meth:`reference_stages` instead of :meth:`stages`."""
        stages = self.reference_stages if reference else self.stages
        times = {k: [] for k in self.STAGES}
        for _ in range(repeats):
            for img in omni_images:
                t = time.perf_counter()
                for name, _ in stages(img):
                    now = time.perf_counter()
                    times[name].append(now - t)
                    t = now
        med = {k: float(np.median(v)) for k, v in times.items()}
        med["total"] = float(sum(med.values()))
        return med


class _FourierFrame:
    """The Fourier path's buffers and constants, built once for one :class:`Localizer`.

    Nothing here is shared with another localizer; nothing is allocated per frame but the
    returned position. The stages equal :meth:`Localizer.reference_stages` up to rounding.
    """

    def __init__(self, loc: Localizer):
        maps, (n_rows, n_cols) = loc.maps, loc.feature_shape
        h, first = maps.pano_height, loc.first_frequency
        n_coeffs = loc.basis.shape[1] // 2
        self.maps, self.resize = maps, n_rows != h
        self.colour = np.empty((h, n_cols, 3), np.uint8)
        self.grey = np.empty((h, n_cols), np.uint8)
        self.small = np.empty((n_rows, n_cols), np.uint8) if self.resize else self.grey
        self.rows = np.zeros((n_rows, n_cols), np.float32)
        # cv2.dft of real rows packs each row's spectrum as Re0, Re1, Im1, Re2, Im2, ...; written
        # one column to the right of a zero column, frequency k's (Re, Im) is columns 2k, 2k + 1
        # (the DC term paired with the zero), so every kept frequency is a pair of one view.
        self.spectra = np.zeros((n_rows, n_cols + 2), np.float32)
        self.dft_out = self.spectra[:, 1 : n_cols + 1]
        # (Re, Im) of the kept frequencies side by side in float32: one complex64 view, whose
        # np.abs is the magnitude (2.5 against 4.9 us for np.hypot of the two strided halves, measured)
        self.pairs = self.spectra[:, 2 * first : 2 * (first + n_coeffs)].view(np.complex64)
        # the features with a 1 appended (the bias row of TwoStepSFA.folded), the same for the linear
        # step's outputs; the regression is affine in the slow features, so the quadratic step's
        # product gives both: [slow features, raw position] = outer @ [w2, w2 @ coef + intercept]
        if not isinstance(loc.model, TwoStepSFA) or not loc.model.fitted_:
            raise ValueError(f"the Fourier robot path needs a fitted TwoStepSFA, got {loc.model!r}")
        w1, w2 = loc.model.folded()
        reg = loc.regressor
        to_xy = w2 @ reg.coef_
        to_xy[-1] += reg.intercept_  # the row of outer's constant entry, 1 * 1
        self.w1, self.w2 = w1, np.ascontiguousarray(np.hstack([w2, to_xy]))
        m = w2.shape[1]
        self.x1 = np.ones(n_rows * n_coeffs + 1)
        self.features = self.x1[:-1]
        self.magnitudes = self.features.reshape(n_rows, n_coeffs)
        d = w1.shape[1]
        self.y1 = np.ones(d + 1)
        self.linear = self.y1[:-1]
        self.outer = np.empty((d + 1, d + 1))
        self.outer_flat = self.outer.reshape(-1)
        self.out = np.empty(m + 2)
        self.slow, self.raw = self.out[:m], self.out[m:]
        self.half = AREA_SIZE / 2
        # every view above must be one (reshape copies silently where it cannot view), and
        # cv2.dft must write into its strided destination rather than a new array
        spectra = cv2.dft(self.rows, self.dft_out, cv2.DFT_ROWS)
        if not all(np.shares_memory(v, b) for v, b in ((self.pairs, self.spectra), (self.magnitudes, self.x1),
                                                        (spectra, self.spectra))):
            raise RuntimeError("the Fourier path's buffers are not views of each other; check numpy/OpenCV")

    # The unwrap stage's parts after _prefetch, methods so that notebook 07 times the path's own
    # calls alone (sfaloc.localization.timing.unwrap_floor): the colour remapped into the grid,
    # the samples converted to grey.
    def remap(self, omni: np.ndarray) -> None:
        cv2.remap(omni, self.maps.fixed1, self.maps.fixed2, cv2.INTER_LINEAR, self.colour, cv2.BORDER_REPLICATE)

    def to_grey(self) -> None:
        cv2.cvtColor(self.colour, cv2.COLOR_RGB2GRAY, self.grey)

    def stages(self, omni: np.ndarray):
        """The four stages of one checked (R, R, 3) uint8 image (see :meth:`Localizer.stages`)."""
        _prefetch(omni)
        self.remap(omni)
        self.to_grey()
        if self.resize:
            cv2.resize(self.grey, self.small.shape[::-1], self.small, interpolation=cv2.INTER_AREA)
        yield "unwrap", self.small
        np.copyto(self.rows, self.small)
        cv2.dft(self.rows, self.dft_out, cv2.DFT_ROWS)
        np.abs(self.pairs, out=self.magnitudes)
        yield "features", self.features
        np.dot(self.x1, self.w1, out=self.linear)
        np.multiply.outer(self.y1, self.y1, out=self.outer)
        np.dot(self.outer_flat, self.w2, out=self.out)
        yield "sfa", self.slow
        # readout.bound_to_area without its argument checks, on two Python floats: for one answer
        # the checks and numpy's calls cost more than the clip
        x, y, h = *self.raw.tolist(), self.half
        yield "regression", np.array((min(max(x, -h), h), min(max(y, -h), h)))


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
        first = 0 if include_dc else 1
        if first + n_coeffs > n_cols // 2 + 1:
            raise ValueError(f"a row of {n_cols} samples has only {n_cols // 2 + 1} frequencies; n_coeffs={n_coeffs} "
                             f"with include_dc={include_dc} needs {first + n_coeffs}")
        maps = make_unwrap_maps(omni_size, pano_width=n_cols, pano_height=PANO_HEIGHT // 2)
        basis = dft_basis(n_cols, first, n_coeffs).astype(np.float32)
        return Localizer(kind, model, regressor, maps, basis, (n_rows, n_cols), first)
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
