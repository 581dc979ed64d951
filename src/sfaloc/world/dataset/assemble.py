"""Assembling a dataset from its rendered frames: unwrap every view to the 600 x 60 panorama
(RGB and grey), store one file per recording, and write the manifest last.

Its code identity (with :mod:`sfaloc.world.unwrap`'s) is recorded as ``assembly_hash``: when what
it does changes, the recordings are assembled again from the kept frames, without rendering.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sfaloc import atomic
from sfaloc.world.dataset.spec import (PANO_SHAPE, DatasetError, DatasetSpec, assembly_identity, identity,
                                       world_source_hash)
from sfaloc.world.dataset.store import read_png, valid_frames


def assemble(path: Path, spec: DatasetSpec, scene, routes, conditions, odometry) -> None:
    """Unwrap every recording into its npz file and write the manifest (last); ``routes``: one
    :class:`~sfaloc.world.trajectory.Trajectory` per recording (:func:`~sfaloc.world.dataset.spec.make_plan`)."""
    from sfaloc.world.unwrap import make_unwrap_maps, to_grey, unwrap

    maps = make_unwrap_maps(spec.resolution)
    files = {}
    for c, cond in enumerate(conditions):
        folder = path / "omni" / f"c{c:02d}"
        valid = valid_frames(folder)
        n = len(routes[c])
        if any(f"f{f:03d}.png" not in valid for f in range(n)):
            raise DatasetError(f"{folder}: {n - len(valid)} frames missing or damaged; rerun to redo them")
        omni = [read_png(folder / f"f{f:03d}.png") for f in range(n)]
        rgb = np.stack([unwrap(o, maps) for o in omni])
        # Grey panoramas: grey first, then unwrap — the order the robot's localizer uses
        # (sfaloc.localization.localizer), since converting the 60 x 600 RGB panorama after the remap would cost more than the remap.
        grey = np.stack([unwrap(to_grey(o), maps) for o in omni])
        assert grey.shape[1:] == PANO_SHAPE, grey.shape
        rec = path / f"recording-{c:02d}.npz"
        atomic.write_npz(rec, panoramas=grey, panoramas_rgb=rgb, poses=routes[c].poses, odometry=odometry[c],
                         condition=np.array(json.dumps(cond.to_dict(), sort_keys=True)))
        files[rec.name] = atomic.sha256(rec)
        files[f"omni/c{c:02d}/frames.json"] = atomic.sha256(folder / "frames.json")
    top = atomic.read_json(path / "top_view.json", dict)
    files["top_view.png"] = atomic.sha256(path / "top_view.png")
    manifest = {
        **identity(spec),
        "assembly_hash": assembly_identity(),
        "source_hash": world_source_hash(),  # provenance only (spec.provenance_note)
        "name": path.name,
        "n_recordings": spec.n_conditions,
        "panorama_shape": list(PANO_SHAPE),
        "scene": scene.to_dict(),
        "conditions": [c.to_dict() for c in conditions],
        # the route as planned (the recordings' own poses, which differ when route_noise > 0, are in
        # their files) and the number of views of each recording
        "trajectory": {"shape": spec.shape, "poses": np.round(routes[0].poses, 6).tolist()
                       if spec.route_noise == 0 else None},
        "n_frames": [len(r) for r in routes],
        "unwrap": {"omni_size": maps.omni_size, "pano_width": maps.pano_width, "pano_height": maps.pano_height,
                   "elev_top_deg": maps.elev_top_deg, "elev_bottom_deg": maps.elev_bottom_deg, "fov_deg": maps.fov_deg},
        "top_view": {"extent": top["extent"]},
        "packages": atomic.package_versions(),
        "checksums": files,
    }
    atomic.write_json(path / "manifest.json", manifest)
