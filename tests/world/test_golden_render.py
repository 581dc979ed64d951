"""Golden renders guard RENDER_VERSION: today's renders of tools/golden_render.py's tiny cases
(every kind of object, each kind of condition) must equal the committed goldens of the current
version pixel for pixel on the machine that made them, and stay within the tolerance elsewhere.

A change that alters pixels fails here until RENDER_VERSION is bumped and the goldens rewritten
(`.venv/bin/python tools/golden_render.py --write`); the dataset identity then changes with it.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from tools_loader import load_tool  # tests/tools_loader.py

pytestmark = [pytest.mark.slow, pytest.mark.blender]

ADVICE = ("rendered pixels changed without a RENDER_VERSION bump: if intended, bump RENDER_VERSION in "
          "src/sfaloc/world/render/__init__.py and run `.venv/bin/python tools/golden_render.py --write`")


@pytest.fixture(scope="module")
def golden():
    return load_tool("golden_render")


@pytest.fixture(scope="module")
def renders(golden):
    return golden.render_cases()


def test_renders_match_the_goldens_of_this_render_version(golden, renders):
    mode = golden.check(renders)  # raises with what to do
    print(f"golden renders match ({mode})")


def test_every_case_sees_the_garden(renders):
    """A golden that shows nothing guards nothing: each case's view is mostly lit and varied (a
    camera that ends up inside an object, as the bins' case did when world v3 moved the shed,
    renders black)."""
    for name, img in renders.items():
        grey = img.astype(float).mean(axis=2)
        assert (grey > 8).mean() > 0.3 and grey.std() > 10, name


def test_goldens_are_small_and_record_their_origin(golden):
    from sfaloc.world.render import RENDER_VERSION

    assert isinstance(RENDER_VERSION, int) and not isinstance(RENDER_VERSION, bool)
    folder = golden.golden_dir()
    record = json.loads((folder / "golden.json").read_text())
    assert record["render_version"] == RENDER_VERSION
    assert {"bpy", "machine"} <= set(record) and {"cpu", "platform"} <= set(record["machine"])
    total = sum(f.stat().st_size for f in golden.GOLDEN.rglob("*") if f.is_file())
    print(f"goldens: {total / 1024:.0f} KiB")
    assert total < 150_000


def test_a_changed_pixel_fails_on_the_goldens_machine(golden, monkeypatch):
    """On the goldens' machine (and bpy) the check is exact: the goldens themselves pass, and one
    grey level changed in one pixel fails. Checked on any machine by taking the goldens as the
    renders and this machine for theirs (here, the check is the tolerance one unless this is it)."""
    record, goldens = golden.load_goldens()
    monkeypatch.setattr(golden, "machine", lambda: record["machine"])
    monkeypatch.setattr(golden, "bpy_version", lambda: record["bpy"])
    assert golden.check(goldens) == "exact"
    changed = dict(goldens)
    img = goldens["default"].copy()
    img[36, 36, 1] ^= 1  # one grey level in one channel of one pixel
    changed["default"] = img
    with pytest.raises(AssertionError) as info:
        golden.check(changed)
    assert ADVICE in str(info.value) and "default" in str(info.value) and "exact" in str(info.value)


def test_the_check_knows_which_machine_it_is_on(golden, renders):
    """Exact where this is the goldens' machine and bpy, the tolerance elsewhere: on this machine
    today's renders pass in the mode that holds here."""
    record, _ = golden.load_goldens()
    here = record["machine"] == golden.machine() and record["bpy"] == golden.bpy_version()
    assert golden.check(renders) == ("exact" if here else "tolerance")


def test_elsewhere_noise_passes_and_a_grass_edit_fails(golden, renders, monkeypatch):
    """Off the goldens' machine the comparison uses the tolerance: sparse float-level differences
    (a few pixels off by several levels, many by one) pass; a colour shift of the grass does not."""
    monkeypatch.setattr(golden, "machine", lambda: {"cpu": "another", "platform": "elsewhere"})
    rng = np.random.default_rng(0)
    noisy = {}
    for name, img in renders.items():
        d = (rng.random(img.shape) < 0.05).astype(np.int16) * rng.choice([-1, 1], img.shape)
        edge = rng.random(img.shape[:2]) < 0.003
        d[edge] += rng.integers(-40, 41, (int(edge.sum()), 3))
        noisy[name] = np.clip(img.astype(np.int16) + d, 0, 255).astype(np.uint8)
    assert golden.check(noisy) == "tolerance"

    greener = dict(renders)
    img = renders["default"].astype(np.int16)
    grass = (img[..., 1] > img[..., 0] + 20) & (img[..., 1] > img[..., 2] + 20)
    img[grass, 1] += 4  # what a slightly greener lawn does (measured: +2 to +6 levels)
    greener["default"] = np.clip(img, 0, 255).astype(np.uint8)
    with pytest.raises(AssertionError) as info:
        golden.check(greener)
    assert ADVICE in str(info.value) and "tolerance" in str(info.value)


def test_missing_goldens_fail_with_the_command(golden, renders, monkeypatch, tmp_path):
    monkeypatch.setattr(golden, "GOLDEN", tmp_path)
    with pytest.raises(AssertionError) as info:
        golden.check(renders)
    assert "no goldens for RENDER_VERSION" in str(info.value) and ADVICE in str(info.value)


def test_write_is_atomic_and_round_trips(golden, renders, monkeypatch, tmp_path):
    monkeypatch.setattr(golden, "GOLDEN", tmp_path)
    (tmp_path / "v0").mkdir()
    (tmp_path / "v0" / "old.png").write_bytes(b"old")
    folder = golden.write(renders)
    assert sorted(p.name for p in tmp_path.iterdir()) == [folder.name]  # other versions removed
    assert not [p for p in folder.iterdir() if ".tmp" in p.name]
    assert golden.check(renders) == "exact"
