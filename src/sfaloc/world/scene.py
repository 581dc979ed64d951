"""The simulated garden: ONE plain data description of the world, built by a seeded function.

This is the file to edit to change the world. :func:`make_scene` returns a :class:`Scene`, a
tree of dataclasses with plain numbers and strings only, so it is JSON-serialisable
(:meth:`Scene.to_dict` / :meth:`Scene.from_dict`) and the dataset manifest can record exactly
which world a recording was rendered from. :mod:`sfaloc.world.render` turns it into a Blender scene;
nothing about the world's content is decided there.

Coordinates: metres, right-handed, z up. The robot area is the square ``[-7.5, 7.5]^2``
(15 x 15 m, as in the paper) centred on the origin, a mowed lawn inside a 60 x 60 m meadow.
Its interior is kept free of anything the robot could bump into: only flat things (a gravel
path, height ~0) cross it, so a trajectory may go anywhere within ``[-7, 7]^2``. Around it, at
several distances, there is structure that makes places distinguishable from a camera 0.4 m
above the ground: a fence, hedges and low garden objects just outside the lawn (8-10 m), a
shed, garden walls and trees (10-20 m), and houses of different colours and heights (16-28 m).
Things that come and go between recordings (``transient``, see below) stay off the lawn too: a
car parked 11-14 m out (beyond the see-through fence, or a hedge where the trees leave no room),
two bicycles leaning on the fence, two wheelie bins beside the shed, a paddling pool and a
person between lawn and hedges (8-9.5 m). Their sizes, colours and places are our choices, named
constants below (``CAR_*``, ``BICYCLE_*``, ``BIN_*``, ``POOL_*``, ``PERSON_*``); each keeps
``TRANSIENT_GAP`` from the footprint of everything else (``MOVE_CLEARANCE`` more from movable
objects, which a condition may shift) and from the robot area, and one that finds no such spot
in ``PLACE_TRIES`` draws is left out (rare: 8 seeds in 200 lose their paddling pool).

The shed stands clear of the hedges, the wall and the fence (world v3, ``RENDER_VERSION`` 4 of
:mod:`sfaloc.world.render`): drawn on a corner's diagonal 14.5-17 m out, it is moved out along
the diagonal until it keeps ``SHED_CLEARANCE`` from each of their footprints. Before, it was
placed without looking, and one end of a hedge ran into it in 173 of seeds 0-199 (in seed 0,
the paper's world, 8 % of its footprint). Now 169 of those 200 sheds are moved, the farthest
to 19.2 m; their bins, which had found no room in 6 worlds, all find it, and a house that the
moved shed now stands on is left out (150 houses in seeds 0-19, 154 before).

Object conventions (:class:`SceneObject`):

* ``position`` is the centre of the object's footprint at its base, ``(x, y, z)``, z = ground.
* ``size`` is ``(sx, sy, sz)``: footprint extent along the object's local x and y, and height.
* ``rotation`` is the yaw about +z in radians (counter-clockwise seen from above).
* ``colour`` is a linear RGB base colour in [0, 1]; the renderer adds procedural texture.
* ``material`` names a procedural material of the renderer (see ``MATERIALS``).
* ``movable``: the object may be displaced by a "moved objects" condition
  (:attr:`sfaloc.world.conditions.Condition.objects_seed`).
* ``foliage``: deciduous leaves: their colour follows the season (``Condition.season_colour``)
  and they fall in winter (``Condition.leaf_cover``). The trees have them; the hedges are
  evergreen (``foliage=False``: green all year, always dense).
* ``transient``: the object comes and goes: it is rendered only in a recording whose
  ``Condition.present`` names it (a parked car, bicycles, bins, a paddling pool, a person).
* ``params``: kind-specific extras (e.g. a tree's trunk height, a house's roof colour).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

AREA_HALF = 7.5  # half side of the 15 x 15 m robot area (paper)
GROUND_HALF = 30.0  # half side of the surrounding ground (60 x 60 m)

KINDS = ("house", "wall", "hedge", "tree", "fence", "shed", "path", "bench", "box", "rock",
         "car", "bicycle", "bin", "pool", "person")
MATERIALS = ("plaster", "brick", "wood", "leaves", "stone", "gravel", "metal", "paint")
FLAT_HEIGHT = 0.05  # objects at most this tall (the path) may lie inside the robot area


@dataclass
class SceneObject:
    """One object of the world (see the module docstring for the conventions)."""

    name: str
    kind: str
    position: tuple[float, float, float]
    size: tuple[float, float, float]
    rotation: float = 0.0
    colour: tuple[float, float, float] = (0.5, 0.5, 0.5)
    material: str = "paint"
    movable: bool = False
    foliage: bool = False
    params: dict[str, Any] = field(default_factory=dict)
    transient: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown kind {self.kind!r}; choose one of {', '.join(KINDS)}")
        if self.material not in MATERIALS:
            raise ValueError(f"unknown material {self.material!r}; choose one of {', '.join(MATERIALS)}")
        self.position = tuple(float(v) for v in self.position)
        self.size = tuple(float(v) for v in self.size)
        self.colour = tuple(float(v) for v in self.colour)
        self.rotation = float(self.rotation)
        if len(self.position) != 3 or len(self.size) != 3 or len(self.colour) != 3:
            raise ValueError(f"{self.name}: position, size and colour need 3 numbers each")
        if min(self.size) <= 0:
            raise ValueError(f"{self.name}: size must be positive, got {self.size}")

    @property
    def height(self) -> float:
        return self.size[2]

    def footprint_bounds(self) -> tuple[float, float, float, float]:
        """Axis-aligned bounds ``(xmin, xmax, ymin, ymax)`` of the rotated footprint."""
        x, y, _ = self.position
        hx, hy = self.size[0] / 2, self.size[1] / 2
        c, s = abs(math.cos(self.rotation)), abs(math.sin(self.rotation))
        ex, ey = hx * c + hy * s, hx * s + hy * c
        return (x - ex, x + ex, y - ey, y + ey)


@dataclass
class Scene:
    """The whole world: ground, sky and objects. Plain data; edit freely."""

    seed: int
    area_half: float = AREA_HALF
    ground_half: float = GROUND_HALF
    lawn_colour: tuple[float, float, float] = (0.10, 0.30, 0.05)  # mowed grass of the robot area
    meadow_colour: tuple[float, float, float] = (0.13, 0.24, 0.05)  # longer grass around it
    sky_zenith: tuple[float, float, float] = (0.10, 0.25, 0.70)
    sky_horizon: tuple[float, float, float] = (0.60, 0.72, 0.85)
    objects: list[SceneObject] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict (tuples become lists)."""
        return json_ready(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Scene":
        d = dict(d)
        objects = [SceneObject(**o) for o in d.pop("objects", [])]
        for k in ("lawn_colour", "meadow_colour", "sky_zenith", "sky_horizon"):
            if k in d:
                d[k] = tuple(d[k])
        return cls(objects=objects, **d)

    def objects_in_area(self, margin: float = 0.0) -> list[SceneObject]:
        """Non-flat objects whose footprint enters the robot area shrunk by ``margin``."""
        lim = self.area_half - margin
        out = []
        for o in self.objects:
            if o.height <= FLAT_HEIGHT:
                continue
            x0, x1, y0, y1 = o.footprint_bounds()
            if x1 > -lim and x0 < lim and y1 > -lim and y0 < lim:
                out.append(o)
        return out

    def by_name(self, name: str) -> SceneObject:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)


