"""tools/check_renders.py: a dataset re-rendered by the code that made it is byte-identical; a
changed pixel, another renderer version and bad input are each reported as such."""
import json
import shutil

import pytest

from sfaloc import atomic
from sfaloc.world.dataset import DatasetSpec
from sfaloc.world.dataset.store import read_png, write_png
from conftest import rendered_once  # tests/conftest.py: a dataset made once per test run
from tools_loader import load_tool  # tests/tools_loader.py

pytestmark = [pytest.mark.slow, pytest.mark.blender]

TINY = DatasetSpec(seed=5, n_conditions=2, n_poses=5, resolution=72, spp=1)


@pytest.fixture(scope="module")
def tool():
    return load_tool("check_renders")


@pytest.fixture(scope="session")
def rendered(tmp_path_factory):
    """The tiny dataset's folder, rendered once per test run and shared by the pytest-xdist
    workers (tests/conftest.py's mechanism for the session's worlds): a render is most of a test's
    time here. Read it; :func:`data` gives a test a copy to change."""
    return rendered_once(tmp_path_factory, "tiny", TINY).path


@pytest.fixture()
def data(rendered, tmp_path):
    """A data folder of the test's own that holds a copy of the rendered dataset, for it to change."""
    shutil.copytree(rendered, tmp_path / "tiny")
    return tmp_path


def test_a_dataset_rerendered_by_its_code_is_byte_identical(tool, data, capsys):
    assert tool.main(["--data", str(data), "--per-recording", "3"]) == 0
    out = capsys.readouterr().out
    assert "tiny: 6 of 6 views byte-identical" in out and "6 of 6 re-rendered views" in out


def test_a_changed_pixel_is_listed_and_fails(tool, data, capsys):
    png = data / "tiny" / "omni" / "c01" / "f004.png"
    img = read_png(png)
    img[10, 10, 0] ^= 1
    journal = json.loads((png.parent / "frames.json").read_text())
    journal[png.name] = write_png(png, img)  # journaled anew: a valid file, other pixels
    atomic.write_json(png.parent / "frames.json", journal)
    (data / "tiny" / "omni" / "c00" / "f000.png").write_bytes(b"damaged")  # checksum off: not compared
    assert tool.main(["--data", str(data), "--per-recording", "2"]) == 1
    out = capsys.readouterr().out
    assert "differs: tiny/omni/c01/f004.png" in out and "(1 sampled views missing or damaged" in out
    assert "2 of 3 re-rendered views" in out


def test_another_render_version_is_not_compared(tool, data, capsys):
    spec = json.loads((data / "tiny" / "spec.json").read_text())
    spec["render_version"] -= 1
    (data / "tiny" / "spec.json").write_text(json.dumps(spec))
    assert tool.main(["--data", str(data)]) == 2
    captured = capsys.readouterr()
    assert "not comparable" in captured.out and "nothing compared" in captured.err


@pytest.mark.parametrize("args, says", [
    (["--per-recording", "0"], "at least 1"),
    (["--dataset", "nope"], "no dataset nope"),
])
def test_bad_input_is_one_line_and_exit_2(tool, data, capsys, args, says):
    with pytest.raises(SystemExit) as done:
        tool.main(["--data", str(data), *args])
    assert done.value.code == 2 and says in capsys.readouterr().err


def test_an_empty_data_folder_says_how_to_make_one(tool, tmp_path, capsys):
    with pytest.raises(SystemExit) as done:
        tool.main(["--data", str(tmp_path)])
    assert done.value.code == 2 and "holds no dataset" in capsys.readouterr().err
