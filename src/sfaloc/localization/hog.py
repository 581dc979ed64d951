"""A place descriptor with no learned weights: histograms of oriented gradients in horizontal
bands of the panorama, the features of the map baseline ``nn-hog-selected``.

Global-appearance descriptors of this kind are what omnidirectional place recognition used before
learned features; Payá, Amorós, Fernández and Reinoso (2014, Sensors 14(2), "Performance of
global-appearance descriptors in map building and localization using omnidirectional vision")
compare them with the Fourier signature for map building and localization, among them gradient
histograms over horizontal cells of a panorama. Our reading of that idea (the code is ours):

1. gradients of the grey panorama (``(H, W)`` uint8, rows = elevation, columns = azimuth):
   central differences, wrapped around in azimuth (the panorama is a closed ring) and
   edge-replicated at the top and bottom rows;
2. each pixel votes its gradient magnitude for its unsigned orientation (0 to 180 degrees) in
   ``n_bins`` bins, split linearly between the two nearest bin centres;
3. the votes are summed over every pixel of each of ``n_bands`` horizontal bands (a band spans the
   full 360 degrees), and each band's histogram is scaled to unit length.

A band sums over the whole ring, so turning the robot (a circular shift of the columns) leaves the
descriptor unchanged, as the Fourier magnitudes are; scaling the brightness leaves it unchanged too
(each band is normalised). What it keeps of the place is how much structure of each orientation
each elevation band sees; what it loses is where in azimuth that structure is.
"""
from __future__ import annotations

import numpy as np

__all__ = ["BAND_CHOICES", "N_BINS", "hog_features", "hog_features_by_bands"]

#: Orientation bins over 0-180 degrees (Dalal and Triggs' 9 in images; 8 here, 22.5 degrees each).
N_BINS = 8
#: Panoramas per block: a block's temporary arrays are ~6 x block x H x W float32 (~220 MB at 256
#: panoramas of 60 x 600).
CHUNK = 256
#: The band counts the map baseline's setting is chosen from (``sfaloc.localization.selection``):
#: 15 of 4 rows first, our default; 6 of 10 rows; 30 of 2 rows.
BAND_CHOICES = (15, 6, 30)


def hog_features(panoramas: np.ndarray, n_bands: int = 15, n_bins: int = N_BINS) -> np.ndarray:
    """Band-wise gradient histograms of ``panoramas (N, H, W)`` (grey, any real dtype).

    Returns ``(N, n_bands * n_bins)`` float64: band by band (top band first), each band's
    ``n_bins`` orientation bins (bin ``i`` centred at ``(i + 0.5) * 180 / n_bins`` degrees; 0
    degrees is a gradient along the azimuth, i.e. a vertical edge), each band of unit Euclidean
    length (all zeros for a band without any gradient). Band ``b`` holds the rows ``r`` with
    ``r * n_bands // H == b``. ``ValueError`` for a wrong shape or counts.
    """
    return hog_features_by_bands(panoramas, (n_bands,), n_bins)[n_bands]