def json_ready(obj: Any) -> Any:
    """Recursively turn tuples into lists and numpy scalars into Python numbers."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


# --- the generator ---------------------------------------------------------------------------

HOUSE_COLOURS = [  # plaster / brick colours, clearly different from each other
    (0.70, 0.62, 0.45), (0.55, 0.18, 0.12), (0.80, 0.80, 0.75), (0.35, 0.40, 0.55),
    (0.75, 0.50, 0.25), (0.45, 0.55, 0.40), (0.60, 0.35, 0.45), (0.85, 0.75, 0.30),
]
ROOF_COLOURS = [(0.35, 0.08, 0.05), (0.12, 0.12, 0.14), (0.30, 0.18, 0.10), (0.20, 0.25, 0.30)]
FENCE_DIST = 8.6  # m from the centre to the fence line

# things that come and go (``transient``; our choices, sizes in metres: (length, width, height))
CAR_SIZE, CAR_DIST = (4.2, 1.8, 1.5), (11.0, 14.0)  # a small family car beyond the fence
CAR_COLOURS = [(0.50, 0.04, 0.03), (0.05, 0.10, 0.35), (0.55, 0.56, 0.58), (0.03, 0.03, 0.035),
               (0.75, 0.75, 0.72)]
BICYCLE_SIZE, BICYCLE_LEAN_DEG = (1.75, 0.66, 1.05), 10.0  # leaning on the fence, top towards it
BICYCLE_COLOURS = [(0.05, 0.15, 0.45), (0.55, 0.05, 0.05), (0.15, 0.15, 0.16), (0.60, 0.60, 0.58)]
BIN_SIZE = (0.6, 0.75, 1.07)  # a 240 l wheelie bin: depth, width, height
BIN_COLOURS = [(0.04, 0.05, 0.05), (0.05, 0.12, 0.40), (0.30, 0.16, 0.06), (0.06, 0.25, 0.08)]
POOL_SIZE, POOL_COLOUR, POOL_WATER = (1.6, 1.6, 0.3), (0.10, 0.35, 0.75), (0.30, 0.55, 0.62)
PERSON_SIZE, PERSON_DIST = (0.3, 0.55, 1.75), (8.5, 9.5)  # depth, shoulders, height; standing
SHIRT_COLOURS = [(0.55, 0.08, 0.06), (0.70, 0.60, 0.15), (0.10, 0.30, 0.15), (0.75, 0.75, 0.75)]
SHED_CLEARANCE = 0.5  # m, the least gap between the shed and a hedge, the wall or the fence
SHED_STEP = 0.1  # m, the shed moves out along its diagonal in these steps until it keeps it
SHED_MAX_DIST = 21.0  # m from the centre: the farthest the shed is moved (never reached in seeds 0-199)
TRANSIENT_GAP = 0.15  # m, the least gap between a transient object and anything else
MOVE_CLEARANCE = 0.7  # m, added towards movable objects (a "moved objects" condition moves them <= 0.6 m)
PLACE_TRIES = 200  # random spots tried per transient object before it is left out


def _free(placed: list[tuple[float, float, float]], x: float, y: float, r: float) -> bool:
    return all(math.hypot(x - px, y - py) > r + pr for px, py, pr in placed)


def _outside_area(x: float, y: float, r: float, clearance: float) -> bool:
    return max(abs(x), abs(y)) - r > AREA_HALF + clearance


def _side_point(k: int, dist: float, along: float) -> tuple[float, float, float]:
    """A point at ``dist`` from the centre on side k (0 = +x, 1 = +y, 2 = -x, 3 = -y), ``along``
    the side; and the side's facing yaw (local x pointing outwards)."""
    ang = k * math.pi / 2
    c, s = math.cos(ang), math.sin(ang)
    return dist * c - along * s, dist * s + along * c, ang


