"""Unwrapping the omnidirectional (fisheye) view into a 600 x 60 panorama with OpenCV.

Geometry of the omnidirectional image (as rendered by :mod:`sfaloc.world.render`, verified against
real Blender renders in ``tests/world/test_render.py::test_marker_lands_at_predicted_pixel``):

* an equidistant fisheye of field of view ``fov_deg`` (240 deg) looking straight up (+z); its
  image circle fills the square image: centre ``c = (N - 1) / 2`` in OpenCV pixel coordinates
  (pixel centres at integers), radius ``R = N / 2``;
* a direction at angle ``theta`` from the zenith lies at pixel radius
  ``r = R * theta / (fov / 2)``; elevation above the horizon is ``90 deg - theta``, so the
  horizon is at ``r = 0.75 R`` and the image rim at 30 deg below it;
* azimuth: let ``a`` be the azimuth of a direction relative to the robot's heading, measured
  counter-clockwise seen from above (``a = 0`` straight ahead, ``a = +90 deg`` the robot's left).
  It appears at ``(col, row) = (c + r cos a, c + r sin a)``: the heading to the right of the
  centre, the robot's left below the centre (image rows go down). This is what an upward
  camera sees (a top-down map is mirrored in it).

Panorama (``pano_height`` x ``pano_width``, default 60 x 600):

* column ``j`` looks at the clockwise angle ``2 pi j / W`` from the heading (relative azimuth
  ``a = -2 pi j / W``): column 0 is straight ahead, columns increase towards the robot's
  RIGHT, so the panorama reads like turning around to the right and is not mirrored;
* row 0 is the top elevation ``elev_top_deg``, the last row ``elev_bottom_deg``, rows
  equally spaced in elevation (pixel centres at ``top - (i + 0.5) * (top - bottom) / H``);
* a robot turning counter-clockwise by ``d`` radians shifts the panorama circularly by
  ``+d * W / (2 pi)`` columns: ``np.roll(pano, round(d * W / (2 pi)), axis=1)``.

Default band: from ``+30 deg`` above the horizon down to ``-10 deg`` below. At 0.4 m camera
height, -10 deg meets the ground 2.3 m away; further down the view is grass and the gravel path
close to the robot, which changes fast and mostly as texture noise when the robot moves. Above
the horizon are the fence, hedges (1-2 m at 8-10 m: up to 9 deg), trees and houses (up to
~25-30 deg at 10-25 m), the structure that differs most between places; above +30 deg there is
mostly sky and tree crowns. The band is a parameter of :func:`make_unwrap_maps`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

PANO_WIDTH = 600  # paper
PANO_HEIGHT = 60  # paper
ELEV_TOP_DEG = 30.0
ELEV_BOTTOM_DEG = -10.0
FOV_DEG = 240.0
MAX_UPSAMPLE = 5.0  # the band may be stretched radially by at most this factor


@dataclass(frozen=True)
class UnwrapMaps:
    """Precomputed ``cv2.remap`` maps and the geometry they encode.

    ``map_x``/``map_y`` are the exact float32 source coordinates; ``fixed1``/``fixed2`` are the
    same maps in OpenCV's fixed-point form (1/32 px), which :func:`unwrap` uses because remap
    runs about twice as fast with them (the robot's per-frame budget, notebook 07).
    """

    map_x: np.ndarray
    map_y: np.ndarray
    omni_size: int
    pano_width: int
    pano_height: int
    elev_top_deg: float
    elev_bottom_deg: float
    fov_deg: float
    fixed1: np.ndarray | None = None
    fixed2: np.ndarray | None = None

    def __post_init__(self):
        if self.fixed1 is None:
            f1, f2 = cv2.convertMaps(self.map_x, self.map_y, cv2.CV_16SC2)
            object.__setattr__(self, "fixed1", f1)
            object.__setattr__(self, "fixed2", f2)

    def elevations_deg(self) -> np.ndarray:
        """Elevation of each panorama row (pixel centre), degrees."""
        return _row_elevations(self.pano_height, self.elev_top_deg, self.elev_bottom_deg)

    def azimuths_rad(self) -> np.ndarray:
        """Relative azimuth (counter-clockwise from the heading) of each column, radians."""
        return -2 * np.pi * np.arange(self.pano_width) / self.pano_width


def _row_elevations(h: int, top: float, bottom: float) -> np.ndarray:
    return top - (np.arange(h) + 0.5) * (top - bottom) / h


def min_omni_size(pano_height: int = PANO_HEIGHT, elev_top_deg: float = ELEV_TOP_DEG,
                  elev_bottom_deg: float = ELEV_BOTTOM_DEG, fov_deg: float = FOV_DEG,
                  max_upsample: float = MAX_UPSAMPLE) -> int:
    """Smallest omnidirectional image size whose band spans >= ``pano_height / max_upsample`` px.

    The band of elevations covers ``R * band / (fov / 2)`` pixels radially (``R = N / 2``); the
    paper's 300 px image gives 50 px for the default 40 deg band, i.e. the 60 rows upsample it
    1.2x. Below the minimum (72 px for the defaults) the panorama would be mostly interpolation.
    """
    band = elev_top_deg - elev_bottom_deg
    return int(math.ceil(2 * pano_height * (fov_deg / 2) / (band * max_upsample)))


def validate_omni_size(omni_size: int, pano_width: int = PANO_WIDTH, pano_height: int = PANO_HEIGHT,
                       elev_top_deg: float = ELEV_TOP_DEG, elev_bottom_deg: float = ELEV_BOTTOM_DEG,
                       fov_deg: float = FOV_DEG) -> int:
    """Return ``omni_size`` if it can be unwrapped into the panorama, else raise ``ValueError``."""
    if isinstance(omni_size, bool) or not isinstance(omni_size, (int, np.integer)):
        raise ValueError(f"omni_size must be an integer number of pixels, got {omni_size!r}")
    if pano_width < 1 or pano_height < 1:
        raise ValueError(f"panorama size must be positive, got {pano_width} x {pano_height}")
    if not -90.0 <= elev_bottom_deg < elev_top_deg < 90.0:
        raise ValueError(f"need -90 <= elev_bottom_deg < elev_top_deg < 90, got "
                         f"{elev_bottom_deg}, {elev_top_deg}")
    if not 0 < fov_deg <= 360:
        raise ValueError(f"fov_deg must be in (0, 360], got {fov_deg}")
    if 90.0 - elev_bottom_deg > fov_deg / 2:
        raise ValueError(f"elev_bottom_deg={elev_bottom_deg} lies outside a {fov_deg} deg fisheye "
                         f"(lowest visible elevation {90 - fov_deg / 2} deg)")
    m = min_omni_size(pano_height, elev_top_deg, elev_bottom_deg, fov_deg)
    if omni_size < m:
        raise ValueError(f"omnidirectional image of {omni_size} px is too small for a {pano_width} x "
                         f"{pano_height} panorama of elevations {elev_bottom_deg}..{elev_top_deg} deg: "
                         f"need at least {m} px (the paper uses 300)")
    return int(omni_size)


def make_unwrap_maps(omni_size: int, pano_width: int = PANO_WIDTH, pano_height: int = PANO_HEIGHT,
                     elev_top_deg: float = ELEV_TOP_DEG, elev_bottom_deg: float = ELEV_BOTTOM_DEG,
                     fov_deg: float = FOV_DEG) -> UnwrapMaps:
    """Maps for :func:`unwrap` (compute once, reuse for every frame). Geometry: module docstring."""
    validate_omni_size(omni_size, pano_width, pano_height, elev_top_deg, elev_bottom_deg, fov_deg)
    n = int(omni_size)
    c, big_r = (n - 1) / 2.0, n / 2.0
    theta = np.deg2rad(90.0 - _row_elevations(pano_height, elev_top_deg, elev_bottom_deg))
    r = big_r * theta / np.deg2rad(fov_deg / 2)
    a = -2 * np.pi * np.arange(pano_width) / pano_width  # relative azimuth, counter-clockwise
    map_x = (c + r[:, None] * np.cos(a)[None, :]).astype(np.float32)
    map_y = (c + r[:, None] * np.sin(a)[None, :]).astype(np.float32)
    return UnwrapMaps(map_x, map_y, n, int(pano_width), int(pano_height), float(elev_top_deg),
                      float(elev_bottom_deg), float(fov_deg))


def pixel_directions(omni_size: int, fov_deg: float = FOV_DEG) -> tuple[np.ndarray, np.ndarray]:
    """Where each pixel of an ``omni_size`` x ``omni_size`` fisheye image looks: (elevation in
    degrees, relative azimuth in radians counter-clockwise from the heading), both
    ``(omni_size, omni_size)`` arrays indexed ``[row, col]``; elevation is NaN outside the image
    circle. The inverse of the geometry in the module docstring."""
    n = int(omni_size)
    c, big_r = (n - 1) / 2.0, n / 2.0
    rows, cols = np.mgrid[0:n, 0:n].astype(np.float64)
    r = np.hypot(cols - c, rows - c)
    elevation = 90.0 - r / big_r * (fov_deg / 2)
    elevation[r > big_r] = np.nan
    return elevation, np.arctan2(rows - c, cols - c)


def band_mask(omni_size: int, elev_top_deg: float = ELEV_TOP_DEG, elev_bottom_deg: float = ELEV_BOTTOM_DEG,
              fov_deg: float = FOV_DEG) -> np.ndarray:
    """Boolean ``(omni_size, omni_size)`` mask of the fisheye pixels whose elevation lies in the
    panorama's band (what :func:`make_unwrap_maps` reads with the same arguments)."""
    el, _ = pixel_directions(omni_size, fov_deg)
    with np.errstate(invalid="ignore"):
        return (el >= elev_bottom_deg) & (el <= elev_top_deg)


def unwrap(img: np.ndarray, maps: UnwrapMaps) -> np.ndarray:
    """The panorama of ``img``: ``(H, W)`` for a grey image, ``(H, W, 3)`` for colour; dtype kept."""
    img = np.asarray(img)
    if img.ndim not in (2, 3) or img.shape[:2] != (maps.omni_size, maps.omni_size):
        raise ValueError(f"expected a {maps.omni_size} x {maps.omni_size} (grey or colour) image, "
                         f"got shape {img.shape}")
    return cv2.remap(img, maps.fixed1, maps.fixed2, interpolation=cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)


def to_grey(img: np.ndarray) -> np.ndarray:
    """Grey image of an RGB image (ITU-R 601 luma as in ``cv2.COLOR_RGB2GRAY``); grey passes through."""
    img = np.asarray(img)
    if img.ndim == 2:
        return img
    if img.ndim == 3 and img.shape[2] == 3:
        return cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_RGB2GRAY)
    raise ValueError(f"expected a grey (H, W) or RGB (H, W, 3) image, got shape {img.shape}")