def hog_features_by_bands(panoramas: np.ndarray, bands, n_bins: int = N_BINS) -> dict:
    """:func:`hog_features` of ``panoramas`` for each band count of ``bands``: ``{n_bands: (N,
    n_bands * n_bins)}``, the same arrays bit for bit. The gradients, their orientations and the
    votes, most of the time, do not depend on the bands: they are computed once for all of them."""
    p = np.asarray(panoramas)
    if p.ndim != 3 or min(p.shape) < 1 or not np.issubdtype(p.dtype, np.number) or np.issubdtype(p.dtype, np.complexfloating):
        raise ValueError(f"panoramas must be a real (N, H, W) stack of grey images, got shape {p.shape} "
                         f"and dtype {p.dtype}")
    n, h, w = p.shape
    bands = tuple(bands)
    if not bands:
        raise ValueError("bands must name at least one band count")
    for name, values, hi in (("n_bands", bands, h), ("n_bins", (n_bins,), 180)):
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= hi:
                raise ValueError(f"{name} must be an integer in 1..{hi} (the panorama has {h} rows), got {v!r}")
    if w < 3:
        raise ValueError(f"panoramas need at least 3 columns for a gradient, got {w}")
    n_bins = int(n_bins)
    out = {int(nb): np.empty((n, int(nb) * n_bins)) for nb in bands}
    band_of_row = {nb: (np.arange(h) * nb) // h for nb in out}  # (H,) per band count
    for s in range(0, n, CHUNK):
        votes = _votes(p[s:s + CHUNK].astype(np.float32), n_bins)
        for nb, o in out.items():
            o[s:s + CHUNK] = _histograms(votes, band_of_row[nb], nb, n_bins)
    return out


def _votes(p: np.ndarray, n_bins: int) -> tuple:
    """Each pixel's two votes of one block ``(B, H, W)`` float32: ``(lo, hi, w_lo, w_hi)``, the two
    nearest orientation bins (int64) and the parts of the gradient magnitude they get (float32)."""
    b, h, w = p.shape
    gx = np.empty_like(p)  # wrapped in azimuth
    np.subtract(p[:, :, 2:], p[:, :, :-2], out=gx[:, :, 1:-1])
    np.subtract(p[:, :, :1], p[:, :, -2:-1], out=gx[:, :, -1:])
    np.subtract(p[:, :, 1:2], p[:, :, -1:], out=gx[:, :, :1])
    gy = np.zeros_like(p)  # edge rows replicated (a single row has no vertical gradient)
    if h > 1:
        np.subtract(p[:, 2:], p[:, :-2], out=gy[:, 1:-1])
        np.subtract(p[:, -1:], p[:, -2:-1], out=gy[:, -1:])
        np.subtract(p[:, 1:2], p[:, :1], out=gy[:, :1])
    mag = np.hypot(gx, gy)
    # unsigned orientation in units of bins, shifted so that bin i's centre is at i
    pos = _mod_pi(np.arctan2(gy, gx))
    pos *= np.float32(n_bins / np.pi)
    pos -= np.float32(0.5)
    lo = np.floor(pos)
    w_hi = (pos - lo) * mag
    w_lo = mag - w_hi
    # pos lies in [-0.5, n_bins - 0.5), so its floor in -1 .. n_bins - 1: -1 is the last bin
    lo = lo.astype(np.int64)
    lo += n_bins * (lo < 0)
    hi = lo + 1
    hi[hi == n_bins] = 0
    return lo, hi, w_lo, w_hi


def _histograms(votes: tuple, band_of_row: np.ndarray, n_bands: int, n_bins: int) -> np.ndarray:
    """The unit-length band histograms ``(B, n_bands * n_bins)`` of one block's :func:`_votes`;
    ``band_of_row (H,)``: each row's band."""
    lo, hi, w_lo, w_hi = votes
    b = lo.shape[0]
    # one bin index per (panorama, band, orientation); bincount sums the votes in float64
    base = (np.arange(b)[:, None, None] * n_bands + band_of_row[None, :, None]) * n_bins
    size = b * n_bands * n_bins
    hist = (np.bincount((base + lo).ravel(), weights=w_lo.ravel(), minlength=size)
            + np.bincount((base + hi).ravel(), weights=w_hi.ravel(), minlength=size))
    hist = hist.reshape(b, n_bands, n_bins)
    norm = np.linalg.norm(hist, axis=2, keepdims=True)
    hist = np.divide(hist, norm, out=np.zeros_like(hist), where=norm > 0)
    return hist.reshape(b, n_bands * n_bins)


def _mod_pi(a: np.ndarray) -> np.ndarray:
    """``np.mod(a, np.pi)`` of angles ``a`` in [-pi, pi] (``np.arctan2``'s float32), the same
    bits, a quarter of the time: in that range the remainder is ``a`` itself, ``a + pi`` below
    zero (rounded as numpy's remainder rounds it), and 0 at +pi (a zero's sign aside, which the
    bin arithmetic after it does not see)."""
    half_turn = np.float32(np.pi)
    out = np.where(a < 0, a + half_turn, a)
    out[a == half_turn] = 0
    return out
