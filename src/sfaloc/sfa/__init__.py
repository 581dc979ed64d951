"""A small Slow Feature Analysis library: linear, quadratic, two-step and hierarchical models.

It knows nothing of robots, images of gardens or positions: it takes time series and learns
the slowest functions of them. The localization layer (:mod:`sfaloc.localization`) uses it.
"""

from sfaloc.sfa.linear import (FORMAT_VERSION, LinearSFA, QuadraticSFA, TwoStepSFA, expanded_dim, load_model,
                               quadratic_expansion)

__all__ = ["LinearSFA", "QuadraticSFA", "TwoStepSFA", "quadratic_expansion", "expanded_dim",
           "load_model", "FORMAT_VERSION"]
