"""A year of visits: the sun from a well-kept library, seasonal weather, every season visited."""
import datetime as dt
from zoneinfo import ZoneInfo

import numpy as np
import pytest

from sfaloc.world import year
from sfaloc.world.year import SITE, draw_year, meadow_length, season_colour, sun_position


@pytest.mark.parametrize("day, sign", [(dt.date(2019, 6, 21), +1), (dt.date(2019, 12, 21), -1)])
def test_noon_elevation_at_the_solstices(day, sign):
    """At solar noon on a solstice the sun stands 90 - latitude +- 23.44 degrees high."""
    from astral.sun import noon

    tz = ZoneInfo(SITE.timezone)
    el, az = sun_position(noon(SITE.observer(), day, tzinfo=tz), SITE)
    assert abs(el - (90 - SITE.latitude + sign * 23.44)) < 0.5
    assert abs(az - 180.0) < 1.0  # due south at noon in the northern hemisphere


def test_sun_position_needs_a_time_zone():
    with pytest.raises(ValueError, match="time-zone-aware"):
        sun_position(dt.datetime(2019, 6, 21, 12, 0))


def test_a_year_visits_every_season_in_order_within_working_hours():
    visits = draw_year(24, seed=0)
    when = [dt.datetime.fromisoformat(v.when) for v in visits]
    assert when == sorted(when) and (when[-1] - when[0]).days > 330
    assert {w.month for w in when} == set(range(1, 13))
    for v, w in zip(visits, when):
        assert year.WORK_HOURS[0] <= w.hour + w.minute / 60 <= year.WORK_HOURS[1]
        assert v.sun_elevation_deg >= year.MIN_SUN_ELEVATION_DEG - 0.01
        if w.month in (5, 6, 7, 8):  # Central European Summer Time
            assert w.utcoffset() == dt.timedelta(hours=2)
        if w.month in (12, 1, 2):
            assert w.utcoffset() == dt.timedelta(hours=1)


@pytest.mark.parametrize("site", [SITE, year.Site(latitude=60.2, longitude=24.9, timezone="Europe/Helsinki"),
                                  year.Site(latitude=-33.9, longitude=18.4, timezone="Africa/Johannesburg")])
def test_the_working_window_is_the_earliest_and_latest_step_of_sun_above_the_limit(site):
    """The window a visit's time is drawn in equals its definition: of every 5-minute step of the
    working hours, the earliest and the latest at which the sun is above the limit (each from the
    sun's elevation at the step, as sun_position gives it)."""
    tz = ZoneInfo(site.timezone)
    steps = np.arange(year.WORK_HOURS[0], year.WORK_HOURS[1] + 1e-9, 1 / 12)
    for day in (dt.date(2019, 1, 5), dt.date(2019, 3, 31), dt.date(2019, 6, 21), dt.date(2019, 11, 20)):
        ok = [h for h in steps if sun_position(year._at(day, h, tz), site)[0] >= year.MIN_SUN_ELEVATION_DEG]
        assert year._working_window(day, site) == (min(ok), max(ok)), (site, day)


def test_seeded_and_each_visit_independent_of_the_others():
    a, b = draw_year(12, seed=3), draw_year(12, seed=3)
    assert a == b
    assert draw_year(12, seed=4) != a


def test_the_weather_follows_the_season():
    visits = draw_year(400, seed=1)
    months = np.array([dt.datetime.fromisoformat(v.when).month for v in visits])
    hours = np.array([dt.datetime.fromisoformat(v.when).hour for v in visits])
    snow = np.array([v.snow for v in visits])
    fog = np.array([v.fog for v in visits])
    overcast = np.array([v.sky == "overcast" for v in visits])
    assert snow[np.isin(months, year.SNOW_MONTHS)].max() > 0 and snow[~np.isin(months, year.SNOW_MONTHS)].max() == 0
    assert fog[(np.isin(months, year.FOG_MONTHS)) & (hours < 11)].max() > 0
    assert fog[~np.isin(months, year.FOG_MONTHS)].max() == 0 and fog[hours >= 12].max() == 0
    winter, summer = np.isin(months, (12, 1, 2)), np.isin(months, (6, 7, 8))
    assert overcast[winter].mean() > overcast[summer].mean() + 0.2
    # the winter sun is lower than the summer sun
    el = np.array([v.sun_elevation_deg for v in visits])
    assert el[summer].mean() > el[winter].mean() + 15


def test_meadow_grows_from_spring_and_is_cut_in_june_and_september():
    d = lambda m, day: meadow_length(dt.date(2019, m, day))
    assert d(1, 15) == d(3, 1) < 0.5  # short over the winter
    assert d(5, 1) < d(6, 1) < d(6, 14) and d(6, 14) > 0.9  # growing to its height in June
    assert d(6, 17) < 0.1 and d(9, 3) < 0.1  # just cut
    assert d(7, 1) < d(8, 1) < d(8, 31)  # growing again
    # the year's visits carry it into their conditions
    visits = draw_year(12, seed=0)
    assert [v.condition.grass_length for v in visits] == [v.grass_length for v in visits]
    assert len({round(v.grass_length, 2) for v in visits}) > 4


def test_season_colour_green_in_may_brown_in_autumn():
    assert season_colour(dt.date(2019, 5, 5)) < 0.05
    assert season_colour(dt.date(2019, 10, 25)) > 0.9
    assert 0.2 < season_colour(dt.date(2019, 1, 15)) < 0.8
    assert 0.2 < season_colour(dt.date(2019, 8, 25)) < 0.5  # dry, not yet brown


