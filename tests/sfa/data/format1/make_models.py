"""Writes the tiny saved models of this folder (sfaloc model format version 1), with their
inputs and outputs in ``expected.npz``; ``tests/sfa/test_models.py`` loads them with today's code.

These files were written by the sfaloc.sfa of commit d0a2f96 (the flat ``linear.py``, before
the library was split into base / moments / solver / expansion / linear / hierarchy / models),
so they stand for the models in existing experiment caches. Do not regenerate them with newer
code: that would turn the test of old files into a test of new ones. If the format changes,
bump ``FORMAT_VERSION`` and add a folder for the new version instead.

Run from the repository root:  .venv/bin/python tests/sfa/data/format1/make_models.py OUT_DIR
"""
import sys

import numpy as np

from sfaloc.sfa import LinearSFA, QuadraticSFA, TwoStepSFA
from sfaloc.sfa.hierarchy import HierarchicalSFA, HierarchyConfig

out = sys.argv[1]
rng = np.random.default_rng(2019)
x = np.cumsum(rng.standard_normal((120, 5)), axis=0) @ rng.standard_normal((5, 5))
# 4 x 16 panoramas: layer 1 fields 2x4 every 1x2 (wrapped) -> 3 x 8; layer 2 one node over all
cfg = HierarchyConfig(image_shape=(4, 16), fields=((2, 4), (3, 8)), strides=((1, 2), (1, 8)),
                      hidden_dim=3, node_dim=3, output_dim=2, noise_std=0.05)
t = np.linspace(0, 2 * np.pi, 40)
pan = (np.sin(t)[:, None, None] * np.arange(16)[None, None, :] / 16
       + 0.1 * rng.standard_normal((40, 4, 16))).astype(np.float32)
models = {"LinearSFA": (LinearSFA(2), x), "QuadraticSFA": (QuadraticSFA(2), x[:, :3]),
          "TwoStepSFA": (TwoStepSFA(linear_dim=3, output_dim=2), x),
          "HierarchicalSFA": (HierarchicalSFA(cfg, seed=0), pan)}
expected = {}
for name, (m, data) in models.items():
    m.fit(data)
    m.save(f"{out}/{name}.npz")
    expected[f"{name}/x"] = data
    expected[f"{name}/y"] = m.transform(data)
np.savez(f"{out}/expected.npz", **expected)
