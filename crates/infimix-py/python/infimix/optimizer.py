"""An ask/tell optimizer (pycma's shape) over infimix's policy-search algorithms."""

from __future__ import annotations

import functools
import json
import math
import numbers
import os
import secrets
from typing import Any, Callable, Iterable, Protocol, SupportsFloat, Union, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core


class Executor(Protocol):
    """What ``Optimizer.optimize(executor=...)`` needs: a ``map(fn, chunks)``
    method that returns the values of ``fn`` in order, as ``concurrent.futures``
    executors, ``multiprocessing`` and Ray pools and Dask's
    ``client.get_executor()`` have (a Dask ``Client``, whose ``map`` returns
    futures, is accepted too: its futures are gathered)."""

    def map(
        self,
        fn: Callable[[list[NDArray[np.float64]]], list[float]],
        iterable: list[list[NDArray[np.float64]]],
        /,
    ) -> Iterable[list[float]]: ...


class HasBounds(Protocol):
    """A search box with ``lb`` and ``ub``, as ``scipy.optimize.Bounds`` and
    :class:`infimix.Problem` have."""

    @property
    def lb(self) -> ArrayLike: ...

    @property
    def ub(self) -> ArrayLike: ...


#: What ``Optimizer(bounds)`` takes: a dimension, (lower, upper) pairs, or an
#: object with ``lb`` and ``ub``.
BoundsLike = Union[int, ArrayLike, HasBounds]

#: The search box of ``Optimizer(d)``: [-5, 5] in every coordinate (the BBOB
#: and CEC convention).
DEFAULT_BOX = (-5.0, 5.0)


class OptimizeResult:
    """The outcome of a run so far.

    Attributes
    ----------
    x : ndarray of shape (m, d)
        The solutions: the distinct modes of the search distribution, best
        first (``dp-reps`` keeps one per optimum it found).
    values : ndarray of shape (m,)
        The algorithm's estimate of the objective at each solution (for
        ``dp-reps``: the best value evaluated in that mode's neighbourhood), in
        the caller's sign (minimised unless ``maximize=True``).
    weights : ndarray of shape (m,)
        Each mode's weight in the search distribution (summing to 1).
    xbest : ndarray of shape (d,) or None
        The best point evaluated so far.
    fbest : float or None
        Its objective value.
    evaluations : int
        Objective evaluations so far.
    iterations : int
        Completed iterations (tells).
    stop : dict
        Why the run stopped ({} while it goes on), as :meth:`Optimizer.stop`.
    """

    __slots__ = ("x", "values", "weights", "xbest", "fbest", "evaluations", "iterations", "stop")

    x: NDArray[np.float64]
    values: NDArray[np.float64]
    weights: NDArray[np.float64]
    xbest: NDArray[np.float64] | None
    fbest: float | None
    evaluations: int
    iterations: int
    stop: dict[str, str]

    def __init__(
        self,
        x: NDArray[np.float64],
        values: NDArray[np.float64],
        weights: NDArray[np.float64],
        xbest: NDArray[np.float64] | None,
        fbest: float | None,
        evaluations: int,
        iterations: int,
        stop: dict[str, str],
    ) -> None:
        self.x = x
        self.values = values
        self.weights = weights
        self.xbest = xbest
        self.fbest = fbest
        self.evaluations = evaluations
        self.iterations = iterations
        self.stop = stop

    def __repr__(self) -> str:
        return (
            f"OptimizeResult({len(self.x)} solutions, fbest={self.fbest}, "
            f"evaluations={self.evaluations}, stop={self.stop})"
        )


