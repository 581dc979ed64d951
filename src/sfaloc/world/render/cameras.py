"""The cameras: the robot's upward fisheye and the orthographic top view for figures.

The robot camera is an equidistant fisheye of 240 deg looking straight up (+z); its geometry and
azimuth convention are :mod:`sfaloc.world.unwrap`'s (verified against Blender by
``tests/world/test_render.py::test_marker_lands_at_predicted_pixel``).
"""
from __future__ import annotations

import math

FISHEYE_FOV_DEG = 240.0
TOP_HEIGHT = 80.0  # m, the top camera's height above the ground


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
