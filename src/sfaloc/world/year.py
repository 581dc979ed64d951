"""A year of recordings: the stand-in for the paper's real-world data (its Sec. IV-B).

The paper's mower robot drove its loop over a whole year, at different times of day, in all
weathers and seasons. That data is private; this module draws a year of *visits* instead, each a
date and a time within a mower's working hours at a stated site, and turns each into a
:class:`~sfaloc.world.conditions.Condition` of the garden generator:

- the sun's elevation and azimuth from the date and time, computed by the ``astral`` library
  (not a formula of ours) for :data:`SITE`;
- the sky (clear, broken cloud, overcast), morning fog and snow cover drawn from seasonal
  probabilities (:data:`SKY_PROBABILITIES`, ...: our choices, Central-European in spirit; the
  paper gives no statistics);
- wet ground after rain, likelier under a cloudy sky (:data:`WET_PROBABILITY`);
- the season's colour of grass and foliage, the deciduous trees' leaves (leafless in winter,
  budding in April, coloured and thinning in autumn) and the length of the meadow's grass
  around the mown lawn (growing from April, cut in June and September), from the day of the year;
- the garden furniture moved on every visit (a seed per date), and the things that come and go
  (a parked car, bicycles, bins, a paddling pool in summer, a person: :func:`transient_probability`);
- the camera's automatic exposure, on for every visit (the renderer meters each recording).

Every choice here is ours (the paper is silent on all of them); each is a named constant.
Scene axes: +x east, +y north (our choice), so a geographic azimuth ``A`` (clockwise from north)
is the scene azimuth ``90 - A`` (counter-clockwise from +x), the convention of ``Condition``.

A dataset spec may move the site, the first day and fix the sky (``year:`` in a profile, read by
:func:`year_options`); every value is checked, so a bad one is a one-line error before anything
is drawn or written.
"""
from __future__ import annotations

import dataclasses
import datetime as dt
import math
from dataclasses import dataclass
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

import numpy as np
from astral import Observer
from astral.sun import azimuth, elevation

from sfaloc.world.conditions import ENERGY_RANGE, Condition


