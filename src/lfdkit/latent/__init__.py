"""Latent-variable models: kernels, GP regression, GPLVM, shared scaled GPLVM (GPCCA), sparse GPLVM.

Notation: N training points, Q latent dimensions, D observed dimensions; ``X`` (N, Q), ``Y`` (N, D).
Hyperparameters live in log space; every model follows scikit-learn's habits (settings in
``__init__``, learned state with a trailing underscore, ``fit`` returns ``self``) and saves to
``.npz`` + JSON with a format version (:mod:`lfdkit.latent.modelio`).
"""

from lfdkit.latent.gp import GPRegression
from lfdkit.latent.gplvm import GPLVM, SharedGPLVM
from lfdkit.latent.kernels import RBF, Bias, Kernel, Linear, Sum, White, make_kernel

__all__ = ["GPLVM", "SharedGPLVM", "GPRegression", "Kernel", "RBF", "Linear", "Bias", "White", "Sum", "make_kernel"]
