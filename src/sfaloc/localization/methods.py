"""The methods of the experiment as objects: what each one reads, how it is trained, how it answers.

A method has a name, the key of its rows in every table and of its results in the cache
(``fourier-position``, ``nn-hog-selected``, ...), and :func:`method_of` turns a name into a
:class:`Method`: the model it trains (its ``family``), the inputs it reads of a panorama, the
order of its training sequence, whether its settings are chosen on the training conditions, and
its readout. Every property is declared here, once (:data:`METHODS`); no other module reads it
off the spelling of a name. A row ``<method>+<readout>`` (ours: the paper's SFA models read out by
another map than its linear regression) is the method with that readout.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

__all__ = ["FAMILIES", "INPUTS", "METHODS", "Method", "find", "method_of", "method_names"]

#: What a method trains: the two-step SFA model on Fourier features, the hierarchical SFA network
#: on raw panoramas, PCA (a model with no slowness), or nothing (a nearest-neighbour map of the
#: training views).
FAMILIES = ("fourier", "hierarchical", "pca", "nn")
#: What a method reads of a panorama (:func:`sfaloc.localization.experiment.panorama_inputs`).
INPUTS = ("fourier", "hog", "raw")
#: The orders of a training sequence (:func:`sfaloc.localization.reorder.build_sequence`).
ORDERINGS = ("position", "concatenated", "shuffled")


@dataclass(frozen=True)
class Method:
    """One method of the experiment (see the module docstring).

    Attributes:
        name: its name in the tables, the results and the cache (``<base>+<readout>`` for another
            readout than the paper's).
        family: what it trains (:data:`FAMILIES`).
        inputs: what it reads of a panorama (:data:`INPUTS`).
        ordering: the order of its training sequence (:data:`ORDERINGS`; a map and PCA ignore the
            order, and are given the recordings one after another).
        selects: a map whose neighbours, normalisation (and bands) are chosen on the training
            conditions (:func:`sfaloc.localization.selection.grid`).
        takes_readouts: one of the paper's SFA models, which notebook 06 also reads out by other
            maps (``readouts``: rows ``<name>+<readout>``).
        readout: how its outputs become a position (``"linear"``: the paper's regression; a map
            has none and answers with its nearest views).
    """

    name: str
    family: str
    inputs: str
    ordering: str = "concatenated"
    selects: bool = False
    takes_readouts: bool = False
    readout: str = "linear"

    def __post_init__(self):
        for field, value, allowed in (("family", self.family, FAMILIES), ("inputs", self.inputs, INPUTS),
                                      ("ordering", self.ordering, ORDERINGS)):
            if value not in allowed:
                raise ValueError(f"method {self.name!r}: {field} must be one of {', '.join(allowed)}, got {value!r}")

    @property
    def base(self) -> str:
        """The name without its readout (``fourier-position`` of ``fourier-position+codebook``)."""
        return self.name.partition("+")[0]

    @property
    def is_sfa(self) -> bool:
        """Whether it trains an SFA model (cached apart from its readout)."""
        return self.family in ("fourier", "hierarchical")

    @property
    def is_map(self) -> bool:
        """Whether it answers with the positions of its nearest training views (no model)."""
        return self.family == "nn"

    @property
    def is_paper_model(self) -> bool:
        """Whether it is one of the paper's models or controls with the paper's readout."""
        return self.is_sfa and self.readout == "linear"


#: Every method of the experiment, in the order of the tables.
METHODS: dict[str, Method] = {m.name: m for m in (
    Method("fourier-position", "fourier", "fourier", "position", takes_readouts=True),
    Method("fourier-concatenated", "fourier", "fourier", "concatenated"),
    Method("fourier-shuffled", "fourier", "fourier", "shuffled"),
    Method("hierarchical-position", "hierarchical", "raw", "position", takes_readouts=True),
    Method("hierarchical-concatenated", "hierarchical", "raw", "concatenated"),
    Method("nn-fourier", "nn", "fourier"),
    Method("nn-fourier-selected", "nn", "fourier", selects=True),
    Method("nn-hog-selected", "nn", "hog", selects=True),
    Method("pca-fourier", "pca", "fourier"),
)}


def method_names() -> tuple[str, ...]:
    """The names of :data:`METHODS`, in order."""
    return tuple(METHODS)


def method_of(name: str) -> Method:
    """The :class:`Method` of a name: one of :data:`METHODS`, or ``<method>+<readout>`` (that
    method with another readout, for a method that takes them). ``ValueError`` names what is
    known when the name is not."""
    base, plus, readout = str(name).partition("+")
    if base not in METHODS:
        raise ValueError(f"unknown method {name!r}; methods: {', '.join(METHODS)} (and <method>+<readout> "
                         "for " + ", ".join(m.name for m in METHODS.values() if m.takes_readouts) + ")")
    m = METHODS[base]
    if not plus:
        return m
    from sfaloc.localization.readout import READOUTS

    if not m.takes_readouts or readout not in READOUTS:
        raise ValueError(f"unknown method {name!r}: another readout is for "
                         + ", ".join(x.name for x in METHODS.values() if x.takes_readouts)
                         + f", and readouts are {', '.join(READOUTS)}")
    return replace(m, name=name, readout=readout)


def find(name: str) -> Method | None:
    """:func:`method_of` for a row name that may be no method's (a control's label such as
    ``"fourier-position n=9"``): its :class:`Method`, or None."""
    try:
        return method_of(name)
    except ValueError:
        return None
