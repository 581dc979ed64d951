"""What every SFA model shares: the model base class, the saved-file format, the input checks.

The bottom of :mod:`sfaloc.sfa`: it imports no other module of the package, and the models
(:mod:`~sfaloc.sfa.linear`, :mod:`~sfaloc.sfa.hierarchy`) and the loader
(:mod:`~sfaloc.sfa.models`) build on it.

Saved-file format (``FORMAT_VERSION`` 1): one uncompressed ``.npz`` holding the model's arrays
and a JSON string ``__meta__`` with at least ``class`` (the model's class name) and
``format_version``, plus the model's parameters. Readable with ``np.load(..., allow_pickle=False)``.
A composite model stores each sub-model's arrays under a prefix (``step1/weights``) and its
metadata as a nested dict (:func:`prefixed`, :func:`unprefixed`). Bump ``FORMAT_VERSION`` by
hand when the layout changes: :func:`read_npz` refuses files of another version.
"""
from __future__ import annotations

import json
import os
import zipfile
import zlib

import numpy as np

from sfaloc import atomic

FORMAT_VERSION = 1

_RETRAIN = "train and save it again"


class ModelFileError(ValueError):
    """A file that cannot be loaded as a saved sfaloc model; the message names the file."""


class MissingModelFileError(ModelFileError, FileNotFoundError):
    """The model file does not exist (also a ``FileNotFoundError``)."""


# --------------------------------------------------------------------------------------------
# the model base class
# --------------------------------------------------------------------------------------------
class SFAModel:
    """Base class of the SFA models: the fit / transform / save contract.

    Shapes: rows are time steps, columns are signals. ``fit(x)`` takes one (T, D) array or a
    list of (T_i, D) arrays, each a separate sequence (no time derivative across their seams),
    and returns ``self``. ``transform(x)`` maps (T, D) -> (T, output_dim) float64, the slowest
    output first. (:class:`~sfaloc.sfa.hierarchy.HierarchicalSFA` takes (N, H, W) panoramas
    instead of (T, D).) After fitting: ``fitted_`` is True, ``input_dim_`` is D, ``delta_``
    holds the Delta values of the outputs (ascending, per unit time step), ``eta_`` the
    corresponding eta values.

    A subclass implements ``fit``, ``transform``, ``output_dim`` and the two halves of
    persistence: ``to_state() -> (meta, arrays)`` (JSON-serialisable dict, dict of arrays) and
    the classmethod ``from_state(meta, arrays)``, its inverse. ``save(path)`` writes that state
    with :func:`save_npz`; :func:`sfaloc.sfa.load_model` reads it back, dispatching on
    ``meta["class"]``.
    """

    def save(self, path) -> None:
        """Write the model to one ``.npz`` file (arrays + JSON metadata, no pickle)."""
        self._check_fitted("save")
        meta, arrays = self.to_state()
        save_npz(path, meta, arrays)

    def to_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """The fitted model as (JSON-serialisable metadata, named arrays)."""
        raise NotImplementedError

    @property
    def nbytes(self) -> int:
        """Bytes of the fitted model's arrays (those :meth:`save` writes): what a robot must store."""
        self._check_fitted("nbytes")
        return int(sum(np.asarray(a).nbytes for a in self.to_state()[1].values()))

    @classmethod
    def from_state(cls, meta: dict, arrays: dict[str, np.ndarray]) -> "SFAModel":
        """A fitted model from the output of :meth:`to_state`."""
        raise NotImplementedError

    def fit_transform(self, x) -> np.ndarray | list[np.ndarray]:
        """``fit(x)`` then ``transform(x)`` (a list in gives a list out)."""
        self.fit(x)
        if isinstance(x, (list, tuple)):
            return [self.transform(c) for c in x]
        return self.transform(x)

    def _check_input(self, x, what: str = "x", finite: bool = True) -> np.ndarray:
        """``x`` as an array after checking it fits the fitted model (shared by the models).

        ``finite=False`` leaves the NaN/inf check to :func:`check_output` (cheaper: the
        outputs are far fewer than the inputs, and a non-finite input always reaches them).
        """
        self._check_fitted("transform")
        x = np.asarray(x)
        if x.ndim != 2:
            raise ValueError(
                f"{what} has shape {x.shape}; transform needs a 2-D (T, {self.input_dim_}) array"
            )
        if x.shape[1] != self.input_dim_:
            raise ValueError(
                f"{what} has {x.shape[1]} columns but the model was trained on "
                f"{self.input_dim_}; pass data with the training data's columns"
            )
        if finite:
            check_finite(x, what)
        return x

    def _check_fitted(self, what: str) -> None:
        if not getattr(self, "fitted_", False):
            raise RuntimeError(
                f"{type(self).__name__} is not fitted yet; call .fit(x) before .{what}()"
            )


