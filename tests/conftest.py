"""Shared test set-up: every test gets a freshly seeded RNG, and the seed is printed."""
from __future__ import annotations

import os
import zlib

import numpy as np
import pytest

os.environ.setdefault("MDP_DISABLE_SKLEARN", "1")
os.environ.setdefault("MPLBACKEND", "agg")


@pytest.fixture
def rng(request) -> np.random.Generator:
    """A numpy Generator seeded from the test's name (stable across runs, distinct per test)."""
    seed = zlib.crc32(request.node.nodeid.encode()) & 0xFFFFFFFF
    print(f"[rng seed {seed} for {request.node.nodeid}]")
    return np.random.default_rng(seed)
