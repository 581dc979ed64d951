"""The light and what a condition changes: sun lamp, sky, fog, film exposure, moved objects.

Lamp (the paper's lighting, our choice of lamp type; see :mod:`sfaloc.world.conditions`): a SUN
lamp of strength ``light_energy`` (times the direct factor of the cloud cover, below), colour
``(red, 1, 1)`` (warmer at a low sun, below), shining
from ``(0, light_y, LAMP_HEIGHT = 6 m)`` towards the area centre (or from
``sun_elevation_deg``/``sun_azimuth_deg`` when given), plus a dim sky light (``SKY_STRENGTH``),
film exposure ``EXPOSURE`` under AgX. :func:`apply_condition` sets all of it for a
:class:`~sfaloc.world.conditions.Condition`, the season, snow, fog, wetness and leaf-cover
inputs of the materials included (:class:`sfaloc.world.render.shaders.Shaders`), and moves the
movable objects and puts the transient ones in or out of sight (:func:`place_transients`).

Cloud cover (``Condition.overcast`` = N / 8, N the cover in oktas; :func:`overcast_factors`):
the measured relations of Kasten & Czeplak (1980, Solar Energy 24: 177-189; ten years of
hourly records at Hamburg) between cloud cover and the light on a horizontal surface: the
global light is ``1 - 0.75 (N/8)^3.4`` of a clear sky's, and the sky's (diffuse) share of it
``0.3 + 0.7 (N/8)^2``. Our clear condition is taken as their clear sky (share 0.3): the lamp is
scaled by the direct part relative to clear, the sky (as seen and as it lights) by the diffuse
part. A full overcast then has no sun and 0.83 of the clear sky's sky light, a quarter of the
clear day's light in all; the lamp's disc widens by up to 40 deg as cloud thins the sun. Before
world v3 (``RENDER_VERSION`` < 4) the lamp kept 0.15 of its strength and the sky was made up to
four times brighter, so an overcast scene came out brighter than a clear one (measured: the
panorama band's mean 114 vs 107 at the paper's sun, 67 vs 48 at a sun 8 deg high).

The sun's elevation (only when the condition gives ``sun_elevation_deg``, as a year's conditions
do; the paper's lamp keeps the fixed sky): the sky's brightness, as seen and as it lights the
garden, is ``SKY_DIM_MIN + (1 - SKY_DIM_MIN) min(1, sin(el) / sin(SKY_FULL_ELEVATION_DEG))`` of
the fixed sky's (the lower the sun, the darker the sky: half at 15 deg, a quarter at 5); below
``LOW_SUN_DEG`` the horizon colour and the lamp warm up linearly towards ``LOW_SUN_HORIZON`` and
``LOW_SUN_TINT`` (multipliers of the scene's horizon colour and of the lamp's and the clouds'
colours; reached at elevation 0): the low sun's light crosses more air, which scatters its blue
and green away (all round the horizon: the glow is not concentrated towards the sun).

Automatic exposure (``Condition.auto_exposure``; :func:`exposure_stops`): a robot's camera
adapts to the light; ours meters ONE view per condition (``METER_POSE``: the area centre,
heading +x; ``METER_PX`` px, ``METER_SPP`` sample(s) per pixel, not denoised: the mean over
~1400 pixels averages the noise out) in linear light (the Raw view transform: no AgX curve to
undo, so the mean is a mean of scene luminance, Rec. 709 weights ``LUMINANCE``), over the pixels
of the panorama's elevation band only (-10..+30 deg, :func:`sfaloc.world.unwrap.band_mask`:
the sky straight up is not what the robot uses). The film exposure is then ``EXPOSURE +
clamp(log2(target / metered), -AUTO_EXPOSURE_LIMIT, +AUTO_EXPOSURE_LIMIT)`` stops, the target
being the same metering of the default ``Condition()`` in the same scene (measured once per
renderer, when first needed): the paper's mid lighting keeps ``EXPOSURE``, a dimmer scene gets
more exposure, a brighter one less.
"""
from __future__ import annotations

import math

import numpy as np

from sfaloc.world.conditions import Condition
from sfaloc.world.scene import Scene, SceneObject

