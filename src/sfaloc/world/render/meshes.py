"""The geometry: the ground and one mesh builder per kind of scene object.

Each object becomes an empty carrying its position and yaw (what a "moved objects" condition
moves) with its meshes as children, made by ``BUILDERS[object.kind]``; a new kind of object
(:data:`sfaloc.world.scene.KINDS`) gets its own builder here. Builders see the object in its
local frame (origin at the centre of its footprint on the ground, local x and y as in
:class:`~sfaloc.world.scene.SceneObject`) and draw their random shape from a generator seeded by
the object's name and the scene's seed.
"""
from __future__ import annotations

import math
import zlib
from typing import Callable

import numpy as np

from sfaloc.world.scene import Scene, SceneObject

Box = tuple[tuple[float, float, float], tuple[float, float, float]]


def rng_for(name: str, seed: int) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(name.encode()), seed & 0xFFFFFFFF])


# --- shapes (vertices and faces) -----------------------------------------------------------------

def boxes(parts: list[Box]):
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


def gable(sx: float, sy: float, z0: float, h: float, overhang: float = 0.3):
    """A gable roof over a sx x sy footprint, ridge along local y."""
    hx, hy = sx / 2 + overhang, sy / 2 + overhang
    v = [(-hx, -hy, z0), (hx, -hy, z0), (hx, hy, z0), (-hx, hy, z0), (0, -hy, z0 + h), (0, hy, z0 + h)]
    f = [(0, 1, 4), (3, 5, 2), (0, 4, 5, 3), (1, 2, 5, 4), (0, 3, 2, 1)]
    return v, f


