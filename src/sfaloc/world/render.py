"""Rendering the robot's omnidirectional views with Blender (Cycles on the CPU, ``bpy``).

:class:`Renderer` builds a Blender scene from a :class:`sfaloc.world.scene.Scene` (plain data) with
``bpy`` only, starting from an empty factory-settings file, and renders

* :meth:`Renderer.render_view`: the robot camera, an equidistant fisheye of 240 deg looking
  straight up (+z) from ``camera_height`` above the ground, turned with the robot's yaw about
  the vertical axis (geometry and azimuth convention: :mod:`sfaloc.world.unwrap`);
* :meth:`Renderer.render_top_view`: an orthographic top view of the whole ground for figures.

:meth:`Renderer.apply_condition` sets lights, sky, materials and movable objects for a
:class:`sfaloc.world.conditions.Condition`; the lamp choice is documented there and in
:mod:`sfaloc.world.conditions`.

Why Cycles: EEVEE and Workbench cannot render panoramic cameras. Cycles is deterministic for a
fixed seed (no animated seed), bit for bit across processes and thread counts.

Cost (``benchmarks/bench_render.py``, the garden of ``make_scene(0)``, 2 threads, CPU time per
thread on the shared 2-core development machine): OpenImageDenoise at FAST quality/prefilter
~0.17 s/frame at 300 px (HIGH, Blender's default, adds ~2 s), plus ~0.09 s per sample per
pixel: 300 px at 4 spp ~0.7 s, 6 spp ~0.9 s, 8 spp ~1.0-1.1 s; 150 px at 2 spp ~0.12 s.
The paper profile uses 4 spp: ~0.7 s/frame, so that ``make reproduce`` (2 790 views) fits in an
hour; the Fourier features of one place seen at two headings are then 5x closer than those of
two places 0.5 m apart (6x at 6 spp, 8x at 8).
Light paths: at most 2 bounces (1 diffuse); world importance map 64 px (see ``_build_world``).

bpy has ONE global scene per process: creating a second :class:`Renderer` resets it, and the
first one then refuses to render (``RuntimeError``) instead of rendering the wrong world.
"""
from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
import zlib
from typing import Iterator

import cv2
import numpy as np

from sfaloc.world.conditions import Condition
from sfaloc.world.scene import Scene, SceneObject
from sfaloc.world.unwrap import min_omni_size, validate_omni_size

# --- choices of the lighting set-up (see sfaloc.world.conditions for the lamp) ---------------------
SKY_STRENGTH = 0.35  # world light that reaches surfaces (fills shadows); visible sky: SKY_VISIBLE
SKY_VISIBLE = 1.0  # brightness of the sky as the camera sees it
EXPOSURE = -0.6  # film exposure (stops) with the AgX view transform: no saturation at energy 8
SUN_ANGLE_DEG = 1.0  # angular diameter of the sun (soft shadow edges)
FOG_DENSITY = 0.06  # 1/m at Condition.fog = 1 (half the contrast gone at 11.5 m)
FOG_COLOUR = (0.75, 0.78, 0.82)
AUTUMN_GRASS = (0.30, 0.24, 0.08)
AUTUMN_LEAVES = (0.45, 0.20, 0.04)
SNOW_COLOUR = (0.85, 0.87, 0.90)
MOVE_RADIUS = 0.6  # m, largest displacement of a movable object (Condition.objects_seed)
MOVE_YAW_DEG = 35.0


class BpyMissingError(ImportError):
    """Blender's Python module ``bpy`` is not importable."""


def _import_bpy():
    try:
        import bpy  # noqa: F401
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise BpyMissingError(
            "Rendering needs Blender as a Python module (bpy 5.0.1), which is not importable "
            f"here ({e}). Run `make venv` in the repository root: it creates .venv with Python "
            "3.11 (bpy 5.0.1 is built for Python 3.11 only) and installs bpy==5.0.1 from "
            "requirements.lock; then use .venv/bin/python or the notebook kernel 'python3' of "
            "that environment.") from e
    return bpy


