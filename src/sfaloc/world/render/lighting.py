"""The light and what a condition changes: sun lamp, sky, fog, film exposure, moved objects.

Lamp (the paper's lighting, our choice of lamp type; see :mod:`sfaloc.world.conditions`): a SUN
lamp of strength ``light_energy`` (times ``1 - 0.85 overcast``), colour ``(red, 1, 1)``, shining
from ``(0, light_y, LAMP_HEIGHT = 6 m)`` towards the area centre (or from
``sun_elevation_deg``/``sun_azimuth_deg`` when given), plus a dim sky light (``SKY_STRENGTH``),
film exposure ``EXPOSURE`` under AgX. :func:`apply_condition` sets all of it for a
:class:`~sfaloc.world.conditions.Condition`, the season, snow and fog inputs of the materials
included (:class:`sfaloc.world.render.shaders.Shaders`), and moves the movable objects.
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


def set_film(sc) -> None:
    """AgX view transform at ``EXPOSURE`` (chosen with the lamp: energies 3 and 8 both usable)."""
    sc.view_settings.view_transform = "AgX"
    sc.view_settings.exposure = EXPOSURE


class Sky:
    """The world shader: a horizon-to-zenith gradient with clouds, greyed when overcast, hazed in
    fog; the camera sees it at ``SKY_VISIBLE``, surfaces are lit by it at ``SKY_STRENGTH``."""

    def __init__(self, bpy, sc, scene: Scene):
        w = bpy.data.worlds.new("sky")
        sc.world = w
        # the sky is smooth: a small importance map suffices (AUTOMATIC bakes 1024 x 512 on every
        # change of the world shader, which costs seconds per condition)
        w.cycles.sampling_method = "MANUAL"
        w.cycles.sample_map_resolution = 64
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
        sky.inputs[7].default_value = (0.85, 0.86, 0.88, 1.0)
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
    lamp.energy = cond.light_energy * (1.0 - 0.85 * cond.overcast)
    lamp.color = (cond.red, 1.0, 1.0)
    lamp.angle = math.radians(SUN_ANGLE_DEG + 40.0 * cond.overcast)

    sky.strength.inputs[2].default_value = SKY_STRENGTH * (1.0 + 3.0 * cond.overcast)
    sky.strength.inputs[3].default_value = SKY_VISIBLE * (1.0 + 0.3 * cond.overcast)
    sky.grey.inputs["Factor"].default_value = cond.overcast
    sky.cloud_ramp.inputs["From Min"].default_value = 0.5 - 0.35 * cond.overcast
    sky.fog.inputs["Factor"].default_value = cond.fog

    # the haze is as bright as a lit surface; lamp.energy as Blender stores it (float32)
    lit = lamp.energy * max(0.2, d.z) / math.pi + SKY_STRENGTH * (1.0 + 3.0 * cond.overcast)
    shaders.set_condition(season=cond.season_colour, snow=cond.snow,
                          fog_density=FOG_DENSITY * cond.fog, fog_strength=0.8 * lit)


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
