"""Immutable multivariate Gaussians and the covariance numerics behind them (two private modules, re-exported).

A :class:`Gaussian` may be *pinned* along coordinate axes: a dimension whose variance is exactly zero (and whose
row and column of the covariance are zero) is a point mass at its mean.  That is how a broken joint (thesis
4.1.2) is represented: its weights are always zero, in samples and in the policy.

The two private modules are re-exported here, so ``from mpadapt.gaussian import X`` is the one import path:

- :mod:`mpadapt.gaussian._distribution`: :class:`Gaussian` (sampling, densities, KL divergences, eq. A.1-A.6),
  :func:`weighted_moments` (eq. 2.9), :func:`pin_dimensions`, :func:`scale_variances`;
- :mod:`mpadapt.gaussian._covariance`: certification and repair of covariances (:func:`factor_or_repair`,
  :func:`repair_covariance`, :class:`PSDRepair`) and :func:`lower_triangular_inverse`.
"""

from __future__ import annotations

from ._covariance import (  # noqa: F401 -- the private helpers for the benchmarks and tests that time them
    PSDRepair,
    _bounded_jitter,
    _clearly_well_conditioned,
    _eig_max_lower,
    _eig_min_upper,
    _eigen_jitter,
    _factor_check,
    _frobenius_inner,
    _jittered,
    _norm_inf,
    _potrf,
    _sum_of_squares,
    factor_or_repair,
    lower_triangular_inverse,
    repair_covariance,
)
from ._distribution import (
    Gaussian,
    pin_dimensions,
    scale_variances,
    squared_norms,
    unbiased_normaliser,
    weighted_moments,
)

__all__ = ["Gaussian", "PSDRepair", "pin_dimensions", "repair_covariance", "scale_variances", "weighted_moments",
           "factor_or_repair", "lower_triangular_inverse", "squared_norms", "unbiased_normaliser"]

for _name in __all__:  # the public names belong to this module (API reference, pickles, reprs), as numpy's do
    globals()[_name].__module__ = __name__
del _name
