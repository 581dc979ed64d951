"""The scene description: seeded, serialisable, robot area free."""
from __future__ import annotations

import json

import pytest

from sfaloc.world.scene import AREA_HALF, KINDS, Scene, SceneObject, make_scene


def test_deterministic_for_a_seed():
    assert make_scene(3).to_dict() == make_scene(3).to_dict()
    assert make_scene(3).to_dict() != make_scene(4).to_dict()


def test_json_round_trip():
    s = make_scene(0)
    text = json.dumps(s.to_dict(), sort_keys=True)
    back = Scene.from_dict(json.loads(text))
    assert back == s
    assert json.dumps(back.to_dict(), sort_keys=True) == text


@pytest.mark.parametrize("seed", range(12))
def test_area_interior_clear(seed):
    s = make_scene(seed)
    assert s.objects_in_area() == []
    # only flat things (the path) may cross the lawn; the loop may go anywhere in [-7, 7]
    for o in s.objects:
        x0, x1, y0, y1 = o.footprint_bounds()
        inside = x1 > -AREA_HALF and x0 < AREA_HALF and y1 > -AREA_HALF and y0 < AREA_HALF
        assert not inside or o.height <= 0.05, o.name


def test_enough_structure():
    s = make_scene(0)
    kinds = {o.kind for o in s.objects}
    assert kinds == set(KINDS), set(KINDS) - kinds
    assert len({o.colour for o in s.objects if o.kind == "house"}) >= 4
    assert len({round(o.height, 2) for o in s.objects if o.kind == "house"}) >= 4
    assert any(o.movable for o in s.objects) and any(o.foliage for o in s.objects)
    names = [o.name for o in s.objects]
    assert len(names) == len(set(names))
    for o in s.objects:  # everything stands on the ground inside the surroundings
        x0, x1, y0, y1 = o.footprint_bounds()
        assert -s.ground_half <= x0 and x1 <= s.ground_half and -s.ground_half <= y0 and y1 <= s.ground_half


def test_bad_objects_rejected():
    with pytest.raises(ValueError, match="unknown kind"):
        SceneObject("x", "spaceship", (0, 0, 0), (1, 1, 1))
    with pytest.raises(ValueError, match="positive"):
        SceneObject("x", "box", (0, 0, 0), (1, 0, 1))
