"""Loading saved models: the registry of model classes and :func:`load_model`.

The top of :mod:`sfaloc.sfa`: it imports the models (:mod:`~sfaloc.sfa.linear`,
:mod:`~sfaloc.sfa.hierarchy`) and nothing in the package imports it except the package face,
so a new model class is added here, in :data:`MODEL_CLASSES`, and nowhere below.
"""
from __future__ import annotations

import os

from sfaloc.sfa.base import ModelFileError, SFAModel, read_npz
from sfaloc.sfa.hierarchy import HierarchicalSFA
from sfaloc.sfa.linear import LinearSFA, QuadraticSFA, TwoStepSFA

# The class name stored in a file's metadata (``meta["class"]``) -> the class that reads it.
MODEL_CLASSES: dict[str, type[SFAModel]] = {
    cls.__name__: cls for cls in (LinearSFA, QuadraticSFA, TwoStepSFA, HierarchicalSFA)
}


def load_model(path) -> SFAModel:
    """Load any model saved by ``.save(path)`` (LinearSFA, QuadraticSFA, TwoStepSFA,
    HierarchicalSFA), dispatching on the class name stored in the file.

    Raises :class:`~sfaloc.sfa.base.ModelFileError` (a ValueError; for a missing file also a
    FileNotFoundError) with a one-line message naming the file if it is missing, empty,
    truncated, not an ``.npz``, not a saved sfaloc model, of another format version, of an
    unknown model class or lacks part of its model's state. Nothing is written.
    """
    meta, arrays = read_npz(path)
    name = os.fspath(path)
    cls_name = meta["class"]
    cls = MODEL_CLASSES.get(cls_name)
    if cls is None:
        raise ModelFileError(
            f"{name} holds a model of unknown class {cls_name!r} (this sfaloc loads "
            f"{', '.join(MODEL_CLASSES)}); load it with the code that saved it, or train and save it again"
        )
    try:
        return cls.from_state(meta, arrays)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise ModelFileError(
            f"{name} holds an incomplete or inconsistent {cls_name} ({type(exc).__name__}: {exc}); "
            "train and save it again"
        ) from exc


__all__ = ["load_model", "MODEL_CLASSES"]
