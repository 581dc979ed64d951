"""The simulated dataset of the paper's Sec. IV-A: render, unwrap, store, verify, resume.

    python -m sfaloc.world.dataset --profile paper          # 10 recordings x 279 views, 300 x 300
    python -m sfaloc.world.dataset --profile quick --all    # quick's dataset and its seeded worlds
    python -m sfaloc.world.dataset --profile paper --workers 2   # on a local Dask cluster

Layout of ``data/<name>/`` (one folder per dataset):

- ``spec.json``       what this folder is being filled with (its identity: parameters, plan hash,
                      render version, format; :mod:`~sfaloc.world.dataset.spec`); written first,
                      so that a different dataset is never mixed in.
- ``omni/cNN/fFFF.png`` the omnidirectional renders (RGB, kept for figures) and
  ``omni/cNN/frames.json``, the SHA-256 of every finished frame (the resume journal).
- ``recording-NN.npz`` one file per recording: ``panoramas`` (N, 60, 600) uint8 grey,
                      ``panoramas_rgb`` (N, 60, 600, 3) uint8, ``poses`` (N, 3) true (x, y, yaw),
                      ``odometry`` (N, 3), ``condition`` (JSON text of the condition); N is the
                      same for every recording unless they drive their own paths (``route_noise``).
- ``top_view.png``    an orthographic top view of the scene for figures (+ its extent).
- ``manifest.json``   written last: every parameter, the seed, the scene, the conditions,
                      package versions and the SHA-256 of every file. Its presence marks the
                      dataset complete; :func:`load_dataset` verifies the checksums.

Every file is written atomically (temporary file + rename). An interrupted run resumes at the
first frame without a valid journal entry; since Cycles renders are deterministic for a fixed
seed, the result is byte-identical to an uninterrupted run. A damaged or truncated file is
detected by its checksum and redone.

Where the views are rendered: in this process by default, or on a Dask cluster (``--workers N``
for a local one, ``--scheduler ADDRESS`` for a running one: :mod:`~sfaloc.world.dataset.cluster`);
the dataset is byte-identical either way.

The package, one job a module: :mod:`~sfaloc.world.dataset.spec` (what a dataset is: spec,
plan, identity), :mod:`~sfaloc.world.dataset.generate` (render the missing views, block by
block), :mod:`~sfaloc.world.dataset.views` (the blocks and the render of one, shared by both),
:mod:`~sfaloc.world.dataset.cluster` (the same on a Dask cluster),
:mod:`~sfaloc.world.dataset.assemble` (frames -> recordings + manifest),
:mod:`~sfaloc.world.dataset.store` (load, verify, the journal),
:mod:`~sfaloc.world.dataset.budget` (the memory, disk and time a spec needs, checked before a
render starts) and the command line in ``__main__``.
"""
from sfaloc.world.dataset.budget import seconds_per_view
from sfaloc.world.dataset.generate import ensure_dataset, generate_dataset, render_extra_view_sets, render_extra_views
from sfaloc.world.dataset.spec import (MAX_RESOLUTION, PANO_SHAPE, DatasetError, DatasetSpec, identity, make_plan,
                                       profile_spec, recording_odometry, year_visits)
from sfaloc.world.dataset.store import Dataset, Recording, load_dataset, verify_dataset

__all__ = ["Dataset", "DatasetError", "DatasetSpec", "MAX_RESOLUTION", "PANO_SHAPE", "Recording", "ensure_dataset",
           "generate_dataset", "identity", "load_dataset", "make_plan", "profile_spec", "recording_odometry",
           "render_extra_view_sets", "render_extra_views", "seconds_per_view", "verify_dataset", "year_visits"]
