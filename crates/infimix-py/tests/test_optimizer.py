"""Optimizer: Himmelblau's four minima, the ask/tell contract, pickling,
executors, errors, and the Rust library's results."""

import pickle
import subprocess
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

from infimix import Optimizer, algorithms

from .conftest import infimix_cli

MINIMA = np.array(
    [[3.0, 2.0], [-2.805118, 3.131312], [-3.779310, -3.283186], [3.584428, -1.848127]]
)


def himmelblau(x):
    return (x[0] ** 2 + x[1] - 11.0) ** 2 + (x[0] + x[1] ** 2 - 7.0) ** 2


def found(result, tol=1e-2):
    """Which of the four minima have a solution within tol."""
    return {
        i
        for i, m in enumerate(MINIMA)
        if np.min(np.linalg.norm(result.x - m, axis=1)) < tol
    }


def test_finds_all_four_himmelblau_minima():
    opt = Optimizer([(-6, 6), (-6, 6)], seed=1)
    result = opt.optimize(himmelblau)
    assert found(result) == {0, 1, 2, 3}
    assert len(result.x) == 4
    assert np.all(result.values < 1e-4)
    assert result.weights.sum() == pytest.approx(1.0)
    assert result.fbest == pytest.approx(himmelblau(result.xbest))
    assert result.fbest is not None and result.fbest < 1e-6
    assert opt.stop() and result.stop == opt.stop()
    assert result.evaluations <= 50_000


def test_maximize_and_budget_and_stop_reasons():
    opt = Optimizer(2, algo="reps", budget=1_000, seed=0, maximize=True, full_budget=True)
    assert opt.stop() == {}
    X = opt.ask()
    assert X.shape[1] == 2 and np.all(np.abs(X) <= 5.0)
    np.testing.assert_array_equal(opt.ask(), X)  # asking again: the same batch
    result = opt.optimize(lambda x: -himmelblau(x))
    assert result.evaluations == 1_000
    assert "budget" in opt.stop()
    assert result.fbest == pytest.approx(-himmelblau(result.xbest))
    assert len(opt.ask()) == 0
    with pytest.raises(ValueError, match="pending"):
        opt.tell(np.zeros((0, 2)), [])


def test_tell_errors_leave_the_optimizer_unchanged():
    opt = Optimizer([(-6, 6), (-6, 6)], seed=3)
    with pytest.raises(ValueError, match="ask"):
        opt.tell(np.zeros((1, 2)), [0.0])
    X = opt.ask()
    values = np.array([himmelblau(x) for x in X])
    with pytest.raises(ValueError, match=f"{len(X) - 1} values for a batch of {len(X)} points"):
        opt.tell(X, values[1:])
    bad = values.copy()
    bad[5] = np.nan
    # In the caller's terms (objective values), not the library's rewards.
    with pytest.raises(ValueError, match="the value of point 5 is nan; every objective value"):
        opt.tell(X, bad)
    bad[5] = -np.inf
    with pytest.raises(ValueError, match="the value of point 5 is -inf"):
        opt.tell(X, bad)
    with pytest.raises(ValueError, match="optimize: f: the value of point 0 is nan"):
        Optimizer([(-6, 6), (-6, 6)], seed=3).optimize(lambda x: float("nan"))
    with pytest.raises(ValueError, match="not the batch"):
        opt.tell(X[::-1], values)
    np.testing.assert_array_equal(opt.ask(), X)
    opt.tell(X, values)
    assert opt.result.iterations == 1


def test_bad_arguments_are_value_errors_naming_what_to_change():
    with pytest.raises(ValueError, match="unknown algorithm 'cma'"):
        Optimizer(2, algo="cma")
    with pytest.raises(ValueError, match="epsilonn"):
        Optimizer(2, epsilonn=1.0)
    with pytest.raises(ValueError, match="lower 1 must be below upper 0"):
        Optimizer([(1, 0), (0, 1)])
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        Optimizer([0, 1])
    with pytest.raises(ValueError, match="budget"):
        Optimizer(2, budget=0)
    with pytest.raises(ValueError, match="algo="):
        Optimizer(2, name="reps")
    with pytest.raises(ValueError, match="hireps:K"):
        Optimizer(2, algo="hireps:x")
    assert "dp-reps" in algorithms()
    # Hyperparameters reach the algorithm (and numpy scalars are accepted).
    opt = Optimizer(2, algo="reps", seed=0, epsilon=np.float64(0.25))
    assert opt.config["algorithm"]["epsilon"] == 0.25


@pytest.mark.parametrize("algo", ["dp-reps", "dp-reps-thesis", "reps", "hireps:4", "ladips:4"])
def test_pickled_optimizer_continues_exactly(algo):
    opt = Optimizer([(-6, 6), (-6, 6)], algo=algo, seed=5, budget=4_000)
    for _ in range(3):
        X = opt.ask()
        opt.tell(X, [himmelblau(x) for x in X])
    X = opt.ask()  # pickled with a batch pending
    clone = pickle.loads(pickle.dumps(opt))
    np.testing.assert_array_equal(clone.ask(), X)
    a = opt.optimize(himmelblau)
    b = clone.optimize(himmelblau)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.evaluations == b.evaluations