_GENERATION = 0  # incremented by every Renderer; only the newest may touch bpy


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Silence Blender's C-level prints (fd 1 and 2) while rendering."""
    saved = []
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:  # pragma: no cover
        yield
        return
    try:
        for fd in (1, 2):
            try:
                saved.append((fd, os.dup(fd)))
                os.dup2(devnull, fd)
            except OSError:  # pragma: no cover
                pass
        yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


def _rng_for(name: str, seed: int) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(name.encode()), seed & 0xFFFFFFFF])


# --- meshes ----------------------------------------------------------------------------------

def _boxes(parts: list[tuple[tuple[float, float, float], tuple[float, float, float]]]):
    """Vertices and faces of axis-aligned boxes given as ((cx, cy, z0), (sx, sy, sz))."""
    verts, faces = [], []
    for (cx, cy, z0), (sx, sy, sz) in parts:
        b = len(verts)
        for dz in (0.0, sz):
            for dx, dy in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                verts.append((cx + dx * sx / 2, cy + dy * sy / 2, z0 + dz))
        faces += [(b, b + 3, b + 2, b + 1), (b + 4, b + 5, b + 6, b + 7), (b, b + 1, b + 5, b + 4),
                  (b + 1, b + 2, b + 6, b + 5), (b + 2, b + 3, b + 7, b + 6), (b + 3, b, b + 4, b + 7)]
    return verts, faces


def _gable(sx: float, sy: float, z0: float, h: float, overhang: float = 0.3):
    """A gable roof over a sx x sy footprint, ridge along local y."""
    hx, hy = sx / 2 + overhang, sy / 2 + overhang
    v = [(-hx, -hy, z0), (hx, -hy, z0), (hx, hy, z0), (-hx, hy, z0), (0, -hy, z0 + h), (0, hy, z0 + h)]
    f = [(0, 1, 4), (3, 5, 2), (0, 4, 5, 3), (1, 2, 5, 4), (0, 3, 2, 1)]
    return v, f


def _blob(rng: np.random.Generator, rx: float, ry: float, rz: float, z0: float, subdiv: int = 2,
          jitter: float = 0.12):
    """A lumpy ellipsoid (tree crown, rock) from an icosphere with seeded radial jitter."""
    import bmesh

    bm = bmesh.new()
    bmesh.ops.create_icosphere(bm, subdivisions=subdiv, radius=1.0)
    verts = []
    for v in bm.verts:
        k = 1.0 + jitter * float(rng.uniform(-1, 1))
        verts.append((v.co.x * rx * k, v.co.y * ry * k, z0 + rz + v.co.z * rz * k))
    faces = [tuple(v.index for v in f.verts) for f in bm.faces]
    bm.free()
    return verts, faces