# --- choices of the lighting set-up (see sfaloc.world.conditions for the lamp) ---------------------
SKY_STRENGTH = 0.35  # world light that reaches surfaces (fills shadows); visible sky: SKY_VISIBLE
SKY_VISIBLE = 1.0  # brightness of the sky as the camera sees it
EXPOSURE = -0.6  # film exposure (stops) with the AgX view transform: no saturation at energy 8
SUN_ANGLE_DEG = 1.0  # angular diameter of the sun (soft shadow edges)
FOG_DENSITY = 0.06  # 1/m at Condition.fog = 1 (half the contrast gone at 11.5 m)
FOG_COLOUR = (0.75, 0.78, 0.82)
MOVE_RADIUS = 0.6  # m, largest displacement of a movable object (Condition.objects_seed)
MOVE_YAW_DEG = 35.0
HIDDEN_DEPTH = 100.0  # m below the ground where a transient object that is not present waits
# the sky and the sun follow the sun's elevation (conditions with sun_elevation_deg only)
SKY_DIM_MIN = 0.1  # sky brightness with the sun at the horizon, relative to the fixed sky
SKY_FULL_ELEVATION_DEG = 35.0  # from this elevation up the sky is as bright as the fixed sky
LOW_SUN_DEG = 15.0  # below this elevation the horizon, the clouds and the lamp warm up
LOW_SUN_HORIZON = (1.4, 0.75, 0.3)  # horizon colour multiplier with the sun at the horizon
LOW_SUN_TINT = (1.0, 0.7, 0.4)  # lamp and cloud colour multiplier with the sun at the horizon
CLOUD_COLOUR = (0.85, 0.86, 0.88)
# cloud cover (Condition.overcast), after Kasten & Czeplak (1980; module docstring)
KC_GLOBAL, KC_POWER = 0.75, 3.4  # global light under cover N/8: 1 - 0.75 (N/8)^3.4 of the clear sky's
KC_DIFFUSE_CLEAR = 0.3  # the sky's share of the global light: 0.3 + 0.7 (N/8)^2
# automatic exposure (Condition.auto_exposure)
METER_POSE = (0.0, 0.0, 0.0)  # x, y (m), yaw (rad) of the metering view: the area centre
METER_PX, METER_SPP = 64, 1  # the metering render (not denoised)
METER_EXPOSURE = -3.0  # stops while metering in linear light: clips only above 8 (sunlit snow ~2)
LUMINANCE = (0.2126, 0.7152, 0.0722)  # Rec. 709 weights of linear R, G, B (Blender's scene linear)
AUTO_EXPOSURE_LIMIT = 3.0  # stops the automatic exposure may move away from EXPOSURE either way


def set_film(sc, exposure: float = EXPOSURE) -> None:
    """AgX view transform at ``exposure`` stops (``EXPOSURE``, chosen with the lamp: energies 3
    and 8 both usable; or what the automatic exposure chose)."""
    sc.view_settings.view_transform = "AgX"
    sc.view_settings.exposure = exposure


def sky_brightness(sun_elevation_deg: float | None) -> float:
    """The sky's brightness relative to the fixed sky (1 without an elevation; module docstring)."""
    if sun_elevation_deg is None:
        return 1.0
    rise = math.sin(math.radians(sun_elevation_deg)) / math.sin(math.radians(SKY_FULL_ELEVATION_DEG))
    return SKY_DIM_MIN + (1.0 - SKY_DIM_MIN) * min(1.0, rise)


def low_sun_tint(sun_elevation_deg: float | None, tint: tuple[float, float, float]) -> tuple[float, float, float]:
    """RGB multiplier: 1 at and above ``LOW_SUN_DEG`` (or without an elevation), ``tint`` at 0."""
    if sun_elevation_deg is None:
        return (1.0, 1.0, 1.0)
    w = min(1.0, max(0.0, 1.0 - sun_elevation_deg / LOW_SUN_DEG))
    return tuple(1.0 + (t - 1.0) * w for t in tint)


def overcast_factors(overcast: float) -> tuple[float, float]:
    """``(direct, diffuse)``: the sun's and the sky's light under cloud cover ``overcast`` (0..1,
    the fraction of the sky covered: oktas / 8), each relative to its clear-sky value (module
    docstring, Kasten & Czeplak 1980): global light ``1 - KC_GLOBAL overcast^KC_POWER`` of the
    clear sky's, of which ``KC_DIFFUSE_CLEAR + (1 - KC_DIFFUSE_CLEAR) overcast^2`` comes from
    the sky. So ``(1, 1)`` when clear, ``(0, 0.83)`` when overcast: never more light in all."""
    o = min(1.0, max(0.0, float(overcast)))
    g = 1.0 - KC_GLOBAL * o ** KC_POWER
    share = KC_DIFFUSE_CLEAR + (1.0 - KC_DIFFUSE_CLEAR) * o * o
    return g * (1.0 - share) / (1.0 - KC_DIFFUSE_CLEAR), g * share / KC_DIFFUSE_CLEAR