@dataclass(frozen=True)
class Site:
    """Where the garden lies: latitude and longitude in degrees (north, east positive) and the
    IANA time zone of its clocks (daylight saving included). Checked on creation (ValueError)."""

    latitude: float = 50.1
    longitude: float = 8.8
    timezone: str = "Europe/Berlin"

    def __post_init__(self) -> None:
        for name, lim in (("latitude", 90.0), ("longitude", 180.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not -lim <= v <= lim:
                raise ValueError(f"{name} must be a number of degrees in [-{lim:g}, {lim:g}], got {v!r}")
        try:
            ZoneInfo(self.timezone)
        except (ZoneInfoNotFoundError, ValueError, TypeError):
            raise ValueError(f"unknown time zone {self.timezone!r}: give an IANA name such as 'Europe/Berlin' "
                             "or 'UTC'") from None

    def observer(self) -> Observer:
        return Observer(latitude=self.latitude, longitude=self.longitude)


#: Our site: 50.1 N, 8.8 E, Central European time (a garden near Frankfurt am Main).
SITE = Site()
#: The first day of the year of visits (a year without a leap day).
YEAR_START = dt.date(2019, 3, 1)
#: A mower's working hours, local time: it starts after 9:00 and is back on its station by 19:00.
WORK_HOURS = (9.0, 19.0)
#: Lowest sun the mower works under (degrees): it does not start in the dusk.
MIN_SUN_ELEVATION_DEG = 5.0
#: Probability of (clear, broken cloud, overcast) skies by month (January first).
SKY_PROBABILITIES = {1: (0.15, 0.25, 0.60), 2: (0.20, 0.30, 0.50), 3: (0.25, 0.35, 0.40), 4: (0.30, 0.40, 0.30),
                     5: (0.35, 0.40, 0.25), 6: (0.40, 0.40, 0.20), 7: (0.45, 0.35, 0.20), 8: (0.45, 0.35, 0.20),
                     9: (0.35, 0.40, 0.25), 10: (0.25, 0.35, 0.40), 11: (0.15, 0.30, 0.55), 12: (0.10, 0.25, 0.65)}
#: ``Condition.overcast`` of each sky, drawn uniformly in the range.
SKY_OVERCAST = {"clear": (0.0, 0.1), "broken": (0.3, 0.6), "overcast": (0.8, 1.0)}
#: Morning fog: months, last hour (local) and probability; its density is drawn in the range.
FOG_MONTHS, FOG_UNTIL_HOUR, FOG_PROBABILITY, FOG_RANGE = (10, 11, 12, 1, 2), 11.0, 0.4, (0.3, 0.8)
#: Snow cover: months, probability, and its amount.
SNOW_MONTHS, SNOW_PROBABILITY, SNOW_RANGE = (12, 1, 2), 0.3, (0.5, 1.0)
#: Wet ground (it rained before the mower went out): probability by sky, and its amount; never
#: under snow.
WET_PROBABILITY, WET_RANGE = {"clear": 0.05, "broken": 0.25, "overcast": 0.6}, (0.4, 1.0)
#: The deciduous trees' ``Condition.leaf_cover`` through the year, (day of the year, value):
#: leafless until early April, budding through April, full leaf from May to early October,
#: falling in late October and November.
LEAF_KEYFRAMES = ((1, 0.0), (95, 0.0), (112, 0.35), (130, 1.0), (280, 1.0), (305, 0.5), (325, 0.0), (366, 0.0))
#: The meadow around the lawn (``Condition.grass_length``, 0 just cut .. 1 long) through the year,
#: (day of the year, value): a hay meadow, short over the winter, growing from April, cut in mid
#: June and at the start of September (a jump between neighbouring days). The lawn is mown.
MEADOW_KEYFRAMES = ((1, 0.3), (90, 0.3), (166, 1.0), (167, 0.05), (244, 0.75), (245, 0.05), (300, 0.3),
                    (366, 0.3))
#: Probability that a thing that comes and goes is there on a visit, (April-September,
#: October-March), by kind of scene object; the paddling pool is out in June-August only.
TRANSIENT_PROBABILITIES = {"car": (0.5, 0.5), "bicycle": (0.5, 0.15), "bin": (0.6, 0.6), "pool": (0.7, 0.0),
                           "person": (0.35, 0.1)}
POOL_MONTHS = (6, 7, 8)
#: Meteorological seasons by month (northern hemisphere), for grouping the visits.
SEASONS = {12: "winter", 1: "winter", 2: "winter", 3: "spring", 4: "spring", 5: "spring", 6: "summer", 7: "summer",
           8: "summer", 9: "autumn", 10: "autumn", 11: "autumn"}
#: The keys a dataset spec's ``year:`` may give (:func:`year_options`).
YEAR_OPTIONS = ("latitude", "longitude", "timezone", "start", "sky")


@dataclass(frozen=True)
class Visit:
    """One recording of the year: when, and what the sky and the season were like.

    ``when`` is local time (ISO 8601 with its UTC offset); ``sky`` one of ``SKY_OVERCAST``;
    ``sun_elevation_deg`` / ``sun_azimuth_deg`` geographic (azimuth clockwise from north)."""

    when: str
    sky: str
    sun_elevation_deg: float
    sun_azimuth_deg: float
    fog: float
    snow: float
    season_colour: float
    grass_length: float
    wetness: float
    leaf_cover: float
    present: tuple[str, ...]
    condition: Condition

    @property
    def season(self) -> str:
        """The meteorological season of the visit's month (:data:`SEASONS`)."""
        return SEASONS[int(self.when[5:7])]

    @property
    def weather(self) -> tuple[str, ...]:
        """What makes the visit hard to recognise beyond its sky: ``"fog"``, ``"snow"``, ``"wet"``."""
        return tuple(name for name, amount in (("fog", self.fog), ("snow", self.snow), ("wet", self.wetness))
                     if amount)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["condition"] = self.condition.to_dict()
        return d


def sun_position(when: dt.datetime, site: Site = SITE) -> tuple[float, float]:
    """(elevation, azimuth) of the sun in degrees at the time-zone-aware ``when``: elevation above
    the horizon (refraction included), azimuth clockwise from north (``astral.sun``)."""
    return sun_elevation(when, site), float(azimuth(site.observer(), when))


def sun_elevation(when: dt.datetime, site: Site = SITE) -> float:
    """The sun's elevation of :func:`sun_position` alone (degrees above the horizon, refraction
    included): half its cost, where the azimuth is not needed."""
    if when.tzinfo is None:
        raise ValueError(f"give a time-zone-aware time, got {when!r}")
    return float(elevation(site.observer(), when))


#: ``Condition.season_colour`` through the year, (day of the year, value) keyframes: fresh green
#: in early May, drying through the summer, brown at the end of October, a dull winter lawn.
SEASON_KEYFRAMES = ((1, 0.55), (74, 0.35), (125, 0.0), (182, 0.15), (237, 0.35), (263, 0.5), (298, 1.0),
                    (334, 0.8), (366, 0.55))


def season_colour(day: dt.date) -> float:
    """``Condition.season_colour`` (0 fresh green .. 1 autumn brown) on ``day``: the
    piecewise-linear curve through :data:`SEASON_KEYFRAMES`."""
    days, values = zip(*SEASON_KEYFRAMES)
    return float(np.interp(day.timetuple().tm_yday, days, values))


def leaf_cover(day: dt.date) -> float:
    """``Condition.leaf_cover`` of the deciduous trees (0 leafless .. 1 full leaf) on ``day``: the
    piecewise-linear curve through :data:`LEAF_KEYFRAMES`."""
    days, values = zip(*LEAF_KEYFRAMES)
    return float(np.interp(day.timetuple().tm_yday, days, values))


def meadow_length(day: dt.date) -> float:
    """``Condition.grass_length`` of the meadow (0 just cut .. 1 long) on ``day``: the
    piecewise-linear curve through :data:`MEADOW_KEYFRAMES`."""
    days, values = zip(*MEADOW_KEYFRAMES)
    return float(np.interp(day.timetuple().tm_yday, days, values))


def transient_probability(kind: str, month: int) -> float:
    """Probability that a transient scene object of ``kind`` is there in ``month`` (1-12)."""
    if kind not in TRANSIENT_PROBABILITIES:
        raise ValueError(f"no visiting statistics for transient objects of kind {kind!r}; known: "
                         f"{', '.join(TRANSIENT_PROBABILITIES)}")
    if kind == "pool" and month not in POOL_MONTHS:
        return 0.0
    summer, winter = TRANSIENT_PROBABILITIES[kind]
    return summer if 4 <= month <= 9 else winter


def year_options(options: dict | None) -> dict:
    """The keyword arguments of :func:`draw_year` from a spec's ``year:`` mapping (``latitude``,
    ``longitude``, ``timezone``, ``start`` as an ISO date, ``sky`` one of :data:`SKY_OVERCAST` for
    every visit); each value checked, ValueError naming the culprit."""
    options = dict(options or {})
    unknown = sorted(set(options) - set(YEAR_OPTIONS))
    if unknown:
        raise ValueError(f"unknown year option(s) {', '.join(unknown)}; known: {', '.join(YEAR_OPTIONS)}")
    out = {}
    if {"latitude", "longitude", "timezone"} & set(options):
        out["site"] = Site(**{k: options[k] for k in ("latitude", "longitude", "timezone") if k in options})
    if "start" in options:
        try:
            out["start"] = dt.date.fromisoformat(str(options["start"]))
        except ValueError:
            raise ValueError(f"year start {options['start']!r} is not a date: give it as YYYY-MM-DD, e.g. "
                             "2019-03-01") from None
    if "sky" in options:
        if options["sky"] not in SKY_OVERCAST:
            raise ValueError(f"unknown sky {options['sky']!r}; choose one of {', '.join(SKY_OVERCAST)}")
        out["sky"] = options["sky"]
    return out


def _working_window(day: dt.date, site: Site) -> tuple[float, float]:
    """Local hours within WORK_HOURS when the sun is above MIN_SUN_ELEVATION_DEG on ``day``;
    ValueError when there are none (a polar winter day: the mower cannot work)."""
    tz = ZoneInfo(site.timezone)
    # search the start/end of the working window in 5-minute steps (the sun changes slowly): the
    # first step from each end where the sun is high enough, which are the earliest and the latest
    # of all such steps, without the sun's position at the steps between (a few instead of 121)
    hours = np.arange(WORK_HOURS[0], WORK_HOURS[1] + 1e-9, 1 / 12)

    def high(h: float) -> bool:
        return sun_elevation(_at(day, h, tz), site) >= MIN_SUN_ELEVATION_DEG

    first = next((h for h in hours if high(h)), None)
    if first is None:
        raise ValueError(f"on {day.isoformat()} at latitude {site.latitude:g} the sun stays below "
                         f"{MIN_SUN_ELEVATION_DEG:g} deg through the working hours {WORK_HOURS[0]:g}-{WORK_HOURS[1]:g} "
                         f"({site.timezone} time), so no visit can be drawn; choose a site nearer the equator")
    return float(first), float(next(h for h in hours[::-1] if high(h)))


def _at(day: dt.date, hour: float, tz: ZoneInfo) -> dt.datetime:
    minutes = int(round(hour * 60))
    return dt.datetime(day.year, day.month, day.day, minutes // 60, minutes % 60, tzinfo=tz)


def draw_year(n: int, seed: int, site: Site = SITE, start: dt.date = YEAR_START, sky: str | None = None,
              transients: tuple[tuple[str, str], ...] = ()) -> list[Visit]:
    """``n`` visits over the 365 days from ``start``, in date order, seeded.

    The year is cut into ``n`` equal slots and one date is drawn in each, so every season is
    visited; the time is drawn uniformly in the day's working window. The sky (unless ``sky``
    fixes it), fog, snow and wet ground are drawn from the month's probabilities, the furniture's
    positions from a seed per visit, and which of the scene's ``transients`` (``(name, kind)``
    pairs of its objects that come and go) are there from :func:`transient_probability`.
    Reproducible, and the k-th visit does not depend on draws made for the others.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n <= 0:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    if sky is not None and sky not in SKY_OVERCAST:
        raise ValueError(f"unknown sky {sky!r}; choose one of {', '.join(SKY_OVERCAST)}")
    tz = ZoneInfo(site.timezone)
    visits = []
    for k in range(int(n)):
        rng = np.random.default_rng([int(seed), k])
        day = start + dt.timedelta(days=int((k + rng.uniform()) * 365 / n))
        lo, hi = _working_window(day, site)
        when = _at(day, rng.uniform(lo, hi), tz)
        el, az = sun_position(when, site)
        month, hour = day.month, when.hour + when.minute / 60
        drawn = str(rng.choice(list(SKY_OVERCAST), p=SKY_PROBABILITIES[month]))
        sky_k = drawn if sky is None else sky
        overcast = float(rng.uniform(*SKY_OVERCAST[sky_k]))
        fog_draw, fog_amount = rng.uniform(), float(rng.uniform(*FOG_RANGE))
        fog = fog_amount if month in FOG_MONTHS and hour <= FOG_UNTIL_HOUR and fog_draw < FOG_PROBABILITY else 0.0
        snow_draw, snow_amount = rng.uniform(), float(rng.uniform(*SNOW_RANGE))
        snow = snow_amount if month in SNOW_MONTHS and snow_draw < SNOW_PROBABILITY else 0.0
        colour, leaves, meadow = season_colour(day), leaf_cover(day), meadow_length(day)
        # drawn after the others, so that adding them kept the dates, skies, fog and snow of a seed
        objects_seed = int(rng.integers(0, 2 ** 31))
        wet_draw, wet_amount = rng.uniform(), float(rng.uniform(*WET_RANGE))
        wet = wet_amount if snow == 0 and wet_draw < WET_PROBABILITY[sky_k] else 0.0
        present = tuple(name for name, kind in sorted(transients)
                        if rng.uniform() < transient_probability(kind, month))
        # the sun's strength follows its elevation within the paper's energy range; the sky
        # (overcast) then dims the sun more than the sky in the renderer (lighting.overcast_factors)
        energy = ENERGY_RANGE[0] + (ENERGY_RANGE[1] - ENERGY_RANGE[0]) * math.sin(math.radians(max(el, 0.0)))
        cond = Condition(light_energy=float(energy), sun_elevation_deg=float(max(el, 0.5)),
                         sun_azimuth_deg=float((90.0 - az) % 360.0), overcast=overcast, fog=fog,
                         season_colour=colour, grass_length=meadow, snow=snow, objects_seed=objects_seed,
                         wetness=wet, leaf_cover=leaves, present=present, auto_exposure=True)
        visits.append(Visit(when=when.isoformat(), sky=sky_k, sun_elevation_deg=el, sun_azimuth_deg=az, fog=fog,
                            snow=snow, season_colour=colour, grass_length=meadow, wetness=wet, leaf_cover=leaves,
                            present=present,
                            condition=cond))
    return visits


def draw_year_conditions(n: int, seed: int, **options) -> list[Condition]:
    """The conditions of :func:`draw_year` (what a dataset with ``conditions: year`` renders);
    ``options`` as :func:`draw_year` takes them."""
    return [v.condition for v in draw_year(n, seed, **options)]
