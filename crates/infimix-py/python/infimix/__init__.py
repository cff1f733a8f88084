"""infimix: find every good solution, not one.

- :class:`DirichletProcessGaussianMixture`, a scikit-learn estimator: a
  Dirichlet-process mixture of Gaussians fitted by collapsed Gibbs sampling with
  split-merge moves or by variational inference, with sample weights.
- :class:`Problem`, the built-in problems (Himmelblau, CEC 2013, the robot
  tasks ``arm-reach`` and ``via-obstacle``) by name.
- :class:`Optimizer`, an ask/tell optimizer (pycma's shape) running infimix's
  policy-search algorithms, ``dp-reps`` by default, which finds and keeps every
  optimum of a multimodal objective.

The numerical work is done in Rust (the ``infimix`` crate) by ``infimix._core``.
"""

from ._core import __version__, algorithms, relative_weights
from .mixture import DirichletProcessGaussianMixture, expected_failed_checks
from .optimizer import OptimizeResult, Optimizer
from .problems import Problem

__all__ = [
    "DirichletProcessGaussianMixture",
    "OptimizeResult",
    "Optimizer",
    "Problem",
    "__version__",
    "algorithms",
    "expected_failed_checks",
    "relative_weights",
]