def mean_luminance(linear_rgb: np.ndarray, mask: np.ndarray) -> float:
    """Mean Rec. 709 luminance of the linear RGB pixels where ``mask`` is True."""
    y = linear_rgb.astype(np.float64) @ np.asarray(LUMINANCE, dtype=np.float64)
    return float(y[mask].mean())


def exposure_stops(metered: float, target: float) -> float:
    """The film exposure (stops) that brings a scene metered at ``metered`` to ``target``
    (module docstring); a black scene gets the most."""
    if not metered > 0.0:
        return EXPOSURE + AUTO_EXPOSURE_LIMIT
    return EXPOSURE + min(AUTO_EXPOSURE_LIMIT, max(-AUTO_EXPOSURE_LIMIT, math.log2(target / metered)))


class Sky:
    """The world shader: a horizon-to-zenith gradient with clouds, greyed when overcast, hazed in
    fog; the camera sees it at ``SKY_VISIBLE``, surfaces are lit by it at ``SKY_STRENGTH``."""

    def __init__(self, bpy, sc, scene: Scene):
        self.horizon, self.zenith = tuple(scene.sky_horizon), tuple(scene.sky_zenith)
        w = bpy.data.worlds.new("sky")
        sc.world = w
        # The sky is not sampled as a lamp (RENDER_VERSION 4): it lights the surfaces through the
        # diffuse bounce rays that reach it, and every light sample goes to the sun. The same
        # image on average; at 4 spp less noise than importance sampling the sky (the sun's
        # shadows are what is noisy) and less time per frame (`make bench`).
        w.cycles.sampling_method = "NONE"
        nt = w.node_tree
        for n in list(nt.nodes):
            nt.nodes.remove(n)
        N, L = nt.nodes.new, nt.links.new
        out = N("ShaderNodeOutputWorld")
        tc = N("ShaderNodeTexCoord")
        sep = N("ShaderNodeSeparateXYZ")
        L(tc.outputs["Generated"], sep.inputs[0])
        pw = N("ShaderNodeMath"); pw.operation = "POWER"; pw.use_clamp = True
        L(sep.outputs["Z"], pw.inputs[0]); pw.inputs[1].default_value = 0.5
        grad = N("ShaderNodeMix"); grad.data_type = "RGBA"
        L(pw.outputs[0], grad.inputs["Factor"])
        grad.inputs[6].default_value = (*scene.sky_horizon, 1.0)
        grad.inputs[7].default_value = (*scene.sky_zenith, 1.0)
        self.gradient = grad
        # clouds: noise on the view direction, thresholded; cover set per condition
        cl = N("ShaderNodeTexNoise")
        cl.inputs["Scale"].default_value = 2.5
        cl.inputs["Detail"].default_value = 5.0
        L(tc.outputs["Generated"], cl.inputs["Vector"])
        ramp = N("ShaderNodeMapRange")
        L(cl.outputs["Fac"], ramp.inputs["Value"])
        ramp.inputs["From Max"].default_value = 0.75
        self.cloud_ramp = ramp
        sky = N("ShaderNodeMix"); sky.data_type = "RGBA"
        L(ramp.outputs["Result"], sky.inputs["Factor"])
        L(grad.outputs[2], sky.inputs[6])
        sky.inputs[7].default_value = (*CLOUD_COLOUR, 1.0)
        self.clouds = sky
        grey = N("ShaderNodeMix"); grey.data_type = "RGBA"  # overcast: towards uniform grey
        L(sky.outputs[2], grey.inputs[6])
        grey.inputs[7].default_value = (0.62, 0.64, 0.67, 1.0)
        self.grey = grey
        fogm = N("ShaderNodeMix"); fogm.data_type = "RGBA"
        L(grey.outputs[2], fogm.inputs[6])
        fogm.inputs[7].default_value = (*FOG_COLOUR, 1.0)
        self.fog = fogm
        bg = N("ShaderNodeBackground")
        L(fogm.outputs[2], bg.inputs["Color"])
        # the camera sees the sky at SKY_VISIBLE, surfaces are lit by it at SKY_STRENGTH
        lp = N("ShaderNodeLightPath")
        st = N("ShaderNodeMix"); st.data_type = "FLOAT"
        L(lp.outputs["Is Camera Ray"], st.inputs["Factor"])
        self.strength = st
        L(st.outputs[0], bg.inputs["Strength"])
        L(bg.outputs[0], out.inputs["Surface"])


def make_sun(bpy, sc):
    """The sun lamp (direction, strength and colour set by :func:`apply_condition`)."""
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sc.collection.objects.link(sun)
    return sun


