"""A dataset with one recording's images replaced: what a test needs to show that a result does
(or does not) depend on that recording's images."""
import hashlib
from dataclasses import replace

import numpy as np


def with_test_images(ds, test: int, panoramas: np.ndarray):
    """A copy of dataset ``ds`` whose recording ``test`` shows ``panoramas`` (same poses), with an
    identity of its own, and that recording too (its file's checksum, made of the new images), so
    that no cached feature or result of ``ds`` is taken for it; the other recordings keep theirs."""
    recs = list(ds.recordings)
    recs[test] = replace(recs[test], panoramas=panoramas)
    altered = "altered " + hashlib.sha256(np.ascontiguousarray(panoramas).tobytes()).hexdigest()
    manifest = {**ds.manifest, "checksums": {**ds.manifest["checksums"], f"recording-{test:02d}.npz": altered}}
    return replace(ds, recordings=recs, manifest=manifest)
