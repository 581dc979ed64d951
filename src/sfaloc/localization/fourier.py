"""Orientation-invariant Fourier features of panoramas (paper Sec. III-C).

The paper: "perform row wise Fourier series expansion and store only the magnitude part
corresponding to the lowest 15 frequency components", giving an SFA input of 450 dimensions.
The text does not say how 450 arises; **our default** (see ``docs/paper-notes.md``) is
450 = 30 rows x 15 coefficients:

1. convert the 600 x 60 (width x height) panorama to grey,
2. resize it to 300 x 30 by area averaging (``cv2.INTER_AREA``; for the factor-2 reduction of
   both axes this is the exact mean of each 2 x 2 block),
3. per row keep ``abs(rfft(row))[:15]``, i.e. frequencies 0..14 (DC included).

Why this is orientation invariant: a yaw rotation of the robot is a circular shift of every
panorama row, and a circular shift only changes the phase of a DFT coefficient, never its
magnitude. After the 2x area resize this holds exactly for shifts by a multiple of 2 px (the
2 x 2 blocks are then shifted as a whole) and approximately for odd shifts (a half-sample
shift of the reduced row; the low frequencies we keep are barely affected).

Every choice (rows, coefficients, DC, reduced width) is a parameter.
"""
from __future__ import annotations

import functools

import cv2
import numpy as np

__all__ = ["fourier_features", "row_magnitudes", "dft_basis", "feature_distance", "normalise_row_brightness", "to_grey", "RGB_TO_GREY"]

#: ITU-R BT.601 luma weights for **RGB** channel order (our colour arrays are RGB, not
#: OpenCV's BGR, so we do not use ``cv2.cvtColor(..., COLOR_BGR2GRAY)``).
RGB_TO_GREY = np.array([0.299, 0.587, 0.114])

# cv2.resize accepts at most 512 channels; we resize up to this many panoramas in one call
# by stacking them as channels, which also bounds the temporary float64 memory.
_CHUNK = 512


def to_grey(panoramas: np.ndarray) -> np.ndarray:
    """Return a float64 grey stack ``(N, H, W)`` from grey or RGB panoramas.

    Accepted shapes: ``(H, W)``, ``(N, H, W)`` (grey) and ``(H, W, 3)``, ``(N, H, W, 3)``
    (RGB, grey = 0.299 R + 0.587 G + 0.114 B). Values keep their scale (uint8 stays 0..255,
    not rounded). A 3-D array whose last axis has length 3 is read as one RGB panorama.
    """
    a = np.asarray(panoramas)
    if a.dtype == bool or not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise ValueError(f"panoramas must be an integer or float array, got dtype {a.dtype}")
    colour = a.ndim in (3, 4) and a.shape[-1] == 3
    if colour:
        grey = a.astype(np.float64, copy=False) @ RGB_TO_GREY
        if grey.ndim == 2:
            grey = grey[None]
    elif a.ndim == 2:
        grey = a.astype(np.float64)[None]
    elif a.ndim == 3:
        grey = a.astype(np.float64, copy=False)
    else:
        raise ValueError(
            f"panoramas must have shape (H, W), (N, H, W), (H, W, 3) or (N, H, W, 3); got {a.shape}"
        )
    if grey.shape[0] == 0:
        raise ValueError("panoramas is an empty stack (N = 0); pass at least one panorama")
    if a.dtype.kind == "f" and not np.all(np.isfinite(grey)):  # integers are always finite
        raise ValueError("panoramas contain NaN or inf; check the rendering/unwrapping step")
    return grey


@functools.lru_cache(maxsize=16)
def dft_basis(n: int, first: int, count: int) -> np.ndarray:
    """(n, 2 count) float64: cos then sin columns of frequencies first..first+count-1 for rows
    of n samples (read-only; cached)."""
    k = np.arange(first, first + count)
    ang = 2 * np.pi * np.outer(np.arange(n), k) / n
    basis = np.hstack([np.cos(ang), np.sin(ang)])
    basis.flags.writeable = False  # shared by every caller through the cache
    return basis