def test_process_pool_gives_the_serial_result():
    serial = Optimizer([(-6, 6), (-6, 6)], seed=2, budget=3_000).optimize(himmelblau)
    with ProcessPoolExecutor(max_workers=2) as pool:
        parallel = Optimizer([(-6, 6), (-6, 6)], seed=2, budget=3_000).optimize(
            himmelblau, executor=pool
        )
    np.testing.assert_array_equal(serial.x, parallel.x)
    np.testing.assert_array_equal(serial.values, parallel.values)
    np.testing.assert_array_equal(serial.xbest, parallel.xbest)


class CountingPool:
    """A two-worker executor that evaluates in this process and records the
    size of every task it is given, and the number of tasks per batch."""

    _max_workers = 2

    def __init__(self):
        self.tasks = []
        self.per_batch = []

    def map(self, fn, chunks):
        chunks = list(chunks)
        self.tasks.extend(len(c) for c in chunks)
        self.per_batch.append(len(chunks))
        return [fn(c) for c in chunks]


class FakeClient:
    """What optimize uses of a Dask Client: map submits and returns futures,
    gather waits for their values (threads stand in for the workers)."""

    def __init__(self, pool):
        self.pool = pool

    def nthreads(self):
        return {"tcp://a": 1, "tcp://b": 1}

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args)

    def map(self, fn, chunks):
        return [self.pool.submit(fn, c) for c in chunks]

    def gather(self, futures):
        return [f.result() for f in futures]


def test_batches_are_evaluated_four_chunks_per_worker():
    serial = Optimizer([(-6, 6), (-6, 6)], seed=2, budget=3_000).optimize(himmelblau)
    pool = CountingPool()
    chunked = Optimizer([(-6, 6), (-6, 6)], seed=2, budget=3_000).optimize(
        himmelblau, executor=pool
    )
    np.testing.assert_array_equal(serial.x, chunked.x)
    np.testing.assert_array_equal(serial.values, chunked.values)
    assert sum(pool.tasks) == serial.evaluations
    # A batch goes out as at most 8 tasks (2 workers x 4), not one per point.
    assert max(pool.tasks) > 1
    assert max(pool.per_batch) <= 8

    pool = CountingPool()
    sized = Optimizer([(-6, 6), (-6, 6)], seed=2, budget=3_000).optimize(
        himmelblau, executor=pool, chunksize=7
    )
    np.testing.assert_array_equal(serial.x, sized.x)
    assert max(pool.tasks) == 7


def test_a_dask_like_client_is_accepted_as_it_is():
    serial = Optimizer([(-6, 6), (-6, 6)], seed=3, budget=2_000).optimize(himmelblau)
    with ThreadPoolExecutor(max_workers=2) as threads:
        client = Optimizer([(-6, 6), (-6, 6)], seed=3, budget=2_000).optimize(
            himmelblau, executor=FakeClient(threads)
        )
    np.testing.assert_array_equal(serial.x, client.x)
    np.testing.assert_array_equal(serial.values, client.values)


def test_an_executor_that_returns_futures_is_refused_clearly():
    class FuturesOnly:
        def map(self, fn, chunks):
            out = []
            for c in chunks:
                f: Future[list[float]] = Future()
                f.set_result(fn(c))
                out.append(f)
            return out

    with pytest.raises(TypeError, match="Future objects, not the values"):
        Optimizer(2, seed=0, budget=500).optimize(himmelblau, executor=FuturesOnly())
    with pytest.raises(ValueError, match="chunksize=0"):
        Optimizer(2, seed=0, budget=500).optimize(himmelblau, executor=CountingPool(), chunksize=0)


def test_same_batches_as_the_command_line(tmp_path):
    """Optimizer(seed=s) is the library's run with seed s: `infimix init/ask/tell`
    asks the same points."""
    exe = infimix_cli()
    state = tmp_path / "run.json"
    subprocess.run(
        [exe, "init", "--state", state, "--dim", "2", "--lower", "-6,-6", "--upper", "6,6",
         "--seed", "4"],
        check=True, capture_output=True,
    )
    opt = Optimizer([(-6, 6), (-6, 6)], seed=4)
    for _ in range(4):
        out = subprocess.run(
            [exe, "ask", "--state", state], check=True, capture_output=True, text=True
        ).stdout
        cli = np.loadtxt(out.splitlines(), delimiter=",", ndmin=2)
        X = opt.ask()
        np.testing.assert_array_equal(X, cli)
        values = [himmelblau(x) for x in X]
        (tmp_path / "r.csv").write_text("".join(f"{-float(v)!r}\n" for v in values))
        subprocess.run(
            [exe, "tell", "--state", state, "--rewards", tmp_path / "r.csv"],
            check=True, capture_output=True,
        )
        opt.tell(X, values)


def test_pycma_loop_ends_on_stop():
    """pycma's idiom: the stop reasons are known right after the last tell."""
    opt = Optimizer(2, algo="reps", budget=1_000, seed=0, full_budget=True)
    while not opt.stop():
        X = opt.ask()
        opt.tell(X, [himmelblau(x) for x in X])
    assert opt.result.evaluations == 1_000
    assert list(opt.stop()) == ["budget"]