def _footprint_circles(o: SceneObject) -> list[tuple[float, float, float]]:
    """Circles ``(x, y, r)`` that cover ``o``'s rotated footprint rectangle, along its long side."""
    sx, sy = o.size[0], o.size[1]
    long_side, short_side = max(sx, sy), min(sx, sy)
    n = max(1, math.ceil(long_side / short_side))
    seg = long_side / n
    r = 0.5 * math.hypot(seg, short_side)
    c, s = math.cos(o.rotation), math.sin(o.rotation)
    ax, ay = (c, s) if sx >= sy else (-s, c)
    x, y = o.position[0], o.position[1]
    return [(x + t * ax, y + t * ay, r) for t in ((i + 0.5) * seg - long_side / 2 for i in range(n))]


def _rect_distance(o: SceneObject, x: float, y: float) -> float:
    """Distance (m) from the point ``(x, y)`` to ``o``'s rotated footprint rectangle (0 inside)."""
    dx, dy = x - o.position[0], y - o.position[1]
    c, s = math.cos(o.rotation), math.sin(o.rotation)
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    return math.hypot(max(abs(lx) - o.size[0] / 2, 0.0), max(abs(ly) - o.size[1] / 2, 0.0))


def _corners(o: SceneObject) -> list[tuple[float, float]]:
    """The four corners ``(x, y)`` (m) of ``o``'s rotated footprint rectangle."""
    c, s = math.cos(o.rotation), math.sin(o.rotation)
    hx, hy = o.size[0] / 2, o.size[1] / 2
    x, y = o.position[0], o.position[1]
    return [(x + c * lx - s * ly, y + s * lx + c * ly) for lx, ly in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]


