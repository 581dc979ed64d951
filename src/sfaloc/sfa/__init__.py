"""A small Slow Feature Analysis library: linear, quadratic, two-step and hierarchical models.

It knows nothing of robots, images of gardens or positions: it takes time series and learns
the slowest functions of them. The localization layer (:mod:`sfaloc.localization`) uses it.

Modules, each importing only those above it in this list:

* :mod:`~sfaloc.sfa.base`: the model base class :class:`SFAModel`, the saved-file format
  (``FORMAT_VERSION``), the input checks;
* :mod:`~sfaloc.sfa.moments`: :class:`MomentAccumulator`, covariances of x and of its time
  derivative accumulated batch by batch;
* :mod:`~sfaloc.sfa.solver`: :func:`solve_sfa`, the generalized eigenproblem from two matrices;
* :mod:`~sfaloc.sfa.expansion`: :func:`quadratic_expansion`, :func:`expanded_dim`;
* :mod:`~sfaloc.sfa.linear`: :class:`LinearSFA`, :class:`QuadraticSFA`, :class:`TwoStepSFA`;
* :mod:`~sfaloc.sfa.hierarchy`: the hierarchical network on panoramas (``HierarchicalSFA``);
* :mod:`~sfaloc.sfa.models`: :func:`load_model` and the registry of model classes.

(:mod:`~sfaloc.sfa.mdp_compat` imports MDP, for the tests and benchmarks that compare with it.)
"""

from sfaloc.sfa.base import FORMAT_VERSION, ModelFileError, SFAModel
from sfaloc.sfa.expansion import expanded_dim, quadratic_expansion
from sfaloc.sfa.linear import LinearSFA, QuadraticSFA, TwoStepSFA, UnderdeterminedWarning
from sfaloc.sfa.models import load_model
from sfaloc.sfa.moments import MomentAccumulator
from sfaloc.sfa.solver import DEFAULT_RANK_THRESHOLD, solve_sfa

__all__ = ["LinearSFA", "QuadraticSFA", "TwoStepSFA", "quadratic_expansion", "expanded_dim",
           "load_model", "FORMAT_VERSION", "SFAModel", "ModelFileError", "MomentAccumulator",
           "solve_sfa", "DEFAULT_RANK_THRESHOLD", "UnderdeterminedWarning"]
