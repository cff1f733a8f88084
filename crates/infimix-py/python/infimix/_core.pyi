"""Types of ``infimix._core``, the compiled half of infimix (``src/lib.rs``).

Arrays are numpy float64 arrays unless said otherwise; the functions read
(n, d) matrices as C-contiguous float64 and raise ValueError for anything else.
The Python classes in ``infimix`` (``Optimizer``, ``Problem``,
``DirichletProcessGaussianMixture``) are the public API; this module is what
they call.
"""

import os
from collections.abc import Callable, Sequence
from typing import TypedDict, final, type_check_only

from typing_extensions import TypeAlias

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "fit_mixture",
    "mixture_log_joint",
    "mixture_sample",
    "check_bounds",
    "algorithms",
    "weight_scale_warning",
    "repeated_rows_warning",
    "relative_weights",
    "AskTellRun",
    "BuiltinProblem",
    "__version__",
]

__version__: str

# What a Rust Vec<f64> argument accepts: a sequence of numbers (list, tuple) or
# a 1-D numpy array (not any iterable: a generator is a TypeError).
_Floats: TypeAlias = Sequence[float] | NDArray[np.float64]

@type_check_only
class _FitResult(TypedDict):
    """What :func:`fit_mixture` returns."""

    weights: NDArray[np.float64]
    means: NDArray[np.float64]
    covariances: NDArray[np.float64]
    labels: NDArray[np.uintp]
    alpha: float
    n_iter: int
    converged: bool | None
    lower_bound: float | None
    log_joint: float | None
    chosen_sweep: int | None
    trace: NDArray[np.float64]
    mean_prior: NDArray[np.float64]
    mean_precision_prior: float
    degrees_of_freedom_prior: float
    covariance_prior: NDArray[np.float64]

def fit_mixture(
    x: NDArray[np.float64],
    sample_weight: NDArray[np.float64] | None,
    *,
    method: str,
    seed: int,
    max_iter: int,
    tol: float,
    n_components: int,
    alpha: float | None,
    alpha_prior: tuple[float, float],
    mean_prior: _Floats | None,
    mean_precision_prior: float | None,
    covariance_prior: NDArray[np.float64] | None,
    degrees_of_freedom_prior: float | None,
    sampler: str,
    split_merge: str,
    estimate: str,
    prune_fraction: float,
    merge_trials: int,
    n_init: int,
    init_labels: Sequence[int] | None = None,
    init_responsibilities: NDArray[np.float64] | None = None,
) -> _FitResult:
    """Fits a Dirichlet-process mixture of Gaussians to the rows of ``x``
    (``method``: ``"gibbs"`` or ``"vi"``)."""

def mixture_log_joint(
    weights: NDArray[np.float64],
    means: NDArray[np.float64],
    covariances: NDArray[np.float64],
    x: NDArray[np.float64],
) -> NDArray[np.float64]:
    """ln pi_k + ln N(x_i | mu_k, Sigma_k) for every row x_i and component k: (n, K)."""

def mixture_sample(
    weights: NDArray[np.float64],
    means: NDArray[np.float64],
    covariances: NDArray[np.float64],
    n: int,
    seed: int,
) -> tuple[NDArray[np.float64], NDArray[np.uintp]]:
    """``n`` draws from the mixture: the points (n, d) and their components (n,)."""

def check_bounds(lower: _Floats, upper: _Floats) -> None:
    """Raises ValueError unless (lower, upper) is a valid search box."""

def algorithms() -> list[str]:
    """The names of the algorithms and presets."""

def weight_scale_warning(w: NDArray[np.float64]) -> str | None:
    """The warning for weights that sum to less than half the number of
    weighted points, or None."""

def repeated_rows_warning(
    x: NDArray[np.float64], sample_weight: NDArray[np.float64] | None = None
) -> str | None:
    """The warning for data of which at least 5% of the rows repeat an
    earlier row exactly (coordinates on a lattice left out), or None."""

def relative_weights(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Relative weights rescaled to multiplicities that sum to the number of
    points with positive weight (their ratios kept)."""

@final
class AskTellRun:
    """One ask/tell run of a policy-search algorithm (the library's Session)."""

    def __new__(cls, algo: str, config_json: str) -> AskTellRun: ...
    def ask(self) -> NDArray[np.float64]:
        """The next batch, (n, d); (0, d) once the run has finished."""
    def tell(self, rewards: NDArray[np.float64]) -> None:
        """The rewards (maximised) of the pending batch, in the asked order."""
    def step(self, evaluate: Callable[[NDArray[np.float64]], _Floats]) -> bool:
        """One iteration: ask, ``evaluate(X)`` for the rewards, tell. False
        once the run has finished."""
    def pending(self) -> int | None:
        """The points asked and not yet told (None when nothing is pending)."""
    def stop_reasons(self) -> list[tuple[str, str]]:
        """Why the run stopped, as (name, description) pairs."""
    def solutions(
        self,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Points (m, d), estimated rewards (m,) and weights (m,), best first."""
    def best(self) -> tuple[NDArray[np.float64], float] | None:
        """The best evaluated point and its reward, or None."""
    def evaluations(self) -> int: ...
    def iterations(self) -> int: ...
    def algorithm(self) -> str: ...
    def seed(self) -> int: ...
    def config_json(self) -> str: ...
    def to_bytes(self) -> bytes:
        """The complete state: the text of an infimix state file."""
    @staticmethod
    def from_bytes(data: bytes) -> AskTellRun:
        """The run saved by :meth:`to_bytes` (or any infimix state file)."""

@final
class BuiltinProblem:
    """A built-in problem by name, maximised."""

    def __new__(cls, name: str, cec_data: str | os.PathLike[str] | None = None) -> BuiltinProblem: ...
    @property
    def name(self) -> str: ...
    @property
    def dim(self) -> int: ...
    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The search box as (lower, upper)."""
    def evaluate(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The reward of every row of ``x``, an (n, dim) array."""
    def known_optima(self) -> NDArray[np.float64] | None: ...
    def best_value(self) -> float | None: ...
    def solution_class(self, x: _Floats) -> str | None: ...
