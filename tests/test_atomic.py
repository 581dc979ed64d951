"""Atomic writes leave either the old or the new complete file, and npz bytes are reproducible."""
import numpy as np
import pytest

from sfaloc import atomic


def test_npz_bytes_reproducible_and_loadable(tmp_path, rng):
    a = rng.integers(0, 255, (5, 6, 7), dtype=np.uint8)
    b = rng.standard_normal(4)
    p1 = atomic.write_npz(tmp_path / "one.npz", a=a, b=b)
    p2 = atomic.write_npz(tmp_path / "two.npz", b=b, a=a)
    assert p1.read_bytes() == p2.read_bytes()
    with np.load(p1, allow_pickle=False) as z:
        np.testing.assert_array_equal(z["a"], a)
        np.testing.assert_array_equal(z["b"], b)


def test_failed_write_leaves_old_file_and_no_temp(tmp_path):
    target = tmp_path / "t.json"
    atomic.write_json(target, {"v": 1})
    with pytest.raises(RuntimeError):
        with atomic.atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("killed")
    assert target.read_text().strip().endswith("}")
    assert '"v": 1' in target.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]
