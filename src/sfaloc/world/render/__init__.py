"""Rendering the robot's omnidirectional views with Blender (Cycles on the CPU, ``bpy``).

:class:`Renderer` builds a Blender scene from a :class:`sfaloc.world.scene.Scene` (plain data) with
``bpy`` only, starting from an empty factory-settings file, and renders

* :meth:`Renderer.render_view`: the robot camera, an equidistant fisheye of 240 deg looking
  straight up (+z) from ``camera_height`` above the ground, turned with the robot's yaw about
  the vertical axis (geometry and azimuth convention: :mod:`sfaloc.world.unwrap`);
* :meth:`Renderer.render_views`: a block of such views in one render call (an animation of the
  camera's poses), bit for bit the same images, cheaper than one call each (what the dataset
  uses; ``make bench`` measures the difference);
* :meth:`Renderer.render_top_view`: an orthographic top view of the whole ground for figures.

:meth:`Renderer.apply_condition` sets lights, sky, materials, movable objects, which transient
objects are there (``Condition.present``: the others are hidden from the render) and the film
exposure (fixed, or metered per condition with ``Condition.auto_exposure``:
:attr:`Renderer.exposure_stops`) for a :class:`sfaloc.world.conditions.Condition`; the lamp
choice and the metering are documented in :mod:`sfaloc.world.render.lighting` and
:mod:`sfaloc.world.conditions`.

Why Cycles: EEVEE and Workbench cannot render panoramic cameras. Cycles is deterministic for a
fixed seed (no animated seed), bit for bit across processes and thread counts. What a frame
costs at each resolution and sample count, and whether the paper's 4 spp is enough: ``make bench``
(``benchmarks/bench_render.py``).

The package, by vocabulary (import it only through this module):

* :mod:`~sfaloc.world.render.engine`: bpy, its one scene per process, Cycles settings, the render
  call, quiet output, temporary folders (removed on close, exit and SIGTERM);
* :mod:`~sfaloc.world.render.shaders`: material node graphs;
* :mod:`~sfaloc.world.render.meshes`: the ground and a mesh builder per kind of object;
* :mod:`~sfaloc.world.render.lighting`: sun, sky, fog, exposure, what a condition changes;
* :mod:`~sfaloc.world.render.cameras`: the robot's fisheye and the top camera.

bpy has ONE global scene per process: creating a second :class:`Renderer` resets it, and the
first one then refuses to render (``RuntimeError``) instead of rendering the wrong world.
"""
from __future__ import annotations

import numpy as np

from sfaloc.world.conditions import Condition
from sfaloc.world.render import cameras, engine, lighting
from sfaloc.world.render.cameras import held_out_below_deg, make_holdout_shell
from sfaloc.world.render.engine import BpyMissingError, cycles_capabilities
from sfaloc.world.render.meshes import Meshes
from sfaloc.world.render.shaders import Shaders
from sfaloc.world.scene import Scene, SceneObject
from sfaloc.world.unwrap import band_mask, min_omni_size, validate_omni_size

#: The version of what the renderer draws. Bump it (by hand) with any change that alters a
#: rendered pixel (geometry, materials, lights, camera, engine settings, bpy version); a pure
#: refactor keeps it. The dataset identity uses it, and tests/world/test_golden_render.py fails
#: when the pixels change without a bump (then: `.venv/bin/python tools/golden_render.py --write`).
RENDER_VERSION = 4  # 3: each recording its own sampling seed; 4: world v3 (the shed clear of the hedges, an
#   overcast sky after Kasten & Czeplak, the sky not a lamp, no light tree, the ground below the band held out)

__all__ = ["RENDER_VERSION", "BpyMissingError", "Renderer", "cycles_capabilities", "held_out_below_deg",
           "make_holdout_shell"]


def _integer(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, np.integer))


