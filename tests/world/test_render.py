"""Real (tiny) Blender renders: determinism, conditions, yaw = circular shift, camera geometry.

The Blender scene is built once per module (bpy has one global scene per process); the test of a
second Renderer superseding the first runs in a subprocess of its own, so the order of the tests
does not matter.
"""
from __future__ import annotations

import hashlib
import math
import subprocess
import sys

import numpy as np
import pytest

from sfaloc.world.conditions import Condition
from sfaloc.world.scene import make_scene
from sfaloc.world.unwrap import make_unwrap_maps, min_omni_size, to_grey, unwrap

pytestmark = pytest.mark.slow

RES, SPP = 112, 2
POSES = [(0.0, 0.0, 0.0), (3.0, -2.0, 1.0)]
CONDS = [Condition(light_energy=3.0, light_y=-10.0, red=0.5), Condition(light_energy=8.0, light_y=6.0, red=1.0)]


@pytest.fixture(scope="module")
def renderer():
    from sfaloc.world.render import Renderer

    r = Renderer(make_scene(0), resolution=RES, spp=SPP, threads=2, seed=0, camera_height=0.4)
    yield r
    r.close()


@pytest.fixture(scope="module")
def maps():
    return make_unwrap_maps(RES)


@pytest.fixture(scope="module")
def views(renderer):
    out = {}
    for ci, c in enumerate(CONDS):
        renderer.apply_condition(c)
        for pi, p in enumerate(POSES):
            out[ci, pi] = renderer.render_view(*p)
    return out


def test_image_format(views):
    img = views[0, 0]
    assert img.shape == (RES, RES, 3) and img.dtype == np.uint8
    # outside the image circle there is nothing (black corners)
    assert img[0, 0].max() < 10 and img[-1, -1].max() < 10


def test_deterministic_for_a_seed(renderer, views):
    renderer.apply_condition(CONDS[1])
    renderer.apply_condition(CONDS[0])  # back and forth: the state is fully set by the condition
    again = renderer.render_view(*POSES[1])
    assert again.tobytes() == views[0, 1].tobytes()


def test_a_block_of_views_in_one_render_equals_the_views_one_by_one(renderer, views):
    renderer.apply_condition(CONDS[1])
    block = renderer.render_views([*POSES, POSES[0]])
    assert [b.tobytes() for b in block] == [views[1, 0].tobytes(), views[1, 1].tobytes(), views[1, 0].tobytes()]
    # the camera is not left animated: a single view afterwards is still its own pose's
    assert renderer.render_view(*POSES[1]).tobytes() == views[1, 1].tobytes()
    assert renderer.render_views([]) == []
    import bpy

    assert renderer._cam.animation_data is None or renderer._cam.animation_data.action is None
    assert len(bpy.data.actions) == 0  # no keyframes left behind per block


def test_a_call_s_own_sampling_seed_changes_only_the_noise_and_only_for_that_call(renderer, views):
    """A dataset renders each recording with its own sampling seed (sfaloc.world.dataset.views):
    another seed gives other noise in the same scene (close, not equal), one block with a seed
    equals its views one by one with that seed, and the renderer's own seed is back afterwards."""
    renderer.apply_condition(CONDS[0])
    other = renderer.render_view(*POSES[1], seed=12345)
    assert other.tobytes() != views[0, 1].tobytes()
    assert np.abs(other.astype(float) - views[0, 1]).mean() < 4.0  # noise, not another scene
    block = renderer.render_views([POSES[1], POSES[0]], seed=12345)
    assert block[0].tobytes() == other.tobytes()
    assert renderer.render_view(*POSES[1]).tobytes() == views[0, 1].tobytes()
    for bad in (-1, 2 ** 31, 1.5, True):
        with pytest.raises(ValueError, match="seed must be an integer"):
            renderer.render_view(*POSES[1], seed=bad)