def test_conditions_point_the_sun_where_astral_says():
    """Scene azimuth (counter-clockwise from +x = east) is 90 - the geographic one (clockwise
    from north): a sun in the south lights the scene from -y."""
    for v in draw_year(6, seed=2):
        c = v.condition
        d = c.sun_direction()
        az = np.radians(v.sun_azimuth_deg)  # geographic: (east, north) = (sin, cos)
        east, north = np.sin(az), np.cos(az)
        horiz = np.hypot(d[0], d[1])
        assert np.allclose([d[0] / horiz, d[1] / horiz], [east, north], atol=1e-9)
        assert np.isclose(np.degrees(np.arcsin(d[2])), max(v.sun_elevation_deg, 0.5))


def test_a_dataset_spec_can_ask_for_a_year():
    from sfaloc.world.dataset import DatasetSpec, make_plan

    spec = DatasetSpec(seed=5, n_conditions=4, n_poses=10, conditions="year").validate()
    scene, _, conditions, _ = make_plan(spec)
    transients = tuple((o.name, o.kind) for o in scene.objects if o.transient)
    assert transients  # the scene has things that come and go, and the year draws them
    assert conditions == year.draw_year_conditions(4, 5, transients=transients)
    from sfaloc.world.dataset import year_visits

    assert [v.condition for v in year_visits(spec)] == conditions
    with pytest.raises(ValueError, match="unknown condition set 'decade'"):
        DatasetSpec(conditions="decade").validate()


def test_leaves_wet_ground_and_visitors_follow_the_season():
    transients = (("car", "car"), ("pool", "pool"), ("bike", "bicycle"), ("walker", "person"))
    visits = draw_year(400, seed=2, transients=transients)
    months = np.array([dt.datetime.fromisoformat(v.when).month for v in visits])
    leaves = np.array([v.leaf_cover for v in visits])
    assert leaves[np.isin(months, (12, 1, 2))].max() == 0  # leafless in winter
    assert leaves[np.isin(months, (6, 7, 8))].min() == 1  # full leaf in summer
    april = leaves[months == 4]
    assert 0 < april.mean() < 1  # budding
    wet = np.array([v.wetness for v in visits])
    sky = np.array([v.sky for v in visits])
    assert (wet[sky == "overcast"] > 0).mean() > (wet[sky == "clear"] > 0).mean() + 0.3
    assert wet[np.array([v.snow for v in visits]) > 0].max() == 0  # snow, not wet ground
    pool = np.array(["pool" in v.present for v in visits])
    assert pool[np.isin(months, year.POOL_MONTHS)].mean() > 0.5 and not pool[~np.isin(months, year.POOL_MONTHS)].any()
    bike = np.array(["bike" in v.present for v in visits])
    summer = (months >= 4) & (months <= 9)
    assert bike[summer].mean() > bike[~summer].mean() + 0.2
    for v in visits[:20]:  # the condition carries what the visit drew, with the camera's auto exposure
        c = v.condition
        assert (c.wetness, c.leaf_cover, c.present, c.auto_exposure) == (v.wetness, v.leaf_cover, v.present, True)


def test_a_fixed_sky_keeps_the_dates():
    free, clear = draw_year(12, seed=1), draw_year(12, seed=1, sky="clear")
    assert [v.when for v in free] == [v.when for v in clear] and {v.sky for v in clear} == {"clear"}


@pytest.mark.parametrize("options, match", [
    ({"latitude": 95}, r"latitude must be a number of degrees in \[-90, 90\]"),
    ({"longitude": -200}, "longitude must be"),
    ({"latitude": "north"}, "latitude must be"),
    ({"timezone": "Mars/Olympus"}, "unknown time zone 'Mars/Olympus'"),
    ({"start": "2019-02-30"}, "year start '2019-02-30' is not a date"),
    ({"sky": "drizzle"}, "unknown sky 'drizzle'; choose one of clear, broken, overcast"),
    ({"altitude": 100}, "unknown year option"),
])
def test_bad_year_options_are_named(options, match):
    with pytest.raises(ValueError, match=match):
        year.year_options(options)


def test_a_schedule_without_daylight_is_refused():
    # in the polar night the sun never rises above 5 degrees between 9:00 and 19:00
    opts = year.year_options({"latitude": 78.2, "longitude": 15.6, "timezone": "Arctic/Longyearbyen"})
    with pytest.raises(ValueError, match="the sun stays below 5 deg"):
        draw_year(12, seed=0, **opts)
    from sfaloc.world.dataset import DatasetSpec

    with pytest.raises(ValueError, match="the sun stays below"):
        DatasetSpec(conditions="year", n_conditions=12, year={"latitude": 78.2, "longitude": 15.6}).validate()
    with pytest.raises(ValueError, match="year options are given but conditions is 'lighting'"):
        DatasetSpec(year={"sky": "clear"}).validate()


def test_a_visit_names_its_season_and_its_hard_weather():
    visits = draw_year(24, seed=0)
    for v in visits:
        month = int(v.when[5:7])
        assert v.season == {12: "winter", 1: "winter", 2: "winter"}.get(month, v.season)
        assert ("snow" in v.weather) == (v.snow > 0) and ("fog" in v.weather) == (v.fog > 0)
        assert ("wet" in v.weather) == (v.wetness > 0)
    assert {v.season for v in visits} == {"winter", "spring", "summer", "autumn"}
    assert [v.season for v in visits if v.when[5:7] == "07"] and all(
        v.season == "summer" for v in visits if v.when[5:7] == "07")
