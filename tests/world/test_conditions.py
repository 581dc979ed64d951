"""Recording conditions: paper lighting draws and the year-long stand-ins."""
from __future__ import annotations

import json
import math

import pytest

from sfaloc.world.conditions import LAMP_HEIGHT, Condition, draw_lighting_conditions


def test_draws_in_range_and_reproducible():
    cs = draw_lighting_conditions(200, seed=1)
    assert len(cs) == 200
    assert all(3.0 <= c.light_energy <= 8.0 for c in cs)
    assert all(-10.0 <= c.light_y <= 10.0 for c in cs)
    assert all(0.5 <= c.red <= 1.0 for c in cs)
    # uniform: spread over the ranges
    assert max(c.light_y for c in cs) > 8 and min(c.light_y for c in cs) < -8
    assert cs == draw_lighting_conditions(200, seed=1)
    assert cs != draw_lighting_conditions(200, seed=2)
    assert draw_lighting_conditions(10, seed=1) == cs[:10]


def test_custom_ranges():
    cs = draw_lighting_conditions(20, seed=0, energy_range=(5, 5), y_range=(0, 1), red_range=(1, 1))
    assert all(c.light_energy == 5 and 0 <= c.light_y <= 1 and c.red == 1 for c in cs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n=0), "positive"), (dict(n=-3), "positive"), (dict(n=2.5), "positive"),
    (dict(n=3, energy_range=(8, 3)), "energy_range"), (dict(n=3, y_range=(10, -10)), "y_range"),
    (dict(n=3, red_range=(1, 0.5)), "red_range"), (dict(n=3, red_range=(0.5, 2)), "red_range"),
])
def test_bad_inputs_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        draw_lighting_conditions(seed=0, **kwargs)


def test_round_trip():
    c = Condition(light_energy=4.0, light_y=3.0, red=0.7, overcast=0.5, fog=0.2, season_colour=1.0,
                  snow=0.3, objects_seed=7, sun_elevation_deg=20.0, sun_azimuth_deg=135.0, wetness=0.6,
                  leaf_cover=0.25, present=("person", "car"), auto_exposure=True)
    back = Condition.from_dict(json.loads(json.dumps(c.to_dict())))
    assert back == c and back.present == ("car", "person") and isinstance(back.present, tuple)
    assert hash(back) == hash(c)
    with pytest.raises(ValueError, match="unknown"):
        Condition.from_dict({"light_energy": 3, "colour": 1})


def test_new_fields_default_to_what_conditions_meant_before():
    """A condition written before wetness, leaf cover, present and auto exposure existed reads back
    as it was: dry, in full leaf, nothing transient there, the fixed exposure."""
    old = {"light_energy": 4.0, "light_y": 3.0, "red": 0.7, "sun_elevation_deg": None, "sun_azimuth_deg": None,
           "overcast": 0.0, "fog": 0.0, "season_colour": 0.0, "snow": 0.0, "objects_seed": None}
    c = Condition.from_dict(old)
    assert (c.wetness, c.leaf_cover, c.present, c.auto_exposure) == (0.0, 1.0, (), False)
    assert Condition(present=["car", "bin0"]) == Condition(present=("bin0", "car"))  # a set of names


def test_sun_direction():
    d = Condition(light_y=-10.0).sun_direction()
    assert math.isclose(math.hypot(*d), 1.0)
    assert d[0] == 0 and d[1] < 0 and math.isclose(math.degrees(math.atan2(d[2], -d[1])),
                                                   math.degrees(math.atan2(LAMP_HEIGHT, 10)))
    d = Condition(sun_elevation_deg=30.0, sun_azimuth_deg=90.0).sun_direction()
    assert abs(d[0]) < 1e-12 and math.isclose(d[2], 0.5)


@pytest.mark.parametrize("kwargs, match", [
    (dict(fog=1.5), "fog"), (dict(snow=-0.1), "snow"), (dict(red=1.2), "red"),
    (dict(sun_elevation_deg=30.0), "both"), (dict(light_energy=-1.0), "light_energy"),
    (dict(wetness=1.2), "wetness"), (dict(wetness=-0.5), "wetness"), (dict(wetness=float("nan")), "wetness"),
    (dict(leaf_cover=-0.1), "leaf_cover"), (dict(leaf_cover=2.0), "leaf_cover"),
    (dict(present="car"), "tuple of object names"), (dict(present=("car", "car")), "twice"),
    (dict(present=("car", "")), "non-empty"), (dict(present=(3,)), "non-empty"), (dict(present=None), "tuple"),
    (dict(auto_exposure=1), "True or False"), (dict(auto_exposure="yes"), "True or False"),
])
def test_bad_condition_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Condition(**kwargs)


def test_a_field_added_later_leaves_the_identity_of_older_conditions_alone():
    from sfaloc.world.conditions import ADDED_LATER

    assert "grass_length" in ADDED_LATER
    plain, long_meadow = Condition(fog=0.3), Condition(fog=0.3, grass_length=0.6)
    assert "grass_length" not in plain.identity_dict()  # as the dict of a condition made before it existed
    assert plain.identity_dict() == {k: v for k, v in plain.to_dict().items() if k != "grass_length"}
    assert long_meadow.identity_dict()["grass_length"] == 0.6
    assert Condition.from_dict(plain.identity_dict()) == plain  # read back with its neutral default


def test_cloud_cover_after_kasten_and_czeplak():
    """overcast_factors: the sun's and the sky's light relative to a clear sky, from the global
    light 1 - 0.75 c^3.4 and the sky's share 0.3 + 0.7 c^2 (c = oktas / 8): clear is (1, 1),
    full cover no sun and 0.25 / 0.3 of the sky light; the light in all never exceeds a clear
    sky's and falls as the cover grows; out-of-range covers are clamped."""
    from sfaloc.world.render.lighting import overcast_factors

    assert overcast_factors(0.0) == (1.0, 1.0)
    direct, diffuse = overcast_factors(1.0)
    assert direct == 0.0 and diffuse == pytest.approx(0.25 / 0.3)
    totals = []
    for c in [i / 20 for i in range(21)]:
        direct, diffuse = overcast_factors(c)
        total = 0.7 * direct + 0.3 * diffuse  # a clear sky's shares
        assert total == pytest.approx(1 - 0.75 * c ** 3.4)
        assert 0.3 * diffuse / total == pytest.approx(0.3 + 0.7 * c * c)
        totals.append(total)
    assert all(b <= a for a, b in zip(totals, totals[1:])) and totals[0] == 1.0
    assert overcast_factors(1.5) == overcast_factors(1.0) and overcast_factors(-0.2) == (1.0, 1.0)