# --------------------------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------------------------
def as_chunks(x, what: str = "x") -> list[np.ndarray]:
    """``x`` (one (T, D) array or a list of them) as a list of 2-D arrays, one per sequence.

    Checks that every chunk is 2-D and numeric and that all have the same number of columns;
    the values are not copied or converted.
    """
    if isinstance(x, np.ndarray):
        chunks = [x]
    elif isinstance(x, (list, tuple)):
        if len(x) == 0:
            raise ValueError(f"{what} is an empty list; pass a (T, D) array or a list of them")
        chunks = [np.asarray(c) for c in x]
    else:
        chunks = [np.asarray(x)]
    dims = set()
    for i, c in enumerate(chunks):
        name = what if len(chunks) == 1 else f"{what}[{i}]"
        if c.ndim != 2:
            raise ValueError(
                f"{name} has shape {c.shape} (ndim {c.ndim}); SFA needs a 2-D array of shape "
                "(T, D): rows are time steps, columns are signals. Reshape it, e.g. "
                "x.reshape(len(x), -1), or pass a list of such arrays as chunks."
            )
        if not (np.issubdtype(c.dtype, np.number) or c.dtype == bool):
            raise ValueError(f"{name} has dtype {c.dtype}; pass numbers (float or integer)")
        dims.add(c.shape[1])
    if len(dims) > 1:
        raise ValueError(f"the chunks of {what} have different numbers of columns {sorted(dims)}")
    return chunks


def check_finite(b: np.ndarray, what: str) -> None:
    """Raise a ValueError naming ``what`` if the float array ``b`` holds NaN or inf."""
    if b.dtype.kind in "fc" and not np.isfinite(b).all():
        raise ValueError(
            f"{what} contains NaN or inf values; remove or interpolate them before SFA "
            "(e.g. np.nan_to_num or dropping those frames)"
        )


def check_output(y: np.ndarray, x: np.ndarray, what: str = "x") -> np.ndarray:
    """``y`` (the outputs for input ``x``) if finite; else the error for a non-finite ``x``,
    or, for a finite ``x``, an overflow error."""
    if not np.isfinite(y).all():
        check_finite(x, what)
        raise ValueError(f"the outputs overflowed although {what} is finite; {what} has values up to "
                         f"{np.abs(x).max():.3g}, far outside the training data's range: rescale it")
    return y


# --------------------------------------------------------------------------------------------
# the saved-file format
# --------------------------------------------------------------------------------------------
def save_npz(path, meta: dict, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` and ``meta`` (plus ``format_version``) atomically to the ``.npz`` ``path``."""
    meta = dict(meta, format_version=FORMAT_VERSION)
    arrays = dict(arrays)
    arrays["__meta__"] = np.array(json.dumps(meta, sort_keys=True))
    atomic.write_npz(path, **arrays)


def read_npz(path) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) of a file written by :func:`save_npz`; ``meta`` still has ``class``.

    Raises :class:`ModelFileError` (a ValueError), with a one-line message that names the
    file, for a missing, empty, truncated or non-``.npz`` file, one without sfaloc metadata,
    or one of another format version. Reads only: nothing is written or removed.
    """
    name = os.fspath(path)
    if not os.path.exists(name):
        raise MissingModelFileError(f"{name} does not exist; check the path, or {_RETRAIN}")
    if os.path.isdir(name):
        raise ModelFileError(f"{name} is a directory, not a saved sfaloc model file; pass the .npz file")
    if os.path.getsize(name) == 0:
        raise ModelFileError(f"{name} is empty (0 bytes), not a saved sfaloc model; {_RETRAIN}")
    with open(name, "rb") as fh:
        magic = fh.read(4)
    if magic != b"PK\x03\x04":  # every .npz is a zip archive
        if len(magic) < 4 and b"PK\x03\x04".startswith(magic):
            raise ModelFileError(f"{name} is truncated ({len(magic)} bytes); {_RETRAIN}")
        raise ModelFileError(f"{name} is not a saved sfaloc model (not an .npz archive); {_RETRAIN}")
    try:
        with np.load(name, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError) as exc:
        raise ModelFileError(f"{name} is truncated or damaged ({type(exc).__name__}: {exc}); "
                             f"{_RETRAIN}") from exc
    except ValueError as exc:  # e.g. pickled object arrays, which save_npz never writes
        raise ModelFileError(f"{name} is not a saved sfaloc model ({exc}); {_RETRAIN}") from exc
    if "__meta__" not in arrays:
        raise ModelFileError(f"{name} is not a saved sfaloc model (an .npz without the __meta__ entry "
                             f"that model.save writes); {_RETRAIN}")
    try:
        meta = json.loads(str(arrays.pop("__meta__")))
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{name} has a damaged __meta__ entry (not JSON: {exc}); {_RETRAIN}") from exc
    if not isinstance(meta, dict) or "class" not in meta:
        raise ModelFileError(f"{name} is not a saved sfaloc model (its __meta__ names no model class); "
                             f"{_RETRAIN}")
    v = meta.get("format_version")
    if v != FORMAT_VERSION:
        raise ModelFileError(
            f"{name} has model format version {v}, but this sfaloc reads version {FORMAT_VERSION}; "
            f"{_RETRAIN}, or load it with the sfaloc version that wrote it"
        )
    return meta, arrays


def prefixed(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """A sub-model's arrays as entries of its parent's file: ``k`` -> ``prefix/k``."""
    return {f"{prefix}/{k}": v for k, v in arrays.items()}


def unprefixed(arrays: dict[str, np.ndarray], prefix: str) -> dict[str, np.ndarray]:
    """The inverse of :func:`prefixed`: the entries under ``prefix/``, with the prefix removed."""
    p = prefix + "/"
    return {k[len(p):]: v for k, v in arrays.items() if k.startswith(p)}


__all__ = ["SFAModel", "ModelFileError", "MissingModelFileError", "FORMAT_VERSION", "as_chunks",
           "check_finite", "check_output", "save_npz", "read_npz", "prefixed", "unprefixed"]
