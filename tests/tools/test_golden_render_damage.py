"""tools/golden_render.py tells damaged goldens (restore them from git) from changed renders (bump
RENDER_VERSION), and finds the damage before it renders anything."""
from __future__ import annotations

import json
import shutil

import pytest
from tools_loader import load_tool  # tests/tools_loader.py

pytestmark = pytest.mark.blender  # the tool imports the renderer (nothing is rendered here)

BUMP = "bump RENDER_VERSION in"
RESTORE = "the goldens are damaged, not the renders: restore them with `git checkout"


@pytest.fixture
def golden(monkeypatch, tmp_path):
    """The tool, reading a copy of the committed goldens, and unable to render."""
    tool = load_tool("golden_render", alias="golden_render_damage")
    shutil.copytree(tool.GOLDEN, tmp_path / "golden")
    monkeypatch.setattr(tool, "GOLDEN", tmp_path / "golden")
    monkeypatch.setattr(tool, "render_cases", lambda *a, **k: pytest.fail("rendered before checking the goldens"))
    return tool


def _record(tool):
    return tool.golden_dir() / "golden.json"


def _truncate_png(tool):
    png = tool.golden_dir() / "default.png"
    png.write_bytes(png.read_bytes()[:40])


def _remove_png(tool):
    (tool.golden_dir() / "fog.png").unlink()


def _record_text(text):
    return lambda tool: _record(tool).write_text(text)


def _record_field(key, value):
    def damage(tool):
        record = json.loads(_record(tool).read_text())
        record[key] = value
        _record(tool).write_text(json.dumps(record))
    return damage


def _entry_not_a_mapping(tool):
    record = json.loads(_record(tool).read_text())
    record["images"]["snow.png"] = "0" * 64
    _record(tool).write_text(json.dumps(record))


@pytest.mark.parametrize("damage, named", [
    (_truncate_png, "default.png"),
    (_remove_png, "fog.png"),
    (_record_text('{"render_version": 2, "images": {'), "golden.json"),
    (_record_text("[1, 2, 3]"), "golden.json"),
    (lambda tool: _record(tool).unlink(), "golden.json"),
    (_record_field("images", "all of them"), "golden.json"),
    (_record_field("render_version", "two"), "golden.json"),
    (_entry_not_a_mapping, "golden.json"),
], ids=["truncated-png", "missing-png", "truncated-record", "record-a-list", "missing-record",
        "images-a-string", "version-a-string", "entry-not-a-mapping"])
def test_damaged_goldens_are_told_apart_from_changed_renders(golden, damage, named):
    damage(golden)
    with pytest.raises(golden.GoldenError) as info:
        golden.check()
    text = str(info.value)
    assert named in text and RESTORE in text and BUMP not in text, text


def test_the_command_says_so_in_its_exit_status(golden, capsys):
    _truncate_png(golden)
    assert golden.main([]) == 1
    err = capsys.readouterr().err
    assert RESTORE in err and "Traceback" not in err


def test_other_cases_than_the_list_name_both_causes(golden):
    record = json.loads(_record(golden).read_text())
    del record["images"]["meadow_long.png"]
    _record(golden).write_text(json.dumps(record))
    with pytest.raises(golden.GoldenError, match="if you changed CASES, run .*--write.*if not, the goldens are damaged"):
        golden.check()


def test_no_goldens_for_this_version_still_advises_the_bump(golden):
    shutil.rmtree(golden.golden_dir())
    with pytest.raises(golden.GoldenError) as info:
        golden.check()
    assert "no goldens for RENDER_VERSION" in str(info.value) and BUMP in str(info.value)