def row_magnitudes(rows: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """DFT magnitudes of each row at the frequencies of ``basis`` (from :func:`dft_basis`).

    ``rows`` (M, n) and ``basis`` (n, 2 k) -> (M, k), in the dtype of their product. Only k of
    the n/2 + 1 frequencies are needed, so one product with their cos and sin columns is
    cheaper than a full ``rfft`` (equal to ~1e-12 relative in float64).
    """
    z = rows @ basis
    k = basis.shape[1] // 2
    z *= z
    return np.sqrt(z[:, :k] + z[:, k:])


def fourier_features(
    panoramas: np.ndarray,
    n_rows: int = 30,
    n_coeffs: int = 15,
    include_dc: bool = True,
    n_cols: int | None = None,
) -> np.ndarray:
    """Row-wise Fourier magnitudes of panoramas: the SFA input of the Fourier model.

    Parameters
    ----------
    panoramas
        ``(H, W)`` or ``(N, H, W)`` grey, or ``(H, W, 3)`` / ``(N, H, W, 3)`` RGB, uint8 or
        float (the paper's panoramas are H = 60, W = 600). Values are used as given (no
        rescaling), so features of uint8 input are in grey-level units.
    n_rows
        Height after area-averaged resizing (default 30; must be <= H).
    n_coeffs
        Magnitudes kept per row (default 15, the paper's "lowest 15 frequency components").
    include_dc
        True (default): frequencies 0..n_coeffs-1 (the DC term is the row's mean brightness
        times the width). False: frequencies 1..n_coeffs (brightness-offset free).
    n_cols
        Width after resizing; default ``W // 2`` (600 -> 300). Must be <= W.

    Returns
    -------
    ``(N, n_rows * n_coeffs)`` float64, row-major: the coefficients of reduced row 0 first
    (450 dims by default). A single panorama gives ``N = 1``.
    """
    for name, v in (("n_rows", n_rows), ("n_coeffs", n_coeffs)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    grey = to_grey(panoramas)
    n, h, w = grey.shape
    if n_cols is None:
        n_cols = w // 2
    if isinstance(n_cols, bool) or not isinstance(n_cols, (int, np.integer)) or n_cols < 1:
        raise ValueError(f"n_cols must be a positive integer, got {n_cols!r}")
    if n_rows > h or n_cols > w:
        raise ValueError(
            f"cannot reduce a {w} x {h} (W x H) panorama to {n_cols} x {n_rows}: area averaging "
            "only shrinks; lower n_rows/n_cols or pass larger panoramas"
        )
    first = 0 if include_dc else 1
    n_freq = n_cols // 2 + 1  # rfft of a length-n_cols row has this many frequencies
    if first + n_coeffs > n_freq:
        raise ValueError(
            f"a row of {n_cols} samples has only {n_freq} rfft frequencies (0..{n_freq - 1}); "
            f"n_coeffs={n_coeffs} with include_dc={include_dc} needs {first + n_coeffs}; "
            "lower n_coeffs or raise n_cols"
        )
    out = np.empty((n, n_rows * n_coeffs), dtype=np.float64)
    basis = dft_basis(n_cols, first, n_coeffs)
    for start in range(0, n, _CHUNK):
        block = grey[start : start + _CHUNK]
        k = len(block)
        # (k, H, W) -> (H, W, k): cv2 resizes all channels (= panoramas) in one call.
        chans = np.ascontiguousarray(block.transpose(1, 2, 0))
        small = cv2.resize(chans, (n_cols, n_rows), interpolation=cv2.INTER_AREA)
        rows = np.ascontiguousarray(small.reshape(n_rows, n_cols, k).transpose(2, 0, 1), dtype=np.float64)
        out[start : start + k] = row_magnitudes(rows.reshape(k * n_rows, n_cols), basis).reshape(k, -1)
    return out


def normalise_row_brightness(panoramas: np.ndarray) -> np.ndarray:
    """Each panorama row divided by its own mean brightness (times 128): a one-line invariance.

    ``(N, H, W)`` or ``(H, W)`` grey (or RGB, made grey first), uint8 or float ->
    ``(N, H, W)`` float32 with every row's mean 128 (a row that is black everywhere stays 0).
    A global change of light (a brighter lamp, a redder one seen in grey) scales each row's
    grey levels; after this it no longer shows, neither in the raw rows nor in their Fourier
    magnitudes (each magnitude of a row scales with the row). What it cannot remove: shadows
    and highlights that move within a row, fog's loss of contrast, a snow-white ground.
    ``ModelParams.normalise`` of :mod:`sfaloc.localization.experiment` applies it before every
    method (an ablation of ours: what SFA learns against what this buys).
    """
    grey = to_grey(panoramas).astype(np.float32)
    mean = grey.mean(axis=2, keepdims=True)
    return np.divide(grey * 128.0, mean, out=np.zeros_like(grey), where=mean > 0)


def feature_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray | float:
    """Euclidean distance between feature vectors along the last axis (broadcasting).

    ``a`` and ``b`` of shapes ``(..., d)``; returns shape ``(...)`` (a float for two vectors).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape[-1:] != b.shape[-1:]:
        raise ValueError(f"feature dimensions differ: {a.shape} vs {b.shape} (last axis is the feature)")
    d = np.sqrt(np.sum((a - b) ** 2, axis=-1))
    return float(d) if d.ndim == 0 else d