def blob(rng: np.random.Generator, rx: float, ry: float, rz: float, z0: float, subdiv: int = 2,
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


def cylinder(r: float, h: float, z0: float = 0.0, n: int = 10):
    verts = [(r * math.cos(2 * math.pi * i / n), r * math.sin(2 * math.pi * i / n), z)
             for z in (z0, z0 + h) for i in range(n)]
    faces = [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
    faces += [tuple(range(n - 1, -1, -1)), tuple(range(n, 2 * n))]
    return verts, faces


def flat_rect(sx: float, sy: float, z: float):
    return [(-sx / 2, -sy / 2, z), (sx / 2, -sy / 2, z), (sx / 2, sy / 2, z), (-sx / 2, sy / 2, z)], [(0, 1, 2, 3)]


# --- the scene's meshes ----------------------------------------------------------------------------

class Meshes:
    """Puts meshes into a Blender scene; ``material(kind, colour, foliage=False)`` gives materials
    (:meth:`sfaloc.world.render.shaders.Shaders.material`)."""

    def __init__(self, bpy, sc, material: Callable, scene_seed: int):
        self._bpy, self._sc = bpy, sc
        self.material = material
        self.scene_seed = scene_seed

    def link(self, name: str, verts, faces, mat, parent=None, smooth: bool = False):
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

    def ground(self, scene: Scene) -> None:
        """The meadow (``ground_half``) and, just above it, the mowed lawn of the robot area."""
        s, a = scene.ground_half, scene.area_half
        self.link("meadow", [(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)], [(0, 1, 2, 3)],
                  self.material("meadow", scene.meadow_colour))
        self.link("lawn", [(-a, -a, 0.003), (a, -a, 0.003), (a, a, 0.003), (-a, a, 0.003)],
                  [(0, 1, 2, 3)], self.material("lawn", scene.lawn_colour))

    def object(self, o: SceneObject):
        """Build ``o`` with its kind's builder; returns the empty that carries it."""
        builder = BUILDERS.get(o.kind)
        if builder is None:  # pragma: no cover - SceneObject validates kinds
            raise ValueError(f"no geometry for kind {o.kind!r}; known: {', '.join(BUILDERS)}")
        root = self._bpy.data.objects.new(o.name, None)  # an empty carrying position and yaw
        self._sc.collection.objects.link(root)
        root.location = o.position
        root.rotation_euler = (0.0, 0.0, o.rotation)
        rng = rng_for(o.name, self.scene_seed)
        mat = self.material(o.material, o.colour, o.foliage)
        builder(self, o, root, mat, rng)
        return root


# --- builders: builder(meshes, object, root, its material, its rng) --------------------------------

def _path(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    sx, sy, _ = o.size
    m.link(o.name + "_surface", *flat_rect(sx, sy, 0.006), mat, root)


def _block(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    sx, sy, sz = o.size
    m.link(o.name + "_body", *boxes([((0, 0, 0), (sx, sy, sz))]), mat, root)


def _building(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    """A house (windows on every floor, wider eaves) or a shed (one row of windows)."""
    sx, sy, sz = o.size
    p = o.params
    house = o.kind == "house"
    m.link(o.name + "_body", *boxes([((0, 0, 0), (sx, sy, sz))]), mat, root)
    roof_col = tuple(p.get("roof_colour", (0.2, 0.2, 0.2)))
    m.link(o.name + "_roof", *gable(sx, sy, sz, p.get("roof_height", 0.6), 0.3 if house else 0.15),
           m.material("paint", roof_col), root)
    glass = m.material("glass", (0.05, 0.07, 0.10))
    parts = []
    n_win = int(p.get("windows", 1))
    floors = max(1, int(sz // 2.8))
    win_h = 1.3 if house else 0.6
    for fl in range(floors):
        z0 = 0.9 + 2.8 * fl if house else 1.2
        for side in (-1, 1):  # facades at local x = +-sx/2 (towards / away from the centre)
            for k in range(n_win):
                yy = (k + 0.5) / n_win * sy - sy / 2
                parts.append(((side * (sx / 2 + 0.02), yy, z0), (0.06, min(1.2, sy / n_win * 0.5), win_h)))
        for side in (-1, 1):  # side facades at local y = +-sy/2
            parts.append(((0.0, side * (sy / 2 + 0.02), z0), (min(1.2, sx * 0.3), 0.06, win_h)))
        if not house:
            break
    m.link(o.name + "_windows", *boxes(parts), glass, root)
    door = [((-(sx / 2 + 0.03), sy * 0.3 if house else 0.0, 0.0), (0.06, 1.0, 2.0))]
    m.link(o.name + "_door", *boxes(door), m.material("wood", (0.25, 0.14, 0.07)), root)


def _fence(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    sx, sy, sz = o.size
    spacing = float(o.params.get("post_spacing", 2.0))
    n_posts = max(2, int(round(sy / spacing)) + 1)
    parts = [((0, -sy / 2 + i * sy / (n_posts - 1), 0), (0.12, 0.12, sz)) for i in range(n_posts)]
    parts += [((0, 0, z), (sx, sy, 0.12)) for z in (0.25 * sz, 0.7 * sz)]
    n_pick = int(sy / 0.25)
    parts += [((0.07, -sy / 2 + (i + 0.5) * sy / n_pick, 0.05), (0.03, 0.12, sz * 0.93))
              for i in range(n_pick)]
    m.link(o.name + "_boards", *boxes(parts), mat, root)


def _tree(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    sx, sy, sz = o.size
    p = o.params
    tr, th = float(p.get("trunk_radius", 0.2)), float(p.get("trunk_height", 2.0))
    trunk_mat = m.material("wood", tuple(p.get("trunk_colour", (0.18, 0.12, 0.07))))
    crown_h = max(0.5, (sz - th) / 2)
    m.link(o.name + "_trunk", *cylinder(tr, th + crown_h * 0.5), trunk_mat, root)
    m.link(o.name + "_crown", *blob(rng, sx / 2, sy / 2, crown_h, th, 2, 0.15), mat, root, smooth=True)


def _bench(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    sx, sy, _ = o.size
    parts = [((0, 0, 0.42), (sx * 0.7, sy, 0.06)), ((sx * 0.32, 0, 0.5), (0.06, sy, 0.4))]
    parts += [((dx, dy, 0), (0.06, 0.06, 0.42)) for dx in (-sx * 0.3, sx * 0.3)
              for dy in (-sy * 0.45, sy * 0.45)]
    m.link(o.name + "_parts", *boxes(parts), mat, root)


def _rock(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    sx, sy, sz = o.size
    m.link(o.name + "_stone", *blob(rng, sx / 2, sy / 2, sz / 2, -0.1 * sz, 1, 0.25), mat, root)


#: The mesh builder of every kind of :data:`sfaloc.world.scene.KINDS`.
BUILDERS: dict[str, Callable] = {
    "path": _path,
    "wall": _block,
    "hedge": _block,
    "box": _block,
    "house": _building,
    "shed": _building,
    "fence": _fence,
    "tree": _tree,
    "bench": _bench,
    "rock": _rock,
}
