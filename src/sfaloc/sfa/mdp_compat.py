"""The one way this project imports MDP (the SFA library the paper's authors used).

MDP 3.6 was written against older NumPy/SciPy. On numpy >= 1.24 with scipy 1.11 its import
fails, because its scipy backend looks up ``scipy.random`` and ``scipy.typeDict``, aliases that
SciPy has since removed. We restore exactly those two aliases (pointing at the numpy objects
they always were) before the first ``import mdp``; with them MDP picks its scipy backend and
its own test suite passes. scipy must stay < 1.12 for this (pinned in requirements.lock).

MDP also wraps every scikit-learn estimator at import time when scikit-learn is installed,
which is slow and not needed here, so ``MDP_DISABLE_SKLEARN`` is set first.

Use ``from sfaloc.sfa.mdp_compat import mdp`` everywhere; never ``import mdp`` directly.
"""
from __future__ import annotations

import os

import numpy
import scipy

os.environ.setdefault("MDP_DISABLE_SKLEARN", "1")

if not hasattr(scipy, "random"):
    scipy.random = numpy.random  # type: ignore[attr-defined]
if not hasattr(scipy, "typeDict"):
    scipy.typeDict = numpy.sctypeDict  # type: ignore[attr-defined]

import mdp  # noqa: E402  (must come after the aliases above)

__all__ = ["mdp"]
