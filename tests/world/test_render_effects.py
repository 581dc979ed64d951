"""The renderer's effects for a year outdoors, each checked on pixels: wet ground, the meadow's
grass length, bare and evergreen foliage, things that come and go, the automatic exposure and the low sun's sky.

Most checks use a small "lab" scene of plain data (a tree, a hedge and one of each transient
object, each in its own direction from the camera at the origin), so that an effect can be
looked for where it should appear and nowhere else; the exposure is checked in the garden of
``make_scene(0)``. bpy has one scene per process: the module keeps ONE renderer at a time and
builds the other scene's when a test asks for it, so the order of the tests does not matter.
Renders are tiny (96 px, 2 spp); every test prints what it measured (``pytest -s``).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from sfaloc.world.conditions import Condition
from sfaloc.world.render import held_out_below_deg
from sfaloc.world.scene import Scene, SceneObject, make_scene
from sfaloc.world.unwrap import ELEV_BOTTOM_DEG, pixel_directions, to_grey

pytestmark = [pytest.mark.slow, pytest.mark.blender]

RES, SPP = 96, 2
#: The lab's light: the paper's lamp high in the south (71.6 deg), so shadows are short.
LAB_LIGHT = dict(light_energy=5.0, light_y=-2.0, red=1.0)
#: Direction (degrees counter-clockwise from +x, as seen from the origin) of each lab object.
LAB_AZIMUTH = {"tree": 0, "hedge": 90, "bicycle": 135, "car": 180, "bin": 225, "pool": 270, "person": 315}


def lab_scene() -> Scene:
    """A tree 5 m east, a hedge 5 m north, and a transient object of each kind around."""
    def at(name, dist):
        a = math.radians(LAB_AZIMUTH[name])
        return dist * math.cos(a), dist * math.sin(a), 0.0

    objs = [
        SceneObject("tree", "tree", at("tree", 5.0), (3.0, 3.0, 6.0), 0.0, (0.07, 0.25, 0.05), "leaves",
                    foliage=True, params={"trunk_height": 2.0, "trunk_radius": 0.2,
                                          "trunk_colour": [0.18, 0.12, 0.07]}),
        SceneObject("hedge", "hedge", at("hedge", 5.0), (1.0, 4.0, 1.5), math.pi / 2, (0.08, 0.24, 0.04), "leaves"),
        # broadside to the camera: the bicycle's and the car's length across the line of sight
        SceneObject("bicycle", "bicycle", at("bicycle", 4.2), (1.75, 0.66, 1.05), math.radians(45),
                    (0.55, 0.05, 0.05), "metal", transient=True, params={"lean_deg": 10.0}),
        SceneObject("car", "car", at("car", 9.0), (4.2, 1.8, 1.5), math.pi / 2, (0.50, 0.04, 0.03), "paint",
                    transient=True),
        SceneObject("bin", "bin", at("bin", 4.0), (0.6, 0.75, 1.07), math.radians(45), (0.05, 0.12, 0.40),
                    "paint", transient=True),
        SceneObject("pool", "pool", at("pool", 4.0), (1.6, 1.6, 0.3), 0.0, (0.10, 0.35, 0.75), "paint",
                    transient=True, params={"water_colour": [0.30, 0.55, 0.62]}),
        SceneObject("person", "person", at("person", 5.0), (0.3, 0.55, 1.75), math.radians(135),
                    (0.55, 0.08, 0.06), "paint", transient=True),
    ]
    return Scene(seed=0, objects=objs)


def bare_lab_scene() -> Scene:
    """The lab without its transient objects."""
    s = lab_scene()
    s.objects = [o for o in s.objects if not o.transient]
    return s


SCENES = {"lab": lab_scene, "bare_lab": bare_lab_scene, "garden": lambda: make_scene(0)}


class _OneAtATime:
    """The renderer of one scene at a time: asking for the other closes the current one."""

    def __init__(self):
        self.name, self.renderer = None, None

    def __call__(self, name: str):
        from sfaloc.world.render import Renderer

        if name != self.name:
            self.close()
            self.renderer = Renderer(SCENES[name](), resolution=RES, spp=SPP, seed=0, camera_height=0.4)
            self.name = name
        return self.renderer

    def close(self):
        if self.renderer is not None:
            self.renderer.close()
        self.name, self.renderer = None, None


@pytest.fixture(scope="module")
def renderer_of():
    one = _OneAtATime()
    yield one
    one.close()


def view(r, cond: Condition, pose=(0.0, 0.0, 0.0)) -> np.ndarray:
    r.apply_condition(cond)
    return r.render_view(*pose).astype(np.float64)


_EL, _AZ = pixel_directions(RES)


def region(az_deg: float, half_width_deg: float, el_lo: float, el_hi: float) -> np.ndarray:
    """Mask of the pixels looking within ``half_width_deg`` of azimuth ``az_deg`` (camera at yaw
    0: world azimuth) at elevations ``el_lo..el_hi`` degrees."""
    off = np.degrees(np.angle(np.exp(1j * (_AZ - math.radians(az_deg)))))
    with np.errstate(invalid="ignore"):
        return (np.abs(off) <= half_width_deg) & (_EL >= el_lo) & (_EL <= el_hi)


DISC = ~np.isnan(_EL)
# what is rendered: the ground below held_out_below_deg is black since RENDER_VERSION 4
# (sfaloc.world.render.cameras); image statistics are taken over the rest
with np.errstate(invalid="ignore"):
    RENDERED = DISC & (_EL >= held_out_below_deg(RES))
LOWEST = ELEV_BOTTOM_DEG  # deg: regions of the ground read down to the panorama's lowest row


def window_of(o: SceneObject, margin_deg: float = 4.0) -> np.ndarray:
    """The pixels where the camera at the origin (0.4 m up) sees the object ``o``, with a margin."""
    x, y, _ = o.position
    d = math.hypot(x, y)
    half = math.degrees(math.atan2(0.5 * math.hypot(o.size[0], o.size[1]), d)) + margin_deg
    near = d - 0.5 * math.hypot(o.size[0], o.size[1])
    el_lo = math.degrees(math.atan2(-0.4, near)) - margin_deg
    el_hi = math.degrees(math.atan2(o.size[2] - 0.4, near)) + margin_deg
    return region(math.degrees(math.atan2(y, x)), half, el_lo, el_hi)


def test_wet_ground_darkens_the_ground_and_leaves_the_sky(renderer_of):
    r = renderer_of("lab")
    dry, wet = view(r, Condition(**LAB_LIGHT)), view(r, Condition(**LAB_LIGHT, wetness=1.0))
    ground, sky = region(0, 180, LOWEST, -8), region(0, 180, 52, 90)
    ratio = to_grey(wet.astype(np.uint8))[ground].mean() / to_grey(dry.astype(np.uint8))[ground].mean()
    sky_diff = np.abs(wet - dry)[sky].mean()
    print(f"wet / dry ground grey {ratio:.3f}; sky mean |diff| {sky_diff:.3f}")
    assert ratio < 0.8 and sky_diff < 0.5


def test_a_long_meadow_is_darker_and_more_varied_and_the_lawn_stays_mown(renderer_of):
    r = renderer_of("lab")
    pose = (6.5, 0.0, 0.0)  # 1 m inside the lawn's east edge, the meadow beyond it
    cut, long = (view(r, Condition(**LAB_LIGHT, grass_length=g), pose) for g in (0.0, 1.0))
    # ahead: the meadow; behind, 1.6-3.8 m away: the lawn (both down to where the ground is held out)
    meadow, lawn = region(0, 35, LOWEST, -4), region(180, 35, LOWEST, -6)
    grey_cut, grey_long = (to_grey(img.astype(np.uint8)).astype(float) for img in (cut, long))
    ratio = grey_long[meadow].mean() / grey_cut[meadow].mean()
    spread = grey_long[meadow].std() / grey_cut[meadow].std()
    lawn_diff = np.abs(long - cut)[lawn].mean()
    print(f"long / cut meadow grey {ratio:.3f}, spread x{spread:.2f}; lawn mean |diff| {lawn_diff:.3f}")
    assert ratio < 0.85 and spread > 1.1 and lawn_diff < 0.5


def test_bare_trees_show_the_sky_through_the_crown(renderer_of):
    r = renderer_of("lab")
    crown = region(LAB_AZIMUTH["tree"], 10, 28, 44)
    stats = {}
    for cover in (1.0, 0.5, 0.0):
        img = view(r, Condition(**LAB_LIGHT, leaf_cover=cover))[crown]
        stats[cover] = (img.mean(), (img[:, 2] - img[:, 0]).mean())  # brightness, blue - red
    print("crown region (mean grey, blue - red) by leaf cover: "
          + ", ".join(f"{c}: ({m:.1f}, {b:.1f})" for c, (m, b) in stats.items()))
    assert stats[0.0][0] > stats[1.0][0] + 40 and stats[0.0][1] > stats[1.0][1] + 40
    assert stats[1.0][0] < stats[0.5][0] < stats[0.0][0]  # budding: in between


def test_hedges_are_evergreen_trees_are_not(renderer_of):
    r = renderer_of("lab")
    summer = view(r, Condition(**LAB_LIGHT))
    autumn = view(r, Condition(**LAB_LIGHT, season_colour=1.0))
    winter = view(r, Condition(**LAB_LIGHT, season_colour=1.0, leaf_cover=0.0))
    hedge, crown = region(LAB_AZIMUTH["hedge"], 15, -3, 10), region(LAB_AZIMUTH["tree"], 10, 28, 44)

    def redder(a, b, where):  # how much redder (red - green, grey levels) ``a`` is than ``b``
        return (a[where][:, 0] - a[where][:, 1]).mean() - (b[where][:, 0] - b[where][:, 1]).mean()

    d_hedge, d_crown = np.abs(autumn - summer)[hedge].mean(), np.abs(autumn - summer)[crown].mean()
    d_hedge_bare = np.abs(winter - autumn)[hedge].mean()
    print(f"season 0 -> 1: hedge mean |diff| {d_hedge:.2f} (red - green {redder(autumn, summer, hedge):+.1f}), "
          f"crown {d_crown:.1f} (red - green {redder(autumn, summer, crown):+.1f}); "
          f"leaf cover 1 -> 0: hedge {d_hedge_bare:.2f}")
    # the hedge changes only by the light the browner lawn throws on it
    assert d_hedge < 0.25 * d_crown and d_hedge_bare < 1.0
    assert abs(redder(autumn, summer, hedge)) < 0.2 * redder(autumn, summer, crown)
    assert redder(autumn, summer, crown) > 30


@pytest.mark.parametrize("name", ["car", "bicycle", "bin", "pool", "person"])
def test_a_transient_object_shows_only_when_present(renderer_of, name):
    r = renderer_of("lab")
    absent = view(r, Condition(**LAB_LIGHT))
    others = view(r, Condition(**LAB_LIGHT, present=tuple(n for n in LAB_AZIMUTH if n != name
                                                               and n not in ("tree", "hedge"))))
    present = view(r, Condition(**LAB_LIGHT, present=(name,)))
    again = view(r, Condition(**LAB_LIGHT))
    window = window_of(r.scene.by_name(name))
    d = np.abs(present - absent).max(axis=2)
    inside, outside = d[window].mean(), d[RENDERED & ~window].mean()
    changed = (d[window] > 20).mean()
    d_others = np.abs(others - absent).max(axis=2)[window].mean()
    print(f"{name}: mean |diff| where it stands {inside:.2f} ({changed:.1%} of it changed > 20), "
          f"elsewhere {outside:.3f}; the other transients there: {d_others:.3f}")
    # the window is wide (the object's shadow, and the denoiser's reach, are inside it); the others'
    # light and shadow reach a little into it. Bounds from measurements (96 px, 2 spp, 2026-12-24;
    # car / bicycle / bin / pool / person): elsewhere 0.25 / 0.26 / 0.21 / 0.16 / 0.22 with
    # RENDER_VERSION 3, 0.46 / 0.29 / 0.36 / 0.17 / 0.25 with 4; the others there 0.41 / 0.34 /
    # 0.50 / 0.41 / 0.24 with 3, 1.54 / 1.08 / 1.47 / 0.40 / 0.20 with 4. Version 4 lights the
    # scene with the sky through bounce rays only, so an object that comes into view changes the
    # noise of every path that meets it, not only its light and shadow (make bench: the spread
    # of a local change). Each bound is about 1.3 times the largest value of version 4.
    assert changed > 0.02 and inside > 5 * outside and outside < 0.6 and d_others < 2.0
    assert again.tobytes() == absent.tobytes()  # hidden again: exactly as before


def test_present_names_are_checked(renderer_of):
    r = renderer_of("lab")
    r.apply_condition(Condition(**LAB_LIGHT, present=("car",)))
    with pytest.raises(ValueError, match="spaceship.*bicycle, bin, car, person, pool"):
        r.apply_condition(Condition(present=("car", "spaceship")))
    with pytest.raises(ValueError, match="no transient"):
        r.apply_condition(Condition(present=("tree",)))  # in the scene, but it does not come and go
    assert r.condition == Condition(**LAB_LIGHT, present=("car",))  # a refused condition changes nothing


def test_a_low_sun_warms_and_dims_the_horizon(renderer_of):
    r = renderer_of("lab")
    horizon = region(45, 10, 1, 6)  # sky just above the horizon, between the tree and the hedge
    out, lamp = {}, {}
    for el in (60.0, 15.0, 5.0):
        img = view(r, Condition(light_energy=5.0, sun_elevation_deg=el, sun_azimuth_deg=200.0))[horizon]
        out[el] = (img[:, 0].mean() / img[:, 2].mean(), to_grey(img[None].astype(np.uint8)).mean())
        lamp[el] = tuple(round(c, 3) for c in r._sun.data.color)
    print("horizon sky (red / blue, grey) by sun elevation: "
          + ", ".join(f"{el:g} deg: ({rb:.2f}, {g:.0f})" for el, (rb, g) in out.items()) + f"; lamp colour {lamp}")
    assert lamp[60.0] == lamp[15.0] == (1.0, 1.0, 1.0) and lamp[5.0][0] > lamp[5.0][1] > lamp[5.0][2]
    assert out[5.0][0] > out[60.0][0] + 0.15 and out[15.0][0] < out[5.0][0]
    assert out[5.0][1] < out[60.0][1] - 15


def test_absent_objects_leave_no_trace(renderer_of):
    """Whatever was shown before, a view without transient objects is bit for bit that of the
    scene without them (hidden objects wait under the ground: ``lighting.place_transients``)."""
    r = renderer_of("lab")
    all_there = Condition(**LAB_LIGHT, present=("bicycle", "bin", "car", "person", "pool"))
    shown_before = []
    for cond in (all_there, Condition(**LAB_LIGHT, present=("car",)), Condition(**LAB_LIGHT, fog=0.5),
                 Condition(**LAB_LIGHT, present=("bin", "pool")), Condition(**LAB_LIGHT)):
        r.apply_condition(cond)
        shown_before.append(r.render_view(0.5, -0.5, 0.3))
    again = r.render_view(0.5, -0.5, 0.3)
    r.apply_condition(all_there)
    assert r.render_view(0.5, -0.5, 0.3).tobytes() == shown_before[0].tobytes()
    bare = renderer_of("bare_lab")
    bare.apply_condition(Condition(**LAB_LIGHT))
    assert bare.render_view(0.5, -0.5, 0.3).tobytes() == shown_before[-1].tobytes() == again.tobytes()


def test_bare_branches_lie_inside_the_crown(renderer_of):
    """In full leaf a tree looks as before branches existed: every branch vertex is inside its
    crown (the crown is star-shaped about its centre: a ray from there leaves it only once)."""
    from mathutils import Vector
    from mathutils.bvhtree import BVHTree
    import bpy

    r = renderer_of("garden")
    worst = 0.0
    trees = [o for o in r.scene.objects if o.kind == "tree"]
    for o in trees:
        crown, branches = bpy.data.objects[o.name + "_crown"].data, bpy.data.objects[o.name + "_branches"].data
        bvh = BVHTree.FromPolygons([v.co.copy() for v in crown.vertices], [p.vertices[:] for p in crown.polygons])
        th = o.params["trunk_height"]
        centre = Vector((0.0, 0.0, th + max(0.5, (o.size[2] - th) / 2)))
        for v in branches.vertices:
            d = v.co - centre
            hit = bvh.ray_cast(centre, d.normalized())
            assert hit[0] is not None, o.name
            worst = max(worst, d.length / hit[3])
    print(f"{len(trees)} trees: branch vertices reach at most {worst:.2f} of the way to the crown's surface")
    assert worst < 0.97


# June noon, clear (the year's sun at 50.1 N); December evening, overcast
JUNE_NOON = Condition(light_energy=8.0, sun_elevation_deg=63.0, sun_azimuth_deg=270.0, season_colour=0.15)
DECEMBER_EVENING = Condition(light_energy=3.5, sun_elevation_deg=6.0, sun_azimuth_deg=220.0, overcast=1.0,
                             season_colour=0.6, leaf_cover=0.0)


def _film_stats(img: np.ndarray) -> tuple[float, float, float]:
    """(mean grey, fraction saturated, fraction black) of what is rendered in the image circle."""
    u8 = img.astype(np.uint8)
    g = to_grey(u8)[RENDERED]
    return float(g.mean()), float((u8[RENDERED] == 255).any(axis=1).mean()), float((g < 8).mean())


def test_auto_exposure_keeps_both_extremes_usable(renderer_of):
    import dataclasses

    r = renderer_of("garden")
    poses = [(0.0, 0.0, 0.0), (4.0, -5.0, 2.0)]
    rows = {}
    for label, cond in (("June noon", JUNE_NOON), ("December evening", DECEMBER_EVENING)):
        for auto in (False, True):
            c = dataclasses.replace(cond, auto_exposure=auto)
            stats = [_film_stats(view(r, c, p)) for p in poses]
            rows[label, auto] = (r.exposure_stops, stats)
            print(f"{label}, auto exposure {auto}: exposure {r.exposure_stops:+.3f} stops; (grey, saturated, "
                  "black) " + ", ".join(f"({m:.0f}, {s:.2%}, {b:.2%})" for m, s, b in stats))
    for label in ("June noon", "December evening"):
        for m, s, b in rows[label, True][1]:
            assert 70 <= m <= 180 and s < 0.02 and b < 0.02
    dark = [m for m, _, _ in rows["December evening", False][1]]
    bright = [m for m, _, _ in rows["December evening", True][1]]
    assert all(a > d + 30 for a, d in zip(bright, dark))
    assert rows["December evening", True][0] > rows["June noon", True][0] + 1.0
    assert rows["June noon", False][0] == rows["December evening", False][0]  # the fixed EXPOSURE


def test_auto_exposure_is_deterministic_and_off_is_todays_film(renderer_of):
    from sfaloc.world.render import lighting

    r = renderer_of("garden")
    c = Condition(**{**DECEMBER_EVENING.to_dict(), "auto_exposure": True})
    r.apply_condition(c)
    first, img = r.exposure_stops, r.render_view(1.0, 2.0, 0.5)
    r._metered.clear()  # meter again, as a fresh renderer would
    r.apply_condition(Condition())
    r.apply_condition(c)
    assert r.exposure_stops == first and r.render_view(1.0, 2.0, 0.5).tobytes() == img.tobytes()
    r.apply_condition(Condition(auto_exposure=True))
    default_auto = r.exposure_stops
    r.apply_condition(DECEMBER_EVENING)
    print(f"auto exposure of December evening {first:+.4f} stops; of Condition() {default_auto:+.4f} "
          f"(EXPOSURE {lighting.EXPOSURE}); film without: {r._sc.view_settings.exposure:+.4f}")
    assert r.exposure_stops == lighting.EXPOSURE
    assert math.isclose(r._sc.view_settings.exposure, lighting.EXPOSURE, abs_tol=1e-6)
    assert r._sc.view_settings.view_transform == "AgX"
    assert default_auto == lighting.EXPOSURE  # the target is the default's own metering


@pytest.mark.parametrize("elevation", [8.0, 35.0, 60.0])
def test_cloud_cover_never_brings_more_light_to_open_ground(renderer_of, elevation):
    """World v3 (RENDER_VERSION 4): cloud cover takes light away (Kasten & Czeplak; the film
    exposure fixed, so what is compared is the light): open ground towards the sun, where no
    shadow falls, is darker under any cover than under a clear sky, at a low, a middle and a high
    sun. (Before, an overcast view was the brighter one. A whole view may still be brighter under
    cloud: sunlit cloud is brighter than blue sky and the sky fills the shadows.)"""
    r = renderer_of("bare_lab")
    ground = region(200, 30, LOWEST, -2)  # towards the sun: the lab has nothing there
    grey = {}
    for cover in (0.0, 0.5, 0.8, 1.0):
        g = to_grey(view(r, Condition(light_energy=5.0, sun_elevation_deg=elevation, sun_azimuth_deg=200.0,
                                      overcast=cover)).astype(np.uint8)).astype(float)
        grey[cover] = g[ground].mean()
    print(f"sun {elevation} deg, open ground's mean grey by cover: "
          + ", ".join(f"{c}: {v:.1f}" for c, v in grey.items()))
    assert grey[0.0] > 20
    for cover in (0.5, 0.8, 1.0):
        assert grey[cover] < grey[0.0]


def test_the_ground_below_the_band_is_held_out_and_the_top_view_sees_through(renderer_of):
    """Pixels more than a pixel below held_out_below_deg are black (not rendered: 0, or 1 where
    the film's curve lifts black by a level), those of the
    panorama's band are rendered, and the top view (80 m up) sees the ground under the shell."""
    r = renderer_of("garden")
    img = view(r, Condition(), (2.0, 1.0, 0.3))
    step = 240.0 / RES  # deg per pixel of the fisheye
    with np.errstate(invalid="ignore"):
        below = DISC & (_EL < held_out_below_deg(RES) - step)
        band = DISC & (_EL >= ELEV_BOTTOM_DEG) & (_EL <= 30.0)
    assert below.sum() > 100 and img[below].max() <= 1
    assert (img[band].max(axis=1) > 0).mean() > 0.999
    top, _ = r.render_top_view(96)
    assert (top.max(axis=2) == 0).mean() < 0.001
