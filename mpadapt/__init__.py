"""mpadapt: adapt movement primitives to contexts they were never trained for.

The core maths of the thesis "Context-driven Movement Primitive Adaptation":
Gaussians (A.1-A.6), radial-basis primitives learned from demonstrations (2.1),
KL-regularised REPS (A.12-A.26) and the two-sub-policy Adapter (Algorithm 1,
eq. 2.3-2.9, A.27-A.41), the linear combination of primitives (2.10) and ProMP
blending (A.10-A.11).
"""

from . import tasks
from .adapter import Adapter
from .combination import ActivationMap, blend, combine
from .gaussian import Gaussian, pin_dimensions, repair_covariance, scale_variances, weighted_moments
from .primitives import RBFBasis, fit_weights, learn_demo_policy
from .reps import REPS

__version__ = "0.1.0"

__all__ = [
    "Gaussian", "pin_dimensions", "repair_covariance", "scale_variances", "weighted_moments",
    "RBFBasis", "fit_weights", "learn_demo_policy",
    "ActivationMap", "blend", "combine",
    "REPS", "Adapter", "tasks",
]