def _cylinder(r: float, h: float, z0: float = 0.0, n: int = 10):
    verts = [(r * math.cos(2 * math.pi * i / n), r * math.sin(2 * math.pi * i / n), z)
             for z in (z0, z0 + h) for i in range(n)]
    faces = [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
    faces += [tuple(range(n - 1, -1, -1)), tuple(range(n, 2 * n))]
    return verts, faces


class Renderer:
    """Blender scene of a :class:`Scene` and its cameras. See the module docstring.

    Parameters: ``resolution`` of the square omnidirectional image (>= the minimum for a
    600 x 60 unwrap, :func:`sfaloc.world.unwrap.min_omni_size`; the paper: 300), ``spp`` Cycles samples
    per pixel (denoised with OpenImageDenoise), ``threads`` CPU threads, ``seed`` the Cycles
    sampling seed, ``camera_height`` in metres.
    """

    def __init__(self, scene: Scene, resolution: int = 300, spp: int = 8, threads: int = 2,
                 seed: int = 0, camera_height: float = 0.4):
        try:
            validate_omni_size(resolution)
        except ValueError as e:
            raise ValueError(f"resolution={resolution!r}: {e} (minimum resolution "
                             f"{min_omni_size()} px)") from None
        if isinstance(spp, bool) or not isinstance(spp, (int, np.integer)) or spp < 1:
            raise ValueError(f"spp must be an integer >= 1, got {spp!r}")
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
        if not 0.05 <= camera_height <= 5.0:
            raise ValueError(f"camera_height must be in [0.05, 5] m, got {camera_height}")
        self._bpy = _import_bpy()
        global _GENERATION
        _GENERATION += 1
        self._generation = _GENERATION
        self._closed = False
        self.scene = scene
        self.resolution = int(resolution)
        self.spp = int(spp)
        self.threads = int(threads)
        self.seed = int(seed)
        self.camera_height = float(camera_height)
        self.condition: Condition | None = None
        self._tmpdir = tempfile.mkdtemp(prefix="sfaloc-render-")
        self._movable: dict[str, tuple[object, SceneObject]] = {}
        self._season_nodes: list = []
        self._build()
        self.apply_condition(Condition())

    # --- life cycle ----------------------------------------------------------------------
    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Free the Blender scene (if still ours) and the temporary folder. Idempotent."""
        if self._closed:
            return
        self._closed = True
        shutil.rmtree(self._tmpdir, ignore_errors=True)
        if self._generation == _GENERATION:
            with _quiet():
                self._bpy.ops.wm.read_factory_settings(use_empty=True)

    def __del__(self):  # pragma: no cover - best effort
        try:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
        except Exception:
            pass

    def _check(self) -> None:
        if self._closed:
            raise RuntimeError("this Renderer is closed")
        if self._generation != _GENERATION:
            raise RuntimeError("a newer Renderer was created in this process and reset bpy's "
                               "global scene; use the newest Renderer (one per process)")

    # --- building --------------------------------------------------------------------------
    def _build(self) -> None:
        bpy = self._bpy
        with _quiet():
            bpy.ops.wm.read_factory_settings(use_empty=True)
        sc = bpy.context.scene
        self._sc = sc
        sc.render.engine = "CYCLES"
        cy = sc.cycles
        cy.device = "CPU"
        cy.samples = self.spp
        cy.seed = self.seed
        cy.use_animated_seed = False
        cy.use_adaptive_sampling = False
        cy.use_denoising = True
        cy.denoiser = "OPENIMAGEDENOISE"
        cy.denoising_quality = "FAST"  # HIGH (the default) adds ~2 s/frame at 300 px
        cy.denoising_prefilter = "FAST"
        cy.denoising_use_gpu = False
        cy.max_bounces = 2
        cy.diffuse_bounces = 1
        cy.glossy_bounces = 1
        cy.transmission_bounces = 0
        cy.volume_bounces = 0
        cy.transparent_max_bounces = 2
        cy.caustics_reflective = False
        cy.caustics_refractive = False
        sc.render.threads_mode = "FIXED"
        sc.render.threads = self.threads
        sc.render.resolution_percentage = 100
        sc.render.use_persistent_data = True
        sc.render.image_settings.file_format = "PNG"
        sc.render.image_settings.color_mode = "RGB"
        sc.render.image_settings.color_depth = "8"
        sc.render.image_settings.compression = 0
        sc.view_settings.view_transform = "AgX"
        sc.view_settings.exposure = EXPOSURE
        sc.frame_set(1)

        self._cond_group = self._make_condition_group()
        self._materials: dict[tuple, object] = {}
        self._build_world()
        self._build_ground()
        for o in self.scene.objects:
            self._build_object(o)
        self._sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
        sc.collection.objects.link(self._sun)

        cam = bpy.data.cameras.new("robot_camera")
        cam.type = "PANO"
        cam.panorama_type = "FISHEYE_EQUIDISTANT"
        cam.fisheye_fov = math.radians(240.0)
        cam.clip_start = 0.02
        cam.clip_end = 500.0
        self._cam = bpy.data.objects.new("robot_camera", cam)
        sc.collection.objects.link(self._cam)
        top = bpy.data.cameras.new("top_camera")
        top.type = "ORTHO"
        top.ortho_scale = 2 * self.scene.ground_half
        top.clip_start = 1.0
        top.clip_end = 200.0
        self._top = bpy.data.objects.new("top_camera", top)
        self._top.location = (0.0, 0.0, 80.0)
        sc.collection.objects.link(self._top)
        sc.camera = self._cam

    def _make_condition_group(self):
        """One shader node group read by every material: season, snow, fog (set per condition)."""
        bpy = self._bpy
        g = bpy.data.node_groups.new("condition", "ShaderNodeTree")
        out = g.nodes.new("NodeGroupOutput")
        self._cond_values = {}
        for i, name in enumerate(("season", "snow", "fog_density", "fog_strength")):
            g.interface.new_socket(name, in_out="OUTPUT", socket_type="NodeSocketFloat")
            v = g.nodes.new("ShaderNodeValue")
            v.outputs[0].default_value = 0.0
            g.links.new(v.outputs[0], out.inputs[i])
            self._cond_values[name] = v
        return g

    def _material(self, kind: str, colour: tuple[float, float, float], foliage: bool = False):
        key = (kind, tuple(round(c, 4) for c in colour), foliage)
        if key in self._materials:
            return self._materials[key]
        bpy = self._bpy
        m = bpy.data.materials.new(f"{kind}{len(self._materials)}")
        nt = m.node_tree
        for n in list(nt.nodes):
            nt.nodes.remove(n)
        N, L = nt.nodes.new, nt.links.new
        out = N("ShaderNodeOutputMaterial")
        cond = N("ShaderNodeGroup")
        cond.node_tree = self._cond_group
        tc = N("ShaderNodeTexCoord")
        coords = tc.outputs["Object"]

        def noise(scale, detail=4.0, rough=0.55):
            t = N("ShaderNodeTexNoise")
            t.inputs["Scale"].default_value = scale
            t.inputs["Detail"].default_value = detail
            t.inputs["Roughness"].default_value = rough
            L(coords, t.inputs["Vector"])
            return t.outputs["Fac"]

        def mix_col(fac, a, b):
            mx = N("ShaderNodeMix")
            mx.data_type = "RGBA"
            if isinstance(fac, float):
                mx.inputs["Factor"].default_value = fac
            else:
                L(fac, mx.inputs["Factor"])
            for sock, v in ((mx.inputs[6], a), (mx.inputs[7], b)):
                if isinstance(v, tuple):
                    sock.default_value = (*v, 1.0)
                else:
                    L(v, sock)
            return mx.outputs[2]

        def scaled(c, k):
            return tuple(min(1.0, x * k) for x in c)

        def varied(c, fac, lo=0.6, hi=1.4):
            return mix_col(fac, scaled(c, lo), scaled(c, hi))

        def seasonal(col_socket, autumn_socket):
            return mix_col(cond.outputs["season"], col_socket, autumn_socket)

        # (no bump mapping: it costs ~15 % render time and is invisible at 300 px)
        c = tuple(colour)
        if kind in ("lawn", "meadow"):
            fine = noise(60.0 if kind == "lawn" else 35.0, 3.0, 0.7)
            patch = noise(0.35, 2.0, 0.5)
            mixf = N("ShaderNodeMath")
            mixf.operation = "MULTIPLY_ADD"
            L(fine, mixf.inputs[0]); mixf.inputs[1].default_value = 0.6; L(patch, mixf.inputs[2])
            mixf2 = N("ShaderNodeMath"); mixf2.operation = "SUBTRACT"
            L(mixf.outputs[0], mixf2.inputs[0]); mixf2.inputs[1].default_value = 0.3
            fac = mixf2.outputs[0]
            base = seasonal(varied(c, fac, 0.45, 1.5), varied(AUTUMN_GRASS, fac, 0.5, 1.5))
        elif kind == "leaves":
            fac = noise(5.0, 4.0, 0.65)
            base = seasonal(varied(c, fac, 0.3, 1.8), varied(AUTUMN_LEAVES, fac, 0.4, 1.6)) \
                if foliage else varied(c, fac, 0.3, 1.8)
        elif kind == "brick":
            b = N("ShaderNodeTexBrick")
            b.inputs["Color1"].default_value = (*scaled(c, 0.8), 1.0)
            b.inputs["Color2"].default_value = (*scaled(c, 1.15), 1.0)
            b.inputs["Mortar"].default_value = (0.55, 0.53, 0.5, 1.0)
            b.inputs["Scale"].default_value = 4.0
            b.inputs["Mortar Size"].default_value = 0.015
            L(coords, b.inputs["Vector"])
            base = b.outputs["Color"]
        elif kind == "wood":
            w = N("ShaderNodeTexWave")
            w.inputs["Scale"].default_value = 3.0
            w.inputs["Distortion"].default_value = 4.0
            L(coords, w.inputs["Vector"])
            base = varied(c, w.outputs["Fac"], 0.7, 1.2)
        elif kind in ("stone", "gravel"):
            base = varied(c, noise(25.0 if kind == "gravel" else 6.0, 4.0, 0.7), 0.55, 1.4)
        elif kind == "plaster":
            base = varied(c, noise(3.0, 3.0, 0.6), 0.85, 1.1)
        elif kind == "glass":
            base = mix_col(0.0, c, c)
        else:  # paint, metal, roof
            base = varied(c, noise(8.0, 2.0, 0.5), 0.85, 1.1)

        # snow on upward-facing surfaces, patchy, amount from the condition group
        geo = N("ShaderNodeNewGeometry")
        sep = N("ShaderNodeSeparateXYZ")
        L(geo.outputs["Normal"], sep.inputs[0])
        up = N("ShaderNodeMapRange")
        L(sep.outputs["Z"], up.inputs["Value"])
        up.inputs["From Min"].default_value = 0.45
        up.inputs["From Max"].default_value = 0.85
        patchy = N("ShaderNodeMath"); patchy.operation = "MULTIPLY_ADD"  # snow*1.6 - 0.6*noise
        L(cond.outputs["snow"], patchy.inputs[0]); patchy.inputs[1].default_value = 1.6
        neg = N("ShaderNodeMath"); neg.operation = "MULTIPLY"
        L(noise(1.5, 3.0, 0.5), neg.inputs[0]); neg.inputs[1].default_value = -0.6
        L(neg.outputs[0], patchy.inputs[2])
        amount = N("ShaderNodeMath"); amount.operation = "MULTIPLY"; amount.use_clamp = True
        L(up.outputs["Result"], amount.inputs[0]); L(patchy.outputs[0], amount.inputs[1])
        col = mix_col(amount.outputs[0], base, SNOW_COLOUR)

        if kind == "glass":
            bsdf = N("ShaderNodeBsdfPrincipled")
            bsdf.inputs["Roughness"].default_value = 0.15
            L(col, bsdf.inputs["Base Color"])
        else:
            bsdf = N("ShaderNodeBsdfDiffuse")
            L(col, bsdf.inputs["Color"])

        # fog: mix towards a haze emission with 1 - exp(-density * distance)
        cam = N("ShaderNodeCameraData")
        m1 = N("ShaderNodeMath"); m1.operation = "MULTIPLY"
        L(cam.outputs["View Distance"], m1.inputs[0]); L(cond.outputs["fog_density"], m1.inputs[1])
        m2 = N("ShaderNodeMath"); m2.operation = "MULTIPLY"
        L(m1.outputs[0], m2.inputs[0]); m2.inputs[1].default_value = -1.0
        e = N("ShaderNodeMath"); e.operation = "EXPONENT"
        L(m2.outputs[0], e.inputs[0])
        f = N("ShaderNodeMath"); f.operation = "SUBTRACT"
        f.inputs[0].default_value = 1.0; L(e.outputs[0], f.inputs[1])
        em = N("ShaderNodeEmission")
        em.inputs["Color"].default_value = (*FOG_COLOUR, 1.0)
        L(cond.outputs["fog_strength"], em.inputs["Strength"])
        ms = N("ShaderNodeMixShader")
        L(f.outputs[0], ms.inputs[0]); L(bsdf.outputs[0], ms.inputs[1]); L(em.outputs[0], ms.inputs[2])
        L(ms.outputs[0], out.inputs["Surface"])
        self._materials[key] = m
        return m

    def _build_world(self) -> None:
        bpy = self._bpy
        w = bpy.data.worlds.new("sky")
        self._sc.world = w
        # the sky is smooth: a small importance map suffices (AUTOMATIC bakes 1024 x 512 on every
        # change of the world shader, ~7 s per condition on 2 cores)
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
        grad.inputs[6].default_value = (*self.scene.sky_horizon, 1.0)
        grad.inputs[7].default_value = (*self.scene.sky_zenith, 1.0)
        # clouds: noise on the view direction, thresholded; cover set per condition
        cl = N("ShaderNodeTexNoise")
        cl.inputs["Scale"].default_value = 2.5
        cl.inputs["Detail"].default_value = 5.0
        L(tc.outputs["Generated"], cl.inputs["Vector"])
        ramp = N("ShaderNodeMapRange")
        L(cl.outputs["Fac"], ramp.inputs["Value"])
        ramp.inputs["From Max"].default_value = 0.75
        self._cloud_ramp = ramp
        sky = N("ShaderNodeMix"); sky.data_type = "RGBA"
        L(ramp.outputs["Result"], sky.inputs["Factor"])
        L(grad.outputs[2], sky.inputs[6])
        sky.inputs[7].default_value = (0.85, 0.86, 0.88, 1.0)
        grey = N("ShaderNodeMix"); grey.data_type = "RGBA"  # overcast: towards uniform grey
        L(sky.outputs[2], grey.inputs[6])
        grey.inputs[7].default_value = (0.62, 0.64, 0.67, 1.0)
        self._sky_grey = grey
        fogm = N("ShaderNodeMix"); fogm.data_type = "RGBA"
        L(grey.outputs[2], fogm.inputs[6])
        fogm.inputs[7].default_value = (*FOG_COLOUR, 1.0)
        self._sky_fog = fogm
        bg = N("ShaderNodeBackground")
        L(fogm.outputs[2], bg.inputs["Color"])
        # the camera sees the sky at SKY_VISIBLE, surfaces are lit by it at SKY_STRENGTH
        lp = N("ShaderNodeLightPath")
        st = N("ShaderNodeMix"); st.data_type = "FLOAT"
        L(lp.outputs["Is Camera Ray"], st.inputs["Factor"])
        self._sky_strength = st
        L(st.outputs[0], bg.inputs["Strength"])
        L(bg.outputs[0], out.inputs["Surface"])

    def _link(self, name: str, verts, faces, mat, parent=None, smooth: bool = False):
        bpy = self._bpy
        me = bpy.data.meshes.new(name)
        me.from_pydata(verts, [], faces)
        me.validate()
        if smooth:
            for p in me.polygons:
                p.use_smooth = True
        me.materials.append(mat)
        ob = bpy.data.objects.new(name, me)
        self._sc.collection.objects.link(ob)
        if parent is not None:
            ob.parent = parent
        return ob

    def _build_ground(self) -> None:
        s, a = self.scene.ground_half, self.scene.area_half
        self._link("meadow", [(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)], [(0, 1, 2, 3)],
                   self._material("meadow", self.scene.meadow_colour))
        self._link("lawn", [(-a, -a, 0.003), (a, -a, 0.003), (a, a, 0.003), (-a, a, 0.003)],
                   [(0, 1, 2, 3)], self._material("lawn", self.scene.lawn_colour))

    def _build_object(self, o: SceneObject) -> None:
        bpy = self._bpy
        root = bpy.data.objects.new(o.name, None)  # an empty carrying position and yaw
        self._sc.collection.objects.link(root)
        root.location = o.position
        root.rotation_euler = (0.0, 0.0, o.rotation)
        sx, sy, sz = o.size
        p = o.params
        rng = _rng_for(o.name, self.scene.seed)
        mat = self._material(o.material, o.colour, o.foliage)
        if o.kind == "path":
            self._link(o.name + "_surface", [(-sx / 2, -sy / 2, 0.006), (sx / 2, -sy / 2, 0.006),
                                             (sx / 2, sy / 2, 0.006), (-sx / 2, sy / 2, 0.006)],
                       [(0, 1, 2, 3)], mat, root)
        elif o.kind in ("wall", "hedge", "box"):
            self._link(o.name + "_body", *_boxes([((0, 0, 0), (sx, sy, sz))]), mat, root)
        elif o.kind in ("house", "shed"):
            self._link(o.name + "_body", *_boxes([((0, 0, 0), (sx, sy, sz))]), mat, root)
            roof_col = tuple(p.get("roof_colour", (0.2, 0.2, 0.2)))
            self._link(o.name + "_roof", *_gable(sx, sy, sz, p.get("roof_height", 0.6),
                                                 0.3 if o.kind == "house" else 0.15),
                       self._material("paint", roof_col), root)
            glass = self._material("glass", (0.05, 0.07, 0.10))
            parts = []
            n_win = int(p.get("windows", 1))
            floors = max(1, int(sz // 2.8))
            for fl in range(floors):
                z0 = 0.9 + 2.8 * fl if o.kind == "house" else 1.2
                for side in (-1, 1):  # facades at local x = +-sx/2 (towards / away from the centre)
                    for k in range(n_win):
                        yy = (k + 0.5) / n_win * sy - sy / 2
                        parts.append(((side * (sx / 2 + 0.02), yy, z0), (0.06, min(1.2, sy / n_win * 0.5), 1.3 if o.kind == "house" else 0.6)))
                for side in (-1, 1):  # side facades at local y = +-sy/2
                    parts.append(((0.0, side * (sy / 2 + 0.02), z0), (min(1.2, sx * 0.3), 0.06, 1.3 if o.kind == "house" else 0.6)))
                if o.kind == "shed":
                    break
            self._link(o.name + "_windows", *_boxes(parts), glass, root)
            door = [((-(sx / 2 + 0.03), 0.0 if o.kind == "shed" else sy * 0.3, 0.0), (0.06, 1.0, 2.0))]
            self._link(o.name + "_door", *_boxes(door), self._material("wood", (0.25, 0.14, 0.07)), root)
        elif o.kind == "fence":
            spacing = float(p.get("post_spacing", 2.0))
            n_posts = max(2, int(round(sy / spacing)) + 1)
            parts = [((0, -sy / 2 + i * sy / (n_posts - 1), 0), (0.12, 0.12, sz)) for i in range(n_posts)]
            parts += [((0, 0, z), (sx, sy, 0.12)) for z in (0.25 * sz, 0.7 * sz)]
            n_pick = int(sy / 0.25)
            parts += [((0.07, -sy / 2 + (i + 0.5) * sy / n_pick, 0.05), (0.03, 0.12, sz * 0.93))
                      for i in range(n_pick)]
            self._link(o.name + "_boards", *_boxes(parts), mat, root)
        elif o.kind == "tree":
            tr, th = float(p.get("trunk_radius", 0.2)), float(p.get("trunk_height", 2.0))
            trunk_mat = self._material("wood", tuple(p.get("trunk_colour", (0.18, 0.12, 0.07))))
            crown_h = max(0.5, (sz - th) / 2)
            self._link(o.name + "_trunk", *_cylinder(tr, th + crown_h * 0.5), trunk_mat, root)
            self._link(o.name + "_crown", *_blob(rng, sx / 2, sy / 2, crown_h, th, 2, 0.15), mat, root,
                       smooth=True)
        elif o.kind == "bench":
            parts = [((0, 0, 0.42), (sx * 0.7, sy, 0.06)), ((sx * 0.32, 0, 0.5), (0.06, sy, 0.4))]
            parts += [((dx, dy, 0), (0.06, 0.06, 0.42)) for dx in (-sx * 0.3, sx * 0.3)
                      for dy in (-sy * 0.45, sy * 0.45)]
            self._link(o.name + "_parts", *_boxes(parts), mat, root)
        elif o.kind == "rock":
            self._link(o.name + "_stone", *_blob(rng, sx / 2, sy / 2, sz / 2, -0.1 * sz, 1, 0.25), mat,
                       root)
        else:  # pragma: no cover - SceneObject validates kinds
            raise ValueError(f"no geometry for kind {o.kind!r}")
        if o.movable:
            self._movable[o.name] = (root, o)

    # --- conditions ------------------------------------------------------------------------
    def apply_condition(self, cond: Condition) -> None:
        """Set lamp, sky, season, snow, fog and movable objects for ``cond``.

        Lamp (the paper's lighting, our choice of lamp type): a SUN lamp of strength
        ``light_energy`` (times ``1 - 0.85 overcast``), colour ``(red, 1, 1)``, shining from
        ``(0, light_y, LAMP_HEIGHT = 6 m)`` towards the area centre (or from
        ``sun_elevation_deg``/``sun_azimuth_deg`` when given), plus a dim sky light
        (``SKY_STRENGTH``), film exposure ``EXPOSURE`` under AgX.
        """
        self._check()
        from mathutils import Vector

        d = Vector(cond.sun_direction())
        self._sun.rotation_mode = "QUATERNION"
        self._sun.rotation_quaternion = d.to_track_quat("Z", "Y")  # light's -Z points along -d
        sun = self._sun.data
        sun.energy = cond.light_energy * (1.0 - 0.85 * cond.overcast)
        sun.color = (cond.red, 1.0, 1.0)
        sun.angle = math.radians(SUN_ANGLE_DEG + 40.0 * cond.overcast)

        self._sky_strength.inputs[2].default_value = SKY_STRENGTH * (1.0 + 3.0 * cond.overcast)
        self._sky_strength.inputs[3].default_value = SKY_VISIBLE * (1.0 + 0.3 * cond.overcast)
        self._sky_grey.inputs["Factor"].default_value = cond.overcast
        self._cloud_ramp.inputs["From Min"].default_value = 0.5 - 0.35 * cond.overcast
        self._sky_fog.inputs["Factor"].default_value = cond.fog

        v = self._cond_values
        v["season"].outputs[0].default_value = cond.season_colour
        v["snow"].outputs[0].default_value = cond.snow
        v["fog_density"].outputs[0].default_value = FOG_DENSITY * cond.fog
        lit = sun.energy * max(0.2, d.z) / math.pi + SKY_STRENGTH * (1.0 + 3.0 * cond.overcast)
        v["fog_strength"].outputs[0].default_value = 0.8 * lit

        self._place_movables(cond.objects_seed)
        self.condition = cond

    def _place_movables(self, objects_seed: int | None) -> None:
        rng = np.random.default_rng(objects_seed) if objects_seed is not None else None
        lim = self.scene.area_half
        for name in sorted(self._movable):
            root, o = self._movable[name]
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

    # --- rendering -------------------------------------------------------------------------
    def _render(self, camera, size: int) -> np.ndarray:
        bpy = self._bpy
        sc = self._sc
        sc.camera = camera
        sc.render.resolution_x = size
        sc.render.resolution_y = size
        path = os.path.join(self._tmpdir, "frame.png")
        sc.render.filepath = path
        with _quiet():
            bpy.ops.render.render(write_still=True)
        img = cv2.imread(path, cv2.IMREAD_COLOR)
        try:
            os.remove(path)
        except OSError:
            pass
        if img is None or img.shape[:2] != (size, size):
            raise RuntimeError(f"Blender did not write the expected {size} x {size} image to {path}")
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)

    def render_view(self, x: float, y: float, yaw: float) -> np.ndarray:
        """The robot's omnidirectional view at ``(x, y)`` with heading ``yaw``.

        ``yaw`` in radians, 0 = +x, counter-clockwise. Returns uint8 RGB of shape
        ``(resolution, resolution, 3)``; geometry and azimuth convention: :mod:`sfaloc.world.unwrap`.
        The camera looks up (+z): rotation (pi, 0, yaw) turns Blender's camera (looking along
        its -Z, image right = its +X) so that image right = the robot's heading.
        """
        self._check()
        self._cam.location = (float(x), float(y), self.camera_height)
        self._cam.rotation_mode = "XYZ"
        self._cam.rotation_euler = (math.pi, 0.0, float(yaw))
        return self._render(self._cam, self.resolution)

    def render_top_view(self, size_px: int = 400) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """Orthographic top view of the whole ground: (uint8 RGB image, (xmin, xmax, ymin, ymax)).

        Image row 0 is ``ymax`` (north up) and column 0 ``xmin``, as ``imshow(img, extent=...)``
        with the default ``origin='upper'`` expects.
        """
        self._check()
        if isinstance(size_px, bool) or not isinstance(size_px, (int, np.integer)) or size_px < 16:
            raise ValueError(f"size_px must be an integer >= 16, got {size_px!r}")
        s = self.scene.ground_half
        img = self._render(self._top, int(size_px))
        return img, (-s, s, -s, s)
