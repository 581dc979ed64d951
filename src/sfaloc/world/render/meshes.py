"""The geometry: the ground and one mesh builder per kind of scene object.

Each object becomes an empty carrying its position and yaw (what a "moved objects" condition
moves) with its meshes as children, made by ``BUILDERS[object.kind]``; a new kind of object
(:data:`sfaloc.world.scene.KINDS`) gets its own builder here. Builders see the object in its
local frame (origin at the centre of its footprint on the ground, local x and y as in
:class:`~sfaloc.world.scene.SceneObject`) and draw their random shape from a generator seeded by
the object's name and the scene's seed.

Our choices of shape, each a named constant below: a tree's bare branches (``BRANCHES``,
``TWIGS_PER_BRANCH``, ``BRANCH_REACH``: they end well inside the crown, so a tree in full leaf
looks as before and a bare one shows its trunk and branches); the transient objects are
low-poly but recognisable: a car (body, glass cabin, roof, four wheels), a bicycle (two wheels
of thin struts, frame, handlebar, saddle, leaning by its ``lean_deg``), a wheelie bin (tapered
body, lid, handle, wheels), a paddling pool (a ring wall round a water disc) and a person
(legs, body, arms, head).
"""
from __future__ import annotations

import math
import zlib
from typing import Callable

import numpy as np

from sfaloc.world.scene import Scene, SceneObject

Box = tuple[tuple[float, float, float], tuple[float, float, float]]

# --- our choices of shape (see the module docstring) -----------------------------------------------
BRANCHES = (5, 7)  # main branches of a tree (seeded count in this range)
TWIGS_PER_BRANCH = 2  # side branches forking off each main branch
BRANCH_START = (0.35, 0.5)  # where main branches leave the trunk: height above the crown's base / crown_h
BRANCH_REACH = (0.5, 0.65)  # where main branches end: fraction of the crown's radii from its centre
TWIG_REACH = (0.55, 0.7)  # where side branches end (the crown's lumps reach in to ~0.82 of its radii)
BRANCH_RADIUS = (0.45, 0.15)  # main branch radius at its base and tip, times the trunk's radius
TWIG_RADIUS = (0.18, 0.06)
TYRE = (0.03, 0.03, 0.03)  # colour of tyres and other black rubber
GLASS_TINT = (0.05, 0.07, 0.10)  # windows (houses, sheds, cars)
CAR_WHEEL = (0.33, 0.22)  # radius, width (m)
CAR_BODY = (0.28, 0.90)  # body from / to height (m); the glass cabin and the roof above it
BICYCLE_WHEEL = 0.34  # radius (m); frame and tyre struts 0.018 / 0.022 m thick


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


