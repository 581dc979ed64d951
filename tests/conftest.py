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


def _rendered_once(tmp_path_factory, name: str, spec: dict):
    """The dataset ``name`` of ``spec``, rendered once per test run: with several pytest-xdist
    workers (`make test`'s TEST_JOBS) the first to ask renders it into the run's shared temporary
    folder while the others wait on a lock, then all read the same files (the dataset store's own
    checks see a complete dataset and render nothing)."""
    import fcntl

    from sfaloc.world.dataset import DatasetSpec, generate_dataset, load_dataset

    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        root = tmp_path_factory.mktemp(name)
    else:  # every worker's base folder lies in the run's one folder
        root = tmp_path_factory.getbasetemp().parent / f"shared-{name}"
        root.mkdir(exist_ok=True)
    with open(root.parent / f"{root.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        generate_dataset(name, DatasetSpec(**spec), root=root, show_progress=False)
    return load_dataset(name, root=root)


@pytest.fixture(scope="session")
def world(tmp_path_factory):
    """The session's rendered dataset (:class:`sfaloc.world.dataset.Dataset`)."""
    return _rendered_once(tmp_path_factory, "world", SESSION_WORLD)


# A small year of visits (notebook 09's kind of dataset): 5 dates, each its own path along the loop
# (lateral deviation 0.3 m) with drifting wheel odometry; 60 views at 96 px, 1 sample (~20 s).
SESSION_YEAR = dict(seed=0, conditions="year", n_conditions=5, n_poses=60, resolution=96, spp=1, route_noise=0.3,
                    odometry_noise=1.0)


@pytest.fixture(scope="session")
def year_world(tmp_path_factory):
    """The session's year of visits (:class:`sfaloc.world.dataset.Dataset`)."""
    return _rendered_once(tmp_path_factory, "year", SESSION_YEAR)


# The small world that a render on a Dask cluster, and a render resumed after a signal, must equal
# byte for byte: 3 recordings (so that a cluster worker changes condition between tasks) of 12
# views at 96 px, 1 sample (tests/world/test_cluster.py, tests/world/test_dataset.py). Rendered
# once per run instead of once per test module and per test that compares with it.
SESSION_SMALL = dict(seed=3, n_conditions=3, n_poses=12, resolution=96, spp=1)


@pytest.fixture(scope="session")
def small_world(tmp_path_factory):
    """The session's small dataset ``small`` (:class:`sfaloc.world.dataset.Dataset`); its folder is
    shared by the tests: read it, or copy it to change it."""
    return _rendered_once(tmp_path_factory, "small", SESSION_SMALL)


# Fixtures that render: a test that uses one needs Blender (`make test-fast` leaves it out).
_RENDERING_FIXTURES = {"world", "year_world", "small_world", "reference", "renderer", "views"}


def pytest_collection_modifyitems(items):
    for item in items:
        if _RENDERING_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.blender)
