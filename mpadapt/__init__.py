"""mpadapt: adapt movement primitives to contexts they were never trained for.

The core maths of the thesis "Context-driven Movement Primitive Adaptation":
Gaussians (A.1-A.6), radial-basis primitives learned from demonstrations (2.1),
KL-regularised REPS (A.12-A.26) and the two-sub-policy Adapter (Algorithm 1,
eq. 2.3-2.9, A.27-A.41), the linear combination of primitives (2.10) and ProMP
blending (A.10-A.11).

The names below are imported on first use (PEP 562), so that ``import mpadapt.process`` (and the CLI)
does not load numpy: the command line pins BLAS to one thread through the environment
before numpy's OpenBLAS starts (a pool limited afterwards keeps a spinning thread).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # what type checkers and IDEs see; at run time the names load on first use
    from . import tasks
    from .adapter import Adapter
    from .combination import ActivationMap, blend, combine
    from .gaussian import Gaussian, pin_dimensions, repair_covariance, scale_variances, weighted_moments
    from .primitives import RBFBasis, fit_weights, learn_demo_policy
    from .reps import REPS

__version__ = "0.2.0"  # the one source of the version (pyproject.toml reads it; CHANGELOG.md)

#: public name -> the submodule that defines it
_EXPORTS = {
    "Gaussian": "gaussian", "pin_dimensions": "gaussian", "repair_covariance": "gaussian",
    "scale_variances": "gaussian", "weighted_moments": "gaussian",
    "RBFBasis": "primitives", "fit_weights": "primitives", "learn_demo_policy": "primitives",
    "ActivationMap": "combination", "blend": "combination", "combine": "combination",
    "REPS": "reps", "Adapter": "adapter",
}

__all__ = [  # the names of _EXPORTS and tasks (a literal, so that linters see the TYPE_CHECKING imports used)
    "Gaussian", "pin_dimensions", "repair_covariance", "scale_variances", "weighted_moments",
    "RBFBasis", "fit_weights", "learn_demo_policy",
    "ActivationMap", "blend", "combine",
    "REPS", "Adapter", "tasks",
]


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value  # later lookups skip __getattr__
        return value
    if not name.startswith("_"):  # a submodule (``mpadapt.reps``, ``mpadapt.tasks``), as an eager package has them
        try:
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise  # the submodule exists but imports something missing
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