def strut(p0, p1, r0: float, r1: float | None = None, n: int = 6):
    """A (tapered) cylinder from point ``p0`` (radius ``r0``) to ``p1`` (radius ``r1``, default
    ``r0``), with ``n`` sides and closed ends: a branch, a spoke, an axle."""
    a, b = np.asarray(p0, float), np.asarray(p1, float)
    axis = b - a
    axis /= np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    r1 = r0 if r1 is None else r1
    verts = []
    for centre, r in ((a, r0), (b, r1)):
        for i in range(n):
            t = 2 * math.pi * i / n
            verts.append(tuple(float(c) for c in centre + r * (math.cos(t) * u + math.sin(t) * v)))
    faces = [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
    faces += [tuple(range(n - 1, -1, -1)), tuple(range(n, 2 * n))]
    return verts, faces


def merged(*parts):
    """One (vertices, faces) of several: their faces renumbered."""
    verts, faces = [], []
    for v, f in parts:
        b = len(verts)
        verts += list(v)
        faces += [tuple(b + i for i in face) for face in f]
    return verts, faces


def prism(profile, y0: float, y1: float):
    """A profile of (x, z) points (a convex polygon) extruded along y from ``y0`` to ``y1``."""
    n = len(profile)
    verts = [(x, y, z) for y in (y0, y1) for x, z in profile]
    faces = [(i, (i + 1) % n, n + (i + 1) % n, n + i) for i in range(n)]
    faces += [tuple(range(n - 1, -1, -1)), tuple(range(n, 2 * n))]
    return verts, faces


def tapered_box(bottom: tuple[float, float], top: tuple[float, float], z0: float, z1: float):
    """A box whose ``(sx, sy)`` section goes from ``bottom`` at ``z0`` to ``top`` at ``z1``."""
    verts = [(dx * sx / 2, dy * sy / 2, z) for (sx, sy), z in ((bottom, z0), (top, z1))
             for dx, dy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    _, faces = boxes([((0, 0, 0), (1, 1, 1))])
    return verts, faces


def tube(r_out: float, r_in: float, h: float, z0: float = 0.0, n: int = 20):
    """A ring wall (outer and inner cylinder, top and bottom rings), open in the middle."""
    ring = [(math.cos(2 * math.pi * i / n), math.sin(2 * math.pi * i / n)) for i in range(n)]
    verts = [(r * c, r * s, z) for r, z in ((r_out, z0), (r_out, z0 + h), (r_in, z0 + h), (r_in, z0))
             for c, s in ring]
    faces = [(k * n + i, k * n + (i + 1) % n, ((k + 1) % 4) * n + (i + 1) % n, ((k + 1) % 4) * n + i)
             for k in range(4) for i in range(n)]
    return verts, faces


def leaning(verts, lean_deg: float, dy: float = 0.0):
    """``verts`` tipped by ``lean_deg`` about the local x axis (the top towards +y), shifted by ``dy``."""
    c, s = math.cos(math.radians(lean_deg)), math.sin(math.radians(lean_deg))
    return [(x, y * c + z * s + dy, -y * s + z * c) for x, y, z in verts]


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
    glass = m.material("glass", GLASS_TINT)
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
    # drawn after the crown, so that its shape stays what it was before trees had branches
    m.link(o.name + "_branches", *_branches(rng, sx / 2, sy / 2, crown_h, th, tr), trunk_mat, root)


def _branches(rng, rx: float, ry: float, crown_h: float, th: float, tr: float):
    """Bare branches inside a crown of radii ``(rx, ry, crown_h)`` whose base is at ``th``: a
    leader up the middle, ``BRANCHES`` main branches from the trunk's top part outwards and up,
    ``TWIGS_PER_BRANCH`` side branches off each; all end inside the crown (``*_REACH``)."""
    zc = th + crown_h  # the crown's centre

    def at(rho: float, phi: float, beta: float) -> np.ndarray:
        """The point at fraction ``rho`` of the crown's radii in direction (azimuth, elevation)."""
        return np.array([rho * rx * math.cos(beta) * math.cos(phi), rho * ry * math.cos(beta) * math.sin(phi),
                         zc + rho * crown_h * math.sin(beta)])

    parts = [strut((0.0, 0.0, th + BRANCH_START[0] * crown_h), at(BRANCH_REACH[1], 0.0, math.pi / 2),
                   BRANCH_RADIUS[0] * tr, BRANCH_RADIUS[1] * tr)]
    n = int(rng.integers(BRANCHES[0], BRANCHES[1] + 1))
    phi0 = float(rng.uniform(0, 2 * math.pi))
    for i in range(n):
        phi = phi0 + 2 * math.pi * i / n + float(rng.uniform(-0.3, 0.3))
        beta = math.radians(float(rng.uniform(-5.0, 55.0)))
        start = np.array([0.0, 0.0, th + crown_h * float(rng.uniform(*BRANCH_START))])
        end = at(float(rng.uniform(*BRANCH_REACH)), phi, beta)
        parts.append(strut(start, end, BRANCH_RADIUS[0] * tr, BRANCH_RADIUS[1] * tr))
        for _ in range(TWIGS_PER_BRANCH):
            fork = start + float(rng.uniform(0.5, 0.8)) * (end - start)
            tip = at(float(rng.uniform(*TWIG_REACH)), phi + float(rng.uniform(-0.7, 0.7)),
                     min(beta + math.radians(float(rng.uniform(0.0, 30.0))), math.radians(70.0)))
            parts.append(strut(fork, tip, TWIG_RADIUS[0] * tr, TWIG_RADIUS[1] * tr, n=5))
    return merged(*parts)


def _bench(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    sx, sy, _ = o.size
    parts = [((0, 0, 0.42), (sx * 0.7, sy, 0.06)), ((sx * 0.32, 0, 0.5), (0.06, sy, 0.4))]
    parts += [((dx, dy, 0), (0.06, 0.06, 0.42)) for dx in (-sx * 0.3, sx * 0.3)
              for dy in (-sy * 0.45, sy * 0.45)]
    m.link(o.name + "_parts", *boxes(parts), mat, root)


def _rock(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    sx, sy, sz = o.size
    m.link(o.name + "_stone", *blob(rng, sx / 2, sy / 2, sz / 2, -0.1 * sz, 1, 0.25), mat, root)


def _car(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    """Length along local x (front at +x), body in the object's colour, a glass cabin set back,
    a roof, four wheels, head and tail lights."""
    sx, sy, sz = o.size
    (wr, ww), (z0, z1) = CAR_WHEEL, CAR_BODY
    body_and_roof = [((0, 0, z0), (sx, sy, z1 - z0)), ((-0.16 * sx, 0, sz - 0.06), (0.42 * sx, sy - 0.2, 0.06))]
    m.link(o.name + "_body", *boxes(body_and_roof), mat, root)
    cabin = [(-0.42 * sx, z1), (0.2 * sx, z1), (0.06 * sx, sz - 0.06), (-0.37 * sx, sz - 0.06)]  # (x, z)
    m.link(o.name + "_cabin", *prism(cabin, -(sy / 2 - 0.08), sy / 2 - 0.08), m.material("glass", GLASS_TINT),
           root)
    wheels = [strut((x, y - ww / 2, wr), (x, y + ww / 2, wr), wr, n=12)
              for x in (-(sx / 2 - 0.75), sx / 2 - 0.75) for y in (-(sy / 2 - ww / 2), sy / 2 - ww / 2)]
    m.link(o.name + "_wheels", *merged(*wheels), m.material("paint", TYRE), root)
    head = [((sx / 2 + 0.01, y, 0.62), (0.03, 0.3, 0.12)) for y in (-0.6, 0.6)]
    m.link(o.name + "_headlights", *boxes(head), m.material("paint", (0.9, 0.9, 0.8)), root)
    tail = [((-(sx / 2 + 0.01), y, 0.7), (0.03, 0.3, 0.1)) for y in (-0.6, 0.6)]
    m.link(o.name + "_taillights", *boxes(tail), m.material("paint", (0.6, 0.02, 0.02)), root)


def _bicycle(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    """Along local x (front wheel at +x), tipped by ``params["lean_deg"]`` towards +y (what it
    leans on): two wheels of thin struts, a diamond frame, fork, handlebar and saddle."""
    sx, sy, sz = o.size
    r = BICYCLE_WHEEL
    lean, dy = float(o.params.get("lean_deg", 0.0)), -0.12
    wx = sx / 2 - r - 0.02
    tyres = []
    for cx in (-wx, wx):
        ring = [(cx + r * math.cos(2 * math.pi * k / 14), 0.0, r + r * math.sin(2 * math.pi * k / 14))
                for k in range(15)]
        tyres += [strut(a, b, 0.022, n=5) for a, b in zip(ring, ring[1:])]
        tyres += [strut((cx, 0, r), (cx + r * math.cos(t), 0, r + r * math.sin(t)), 0.006, n=3)
                  for t in (0.3, 2.4, 4.5)]
    bb, seat, head_top, head_bot = (0.0, 0, 0.3), (-0.12, 0, 0.82), (0.38, 0, 0.84), (0.42, 0, 0.66)
    rear, front = (-wx, 0, r), (wx, 0, r)
    bar = (0.34, 0, sz - 0.05)
    frame = [strut(a, b, 0.018) for a, b in ((bb, seat), (seat, head_top), (bb, head_bot), (bb, rear),
                                              (seat, rear), (head_bot, front), (head_top, head_bot),
                                              (head_top, bar), (seat, (-0.14, 0, 0.9)))]
    frame.append(strut((bar[0], -0.22, bar[2]), (bar[0], 0.22, bar[2]), 0.014))
    v, f = merged(*frame)
    m.link(o.name + "_frame", leaning(v, lean, dy), f, mat, root)
    v, f = merged(*tyres, boxes([((-0.15, 0, 0.9), (0.26, 0.12, 0.06))]))
    m.link(o.name + "_tyres", leaning(v, lean, dy), f, m.material("paint", TYRE), root)


def _bin(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    """A wheelie bin: front at local +x; lid hinge, handle and wheels at the back (-x)."""
    sx, sy, sz = o.size
    body = tapered_box((sx - 0.12, sy - 0.12), (sx - 0.04, sy - 0.04), 0.06, sz - 0.07)
    lid = boxes([((0.0, 0, sz - 0.07), (sx, sy, 0.07)),  # and its grip at the front
                 ((sx / 2 - 0.01, 0, sz - 0.14), (0.03, sy * 0.6, 0.07))])
    m.link(o.name + "_body", *merged(body, lid), mat, root)
    hx = -sx / 2
    parts = [strut((hx - 0.05, -sy / 2 + 0.1, sz - 0.12), (hx - 0.05, sy / 2 - 0.1, sz - 0.12), 0.02)]
    parts += [strut((hx + 0.08, side * (sy / 2 - 0.1), 0.1), (hx + 0.08, side * (sy / 2 + 0.01), 0.1), 0.1,
                    n=10) for side in (-1, 1)]
    m.link(o.name + "_wheels", *merged(*parts), m.material("paint", TYRE), root)


def _pool(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    """A paddling pool: a ring wall of the object's colour round a water disc."""
    sx, _, sz = o.size
    r, wall = sx / 2, 0.09
    m.link(o.name + "_wall", *tube(r, r - wall, sz), mat, root)
    water = tuple(o.params.get("water_colour", (0.3, 0.55, 0.62)))
    m.link(o.name + "_water", *cylinder(r - wall + 0.005, 0.01, sz - 0.09, n=20), m.material("glass", water),
           root)


def _person(m: Meshes, o: SceneObject, root, mat, rng) -> None:
    """A person standing, facing local +x: legs, body and arms (the object's colour: the shirt),
    head; scaled to the object's height."""
    k = o.size[2] / 1.75
    trousers = m.material("paint", tuple(o.params.get("trousers_colour", (0.08, 0.09, 0.18))))
    skin = m.material("paint", tuple(o.params.get("skin_colour", (0.60, 0.42, 0.32))))

    def scaled(parts):
        return [((x * k, y * k, z * k), (a * k, b * k, c * k)) for (x, y, z), (a, b, c) in parts]

    legs = [((0, y, 0.06), (0.14, 0.15, 0.78)) for y in (-0.1, 0.1)]
    shoes = [((0.03, y, 0), (0.26, 0.13, 0.07)) for y in (-0.1, 0.1)]
    body = [((0, 0, 0.84), (0.24, 0.42, 0.62))] + [((0, y, 0.84), (0.1, 0.1, 0.6)) for y in (-0.27, 0.27)]
    m.link(o.name + "_legs", *boxes(scaled(legs)), trousers, root)
    m.link(o.name + "_shoes", *boxes(scaled(shoes)), m.material("paint", TYRE), root)
    m.link(o.name + "_body", *boxes(scaled(body)), mat, root)
    neck = boxes(scaled([((0, 0, 1.46), (0.1, 0.1, 0.07))]))
    head = blob(rng, 0.1 * k, 0.09 * k, 0.12 * k, 1.51 * k, 1, 0.05)
    m.link(o.name + "_head", *merged(neck, head), skin, root)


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
    "car": _car,
    "bicycle": _bicycle,
    "bin": _bin,
    "pool": _pool,
    "person": _person,
}