def test_identical_across_processes_and_threads(views):
    """A fresh process with 1 thread renders the same bytes (what dataset resume relies on)."""
    code = (
        "import sys, hashlib\n"
        "from sfaloc.world.scene import make_scene\n"
        "from sfaloc.world.render import Renderer\n"
        "from sfaloc.world.conditions import Condition\n"
        f"r = Renderer(make_scene(0), resolution={RES}, spp={SPP}, threads=1, seed=0, camera_height=0.4)\n"
        f"r.apply_condition(Condition(**{CONDS[1].to_dict()!r}))\n"
        f"img = r.render_view(*{POSES[1]!r})\n"
        "print('SHA', hashlib.sha256(img.tobytes()).hexdigest())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    sha = [ln.split()[1] for ln in out.stdout.splitlines() if ln.startswith("SHA ")][0]
    assert sha == hashlib.sha256(views[1, 1].tobytes()).hexdigest()


def test_conditions_and_places_differ(views):
    d_cond = np.abs(views[0, 0].astype(float) - views[1, 0]).mean()
    d_place = np.abs(views[0, 0].astype(float) - views[0, 1]).mean()
    print(f"mean |diff| between conditions {d_cond:.1f}, between places {d_place:.1f}")
    assert d_cond > 5 and d_place > 5


def test_exposure_range(renderer, maps):
    """Neither dark at the dimmest nor saturated at the brightest paper lighting."""
    for c in (Condition(light_energy=3.0, light_y=10.0, red=0.5), Condition(light_energy=8.0, light_y=0.0, red=1.0)):
        renderer.apply_condition(c)
        pano = unwrap(renderer.render_view(0.0, 0.0, 0.0), maps)
        g = to_grey(pano)
        sat = (pano == 255).any(axis=2).mean()
        print(f"E={c.light_energy} y={c.light_y}: grey mean {g.mean():.0f}, saturated {sat:.3%}")
        assert 50 < g.mean() < 200 and sat < 0.01 and (g < 5).mean() < 0.01


def test_yaw_is_circular_shift(renderer, maps):
    renderer.apply_condition(CONDS[0])
    x, y = 1.0, 2.0
    p0 = unwrap(renderer.render_view(x, y, 0.0), maps).astype(float)
    for yaw_cols in (150, 75, -200):  # robot turns ccw by 2 pi cols / 600
        yaw = 2 * math.pi * yaw_cols / 600
        p1 = unwrap(renderer.render_view(x, y, yaw), maps).astype(float)
        err = np.abs(p1 - np.roll(p0, yaw_cols, axis=1)).mean()
        base = np.abs(p1 - p0).mean()
        # best shift over all 600 columns must be the predicted one (within a column)
        errs = [np.abs(p1 - np.roll(p0, s, axis=1)).mean() for s in range(600)]
        best = int(np.argmin(errs))
        print(f"yaw {yaw_cols} cols: |p1 - roll(p0)| = {err:.2f}, unshifted {base:.2f}, best shift {best}")
        assert (best - yaw_cols + 300) % 600 - 300 in (-1, 0, 1)
        assert err < 8.0 and err < base / 4


def _add_marker(pos):
    import bmesh
    import bpy

    m = bpy.data.materials.new("marker")
    nt = m.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    e = nt.nodes.new("ShaderNodeEmission")
    e.inputs["Color"].default_value = (1, 0, 1, 1)
    e.inputs["Strength"].default_value = 3.0
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    nt.links.new(e.outputs[0], out.inputs["Surface"])
    me = bpy.data.meshes.new("marker")
    bm = bmesh.new()
    bmesh.ops.create_icosphere(bm, subdivisions=2, radius=0.12)
    bm.to_mesh(me)
    bm.free()
    me.materials.append(m)
    ob = bpy.data.objects.new("marker", me)
    bpy.context.scene.collection.objects.link(ob)
    ob.location = pos
    return ob


def test_marker_lands_at_predicted_pixel(renderer):
    """Verifies the fisheye geometry of sfaloc.world.unwrap against Blender: a magenta marker at known
    relative azimuth (ccw from the heading) and elevation appears at
    (col, row) = (c + r cos a, c + r sin a), r = (N / 2) * (90 - el) / 120, c = (N - 1) / 2."""
    import bpy

    renderer.apply_condition(CONDS[1])
    cx, cy, yaw = 1.0, -2.0, math.radians(50)
    c = (RES - 1) / 2
    for az, el in [(30, 10), (-100, 25), (170, -5)]:
        a, e, d = yaw + math.radians(az), math.radians(el), 2.0
        ob = _add_marker((cx + d * math.cos(e) * math.cos(a), cy + d * math.cos(e) * math.sin(a),
                          renderer.camera_height + d * math.sin(e)))
        try:
            img = renderer.render_view(cx, cy, yaw).astype(int)
        finally:
            bpy.data.objects.remove(ob)
        s = (img[..., 0] + img[..., 2]) / 2 - img[..., 1]
        ys, xs = np.nonzero(s > 0.6 * s.max())
        r = RES / 2 * (90 - el) / 120
        px, py = c + r * math.cos(math.radians(az)), c + r * math.sin(math.radians(az))
        print(f"az {az} el {el}: found ({xs.mean():.2f}, {ys.mean():.2f}), predicted ({px:.2f}, {py:.2f})")
        assert s.max() > 40 and math.hypot(xs.mean() - px, ys.mean() - py) < 0.7


@pytest.mark.parametrize("field, value", [("overcast", 1.0), ("fog", 1.0), ("season_colour", 1.0),
                                          ("snow", 1.0), ("objects_seed", 3), ("sun_elevation_deg", None)])
def test_year_long_fields_change_the_view(renderer, views, field, value):
    kw = {"light_energy": 3.0, "light_y": -10.0, "red": 0.5}
    if field == "sun_elevation_deg":
        kw.update(sun_elevation_deg=15.0, sun_azimuth_deg=-90.0)
    else:
        kw[field] = value
    renderer.apply_condition(Condition(**kw))
    img = renderer.render_view(*POSES[0])
    d = np.abs(img.astype(float) - views[0, 0]).mean()
    print(f"{field}: mean |diff| {d:.2f}")
    assert d > (0.05 if field == "objects_seed" else 3.0)  # renders are deterministic: any change is real
    renderer.apply_condition(CONDS[0])


def test_top_view(renderer):
    img, ext = renderer.render_top_view(64)
    assert img.shape == (64, 64, 3) and img.dtype == np.uint8
    assert ext == (-30.0, 30.0, -30.0, 30.0)
    assert img.std() > 5
    # the rest keeps working after the top view (camera and resolution restored per call)
    assert renderer.render_view(0.0, 0.0, 0.0).shape == (RES, RES, 3)


def test_bad_arguments():
    from sfaloc.world.render import Renderer

    s = make_scene(0)
    ok = dict(resolution=RES, spp=1, seed=0, camera_height=0.4)
    with pytest.raises(ValueError, match=f"minimum resolution {min_omni_size()}"):
        Renderer(s, **{**ok, "resolution": min_omni_size() - 1})
    with pytest.raises(ValueError, match="spp"):
        Renderer(s, **{**ok, "spp": 0})
    with pytest.raises(ValueError, match="camera_height"):
        Renderer(s, **{**ok, "camera_height": 0.0})
    for name in ok:  # the dataset spec decides them: no defaults
        with pytest.raises(TypeError, match=name):
            Renderer(s, **{k: v for k, v in ok.items() if k != name})
    with pytest.raises(TypeError):
        Renderer(s, RES, 1, 0, 0.4)  # keywords only


def test_missing_bpy_message(monkeypatch):
    from sfaloc.world.render import BpyMissingError, Renderer

    monkeypatch.setitem(sys.modules, "bpy", None)
    with pytest.raises(BpyMissingError) as info:
        Renderer(make_scene(0), resolution=RES, spp=1, seed=0, camera_height=0.4)
    for words in ("make venv", "bpy==5.0.1", "requirements.lock", "Python 3.11"):
        assert words in str(info.value)


def test_every_kind_and_material_has_a_builder():
    from sfaloc.world.render import meshes, shaders
    from sfaloc.world.scene import KINDS, MATERIALS

    assert set(meshes.BUILDERS) == set(KINDS)
    assert set(MATERIALS) | {"lawn", "meadow", "glass"} == set(shaders.BASES)


@pytest.mark.blender
def test_second_renderer_supersedes_first():
    """A second Renderer resets bpy's one scene; the first then refuses to render, and a closed
    one refuses too (in a subprocess: it would invalidate the module's renderer)."""
    code = (
        "import pytest\n"
        "from sfaloc.world.scene import make_scene\n"
        "from sfaloc.world.render import Renderer\n"
        "from sfaloc.world.unwrap import min_omni_size\n"
        "kw = dict(resolution=min_omni_size(), spp=1, seed=0, camera_height=0.4)\n"
        "r1 = Renderer(make_scene(0), **kw)\n"
        "with Renderer(make_scene(1), **kw) as r2:\n"
        "    img = r2.render_view(0.0, 0.0, 0.0)\n"
        "    assert img.shape == (min_omni_size(),) * 2 + (3,)\n"
        "    with pytest.raises(RuntimeError, match='newer Renderer'):\n"
        "        r1.render_view(0.0, 0.0, 0.0)\n"
        "    r1.close()  # closing the superseded one leaves the newer scene alone\n"
        "    assert r2.render_view(0.0, 0.0, 0.0).tobytes() == img.tobytes()\n"
        "with pytest.raises(RuntimeError, match='closed'):\n"
        "    r2.render_view(0.0, 0.0, 0.0)\n"
        "print('OK')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and "OK" in out.stdout, out.stderr[-2000:]


def test_other_code_imports_the_renderer_only_through_its_facade():
    """Outside src/sfaloc/world/render/, code imports `sfaloc.world.render` (the facade), never its
    modules: the split by vocabulary stays free to change."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    package = root / "src" / "sfaloc" / "world" / "render"
    files = [p for d in ("src", "benchmarks", "tools") for p in (root / d).rglob("*.py")
             if package not in p.parents]
    bad = []
    for p in files:
        for node in ast.walk(ast.parse(p.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if isinstance(node, ast.ImportFrom) and node.module == "sfaloc.world.render":
                names += [f"sfaloc.world.render.{a.name}" for a in node.names
                          if (package / f"{a.name}.py").is_file()]
            bad += [f"{p.relative_to(root)}: {n}" for n in names if n.startswith("sfaloc.world.render.")]
    assert not bad, "import the renderer via sfaloc.world.render only:\n" + "\n".join(bad)