class Renderer:
    """Blender scene of a :class:`Scene` and its cameras. See the module docstring.

    Parameters (keywords; a dataset's spec decides them): ``resolution`` of the square
    omnidirectional image (>= the minimum for a 600 x 60 unwrap,
    :func:`sfaloc.world.unwrap.min_omni_size`; the paper: 300), ``spp`` Cycles samples per pixel
    (denoised with OpenImageDenoise), ``seed`` the Cycles sampling seed, ``camera_height`` in
    metres, ``threads`` CPU threads (the images do not depend on it).

    After :meth:`apply_condition`, :attr:`condition` is the condition applied and
    :attr:`exposure_stops` the film exposure it got (``lighting.EXPOSURE`` unless the condition
    asks for the automatic exposure).
    """

    def __init__(self, scene: Scene, *, resolution: int, spp: int, seed: int, camera_height: float,
                 threads: int = 2):
        try:
            validate_omni_size(resolution)
        except ValueError as e:
            raise ValueError(f"resolution={resolution!r}: {e} (minimum resolution "
                             f"{min_omni_size()} px)") from None
        if not _integer(spp) or spp < 1:
            raise ValueError(f"spp must be an integer >= 1, got {spp!r}")
        if not _integer(threads) or threads < 1:
            raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
        if not _integer(seed):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        if not 0.05 <= camera_height <= 5.0:
            raise ValueError(f"camera_height must be in [0.05, 5] m, got {camera_height}")
        self._closed = True  # until the scene is built
        self._tmpdir = None
        self._bpy = engine.import_bpy()
        self._claim = engine.SceneClaim()
        self.scene = scene
        self.resolution = int(resolution)
        self.spp = int(spp)
        self.threads = int(threads)
        self.seed = int(seed)
        self.camera_height = float(camera_height)
        self.condition: Condition | None = None
        self.exposure_stops: float = lighting.EXPOSURE
        self._meter_target: float | None = None  # metered luminance of Condition(), when needed
        self._metered: dict[Condition, float] = {}  # exposure chosen per auto-exposed condition
        self._tmpdir = engine.make_temp_folder()
        self._closed = False
        try:
            self._build()
            self.apply_condition(Condition())
        except BaseException:
            self.close()
            raise

    # --- life cycle ----------------------------------------------------------------------
    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Free the Blender scene (if still ours) and the temporary folders. Idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._claim.current:
                engine.reset_bpy(self._bpy)  # Blender's temporary directory back to the system's
        finally:
            engine.remove_temp_folder(self._tmpdir)

    def __del__(self):  # pragma: no cover - best effort (bpy's scene is left as it is)
        try:
            if self._tmpdir is not None and not self._closed:
                engine.remove_temp_folder(self._tmpdir)
        except Exception:
            pass

    def _check(self) -> None:
        if self._closed:
            raise RuntimeError("this Renderer is closed")
        if not self._claim.current:
            raise RuntimeError("a newer Renderer was created in this process and reset bpy's "
                               "global scene; use the newest Renderer (one per process)")

    # --- building --------------------------------------------------------------------------
    def _build(self) -> None:
        bpy = self._bpy
        engine.reset_bpy(bpy, tempdir=self._tmpdir)
        sc = bpy.context.scene
        self._sc = sc
        engine.configure_cycles(sc, spp=self.spp, seed=self.seed, threads=self.threads)
        lighting.set_film(sc)
        sc.frame_set(1)

        self._shaders = Shaders(bpy)
        self._sky = lighting.Sky(bpy, sc, self.scene)
        meshes = Meshes(bpy, sc, self._shaders.material, self.scene.seed)
        meshes.ground(self.scene)
        self._movable: dict[str, tuple[object, SceneObject]] = {}
        self._transient: dict[str, tuple[object, SceneObject]] = {}
        for o in self.scene.objects:
            root = meshes.object(o)
            if o.movable:
                self._movable[o.name] = (root, o)
            if o.transient:
                self._transient[o.name] = (root, o)
        self._sun = lighting.make_sun(bpy, sc)
        self._cam = cameras.make_robot_camera(bpy, sc)
        cameras.make_ground_shell(bpy, sc, self._cam, self.resolution)
        self._top = cameras.make_top_camera(bpy, sc, self.scene.ground_half)
        sc.camera = self._cam

    # --- conditions ------------------------------------------------------------------------
    def apply_condition(self, cond: Condition) -> None:
        """Set lamp, sky, season, snow, fog, wetness, leaf cover, movable and transient objects
        and the film exposure for ``cond`` (:mod:`sfaloc.world.render.lighting`).

        ``ValueError`` (and nothing changed) if ``cond.present`` names an object that is not a
        transient object of this scene. With ``cond.auto_exposure`` the first call for a
        condition renders a small metering view (and, the first time, one of ``Condition()``)."""
        self._check()
        unknown = sorted(set(cond.present) - set(self._transient))
        if unknown:
            known = ", ".join(sorted(self._transient)) or "none"
            raise ValueError(f"Condition.present names {unknown}, which this scene has no transient "
                             f"object of; its transient objects: {known}")
        self._set_scene(cond)
        self.exposure_stops = self._exposure(cond) if cond.auto_exposure else lighting.EXPOSURE
        lighting.set_film(self._sc, self.exposure_stops)
        self.condition = cond

    def _set_scene(self, cond: Condition) -> None:
        """Everything of ``cond`` but the film exposure."""
        lighting.apply_condition(cond, self._sun, self._sky, self._shaders)
        lighting.place_movables(self._movable, cond.objects_seed, self.scene.area_half)
        lighting.place_transients(self._transient, cond.present)

    def _exposure(self, cond: Condition) -> float:
        """The automatic exposure of ``cond`` (its scene already set): metered once per condition
        against the metering of ``Condition()`` (once per renderer); module ``lighting``."""
        if cond not in self._metered:
            if self._meter_target is None:
                self._set_scene(Condition())
                self._meter_target = self._meter()
                self._set_scene(cond)
            self._metered[cond] = lighting.exposure_stops(self._meter(), self._meter_target)
        return self._metered[cond]

    def _meter(self) -> float:
        """Mean linear luminance of the metering view over the panorama's elevation band."""
        x, y, yaw = lighting.METER_POSE
        cameras.pose_robot_camera(self._cam, x, y, yaw, self.camera_height)
        img = engine.render_linear(self._bpy, self._sc, self._cam, lighting.METER_PX, self._tmpdir,
                                   lighting.METER_SPP, lighting.METER_EXPOSURE)
        return lighting.mean_luminance(img, band_mask(lighting.METER_PX))

    # --- rendering -------------------------------------------------------------------------
    def _sampling(self, seed):
        """The Cycles sampling seed of one render call: ``seed``, or the renderer's own."""
        if seed is None:
            return engine.sampling_seed(self._sc, self.seed)
        if not _integer(seed) or not 0 <= seed < 2 ** 31:
            raise ValueError(f"seed must be an integer in [0, 2**31), got {seed!r}")
        return engine.sampling_seed(self._sc, int(seed))

    def render_view(self, x: float, y: float, yaw: float, seed: int | None = None) -> np.ndarray:
        """The robot's omnidirectional view at ``(x, y)`` with heading ``yaw``.

        ``yaw`` in radians, 0 = +x, counter-clockwise; ``seed`` the Cycles sampling seed of this
        render (default: the renderer's ``seed``). Returns uint8 RGB of shape
        ``(resolution, resolution, 3)``; geometry and azimuth convention: :mod:`sfaloc.world.unwrap`.
        """
        self._check()
        with self._sampling(seed):
            cameras.pose_robot_camera(self._cam, x, y, yaw, self.camera_height)
            return engine.render_still(self._bpy, self._sc, self._cam, self.resolution, self._tmpdir)

    def render_views(self, poses, seed: int | None = None) -> list[np.ndarray]:
        """The views at ``poses`` ((x, y, yaw) rows, as :meth:`render_view` takes them), rendered
        in one call (:func:`~sfaloc.world.render.engine.render_sequence`) with sampling seed
        ``seed`` (default: the renderer's): each image is bit for bit :meth:`render_view`'s with
        that seed, the block costs less than rendering them one by one."""
        self._check()
        poses = [tuple(float(v) for v in p) for p in poses]
        if not poses:
            return []
        cam = self._cam
        with self._sampling(seed):
            return self._render_block(cam, poses)

    def _render_block(self, cam, poses) -> list[np.ndarray]:
        """``poses`` keyframed on ``cam`` and rendered as one animation; the keys removed after."""
        try:
            for i, (x, y, yaw) in enumerate(poses, start=1):
                cameras.pose_robot_camera(cam, x, y, yaw, self.camera_height)
                cam.keyframe_insert("location", frame=i)
                cam.keyframe_insert("rotation_euler", frame=i)
            return engine.render_sequence(self._bpy, self._sc, cam, self.resolution, self._tmpdir, len(poses))
        finally:
            action = cam.animation_data.action if cam.animation_data else None
            cam.animation_data_clear()  # the next render poses the camera itself
            if action is not None:
                self._bpy.data.actions.remove(action)

    def render_top_view(self, size_px: int = 400) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """Orthographic top view of the whole ground: (uint8 RGB image, (xmin, xmax, ymin, ymax)).

        Image row 0 is ``ymax`` (north up) and column 0 ``xmin``, as ``imshow(img, extent=...)``
        with the default ``origin='upper'`` expects.
        """
        self._check()
        if not _integer(size_px) or size_px < 16:
            raise ValueError(f"size_px must be an integer >= 16, got {size_px!r}")
        s = self.scene.ground_half
        img = engine.render_still(self._bpy, self._sc, self._top, int(size_px), self._tmpdir)
        return img, (-s, s, -s, s)
