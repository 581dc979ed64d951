"""The hierarchical SFA network: geometry, patches, a tiny end-to-end run, save/load, errors."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from sfaloc.sfa.hierarchy import HierarchicalSFA, HierarchyConfig, extract_patches, rotated_copies
from sfaloc.sfa import load_model

# 12 x 48 panoramas: layer 1 fields 4x8 stride 2x4 -> 5 x 12; 3x4 stride 2x2 -> 2 x 6;
# 2x6 (all) -> 1 x 1.
TINY = HierarchyConfig(image_shape=(12, 48), fields=((4, 8), (3, 4), (2, 6)),
                       strides=((2, 4), (2, 2), (2, 6)), hidden_dim=8, node_dim=8, output_dim=3,
                       noise_std=0.05)


def _tiny_panoramas(rng, n=400):
    """A camera moving slowly back and forth (latent s) through a smooth wrapped world,
    with a fast flicker of brightness as the distractor."""
    world = gaussian_filter(rng.standard_normal((12, 200)), 2.0, mode="wrap")
    s = np.sin(np.linspace(0, 2 * np.pi, n))  # one slow back-and-forth
    off = np.round((s + 1) * 70).astype(int)
    pan = np.stack([world[:, o : o + 48] for o in off])
    pan = pan + 0.5 * rng.standard_normal(n)[:, None, None]  # fast global flicker
    return pan, s


def test_default_config_tiles_600x60():
    c = HierarchyConfig()
    assert c.grids() == [(11, 60), (5, 20), (2, 5), (1, 1)]
    assert c.input_dims() == [200, 288, 384, 160]
    assert TINY.grids() == [(5, 12), (2, 6), (1, 1)]


def test_config_rejects_non_tiling():
    with pytest.raises(ValueError, match="tile"):
        HierarchyConfig(fields=((11, 20), (3, 6), (3, 8), (2, 5)))
    with pytest.raises(ValueError, match="multiple of the stride"):
        HierarchyConfig(strides=((5, 7), (2, 3), (2, 4), (2, 5)))
    with pytest.raises(ValueError, match="one node"):
        HierarchyConfig(fields=((10, 20), (3, 6), (3, 8), (1, 5)), strides=((5, 10), (2, 3), (2, 4), (1, 5)))


def test_patches_wrap_circularly(rng):
    a = rng.standard_normal((2, 12, 48, 1))
    v = extract_patches(a, (4, 8), (2, 4), wrap=True)
    assert v.shape == (2, 5, 12, 4, 8, 1)
    np.testing.assert_array_equal(v[:, 1, 3, :, :, 0], a[:, 2:6, 12:20, 0])
    last = np.concatenate([a[:, 4:8, 44:, 0], a[:, 4:8, :4, 0]], axis=2)
    np.testing.assert_array_equal(v[:, 2, 11, :, :, 0], last)


def test_rotated_copies_interleave(rng):
    p = rng.integers(0, 255, (3, 2, 8), dtype=np.uint8)
    r = rotated_copies(p, 4)
    assert r.shape == (12, 2, 8)
    np.testing.assert_array_equal(r[4 * 1 + 2], np.roll(p[1], 4, axis=1))


def test_tiny_network_learns_slow_latent(rng, tmp_path):
    pan, s = _tiny_panoramas(rng)
    h = HierarchicalSFA(TINY, seed=0).fit(pan)
    y = h.transform(pan)
    assert y.shape == (len(pan), 3)
    # slowest output follows the slow position, not the flicker
    assert abs(np.corrcoef(y[:, 0], s)[0, 1]) > 0.9
    assert abs(np.corrcoef(y[:, 0], pan.mean(axis=(1, 2)))[0, 1]) < 0.5
    p = tmp_path / "h.npz"
    h.save(p)
    h2 = load_model(p)
    assert isinstance(h2, HierarchicalSFA) and h2.config == TINY
    np.testing.assert_array_equal(h2.transform(pan), y)
    # deterministic: same seed, same outputs
    np.testing.assert_array_equal(HierarchicalSFA(TINY, seed=0).fit(pan).transform(pan), y)


def test_chunks_and_rotations_and_uint8(rng):
    pan, _ = _tiny_panoramas(rng, n=200)
    u8 = np.clip((pan - pan.min()) / np.ptp(pan) * 255, 0, 255).astype(np.uint8)
    h = HierarchicalSFA(TINY, seed=1).fit([u8[:100], u8[100:]], n_rotations=2)
    y = h.transform(u8)
    assert y.shape == (200, 3) and np.isfinite(y).all()


def test_hierarchy_errors(rng):
    h = HierarchicalSFA(TINY)
    with pytest.raises(RuntimeError, match="not fitted"):
        h.transform(np.zeros((5, 12, 48)))
    with pytest.raises(ValueError, match=r"expected \(N, 12, 48\)"):
        h.fit(np.zeros((5, 48, 12)))
    with pytest.raises(ValueError, match="NaN"):
        h.fit(np.full((5, 12, 48), np.nan))
