"""The scene description: seeded, serialisable, robot area free."""
from __future__ import annotations

import json
import math

import pytest

from sfaloc.world.scene import AREA_HALF, KINDS, SHED_CLEARANCE, Scene, SceneObject, _rect_gap, _surely_apart, make_scene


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


@pytest.mark.parametrize("seed", range(12))
def test_transient_objects_stand_where_they_belong(seed):
    """A car beyond the hedges and fence (11-14 m), two bicycles leaning on the fence, two bins
    beside the shed, a paddling pool and a person between lawn and hedges: none on the lawn
    (the robot area stays empty), none overlapping anything but what it leans on."""
    s = make_scene(seed)
    t = {o.name: o for o in s.objects if o.transient}
    assert sorted(t) == ["bicycle0", "bicycle1", "bin0", "bin1", "car", "person", "pool"]
    assert s.objects_in_area() == [] and all(not o.movable for o in t.values())
    assert s.objects[-len(t):] == list(t.values())  # drawn last
    out = {n: max(abs(o.position[0]), abs(o.position[1])) for n, o in t.items()}  # from the centre line
    fence, shed = s.by_name("fence"), s.by_name("shed")
    assert 11.0 < out["car"] < 14.0
    for n in ("bicycle0", "bicycle1"):  # across the fence's normal, between lawn and fence
        assert abs(math.cos(t[n].rotation - fence.rotation)) < 1e-9 and AREA_HALF < out[n] < 8.6
    for n in ("bin0", "bin1"):
        assert math.hypot(t[n].position[0] - shed.position[0], t[n].position[1] - shed.position[1]) < 2.5
    assert 8.3 < out["pool"] < 9.0 and 8.4 < out["person"] < 9.6
    for o in t.values():
        lean = {"bicycle": "fence", "bin": "shed"}.get(o.kind)
        for other in s.objects:
            if other is not o and other.height > 0.05 and other.name != lean and not (o.kind == other.kind == "bin"):
                assert not _overlap(o, other), (o.name, other.name)


def _overlap(a, b) -> bool:
    """Whether the rotated footprint rectangles of a and b overlap (separating axis test)."""
    def corners(o):
        c, s = math.cos(o.rotation), math.sin(o.rotation)
        return [(o.position[0] + c * dx * o.size[0] / 2 - s * dy * o.size[1] / 2,
                 o.position[1] + s * dx * o.size[0] / 2 + c * dy * o.size[1] / 2)
                for dx, dy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]

    ca, cb = corners(a), corners(b)
    for o in (a, b):
        for ax, ay in ((math.cos(o.rotation), math.sin(o.rotation)), (-math.sin(o.rotation), math.cos(o.rotation))):
            pa, pb = [x * ax + y * ay for x, y in ca], [x * ax + y * ay for x, y in cb]
            if max(pa) <= min(pb) or max(pb) <= min(pa):
                return False
    return True


def test_the_shed_stands_clear_of_hedges_wall_and_fence():
    """In every world of seeds 0-199 (most of which had a hedge running into the shed before
    world v3), the shed overlaps none of them and keeps SHED_CLEARANCE from each, and its bins
    find their place beside it."""
    for seed in range(200):
        s = make_scene(seed)
        shed = s.by_name("shed")
        for o in s.objects:
            if o.kind in ("hedge", "wall", "fence"):
                assert not _overlap(shed, o), (seed, o.name)
                assert _rect_gap(shed, o) >= SHED_CLEARANCE - 1e-9, (seed, o.name)
        assert {"bin0", "bin1"} <= {o.name for o in s.objects}, seed


def test_footprints_called_surely_apart_are_apart_and_far_ones_are_called_so(rng):
    """The shortcut before the exact gap: never 'apart' for footprints the exact gap puts within
    the distance, and 'apart' for those whose centres are far off (else it would save nothing)."""
    said = 0
    for _ in range(3000):
        a, b = (SceneObject(n, "box", (*rng.uniform(-12, 12, 2), 0.0), (*rng.uniform(0.1, 9, 2), 1.0),
                            float(rng.uniform(0, math.pi))) for n in "ab")
        gap = float(rng.uniform(0, 2))
        if _surely_apart(a, b, gap):
            said += 1
            assert _rect_gap(a, b) > gap, (a, b, gap)
    assert said > 300
    far = SceneObject("c", "box", (30.0, 0.0, 0.0), (2.0, 2.0, 1.0))
    assert _surely_apart(SceneObject("d", "box", (0.0, 0.0, 0.0), (2.0, 2.0, 1.0)), far, 0.5)


@pytest.mark.parametrize("b, gap", [
    (SceneObject("b", "box", (3.0, 0.0, 0.0), (1.0, 1.0, 1.0)), 2.0),  # side by side
    (SceneObject("b", "box", (3.0, 3.0, 0.0), (1.0, 1.0, 1.0)), math.hypot(2.0, 2.0)),  # corner to corner
    (SceneObject("b", "box", (0.5 + 2.0 + 0.5 * math.sqrt(2), 0.0, 0.0), (1.0, 1.0, 1.0), math.pi / 4), 2.0),  # corner to side
    (SceneObject("b", "box", (0.9, 0.0, 0.0), (1.0, 1.0, 1.0), 0.3), 0.0),  # overlapping
    (SceneObject("b", "box", (0.0, 0.0, 0.0), (0.2, 0.2, 1.0)), 0.0),  # inside
])
def test_the_gap_between_two_footprints(b, gap):
    a = SceneObject("a", "box", (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    assert _rect_gap(a, b) == pytest.approx(gap) and _rect_gap(b, a) == pytest.approx(gap)


def test_transients_leave_the_rest_of_the_world_as_it_was():
    """Drawn after everything else: without the transient objects the world is the same draw."""
    s = make_scene(0)
    rest = [o for o in s.objects if not o.transient]
    assert [o.name for o in rest][:3] == ["path", "fence", "hedge0"]
    assert all(o.foliage == (o.kind == "tree") for o in rest)  # hedges are evergreen


def test_bad_objects_rejected():
    with pytest.raises(ValueError, match="unknown kind"):
        SceneObject("x", "spaceship", (0, 0, 0), (1, 1, 1))
    with pytest.raises(ValueError, match="positive"):
        SceneObject("x", "box", (0, 0, 0), (1, 0, 1))