def apply_condition(cond: Condition, sun, sky: Sky, shaders) -> None:
    """Lamp, sky and the materials' season, snow and fog inputs for ``cond`` (see the module
    docstring); the movable objects: :func:`place_movables`."""
    from mathutils import Vector

    d = Vector(cond.sun_direction())
    sun.rotation_mode = "QUATERNION"
    sun.rotation_quaternion = d.to_track_quat("Z", "Y")  # light's -Z points along -d
    lamp = sun.data
    direct, diffuse = overcast_factors(cond.overcast)
    lamp.energy = cond.light_energy * direct
    el = cond.sun_elevation_deg
    tr, tg, tb = low_sun_tint(el, LOW_SUN_TINT)
    lamp.color = (cond.red * tr, tg, tb)
    lamp.angle = math.radians(SUN_ANGLE_DEG + 40.0 * cond.overcast)

    bright = sky_brightness(el)
    horizon = low_sun_tint(el, LOW_SUN_HORIZON)
    sky.gradient.inputs[6].default_value = (*(min(1.0, c * t) for c, t in zip(sky.horizon, horizon)), 1.0)
    sky.gradient.inputs[7].default_value = (*sky.zenith, 1.0)
    sky.clouds.inputs[7].default_value = (*(c * t for c, t in zip(CLOUD_COLOUR, (tr, tg, tb))), 1.0)
    sky_light = SKY_STRENGTH * diffuse * bright
    sky.strength.inputs[2].default_value = sky_light
    sky.strength.inputs[3].default_value = SKY_VISIBLE * diffuse * bright
    sky.grey.inputs["Factor"].default_value = cond.overcast
    sky.cloud_ramp.inputs["From Min"].default_value = 0.5 - 0.35 * cond.overcast
    sky.fog.inputs["Factor"].default_value = cond.fog

    # the haze is as bright as a lit surface; lamp.energy as Blender stores it (float32)
    lit = lamp.energy * max(0.2, d.z) / math.pi + sky_light
    shaders.set_condition(season=cond.season_colour, snow=cond.snow, fog_density=FOG_DENSITY * cond.fog,
                          fog_strength=0.8 * lit, wetness=cond.wetness, leaf_cover=cond.leaf_cover,
                          grass_length=cond.grass_length)


def place_movables(movable: dict[str, tuple[object, SceneObject]], objects_seed: int | None,
                   area_half: float) -> None:
    """Put every movable object (``{name: (Blender root, SceneObject)}``) at its place, displaced
    by up to ``MOVE_RADIUS`` and turned by up to ``MOVE_YAW_DEG`` when ``objects_seed`` is given;
    an offset that would enter the robot area is flipped (or dropped)."""
    rng = np.random.default_rng(objects_seed) if objects_seed is not None else None
    lim = area_half
    for name in sorted(movable):
        root, o = movable[name]
        x, y, z = o.position
        yaw = o.rotation
        if rng is not None:
            r = MOVE_RADIUS * math.sqrt(float(rng.uniform()))
            phi = float(rng.uniform(0, 2 * math.pi))
            dyaw = math.radians(MOVE_YAW_DEG) * float(rng.uniform(-1, 1))
            for sgn in (1.0, -1.0, 0.0):  # flip the offset if it would enter the robot area
                nx, ny = x + sgn * r * math.cos(phi), y + sgn * r * math.sin(phi)
                moved = SceneObject(o.name, o.kind, (nx, ny, z), o.size, yaw + dyaw)
                bx0, bx1, by0, by1 = moved.footprint_bounds()
                if not (bx1 > -lim and bx0 < lim and by1 > -lim and by0 < lim):
                    x, y, yaw = nx, ny, yaw + dyaw
                    break
        root.location = (x, y, z)
        root.rotation_euler = (0.0, 0.0, yaw)


def place_transients(transient: dict[str, tuple[object, SceneObject]], present: tuple[str, ...]) -> None:
    """Put every transient object (``{name: (Blender root, SceneObject)}``) at its place if its
    name is in ``present``, else ``HIDDEN_DEPTH`` below it, under the ground.

    Why not ``hide_render``: hiding removes an object from Cycles' scene and showing it adds it
    back, which reorders Cycles' objects in a way that differs from run to run, and with it the
    sampling: the same sequence of conditions then rendered one of two different images
    (measured, bpy 5.0.1). Moved under the ground (the meadow covers every object's footprint,
    and no ray reaches below it except through it), an absent object is invisible, casts no
    shadow, and the scene keeps its objects in a fixed order: the images are bit for bit those of
    a scene without it (measured too) whatever came before."""
    for name, (root, o) in transient.items():
        x, y, z = o.position
        root.location = (x, y, z if name in present else z - HIDDEN_DEPTH)
