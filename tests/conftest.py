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


# The session's worlds are the quick profile's own (params/quick.yaml): its main world (4 conditions
# x 100 poses at 128 px, 2 samples per pixel), on which the localization tests train and test, and
# its year (6 visits of about 60 views at 96 px: notebook 09's). So `make test` renders each once
# (into data/, before the unit tests: see the Makefile) and the unit tests read that render instead
# of rendering worlds of their own; run alone, pytest renders them into its temporary folder. The
# tests of the store render their own.


def rendered_once(tmp_path_factory, name: str, spec):
    """The dataset ``name`` of ``spec`` (a DatasetSpec), made once per test run: with several
    pytest-xdist workers (`make test`'s TEST_JOBS) the first to ask makes it in the run's shared
    temporary folder while the others wait on a lock, then all read the same files (the dataset
    store's own checks see a complete dataset and render nothing). Made means copied from
    ``data/<name>`` where that holds this very dataset, complete (the same spec, plan and renderer
    version: the same bytes as a render here), and rendered otherwise. The copy keeps ``data/``
    out of the tests' reach: tests write beside the session's worlds (caches, extra views)."""
    import fcntl
    import shutil

    from sfaloc import paths
    from sfaloc.world.dataset import generate_dataset, load_dataset
    from sfaloc.world.dataset.generate import holds

    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        root = tmp_path_factory.mktemp(name)
    else:  # every worker's base folder lies in the run's one folder
        root = tmp_path_factory.getbasetemp().parent / f"shared-{name}"
        root.mkdir(exist_ok=True)
    with open(root.parent / f"{root.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        made, there = root / name, paths.DATA / name
        if not made.exists() and holds(there, spec):
            # the dataset, without a writer's temporaries or the views other runs rendered beside it
            shutil.copytree(there, made, ignore=shutil.ignore_patterns(".*", "extra"))
        generate_dataset(name, spec, root=root, show_progress=False)
    return load_dataset(name, root=root)


@pytest.fixture(scope="session")
def world(tmp_path_factory):
    """The session's rendered dataset (:class:`sfaloc.world.dataset.Dataset`): the quick world."""
    from sfaloc.world.dataset.spec import profile_spec

    return rendered_once(tmp_path_factory, *profile_spec("quick"))


@pytest.fixture(scope="session")
def year_world(tmp_path_factory):
    """The session's year of visits (:class:`sfaloc.world.dataset.Dataset`): the quick year, each
    visit its own path along the loop (lateral deviation 0.3 m) with drifting wheel odometry."""
    from sfaloc.world.dataset.spec import profile_spec

    return rendered_once(tmp_path_factory, *profile_spec("quick", "quick-year"))


# The small world that a render on a Dask cluster, and a render resumed after a signal, must equal
# byte for byte: 3 recordings (so that a cluster worker changes condition between tasks) of 12
# views at 96 px, 1 sample (tests/world/test_cluster.py, tests/world/test_dataset.py). Rendered
# once per run instead of once per test module and per test that compares with it.
SESSION_SMALL = dict(seed=3, n_conditions=3, n_poses=12, resolution=96, spp=1)


@pytest.fixture(scope="session")
def small_world(tmp_path_factory):
    """The session's small dataset ``small`` (:class:`sfaloc.world.dataset.Dataset`); its folder is
    shared by the tests: read it, or copy it to change it."""
    from sfaloc.world.dataset import DatasetSpec

    return rendered_once(tmp_path_factory, "small", DatasetSpec(**SESSION_SMALL))


# Fixtures that render: a test that uses one needs Blender (`make test-fast` leaves it out).
_RENDERING_FIXTURES = {"world", "year_world", "small_world", "reference", "renderer", "views"}


def pytest_collection_modifyitems(items):
    for item in items:
        if _RENDERING_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.blender)