def _rect_gap(a: SceneObject, b: SceneObject) -> float:
    """The least distance (m) between the footprint rectangles of ``a`` and ``b``, 0 where they
    overlap. Overlap by separating axes (the rectangles' four edge normals); apart, the nearest
    points of two convex polygons include a corner of one of them."""
    ca, cb = _corners(a), _corners(b)
    for ang in (a.rotation, a.rotation + math.pi / 2, b.rotation, b.rotation + math.pi / 2):
        ux, uy = math.cos(ang), math.sin(ang)
        pa = [px * ux + py * uy for px, py in ca]
        pb = [px * ux + py * uy for px, py in cb]
        if max(pa) < min(pb) or max(pb) < min(pa):
            break  # a separating axis: apart
    else:
        return 0.0
    return min(min(_rect_distance(b, x, y) for x, y in ca), min(_rect_distance(a, x, y) for x, y in cb))


def _surely_apart(a: SceneObject, b: SceneObject, gap: float, reach: float | None = None) -> bool:
    """True when everything within ``reach`` (m; default: ``a``'s half diagonal, so all of its
    footprint) of ``a``'s centre is certainly more than ``gap`` (m) from ``b``'s footprint: the
    centres' distance less ``reach`` and ``b``'s half diagonal (a lower bound of every such
    distance) exceeds it by a margin far above rounding. False says nothing: the exact test decides."""
    if reach is None:
        reach = 0.5 * math.hypot(a.size[0], a.size[1])
    apart = math.hypot(a.position[0] - b.position[0], a.position[1] - b.position[1])
    return apart - reach - 0.5 * math.hypot(b.size[0], b.size[1]) >= gap + 1e-9


def _clear(objs: list[SceneObject], new: SceneObject, skip: tuple[str, ...] = ()) -> bool:
    """True if ``new`` keeps ``TRANSIENT_GAP`` from every non-flat object's footprint (plus
    ``MOVE_CLEARANCE`` from movable ones), except those named in ``skip``, and stays off the
    robot area and inside the ground.

    The same idea as :func:`_free`, but against each object's exact rectangle: ``placed`` knows
    only circles of the objects that registered a radius (not the hedges, fence and wall), and a
    bin stands closer to the shed than the shed's circle.
    """
    x0, x1, y0, y1 = new.footprint_bounds()
    lim = AREA_HALF + TRANSIENT_GAP
    if x1 > -lim and x0 < lim and y1 > -lim and y0 < lim:
        return False
    if min(x0, y0) < -GROUND_HALF + 1.0 or max(x1, y1) > GROUND_HALF - 1.0:
        return False
    circles = _footprint_circles(new)  # once, not once per neighbour
    # how far the circles reach from new's centre: an object beyond that and the gap is skipped
    reach = max(math.hypot(cx - new.position[0], cy - new.position[1]) + r for cx, cy, r in circles)
    for o in objs:
        if o.height <= FLAT_HEIGHT or o.name in skip:
            continue
        gap = TRANSIENT_GAP + (MOVE_CLEARANCE if o.movable else 0.0)
        if _surely_apart(new, o, gap, reach):  # far off: the same answer as the exact test, without its cost
            continue
        if any(_rect_distance(o, cx, cy) < r + gap for cx, cy, r in circles):
            return False
    return True


