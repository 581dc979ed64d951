"""A dataset's render loop, shared by this process and a cluster's workers: the renderer a spec
asks for, the views still to render cut into blocks of contiguous views of one recording, a block
rendered in one call, and the top view."""
from __future__ import annotations

import hashlib
from typing import Sequence

from sfaloc.world.dataset.store import encode_png

#: Views per block (a task on a cluster, one render call everywhere): a few seconds of work at the
#: paper's 300 px, small against the ~1-5 ms a task costs a Dask scheduler, and fine-grained enough
#: to spread 2 790 views over many workers; a stop loses at most the block being rendered.
BLOCK = 10


def blocks(todo: Sequence[tuple[int, int]], size: int = BLOCK) -> list[tuple[int, list[int]]]:
    """The views ``todo`` ((recording, frame) pairs, in render order) as tasks: (recording,
    frames) of at most ``size`` frames that follow each other in the recording."""
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise ValueError(f"block must be an integer >= 1 (views per task), got {size!r}")
    out: list[tuple[int, list[int]]] = []
    for c, f in todo:
        if out and out[-1][0] == c and len(out[-1][1]) < size and out[-1][1][-1] == f - 1:
            out[-1][1].append(f)
        else:
            out.append((c, [f]))
    return out


def sampling_seed(dataset_seed: int, part: str) -> int:
    """The Cycles sampling seed of one part of a dataset: ``part`` is ``"recording <c>"`` or
    ``"extra <key>"``, a number in [0, 2**31) drawn from it and the dataset's ``seed``.

    Why each part has its own: with one seed for every render, a test view at a training pose
    would carry the very sampling-noise pattern of the training view there (the same pixels
    light up in both), a cue shared by the two recordings that no real robot's camera gives."""
    digest = hashlib.sha256(f"{int(dataset_seed)}/{part}".encode()).digest()
    return int.from_bytes(digest[:4], "little") & 0x7FFFFFFF


def render_frames(renderer, recording: int, condition, route, frames: Sequence[int]) -> list[tuple[int, bytes]]:
    """(frame, PNG bytes) of each of ``frames`` of ``route`` (a
    :class:`~sfaloc.world.trajectory.Trajectory`) of recording number ``recording`` under
    ``condition``, rendered by ``renderer`` in one call
    (:meth:`~sfaloc.world.render.Renderer.render_views`; its condition changed first when it is
    another) with the recording's own sampling seed (:func:`sampling_seed`). The one render loop
    of a dataset: in this process and in a cluster's worker (:mod:`sfaloc.world.dataset.cluster`)."""
    if renderer.condition != condition:
        renderer.apply_condition(condition)
    images = renderer.render_views([route.poses[f] for f in frames],
                                   seed=sampling_seed(renderer.seed, f"recording {int(recording)}"))
    return [(f, encode_png(img)) for f, img in zip(frames, images)]


def spec_renderer(spec, scene, threads: int):
    """The :class:`~sfaloc.world.render.Renderer` of dataset spec ``spec`` (its resolution,
    samples, seed, camera height) for ``scene`` (``make_plan(spec)``'s), with ``threads`` Blender
    threads (the images do not depend on them)."""
    from sfaloc.world.render import Renderer

    return Renderer(scene, resolution=spec.resolution, spp=spec.spp, threads=threads, seed=spec.seed,
                    camera_height=spec.camera_height)


def render_top(renderer, conditions) -> tuple[bytes, tuple[float, ...]]:
    """(PNG bytes, extent (xmin, xmax, ymin, ymax) in metres) of the dataset's top view, under its
    first recording's condition."""
    renderer.apply_condition(conditions[0])
    img, extent = renderer.render_top_view()
    return encode_png(img), tuple(float(e) for e in extent)
