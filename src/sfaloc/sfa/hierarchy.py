"""Hierarchical SFA network on raw panoramas (the paper's "four-layer hierarchical SFA network").

The paper uses "the same parameter settings as in [14]" (Metka et al.); those are not in the
surviving text, so we follow the group's pattern (Franzius, Sprekeler & Wiskott 2007; the
Wiskott lab's RatLab ``train.py``), scaled to a 600 x 60 panorama:

* a switchboard cuts the layer's input grid into overlapping receptive fields;
* ONE node per layer (weights shared): it is trained on the patches of all positions, each
  position's patch sequence a separate chunk (no derivative across positions), which is what
  MDP's ``CloneLayer`` does;
* every node = linear SFA to ``hidden_dim`` (16) -> quadratic expansion -> additive Gaussian
  noise (training only, seeded) -> linear SFA to ``node_dim`` (16) -> clipping to +-``clip``;
* layers are trained bottom-up; the top node's ``output_dim`` (8) slowest outputs are returned.

Default geometry (:class:`HierarchyConfig`, grids are rows x columns, fields height x width;
node dims 16, not the group's ~32: see the comment at ``HierarchyConfig.hidden_dim``):

=====  =================  ===============  ===========  =============  ==============
layer  input grid         field            stride       output grid    node input dim
=====  =================  ===============  ===========  =============  ==============
1      60 x 600 px x 1    10 x 20 px       5 x 10 px    11 x 60        200
2      11 x 60 x 16       3 x 6 nodes      2 x 3        5 x 20         288
3      5 x 20 x 16        3 x 8 nodes      2 x 4        2 x 5          384
4      2 x 5 x 16         2 x 5 (all)      2 x 5        1 x 1          160 -> 8 outputs
=====  =================  ===============  ===========  =============  ==============

Horizontally the panorama is a full 360 degree view, so with ``wrap=True`` (default) the fields
wrap around circularly: columns need ``W % stride == 0`` and give ``W / stride`` positions
(the last field of layer 1 covers columns 590..599 and 0..9). Vertically there is no wrap:
``(H - field) % stride == 0`` and ``(H - field) / stride + 1`` rows. Horizontal fields overlap
by exactly half; vertical fields of layers 2 and 3 (3 with stride 2) overlap by one of three.
With ``wrap=False`` horizontally the same rule as vertically applies (MDP's
``Rectangular2dSwitchboard``); then layer 1 would need e.g. field 20 stride 10 -> 59 columns.

Simulated rotation (``n_rotations`` > 1): every training frame is followed by its circularly
shifted copies (shifts k * W / n_rotations columns, k = 1 .. n_rotations - 1), so that yaw
changes fast in the training sequence and the network learns to ignore it.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Iterator

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from sfaloc.sfa.base import SFAModel, prefixed, unprefixed
from sfaloc.sfa.expansion import quadratic_expansion
from sfaloc.sfa.linear import LinearSFA
from sfaloc.sfa.solver import DEFAULT_RANK_THRESHOLD


@dataclass(frozen=True)
class HierarchyConfig:
    """Geometry and node parameters of :class:`HierarchicalSFA` (see the module docstring table).

    ==================  ==========================================  ==========================
    field               meaning                                     default
    ==================  ==========================================  ==========================
    image_shape         panorama (height, width) in px               (60, 600)
    fields              receptive field (rows, cols) per layer,      ((10, 20), (3, 6),
                        in px for layer 1, in nodes above            (3, 8), (2, 5))
    strides             field spacing (rows, cols) per layer         ((5, 10), (2, 3),
                                                                     (2, 4), (2, 5))
    wrap                circular wrap of columns (360 deg panorama)  True
    hidden_dim          linear SFA dims before the expansion         16 (see below)
    node_dim            outputs of every node below the top          16
    output_dim          slowest outputs of the top node (returned)   8
    noise_std           std of the additive Gaussian noise on the    0.05
                        expanded signal (training only; its
                        variance is unit, so this is 5 %)
    clip                node outputs clipped to [-clip, clip]        64.0
                        (Franzius et al. 2007); None: no clipping
    n_rotations         simulated rotations per training frame       1 (none)
    max_train_positions train each shared node on at most this many  None (all)
                        seeded random positions (speed); None: all
    rank_threshold      relative whitening threshold of every SFA    1e-10
    ==================  ==========================================  ==========================
    """

    image_shape: tuple[int, int] = (60, 600)
    fields: tuple[tuple[int, int], ...] = ((10, 20), (3, 6), (3, 8), (2, 5))
    strides: tuple[tuple[int, int], ...] = ((5, 10), (2, 3), (2, 4), (2, 5))
    wrap: bool = True
    # Our choice: the group's networks use ~32 dims per node (docs/paper-notes.md), but then the
    # top node expands 32 -> 560 quadratic monomials, more than the 279 images of one recording
    # (or the 300 of the quick set's 3 conditions): SFA overfits, the training outputs are
    # perfectly slow and the test error explodes (a comparison on the quick data, training on
    # 3 conditions and testing on the 4th); 16 dims also train in a fraction of the time.
    hidden_dim: int = 16
    node_dim: int = 16
    output_dim: int = 8
    noise_std: float = 0.05
    clip: float | None = 64.0
    n_rotations: int = 1
    max_train_positions: int | None = None
    rank_threshold: float = DEFAULT_RANK_THRESHOLD

    def __post_init__(self):
        object.__setattr__(self, "image_shape", tuple(int(v) for v in self.image_shape))
        object.__setattr__(self, "fields", tuple(tuple(int(v) for v in f) for f in self.fields))
        object.__setattr__(self, "strides", tuple(tuple(int(v) for v in s) for s in self.strides))
        if len(self.fields) != len(self.strides) or not self.fields:
            raise ValueError("fields and strides need one (rows, cols) pair per layer, same length")
        if self.n_rotations < 1:
            raise ValueError(f"n_rotations must be >= 1, got {self.n_rotations}")
        self.grids()  # validates the tiling

    def grids(self) -> list[tuple[int, int]]:
        """Grid (rows, cols) after each layer; raises ValueError if a layer does not tile."""
        h, w = self.image_shape
        out = []
        for li, ((fh, fw), (sh, sw)) in enumerate(zip(self.fields, self.strides)):
            nr = _n_positions(h, fh, sh, False, f"layer {li + 1} rows")
            nc = _n_positions(w, fw, sw, self.wrap, f"layer {li + 1} columns")
            out.append((nr, nc))
            h, w = nr, nc
        if out[-1] != (1, 1):
            raise ValueError(
                f"the top layer must end in one node, but the last grid is {out[-1]}; make the "
                "last layer's field cover its whole input grid"
            )
        return out

    def input_dims(self) -> list[int]:
        """Input dimension of the node of each layer."""
        dims, c = [], 1
        for li, (fh, fw) in enumerate(self.fields):
            dims.append(fh * fw * c)
            c = self.node_dim
        return dims

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "HierarchyConfig":
        return cls(**d)


def _n_positions(size: int, f: int, s: int, wrap: bool, what: str) -> int:
    if f < 1 or s < 1:
        raise ValueError(f"{what}: field and stride must be >= 1 (got {f}, {s})")
    if wrap:
        if size % s or f < s or f > size:
            raise ValueError(
                f"{what}: with circular wrap the size {size} must be a multiple of the stride "
                f"{s} and stride <= field {f} <= size"
            )
        return size // s
    if f > size or (size - f) % s:
        raise ValueError(
            f"{what}: field {f} with stride {s} does not tile {size} exactly; need "
            f"(size - field) % stride == 0"
        )
    return (size - f) // s + 1


def extract_patches(a: np.ndarray, field: tuple[int, int], stride: tuple[int, int],
                    wrap: bool) -> np.ndarray:
    """Receptive fields of ``a`` (N, H, W, C) as a strided view (N, rows, cols, fh, fw, C).

    With ``wrap`` the columns are padded circularly by ``fw - sw`` (one small copy of ``a``);
    otherwise no copy is made. Patch (i, j) covers rows i*sh .. i*sh+fh-1 and columns
    j*sw .. j*sw+fw-1 (mod W if wrapping).
    """
    (fh, fw), (sh, sw) = field, stride
    if wrap and fw > sw:
        a = np.concatenate([a, a[:, :, : fw - sw]], axis=2)
    v = sliding_window_view(a, (fh, fw), axis=(1, 2))  # (N, H', W', C, fh, fw)
    v = v[:, ::sh, ::sw]
    return v.transpose(0, 1, 2, 4, 5, 3)


def rotated_copies(panoramas: np.ndarray, n_rotations: int) -> np.ndarray:
    """Interleave each frame with its circular shifts by k * W / n (k = 0 .. n - 1)."""
    if n_rotations == 1:
        return panoramas
    n, h, w = panoramas.shape[:3]
    out = np.empty((n, n_rotations) + panoramas.shape[1:], dtype=panoramas.dtype)
    for k in range(n_rotations):
        out[:, k] = np.roll(panoramas, (k * w) // n_rotations, axis=2)
    return out.reshape((n * n_rotations,) + panoramas.shape[1:])


class _Node:
    """One shared node: LinearSFA -> quadratic expansion -> noise -> LinearSFA -> clip."""

    def __init__(self, hidden_dim, out_dim, noise_std, clip, rank_threshold, seed):
        self.sfa1 = LinearSFA(hidden_dim, rank_threshold)
        self.sfa2 = LinearSFA(out_dim, rank_threshold)
        self.noise_std, self.clip, self.seed = float(noise_std), clip, int(seed)

    def _hidden(self, x):
        return quadratic_expansion(self.sfa1.project(x))

    def fit(self, chunk_iter_factory) -> None:
        """``chunk_iter_factory()`` yields the (T, D) chunks; called twice (two passes)."""
        for c in chunk_iter_factory():
            self.sfa1.partial_fit(c)
        self.sfa1.finish_fit()
        rng = np.random.default_rng(self.seed)
        for c in chunk_iter_factory():
            h = self._hidden(c)
            e = h
            if self.noise_std > 0:
                # std * z + h, in the noise's buffer: the same sum, bit for bit, as h + std * z
                e = rng.standard_normal(h.shape)
                e *= self.noise_std
                e += h
            self.sfa2.partial_fit(e)
        self.sfa2.finish_fit()

    def output(self, hidden: np.ndarray) -> np.ndarray:
        """(T, E) expanded signal (:meth:`_hidden`) -> (T, out_dim) node outputs, clipped."""
        y = self.sfa2.project(hidden)
        if self.clip is not None:
            np.clip(y, -self.clip, self.clip, out=y)
        return y

    def transform(self, x) -> np.ndarray:
        return self.output(self._hidden(x))


class HierarchicalSFA(SFAModel):
    """Four-layer hierarchical SFA network on raw grey panoramas (N, H, W) -> (N, output_dim).

    ``fit(panoramas)`` takes one (N, H, W) array (uint8 or float) or a list of them (separate
    sequences: no derivative across their seams). ``fit(..., n_rotations=k)`` overrides the
    config's simulated rotation. ``timings_`` (seconds per layer) is set after fit.
    """

    def __init__(self, config: HierarchyConfig | None = None, seed: int = 0, verbose: bool = False):
        self.config = config if config is not None else HierarchyConfig()
        self.seed = int(seed)
        self.verbose = bool(verbose)
        self.fitted_ = False

    @property
    def output_dim(self) -> int:
        return self.config.output_dim

    @property
    def delta_(self) -> np.ndarray:
        self._check_fitted("delta_")
        return self.nodes_[-1].sfa2.delta_

    @property
    def eta_(self) -> np.ndarray:
        self._check_fitted("eta_")
        return self.nodes_[-1].sfa2.eta_

    def _check_panoramas(self, p, what="panoramas") -> np.ndarray:
        p = np.asarray(p)
        h, w = self.config.image_shape
        if p.ndim != 3 or p.shape[1:] != (h, w):
            raise ValueError(
                f"{what} has shape {p.shape}; expected (N, {h}, {w}) grey panoramas (N frames "
                f"of height {h}, width {w}); set HierarchyConfig(image_shape=...) for other sizes"
            )
        if p.dtype.kind in "fc" and not np.isfinite(p).all():
            raise ValueError(f"{what} contains NaN or inf values")
        return p

    def _make_node(self, li: int) -> _Node:
        c = self.config
        last = li == len(c.fields) - 1
        return _Node(c.hidden_dim, c.output_dim if last else c.node_dim, c.noise_std, c.clip,
                     c.rank_threshold, self.seed * 1000 + li)

    def fit(self, panoramas, n_rotations: int | None = None) -> "HierarchicalSFA":
        c = self.config
        nrot = c.n_rotations if n_rotations is None else int(n_rotations)
        if nrot < 1:
            raise ValueError(f"n_rotations must be >= 1, got {nrot}")
        chunks = panoramas if isinstance(panoramas, (list, tuple)) else [panoramas]
        if not chunks:
            raise ValueError("panoramas is an empty list")
        chunks = [self._check_panoramas(p, "panoramas" if len(chunks) == 1 else f"panoramas[{i}]")
                  for i, p in enumerate(chunks)]
        for i, p in enumerate(chunks):
            if p.shape[0] * nrot < 2:
                raise ValueError(f"panoramas[{i}] has {p.shape[0]} frame(s); need >= 2 per sequence")
        # layer inputs as (N, H, W, C); layer 1 keeps the input dtype (uint8 stays small)
        acts = [rotated_copies(p, nrot)[..., None] for p in chunks]
        grids = c.grids()
        rng = np.random.default_rng(self.seed)
        self.nodes_, self.timings_ = [], []
        for li, (fld, std) in enumerate(zip(c.fields, c.strides)):
            t0 = time.perf_counter()
            views = [extract_patches(a, fld, std, c.wrap) for a in acts]
            nr, nc = grids[li]
            pos = [(i, j) for i in range(nr) for j in range(nc)]
            if c.max_train_positions is not None and len(pos) > c.max_train_positions:
                sel = np.sort(rng.choice(len(pos), c.max_train_positions, replace=False))
                pos = [pos[k] for k in sel]

            def chunk_iter(views=views, pos=pos) -> Iterator[np.ndarray]:
                for v in views:
                    n = v.shape[0]
                    for i, j in pos:
                        yield v[:, i, j].reshape(n, -1)

            node = self._make_node(li)
            # the layer's output projects and expands each training patch again: keeping the
            # second pass's expansions would cost up to 512 MiB and save no time (docs/measurements.md)
            node.fit(chunk_iter)
            self.nodes_.append(node)
            acts = [self._layer_out(node, v, nr, nc) for v in views]
            self.timings_.append(time.perf_counter() - t0)
            if self.verbose:
                print(f"layer {li + 1}: grid {nr}x{nc}, node input {views[0][0, 0, 0].size}, "
                      f"{self.timings_[-1]:.1f} s", flush=True)
        self.input_shape_ = tuple(c.image_shape)
        self.input_dim_ = int(np.prod(c.image_shape))
        self.fitted_ = True
        return self

    @staticmethod
    def _layer_out(node: _Node, v: np.ndarray, nr: int, nc: int) -> np.ndarray:
        """The node's outputs at every position of the (N, nr, nc, ...) patch view ``v`` ->
        (N, nr, nc, out_dim) float32."""
        n = v.shape[0]
        out = np.empty((n, nr, nc, node.sfa2.weights_.shape[1]), dtype=np.float32)
        for i in range(nr):
            for j in range(nc):
                out[:, i, j] = node.transform(v[:, i, j].reshape(n, -1))
        return out

    def transform(self, panoramas) -> np.ndarray:
        """Slowest ``output_dim`` outputs of the top node: (N, H, W) -> (N, output_dim)."""
        self._check_fitted("transform")
        if isinstance(panoramas, (list, tuple)):
            return [self.transform(p) for p in panoramas]
        a = self._check_panoramas(panoramas)[..., None]
        c = self.config
        for node, fld, std, (nr, nc) in zip(self.nodes_, c.fields, c.strides, c.grids()):
            a = self._layer_out(node, extract_patches(a, fld, std, c.wrap), nr, nc)
        return a.reshape(a.shape[0], -1).astype(np.float64)

    # -- persistence -----------------------------------------------------------------------
    def to_state(self):
        meta = {"class": "HierarchicalSFA", "seed": self.seed, "config": self.config.to_dict(),
                "nodes": []}
        arrays = {}
        for li, nd in enumerate(self.nodes_):
            m1, a1 = nd.sfa1.to_state()
            m2, a2 = nd.sfa2.to_state()
            meta["nodes"].append({"sfa1": m1, "sfa2": m2})
            arrays.update(prefixed(a1, f"layer{li}/sfa1"))
            arrays.update(prefixed(a2, f"layer{li}/sfa2"))
        return meta, arrays

    @classmethod
    def from_state(cls, meta, arrays):
        cfg = HierarchyConfig.from_dict(meta["config"])
        h = cls(cfg, seed=meta["seed"])
        h.nodes_ = []
        for li, nm in enumerate(meta["nodes"]):
            nd = h._make_node(li)
            nd.sfa1 = LinearSFA.from_state(nm["sfa1"], unprefixed(arrays, f"layer{li}/sfa1"))
            nd.sfa2 = LinearSFA.from_state(nm["sfa2"], unprefixed(arrays, f"layer{li}/sfa2"))
            h.nodes_.append(nd)
        h.input_shape_ = tuple(cfg.image_shape)
        h.input_dim_ = int(np.prod(cfg.image_shape))
        h.fitted_ = True
        return h


__all__ = ["HierarchyConfig", "HierarchicalSFA", "extract_patches", "rotated_copies"]