def make_scene(seed: int = 0) -> Scene:
    """A garden-like world, reproducible for ``seed`` (a numpy Generator is the only randomness).

    Layout: the lawn (robot area) in the middle, a gravel path across it, a fence along one
    side and hedge segments with gaps along the others just outside it, garden objects (bench,
    boxes, rocks; movable) between lawn and hedges, a shed, garden walls and trees further out,
    and houses around at 16-28 m. Sides and gaps are chosen from the seed so that the four
    directions look different. Then the transient objects (:func:`_add_transients`), drawn last
    so that everything before is the same draw as in a world without them.
    """
    rng = np.random.default_rng(seed)
    objs: list[SceneObject] = []
    placed: list[tuple[float, float, float]] = []  # (x, y, radius) of what is already there

    def u(a: float, b: float) -> float:
        return float(rng.uniform(a, b))

    def add(o: SceneObject, radius: float | None = None) -> None:
        objs.append(o)
        if radius is not None:
            placed.append((o.position[0], o.position[1], radius))

    side_point = _side_point  # side k: 0 = +x (east), 1 = +y (north), 2 = -x (west), 3 = -y (south)

    sides = [int(v) for v in rng.permutation(4)]
    fence_side, wall_side = sides[0], sides[1]

    # path: a 1.1 m gravel strip across the lawn, running along x or y, offset from the centre
    along_x = bool(rng.integers(2))
    off = u(-4.5, 4.5)
    length = 2 * GROUND_HALF - 2
    add(SceneObject("path", "path", (0.0, off, 0.0) if along_x else (off, 0.0, 0.0),
                    (length, 1.1, 0.01) if along_x else (1.1, length, 0.01),
                    0.0, (0.55, 0.50, 0.42), "gravel"))

    # fence along one side, 8.6 m out, 1.2 m high, with posts (renderer) every ~2 m
    fx, fy, fyaw = side_point(fence_side, FENCE_DIST, u(-2, 2))
    add(SceneObject("fence", "fence", (fx, fy, 0.0), (0.08, 13.0, 1.2), fyaw,
                    (0.45, 0.30, 0.16), "wood", params={"post_spacing": 2.0}))

    # hedges on the other three sides, 9.8-10.3 m out, 2-3 segments with gaps
    n_hedge = 0
    for k in sides[1:]:
        dist = u(9.8, 10.3)
        a = -12.0
        while a < 12.0:
            seg = u(3.0, 7.0)
            if rng.random() < 0.8:
                hx, hy, hyaw = side_point(k, dist, a + seg / 2)
                add(SceneObject(f"hedge{n_hedge}", "hedge", (hx, hy, 0.0),
                                (u(0.8, 1.2), seg, u(0.9, 1.8)), hyaw,
                                (0.06 + u(0, .04), 0.20 + u(0, .08), 0.04), "leaves"))  # evergreen
                n_hedge += 1
            a += seg + u(0.8, 2.5)

    # garden wall on one side behind the hedge, 12.5 m out
    wx, wy, wyaw = side_point(wall_side, 12.5, u(-4, 4))
    add(SceneObject("wall", "wall", (wx, wy, 0.0), (0.3, u(10, 16), u(1.6, 2.4)), wyaw,
                    (0.60, 0.30, 0.20), "brick"))

    # shed in a corner, 14.5-17 m out on the diagonal, then moved out along it until it keeps
    # SHED_CLEARANCE from the hedges, the wall and the fence (the draws are those of before, so
    # that the rest of the world is drawn as before)
    corner = int(rng.integers(4))
    ca = math.pi / 4 + corner * math.pi / 2
    d = u(14.5, 17.0)
    shed_yaw = ca + u(-0.3, 0.3)
    fixed = [o for o in objs if o.kind in ("hedge", "wall", "fence")]
    while True:
        shed = SceneObject("shed", "shed", (d * math.cos(ca), d * math.sin(ca), 0.0), (2.6, 2.0, 2.4),
                           shed_yaw, (0.25, 0.35, 0.22), "wood", params={"roof_colour": [0.15, 0.15, 0.15]})
        if d >= SHED_MAX_DIST or all(_surely_apart(shed, o, SHED_CLEARANCE) or _rect_gap(shed, o) >= SHED_CLEARANCE
                                     for o in fixed):
            break
        d += SHED_STEP
    add(shed, 2.2)

    # houses: 2 per side at 17-27 m, different colours and heights
    colours = [HOUSE_COLOURS[i] for i in rng.permutation(len(HOUSE_COLOURS))]
    hi = 0
    for k in range(4):
        for along in (u(-14, -4), u(4, 14)):
            dist = u(18, 25)
            hx, hy, hyaw = side_point(k, dist, along)
            w, dpt, h = u(6, 10), u(5, 8), u(3.5, 8.0)
            if not _free(placed, hx, hy, 0.5 * math.hypot(w, dpt)):
                continue
            roof = ROOF_COLOURS[int(rng.integers(len(ROOF_COLOURS)))]
            add(SceneObject(f"house{hi}", "house", (hx, hy, 0.0), (dpt, w, h), hyaw + u(-0.15, 0.15),
                            colours[hi % len(colours)], "brick" if rng.random() < 0.4 else "plaster",
                            params={"roof_colour": list(roof), "roof_height": u(1.5, 3.0),
                                    "windows": int(rng.integers(2, 5))}),
                0.5 * math.hypot(w, dpt))
            hi += 1

    # trees: trunk + crown, 10-20 m out (some closer on the open sides), not on anything else
    ti, tries = 0, 0
    while ti < 14 and tries < 500:
        tries += 1
        ang = u(-math.pi, math.pi)
        dist = u(10.5, 20.0)
        x, y = dist * math.cos(ang), dist * math.sin(ang)
        crown = u(2.2, 4.5)
        if not (_outside_area(x, y, crown / 2, 1.0) and _free(placed, x, y, crown / 2)):
            continue
        height = u(4.0, 9.0)
        add(SceneObject(f"tree{ti}", "tree", (x, y, 0.0), (crown, crown, height), u(0, 2 * math.pi),
                        (0.05 + u(0, .05), 0.18 + u(0, .12), 0.03 + u(0, .03)), "leaves", foliage=True,
                        params={"trunk_height": u(1.5, 0.5 * height), "trunk_radius": u(0.12, 0.3),
                                "trunk_colour": [0.18, 0.12, 0.07]}), crown / 2)
        ti += 1

    # movable garden objects between lawn edge and hedges (7.75-9.4 m out), not on the fence side
    small = [("bench", "bench", (0.6, 1.6, 0.85), (0.40, 0.25, 0.12), "wood"),
             ("box0", "box", (0.6, 0.6, 0.6), (0.70, 0.45, 0.20), "wood"),
             ("box1", "box", (0.5, 0.8, 0.45), (0.15, 0.30, 0.60), "paint"),
             ("box2", "box", (0.45, 0.45, 0.9), (0.75, 0.10, 0.08), "paint"),
             ("rock0", "rock", (0.8, 0.6, 0.5), (0.40, 0.40, 0.38), "stone"),
             ("rock1", "rock", (0.6, 0.6, 0.35), (0.35, 0.33, 0.30), "stone"),
             ("rock2", "rock", (1.1, 0.8, 0.7), (0.45, 0.42, 0.40), "stone")]
    for name, kind, size, colour, mat in small:
        r = 0.5 * math.hypot(size[0], size[1])
        for _ in range(200):  # the distance alone keeps it off the lawn; retry only overlaps
            k = sides[1 + int(rng.integers(3))]
            x, y, yaw = side_point(k, AREA_HALF + 0.25 + r + u(0.0, 0.4), u(-7.0, 7.0))
            if _free(placed, x, y, r):
                break
        add(SceneObject(name, kind, (x, y, 0.0), size, yaw + u(-0.4, 0.4), colour, mat,
                        movable=True), r)

    # things that come and go: drawn last, so that the draws above stay what they were
    _add_transients(rng, objs, placed, sides)
    return Scene(seed=int(seed), objects=objs)