class Optimizer:
    """Ask/tell optimizer that finds every optimum (pycma's ``ask``/``tell``/``stop``/``result``).

    Parameters
    ----------
    bounds : int, array-like of shape (d, 2), or scipy.optimize.Bounds
        The search box: ``d`` for [-5, 5]^d, one (lower, upper) pair per
        coordinate, or a ``scipy.optimize.Bounds``.
    algo : str, default="dp-reps"
        ``dp-reps`` (infinite-mixture REPS, finds and keeps every optimum), its
        preset ``dp-reps-hd`` (for 10 to 50 parameters), ``dp-reps-thesis``,
        ``reps`` (one Gaussian), ``hireps`` / ``hireps:K``, ``ladips`` /
        ``ladips:K`` (see :func:`infimix.algorithms`).
    budget : int or None, default=None
        The most objective evaluations (None: 50 000).
    seed : int or None, default=None
        The seed; the same seed gives the same run. None: a random seed (read
        it back from :attr:`seed` to repeat the run).
    maximize : bool, default=False
        Maximise the objective instead of minimising it.
    max_iterations : int or None, default=None
        The most iterations.
    target : float or None, default=None
        Stop once a value at least this good was evaluated.
    full_budget : bool, default=False
        Spend the whole budget even when the algorithm reports that it
        converged.
    **hyperparameters
        The algorithm's hyperparameters by name, e.g. ``epsilon=1.0``, and its
        groups as dicts, e.g. ``exploration={"samples": 400}`` (the keys of an
        ``infimix`` run file's ``[algorithm]`` table and its subtables, which
        ``infimix solve --print-config`` lists; an unknown or misplaced name is
        an error that names it).

    Pickling an optimizer saves its complete state: the unpickled one asks the
    same batches as the original would have.
    """

    def __init__(
        self,
        bounds: BoundsLike,
        algo: str = "dp-reps",
        budget: int | None = None,
        seed: int | None = None,
        maximize: bool = False,
        *,
        max_iterations: int | None = None,
        target: float | None = None,
        full_budget: bool = False,
        **hyperparameters: Any,
    ) -> None:
        if "name" in hyperparameters:
            raise ValueError("give the algorithm as algo=..., not as a hyperparameter 'name'")
        lower, upper = _box(bounds)
        _core.check_bounds(lower, upper)
        if seed is None:
            seed = secrets.randbits(63)
        self.maximize = bool(maximize)
        config: dict[str, Any] = {
            "seed": _integer("seed", seed, minimum=0),
            "bounds": {"lower": lower, "upper": upper},
            "full_budget": bool(full_budget),
            "algorithm": hyperparameters,
        }
        if budget is not None:
            config["budget"] = _integer("budget", budget, minimum=1)
        if max_iterations is not None:
            config["max_iterations"] = _integer("max_iterations", max_iterations, minimum=1)
        if target is not None:
            config["target"] = self._reward(float(target))
        try:
            text = json.dumps(config, default=_plain, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ValueError(f"hyperparameters: {e}; give numbers, strings, booleans or lists") from None
        self._run = _core.AskTellRun(str(algo), text)

    @overload
    def _reward(self, value: float) -> float: ...
    @overload
    def _reward(self, value: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def _reward(self, value: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
        """The library maximises: the reward of an objective value."""
        return value if self.maximize else -value

    @property
    def seed(self) -> int:
        """The seed of the run."""
        return self._run.seed()

    @property
    def algo(self) -> str:
        """The algorithm's name."""
        return self._run.algorithm()

    @property
    def config(self) -> dict[str, Any]:
        """The effective run configuration (the keys of an ``infimix`` run file;
        ``target`` in rewards, which are maximised)."""
        return json.loads(self._run.config_json())

    def ask(self) -> NDArray[np.float64]:
        """The next batch of points to evaluate, an (n, d) array; (0, d) once the
        run has finished. Asking again before :meth:`tell` returns the same batch."""
        return self._run.ask()

    def tell(self, X: ArrayLike, values: ArrayLike) -> None:
        """The objective values of the batch of the last :meth:`ask`.

        ``X`` must be that batch, rows in the asked order; ``values`` one finite
        number per row. Errors (ValueError) leave the optimizer unchanged.
        """
        if self._run.pending() is None:
            raise ValueError("no batch is pending; call ask() before tell()")
        asked = self._run.ask()
        X = np.asarray(X, dtype=np.float64)
        if X.shape != asked.shape or not np.array_equal(X, asked):
            raise ValueError(
                f"tell(X, values): X (shape {X.shape}) is not the batch of the last ask() "
                f"(shape {asked.shape}); tell the asked points, in the asked order"
            )
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 1:
            values = values.reshape(-1)
        _check_values("tell(X, values)", values, len(asked))
        self._run.tell(np.ascontiguousarray(self._reward(values)))

    def stop(self) -> dict[str, str]:
        """Why the run stopped, {name: description}; {} while it goes on.

        Names: ``budget``, ``max_iterations``, ``target_reached``,
        ``converged``, ``flat_rewards``, ``other``.
        """
        return dict(self._run.stop_reasons())

    @property
    def result(self) -> OptimizeResult:
        """The solutions so far, an :class:`OptimizeResult`."""
        x, rewards, weights = self._run.solutions()
        best = self._run.best()
        xbest, fbest = (None, None) if best is None else (best[0], self._reward(best[1]))
        return OptimizeResult(
            x=x,
            values=self._reward(rewards),
            weights=weights,
            xbest=xbest,
            fbest=fbest,
            evaluations=self._run.evaluations(),
            iterations=self._run.iterations(),
            stop=self.stop(),
        )

    def optimize(
        self,
        f: Callable[[NDArray[np.float64]], SupportsFloat],
        executor: Executor | None = None,
        callback: Callable[[Optimizer], object] | None = None,
        chunksize: int | None = None,
    ) -> OptimizeResult:
        """Run to the end: ask, evaluate ``f`` on every point, tell, repeat.

        Parameters
        ----------
        f : callable
            ``f(x) -> float`` for a point ``x`` of shape (d,).
        executor : object with a ``map(fn, iterable)`` method, a Dask ``Client``, or None
            Evaluates each batch in chunks of ``chunksize`` points, one task
            per chunk: a ``concurrent.futures.ProcessPoolExecutor`` (``f`` must
            then be picklable), a ``multiprocessing`` or Ray pool, a Dask
            ``Client`` or its ``client.get_executor()``. None: in this process,
            in order. The result does not depend on it, nor on ``chunksize``.
        callback : callable or None
            Called as ``callback(optimizer)`` after every tell.
        chunksize : int or None
            Points per task (>= 1). None: the batch split into four chunks per
            worker of the executor (one task costs a process pool about a
            millisecond and a Dask cluster several, so a task per point can
            cost more than ``f``).

        Returns
        -------
        OptimizeResult
        """
        if chunksize is not None:
            chunksize = _integer("chunksize", chunksize, minimum=1)
        values_of = _batch_evaluator(f, executor, chunksize)

        def evaluate(X: NDArray[np.float64]) -> list[float]:
            values = np.asarray(values_of(list(X)), dtype=np.float64).reshape(-1)
            _check_values("optimize: f", values, len(X))
            return self._reward(values).tolist()

        # One iteration of the library's run loop per step: ask, evaluate, tell.
        while self._run.step(evaluate):
            if callback is not None:
                callback(self)
        return self.result

    def __getstate__(self) -> dict[str, Any]:
        return {"run": self._run.to_bytes(), "maximize": self.maximize}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._run = _core.AskTellRun.from_bytes(state["run"])
        self.maximize = state["maximize"]

    def __repr__(self) -> str:
        return (
            f"Optimizer(algo={self.algo!r}, seed={self.seed}, maximize={self.maximize}, "
            f"evaluations={self._run.evaluations()}, stop={self.stop()})"
        )


def _check_values(what: str, values: NDArray[np.float64], n: int) -> None:
    """One finite value per point of a batch of n, or a ValueError in the
    caller's terms (the library sees rewards, the negated values of a
    minimisation, and would name them so)."""
    if len(values) != n:
        raise ValueError(
            f"{what}: {len(values)} values for a batch of {n} points; "
            "give one objective value per asked point"
        )
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"{what}: the value of point {i} is {values[i]}; every objective "
            f"value must be a finite number ({bad.size} of {len(values)} are not)"
        )


def _box(bounds: BoundsLike) -> tuple[list[float], list[float]]:
    """(lower, upper) lists from a dimension, (d, 2) pairs or scipy Bounds."""
    if isinstance(bounds, numbers.Integral) and not isinstance(bounds, bool):
        d = _integer("the dimension", bounds, minimum=1)
        return [DEFAULT_BOX[0]] * d, [DEFAULT_BOX[1]] * d
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lower = np.atleast_1d(np.asarray(bounds.lb, dtype=np.float64))
        upper = np.atleast_1d(np.asarray(bounds.ub, dtype=np.float64))
        lower, upper = np.broadcast_arrays(lower, upper)
        return [float(v) for v in lower], [float(v) for v in upper]
    b = np.asarray(bounds, dtype=np.float64)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] == 0:
        raise ValueError(
            f"bounds has shape {b.shape}; give the dimension d, one (lower, upper) pair per "
            "coordinate (shape (d, 2)), or a scipy.optimize.Bounds"
        )
    return [float(v) for v in b[:, 0]], [float(v) for v in b[:, 1]]


def _evaluate_chunk(
    f: Callable[[NDArray[np.float64]], SupportsFloat], rows: list[NDArray[np.float64]]
) -> list[float]:
    """``f`` on each row of a chunk; at module level, so that process pools can
    pickle it (with ``f``)."""
    return [float(f(x)) for x in rows]


def _workers(executor: object) -> int:
    """How many tasks ``executor`` runs at once, as far as it tells: a
    ``concurrent.futures`` executor's or ``multiprocessing`` pool's workers, a
    Dask client's threads (also behind ``client.get_executor()``), else the
    machine's cores."""
    for attr in ("_max_workers", "_processes"):
        n = getattr(executor, attr, None)
        if isinstance(n, int) and n > 0:
            return n
    client = getattr(executor, "_client", executor)
    nthreads = getattr(client, "nthreads", None)
    if callable(nthreads):
        try:
            total = sum(int(v) for v in nthreads().values())
        except Exception:  # a client that cannot say: fall back to the cores
            total = 0
        if total > 0:
            return total
    return os.cpu_count() or 1


def _batch_evaluator(
    f: Callable[[NDArray[np.float64]], SupportsFloat],
    executor: Any,
    chunksize: int | None,
) -> Callable[[list[NDArray[np.float64]]], list[float]]:
    """The values of ``f`` on a batch's rows, in order: in this process, or on
    ``executor`` one task per chunk of rows (see ``Optimizer.optimize``)."""
    task = functools.partial(_evaluate_chunk, f)
    if executor is None:
        return task
    # A Dask Client: map returns futures, gather waits for their values.
    is_client = callable(getattr(executor, "gather", None)) and callable(
        getattr(executor, "submit", None)
    )
    workers = _workers(executor)

    def evaluate(rows: list[NDArray[np.float64]]) -> list[float]:
        size = chunksize or max(1, math.ceil(len(rows) / (4 * workers)))
        chunks = [rows[i : i + size] for i in range(0, len(rows), size)]
        parts = executor.map(task, chunks)
        if is_client:
            parts = executor.gather(parts)
        values: list[float] = []
        for part in parts:
            if not isinstance(part, list):
                raise TypeError(
                    f"executor.map returned {type(part).__name__} objects, not the values of "
                    "the function: pass an executor whose map returns values (a "
                    "concurrent.futures executor, a multiprocessing or Ray pool, "
                    "client.get_executor()) or a Dask Client itself"
                )
            values.extend(part)
        if len(values) != len(rows):
            raise ValueError(
                f"executor.map returned {len(values)} values for {len(rows)} points"
            )
        return values

    return evaluate


def _integer(name: str, value: object, minimum: int) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < minimum:
        raise ValueError(f"{name}={value!r}; give an integer >= {minimum}")
    return int(value)


def _plain(value: object) -> Any:
    """JSON for numpy scalars and arrays in hyperparameters."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{value!r} is not a number, string, boolean or list")
