"""A dataset's render loop, shared by this process and a cluster's workers: the views still to
render cut into blocks of contiguous views of one recording, and a block rendered in one call."""
from __future__ import annotations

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


def render_frames(renderer, condition, route, frames: Sequence[int]) -> list[tuple[int, bytes]]:
    """(frame, PNG bytes) of each of ``frames`` of ``route`` (a
    :class:`~sfaloc.world.trajectory.Trajectory`) under ``condition``, rendered by ``renderer`` in
    one call (:meth:`~sfaloc.world.render.Renderer.render_views`; its condition changed first
    when it is another). The one render loop of a dataset: in this process and in a cluster's
    worker (:mod:`sfaloc.world.dataset.cluster`)."""
    if renderer.condition != condition:
        renderer.apply_condition(condition)
    images = renderer.render_views([route.poses[f] for f in frames])
    return [(f, encode_png(img)) for f, img in zip(frames, images)]