# --- things that come and go (transient) ---------------------------------------------------------

def _add_first_clear(objs: list[SceneObject], placed: list, candidates, skip: tuple[str, ...] = ()) -> bool:
    """Add the first draw of ``candidates()`` (one object or a list of them, a fresh random draw
    each of ``PLACE_TRIES`` tries) that is clear of everything (:func:`_clear`; a group's own
    members stand as the candidate puts them); False if none was."""
    for _ in range(PLACE_TRIES):
        group = candidates()
        group = group if isinstance(group, list) else [group]
        if all(_clear(objs, o, skip) for o in group):
            for o in group:
                objs.append(o)
                placed.extend(_footprint_circles(o))
            return True
    return False


def _add_transients(rng: np.random.Generator, objs: list[SceneObject], placed: list, sides: list[int]) -> None:
    """The transient objects (module docstring), drawn from ``rng`` after everything else: a car
    parked along a side 11-14 m out (beyond the see-through fence if there is room among the
    trees, else beyond a hedge), two bicycles leaning on the fence (on the lawn's side), two
    wheelie bins against a wall of the shed, a paddling pool and a person between the lawn and
    the hedges. ``sides[0]`` is the fence's side, ``sides[1:]`` the hedges'. An object with no
    clear spot in ``PLACE_TRIES`` draws is left out (rare: where the shed stands in a hedge)."""
    def u(a: float, b: float) -> float:
        return float(rng.uniform(a, b))

    fence_side = sides[0]
    fence = next(o for o in objs if o.kind == "fence")
    shed = next(o for o in objs if o.kind == "shed")

    car_colour = CAR_COLOURS[int(rng.integers(len(CAR_COLOURS)))]

    def car(k: int | None = None) -> SceneObject:
        k = sides[int(rng.integers(4))] if k is None else k
        x, y, ang = _side_point(k, u(CAR_DIST[0] + CAR_SIZE[1] / 2, CAR_DIST[1] - CAR_SIZE[1] / 2),
                                u(-11.0, 11.0))
        return SceneObject("car", "car", (x, y, 0.0), CAR_SIZE, ang + math.pi / 2 + u(-0.15, 0.15),
                           car_colour, "paint", transient=True)
    if not _add_first_clear(objs, placed, lambda: car(fence_side)):
        _add_first_clear(objs, placed, car)

    fx, fy, _ = fence.position
    fence_along = -fx * math.sin(fence.rotation) + fy * math.cos(fence.rotation)  # its centre, along its side
    for i, ci in enumerate(rng.permutation(len(BICYCLE_COLOURS))[:2]):
        def bicycle(i: int = i, ci: int = int(ci)) -> SceneObject:  # local +y towards the fence
            x, y, ang = _side_point(fence_side, FENCE_DIST - 0.08 - BICYCLE_SIZE[1] / 2,
                                    fence_along + u(-5.5, 5.5))
            return SceneObject(f"bicycle{i}", "bicycle", (x, y, 0.0), BICYCLE_SIZE, ang - math.pi / 2,
                               BICYCLE_COLOURS[ci], "metal", transient=True,
                               params={"lean_deg": BICYCLE_LEAN_DEG})
        _add_first_clear(objs, placed, bicycle, skip=("fence",))

    bin_colours = [BIN_COLOURS[int(k)] for k in rng.permutation(len(BIN_COLOURS))[:2]]
    _add_first_clear(objs, placed, lambda: _wheelie_bins(rng, shed, bin_colours), skip=("shed",))

    def pool() -> SceneObject:
        r = POOL_SIZE[0] / 2
        x, y, _ = _side_point(sides[1 + int(rng.integers(3))], AREA_HALF + 0.15 + r + u(0.0, 0.15),
                              u(-7.0, 7.0))
        return SceneObject("pool", "pool", (x, y, 0.0), POOL_SIZE, 0.0, POOL_COLOUR, "paint",
                           transient=True, params={"water_colour": list(POOL_WATER)})
    _add_first_clear(objs, placed, pool)

    shirt = SHIRT_COLOURS[int(rng.integers(len(SHIRT_COLOURS)))]

    def person() -> SceneObject:  # facing the lawn
        x, y, ang = _side_point(sides[1 + int(rng.integers(3))], u(*PERSON_DIST), u(-7.0, 7.0))
        return SceneObject("person", "person", (x, y, 0.0), PERSON_SIZE, ang + math.pi + u(-0.5, 0.5),
                           shirt, "paint", transient=True,
                           params={"trousers_colour": [0.08, 0.09, 0.18], "skin_colour": [0.60, 0.42, 0.32]})
    _add_first_clear(objs, placed, person)


