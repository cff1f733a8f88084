"""The built-in problems of ``infimix solve --problem NAME``, from Python."""

from __future__ import annotations

import os
from typing import Sequence, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core


class Problem:
    """A built-in problem by name, as the library defines it: maximised.

    Names: ``himmelblau``, ``camel``, ``cec2013:P`` (P = 1..20; problems 11 to
    20 read the benchmark's data from ``cec_data`` or the environment variable
    ``INFIMIX_CEC2013_DATA``), ``arm-reach`` (two links), ``arm-reach:N``,
    ``via-obstacle`` (10 parameters) and ``via-obstacle:2`` (20 parameters).

    A problem has ``lb`` and ``ub`` like ``scipy.optimize.Bounds``, so it can be
    given to :class:`infimix.Optimizer` as its bounds; its values are rewards
    to maximise, so use ``maximize=True``::

        p = infimix.Problem("arm-reach")
        opt = infimix.Optimizer(p, seed=0, maximize=True)
        result = opt.optimize(p)
        [p.solution_class(x) for x in result.x]   # ['elbow up', 'elbow down']

    Calling it on one point (shape (d,)) gives a float, on rows (shape (n, d))
    an array of n rewards. It pickles by name, so a process pool can evaluate
    it.
    """

    def __init__(self, name: str, cec_data: str | os.PathLike[str] | None = None) -> None:
        self._cec_data = None if cec_data is None else os.fspath(cec_data)
        self._p = _core.BuiltinProblem(str(name), self._cec_data)

    def __reduce__(self) -> tuple[type[Problem], tuple[str, str | None]]:
        return (Problem, (self.name, self._cec_data))

    def __repr__(self) -> str:
        return f"Problem({self.name!r})"

    @property
    def name(self) -> str:
        """The problem's name."""
        return self._p.name

    @property
    def dim(self) -> int:
        """The number of parameters."""
        return self._p.dim

    @property
    def lb(self) -> NDArray[np.float64]:
        """The lower bounds of the search box."""
        return self._p.bounds[0]

    @property
    def ub(self) -> NDArray[np.float64]:
        """The upper bounds of the search box."""
        return self._p.bounds[1]

    @overload
    def __call__(self, x: Sequence[float]) -> float: ...
    @overload
    def __call__(self, x: Sequence[Sequence[float]]) -> NDArray[np.float64]: ...
    @overload
    def __call__(self, x: ArrayLike) -> float | NDArray[np.float64]: ...
    def __call__(self, x: ArrayLike) -> float | NDArray[np.float64]:
        """The reward of one point (shape (d,)): a float; of rows (shape
        (n, d)): an array of n rewards."""
        a = np.ascontiguousarray(x, dtype=np.float64)
        if a.ndim == 1:
            return float(self._p.evaluate(a.reshape(1, -1))[0])
        if a.ndim == 2:
            return self._p.evaluate(a)
        raise ValueError(
            f"x has shape {a.shape}; give one point (shape ({self.dim},)) "
            f"or rows (shape (n, {self.dim}))"
        )

    def known_optima(self) -> NDArray[np.float64] | None:
        """The known global optima (or the best point of each solution class)
        as an (m, d) array, or None."""
        return self._p.known_optima()

    @property
    def best_value(self) -> float | None:
        """The best reachable reward, or None when it is not known."""
        return self._p.best_value()

    def solution_class(self, x: ArrayLike) -> str | None:
        """The name of the solution class of ``x`` (``"elbow up"``,
        ``"left-right"``, ...), or None for problems without classes."""
        a = np.ascontiguousarray(x, dtype=np.float64)
        if a.ndim != 1:
            raise ValueError(f"x has shape {a.shape}; give one point of shape ({self.dim},)")
        return self._p.solution_class(a.tolist())
