"""Shared test set-up: every test gets a freshly seeded RNG, and the seed is printed."""
from __future__ import annotations

import sfaloc  # noqa: F401  first: the numeric pins, before numpy loads (sfaloc.numerics)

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


# One small rendered world for the whole session, in a temporary folder (never the checkout's
# data/): 3 conditions x 100 poses at 96 px, 1 sample per pixel (about a minute to render on two
# cores). The localization tests train and test on it; tests of the store render their own.
SESSION_WORLD = dict(seed=0, n_conditions=3, n_poses=100, resolution=96, spp=1)


@pytest.fixture(scope="session")
def world(tmp_path_factory):
    """The session's rendered dataset (:class:`sfaloc.world.dataset.Dataset`)."""
    from sfaloc.world.dataset import DatasetSpec, generate_dataset, load_dataset

    root = tmp_path_factory.mktemp("data")
    generate_dataset("world", DatasetSpec(**SESSION_WORLD), root=root, show_progress=False)
    return load_dataset("world", root=root)


# A small year of visits (notebook 09's kind of dataset): 5 dates, each its own path along the loop
# (lateral deviation 0.3 m) with drifting wheel odometry; 60 views at 96 px, 1 sample (~20 s).
SESSION_YEAR = dict(seed=0, conditions="year", n_conditions=5, n_poses=60, resolution=96, spp=1, route_noise=0.3,
                    odometry_noise=1.0)


@pytest.fixture(scope="session")
def year_world(tmp_path_factory):
    """The session's year of visits (:class:`sfaloc.world.dataset.Dataset`)."""
    from sfaloc.world.dataset import DatasetSpec, generate_dataset, load_dataset

    root = tmp_path_factory.mktemp("year")
    generate_dataset("year", DatasetSpec(**SESSION_YEAR), root=root, show_progress=False)
    return load_dataset("year", root=root)


# Fixtures that render: a test that uses one needs Blender (`make test-fast` leaves it out).
_RENDERING_FIXTURES = {"world", "year_world", "reference", "renderer", "views"}


def pytest_collection_modifyitems(items):
    for item in items:
        if _RENDERING_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.blender)