def _wheelie_bins(rng: np.random.Generator, shed: SceneObject,
                  colours: list[tuple[float, float, float]]) -> list[SceneObject]:
    """Two bins side by side against a side wall (local y = +-sy/2) or the back wall (local +x)
    of the shed, their fronts (local +x) facing away from it; one random draw."""
    wall = int(rng.integers(3))
    hx, hy = shed.size[0] / 2, shed.size[1] / 2
    depth, width = BIN_SIZE[0], BIN_SIZE[1] + 0.1  # a slot per bin: 0.1 m between the two
    free = (hx if wall < 2 else hy) - width  # how far the pair's centre may slide along the wall
    mid = float(rng.uniform(-free, free))
    c, s = math.cos(shed.rotation), math.sin(shed.rotation)
    out = []
    for i, along in enumerate((mid - width / 2, mid + width / 2)):
        if wall < 2:
            side = 1.0 - 2.0 * wall
            lx, ly, yaw = along, side * (hy + 0.05 + depth / 2), shed.rotation + side * math.pi / 2
        else:
            lx, ly, yaw = hx + 0.05 + depth / 2, along, shed.rotation
        x, y = shed.position[0] + c * lx - s * ly, shed.position[1] + s * lx + c * ly
        out.append(SceneObject(f"bin{i}", "bin", (x, y, 0.0), BIN_SIZE, yaw, colours[i], "paint",
                               transient=True))
    return out
