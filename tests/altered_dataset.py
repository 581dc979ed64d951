"""A dataset with one recording's images replaced: what a test needs to show that a result does
(or does not) depend on that recording's images."""
from dataclasses import replace

import numpy as np


def with_test_images(ds, test: int, panoramas: np.ndarray):
    """A copy of dataset ``ds`` whose recording ``test`` shows ``panoramas`` (same poses), with an
    identity of its own so that no cached feature or result of ``ds`` is taken for it."""
    recs = list(ds.recordings)
    recs[test] = replace(recs[test], panoramas=panoramas)
    manifest = {**ds.manifest, "checksums": {**ds.manifest["checksums"], "altered": f"test {test}"}}
    return replace(ds, recordings=recs, manifest=manifest)
