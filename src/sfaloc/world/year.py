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
- the season's colour of grass and foliage from the day of the year;
- the garden furniture moved on every visit (a seed per date).

Every choice here is ours (the paper is silent on all of them); each is a named constant.
Scene axes: +x east, +y north (our choice), so a geographic azimuth ``A`` (clockwise from north)
is the scene azimuth ``90 - A`` (counter-clockwise from +x), the convention of ``Condition``.

Not yet drawn (see the issue on the year-long dataset): wet ground after rain, leafless and
budding trees, things that come and go (a car, bicycles, a person), an automatic exposure; the
renderer has no such fields yet, so a visit does not pretend to have them.
"""
from __future__ import annotations

import dataclasses
import datetime as dt
import math
from dataclasses import dataclass
from zoneinfo import ZoneInfo

import numpy as np
from astral import Observer
from astral.sun import azimuth, elevation, sun

from sfaloc.world.conditions import ENERGY_RANGE, Condition


@dataclass(frozen=True)
class Site:
    """Where the garden lies: latitude and longitude in degrees (north, east positive) and the
    IANA time zone of its clocks (daylight saving included)."""

    latitude: float = 50.1
    longitude: float = 8.8
    timezone: str = "Europe/Berlin"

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
    condition: Condition

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["condition"] = self.condition.to_dict()
        return d


def sun_position(when: dt.datetime, site: Site = SITE) -> tuple[float, float]:
    """(elevation, azimuth) of the sun in degrees at the time-zone-aware ``when``: elevation above
    the horizon (refraction included), azimuth clockwise from north (``astral.sun``)."""
    if when.tzinfo is None:
        raise ValueError(f"give a time-zone-aware time, got {when!r}")
    o = site.observer()
    return float(elevation(o, when)), float(azimuth(o, when))


#: ``Condition.season_colour`` through the year, (day of the year, value) keyframes: fresh green
#: in early May, drying through the summer, brown at the end of October, a dull winter lawn.
SEASON_KEYFRAMES = ((1, 0.55), (74, 0.35), (125, 0.0), (182, 0.15), (237, 0.35), (263, 0.5), (298, 1.0),
                    (334, 0.8), (366, 0.55))


def season_colour(day: dt.date) -> float:
    """``Condition.season_colour`` (0 fresh green .. 1 autumn brown) on ``day``: the
    piecewise-linear curve through :data:`SEASON_KEYFRAMES`."""
    days, values = zip(*SEASON_KEYFRAMES)
    return float(np.interp(day.timetuple().tm_yday, days, values))


def _working_window(day: dt.date, site: Site) -> tuple[float, float]:
    """Local hours within WORK_HOURS when the sun is above MIN_SUN_ELEVATION_DEG on ``day``."""
    tz = ZoneInfo(site.timezone)
    times = sun(site.observer(), day, tzinfo=tz)
    noon = times["noon"]
    # search the start/end of the working window in 5-minute steps (the sun changes slowly)
    hours = np.arange(WORK_HOURS[0], WORK_HOURS[1] + 1e-9, 1 / 12)
    ok = [h for h in hours if sun_position(_at(day, h, tz), site)[0] >= MIN_SUN_ELEVATION_DEG]
    if not ok:
        h = noon.hour + noon.minute / 60
        return h, h
    return float(min(ok)), float(max(ok))


def _at(day: dt.date, hour: float, tz: ZoneInfo) -> dt.datetime:
    minutes = int(round(hour * 60))
    return dt.datetime(day.year, day.month, day.day, minutes // 60, minutes % 60, tzinfo=tz)


def draw_year(n: int, seed: int, site: Site = SITE, start: dt.date = YEAR_START) -> list[Visit]:
    """``n`` visits over the 365 days from ``start``, in date order, seeded.

    The year is cut into ``n`` equal slots and one date is drawn in each, so every season is
    visited; the time is drawn uniformly in the day's working window. The sky, fog and snow are
    drawn from the month's probabilities, the furniture's positions from a seed per visit.
    Reproducible, and the k-th visit does not depend on draws made for the others.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n <= 0:
        raise ValueError(f"n must be a positive integer, got {n!r}")
    tz = ZoneInfo(site.timezone)
    visits = []
    for k in range(int(n)):
        rng = np.random.default_rng([int(seed), k])
        day = start + dt.timedelta(days=int((k + rng.uniform()) * 365 / n))
        lo, hi = _working_window(day, site)
        when = _at(day, rng.uniform(lo, hi), tz)
        el, az = sun_position(when, site)
        month, hour = day.month, when.hour + when.minute / 60
        sky = str(rng.choice(list(SKY_OVERCAST), p=SKY_PROBABILITIES[month]))
        overcast = float(rng.uniform(*SKY_OVERCAST[sky]))
        fog_draw, fog_amount = rng.uniform(), float(rng.uniform(*FOG_RANGE))
        fog = fog_amount if month in FOG_MONTHS and hour <= FOG_UNTIL_HOUR and fog_draw < FOG_PROBABILITY else 0.0
        snow_draw, snow_amount = rng.uniform(), float(rng.uniform(*SNOW_RANGE))
        snow = snow_amount if month in SNOW_MONTHS and snow_draw < SNOW_PROBABILITY else 0.0
        colour = season_colour(day)
        # the sun's strength follows its elevation within the paper's energy range; the sky
        # (overcast) then moves light from the sun to the sky in the renderer
        energy = ENERGY_RANGE[0] + (ENERGY_RANGE[1] - ENERGY_RANGE[0]) * math.sin(math.radians(max(el, 0.0)))
        cond = Condition(light_energy=float(energy), sun_elevation_deg=float(max(el, 0.5)),
                         sun_azimuth_deg=float((90.0 - az) % 360.0), overcast=overcast, fog=fog,
                         season_colour=colour, snow=snow, objects_seed=int(rng.integers(0, 2 ** 31)))
        visits.append(Visit(when=when.isoformat(), sky=sky, sun_elevation_deg=el, sun_azimuth_deg=az, fog=fog,
                            snow=snow, season_colour=colour, condition=cond))
    return visits


def draw_year_conditions(n: int, seed: int, site: Site = SITE) -> list[Condition]:
    """The conditions of :func:`draw_year` (what a dataset with ``conditions: year`` renders)."""
    return [v.condition for v in draw_year(n, seed, site)]
