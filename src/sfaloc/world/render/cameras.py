"""The cameras: the robot's upward fisheye and the orthographic top view for figures.

The robot camera is an equidistant fisheye of 240 deg looking straight up (+z); its geometry and
azimuth convention are :mod:`sfaloc.world.unwrap`'s (verified against Blender by
``tests/world/test_render.py::test_marker_lands_at_predicted_pixel``).

The ground the panorama never reads is not rendered (our choice, RENDER_VERSION 4): the fisheye
sees down to -30 deg elevation at its rim, the panorama reads +30 .. -10 deg
(:data:`sfaloc.world.unwrap.ELEV_BOTTOM_DEG`). A holdout shell around the robot camera, seen by
camera rays only and only by camera rays shorter than ``SHELL_SEEN_WITHIN_M`` (the robot
camera's own), covers every direction below :func:`held_out_below_deg`: those pixels of the
stored omnidirectional image are black, its geometry is unchanged, and a frame costs less
(``make bench``). The margin between the shell and the panorama's lowest row keeps the
denoiser's edge away from the rows the panorama reads: the denoiser, which works on the whole
image, darkens the 2-3 pixels next to a black edge (measured 2026-12-24 at 96, 150 and 300 px:
mean |difference| 11-15 grey levels in the first pixel, 2.4-4.8 in the second, noise level from
the third on), so the margin is ``GROUND_MARGIN_DEG`` or ``GROUND_MARGIN_PX`` pixels, whichever
is wider (5 deg at the paper's 300 px; 6.4 deg at the quick 150 px). The panorama's fidelity to
a high-sample render is as before or better (``make bench``). The top view, 80 m away, sees
through the shell.
"""
from __future__ import annotations

import math

import numpy as np

from sfaloc.world.unwrap import ELEV_BOTTOM_DEG

FISHEYE_FOV_DEG = 240.0
TOP_HEIGHT = 80.0  # m, the top camera's height above the ground
GROUND_MARGIN_DEG = 5.0  # the shell begins at least this far below the panorama's lowest row,
GROUND_MARGIN_PX = 4  # and at least this many pixels (module docstring)
SHELL_RADIUS_M = 0.05  # m: beyond the robot camera's clip start (0.02 m), nearer than anything in the scene
SHELL_SEEN_WITHIN_M = 1.0  # camera rays longer than this (the top view's) pass through the shell


def make_robot_camera(bpy, sc):
    cam = bpy.data.cameras.new("robot_camera")
    cam.type = "PANO"
    cam.panorama_type = "FISHEYE_EQUIDISTANT"
    cam.fisheye_fov = math.radians(FISHEYE_FOV_DEG)
    cam.clip_start = 0.02
    cam.clip_end = 500.0
    ob = bpy.data.objects.new("robot_camera", cam)
    sc.collection.objects.link(ob)
    return ob


def held_out_below_deg(resolution: int) -> float:
    """The elevation (deg) below which an omnidirectional image of ``resolution`` x
    ``resolution`` px is held out (black): ``ELEV_BOTTOM_DEG`` less ``GROUND_MARGIN_DEG`` or
    ``GROUND_MARGIN_PX`` of the fisheye's pixels, whichever is more (module docstring)."""
    deg_per_px = FISHEYE_FOV_DEG / int(resolution)
    return ELEV_BOTTOM_DEG - max(GROUND_MARGIN_DEG, GROUND_MARGIN_PX * deg_per_px)


def make_ground_shell(bpy, sc, cam, resolution: int):
    """The holdout shell below :func:`held_out_below_deg` around the robot camera ``cam`` (module
    docstring): :func:`make_holdout_shell` from that elevation down to the nadir."""
    return make_holdout_shell(bpy, sc, cam, "ground_shell", held_out_below_deg(resolution), -89.9, rings=24)


def make_holdout_shell(bpy, sc, cam, name: str, elev_from_deg: float, elev_to_deg: float, rings: int):
    """A holdout shell parented to the robot camera ``cam``: ``rings`` rings of 128 quads from
    elevation ``elev_from_deg`` to ``elev_to_deg`` (deg, in the camera's frame: it looks along
    its -z), ``SHELL_RADIUS_M`` from it, seen by camera rays only and held out (black) for those
    shorter than ``SHELL_SEEN_WITHIN_M`` (the robot camera's), transparent for longer ones (the
    top view's). The ground's (:func:`make_ground_shell`) and, in ``make bench``, the sky's."""
    import bmesh

    me, bm = bpy.data.meshes.new(name), bmesh.new()
    n = 128  # quads around: the ring's edge is a 128-gon, 0.03 % of the radius from a circle
    verts = []
    for e in np.radians(np.linspace(elev_from_deg, elev_to_deg, rings)):
        verts.append([bm.verts.new((SHELL_RADIUS_M * math.cos(e) * math.cos(a),
                                    SHELL_RADIUS_M * math.cos(e) * math.sin(a),
                                    -SHELL_RADIUS_M * math.sin(e)))
                      for a in np.linspace(0.0, 2 * math.pi, n, endpoint=False)])
    for r0, r1 in zip(verts[:-1], verts[1:]):
        for i in range(n):
            bm.faces.new((r0[i], r0[(i + 1) % n], r1[(i + 1) % n], r1[i]))
    bm.to_mesh(me)
    bm.free()
    mat = bpy.data.materials.new(name)
    nt = mat.node_tree
    nt.nodes.clear()
    # holdout for the robot camera's rays (0.05 m long), transparent for the top view's (80 m)
    far = nt.nodes.new("ShaderNodeMath"); far.operation = "GREATER_THAN"
    nt.links.new(nt.nodes.new("ShaderNodeLightPath").outputs["Ray Length"], far.inputs[0])
    far.inputs[1].default_value = SHELL_SEEN_WITHIN_M
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(far.outputs[0], mix.inputs[0])
    nt.links.new(nt.nodes.new("ShaderNodeHoldout").outputs[0], mix.inputs[1])
    nt.links.new(nt.nodes.new("ShaderNodeBsdfTransparent").outputs[0], mix.inputs[2])
    nt.links.new(mix.outputs[0], nt.nodes.new("ShaderNodeOutputMaterial").inputs["Surface"])
    me.materials.append(mat)
    ob = bpy.data.objects.new(name, me)
    sc.collection.objects.link(ob)
    for ray in ("diffuse", "glossy", "transmission", "volume_scatter", "shadow"):
        setattr(ob, f"visible_{ray}", False)
    ob.parent = cam
    return ob


def make_top_camera(bpy, sc, ground_half: float):
    """Looks down on the whole ``2 ground_half`` square: image row 0 is +y, column 0 is -x."""
    top = bpy.data.cameras.new("top_camera")
    top.type = "ORTHO"
    top.ortho_scale = 2 * ground_half
    top.clip_start = 1.0
    top.clip_end = 200.0
    ob = bpy.data.objects.new("top_camera", top)
    ob.location = (0.0, 0.0, TOP_HEIGHT)
    sc.collection.objects.link(ob)
    return ob


def pose_robot_camera(cam, x: float, y: float, yaw: float, height: float) -> None:
    """Put the camera at ``(x, y, height)`` with the robot's heading ``yaw`` (radians, 0 = +x,
    counter-clockwise). It looks up (+z): rotation (pi, 0, yaw) turns Blender's camera (looking
    along its -Z, image right = its +X) so that image right = the robot's heading."""
    cam.location = (float(x), float(y), height)
    cam.rotation_mode = "XYZ"
    cam.rotation_euler = (math.pi, 0.0, float(yaw))
