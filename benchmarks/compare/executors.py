"""What `Optimizer.optimize(f, executor=...)` costs on each kind of executor: the
Python `Optimizer` (dp-reps, seed 1, its default budget) on Himmelblau with an
objective that sleeps `--sleep-ms` per point (a stand-in for a simulator), serial
and on two workers of a process pool, a multiprocessing pool, and, where they
are installed, Dask (`distributed.LocalCluster(n_workers=2)`, its `Client` and
`client.get_executor()`) and Ray (`ray.util.multiprocessing.Pool(2)`).

It installs nothing: the infimix wheel, and `pip install "dask[distributed]" ray`
for those columns (without them they are left out and the script says so).

    python benchmarks/compare/executors.py                 # automatic chunks
    python benchmarks/compare/executors.py --chunksize 1   # one task per point

Prints, per executor, the wall time, its ratio to serial in the same run, and
whether the solutions equal the serial run's (they must).
"""

import argparse
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from infimix import Optimizer

SLEEP = 0.002


def himmelblau_slow(x):
    time.sleep(SLEEP)
    return (x[0] ** 2 + x[1] - 11.0) ** 2 + (x[0] + x[1] ** 2 - 7.0) ** 2


def run(executor, chunksize):
    opt = Optimizer([(-6, 6), (-6, 6)], seed=1)
    t = time.perf_counter()
    res = opt.optimize(himmelblau_slow, executor=executor, chunksize=chunksize)
    return time.perf_counter() - t, res


def main():
    global SLEEP
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sleep-ms", type=float, default=2.0, help="sleep per evaluation")
    ap.add_argument("--chunksize", type=int, default=None, help="points per task (default: automatic)")
    args = ap.parse_args()
    SLEEP = args.sleep_ms / 1000.0

    rows = []
    serial_s, serial = run(None, None)
    rows.append(("serial", serial_s, True))

    def record(name, executor):
        s, res = run(executor, args.chunksize)
        same = np.array_equal(res.x, serial.x) and np.array_equal(res.values, serial.values)
        rows.append((name, s, same))

    with ProcessPoolExecutor(max_workers=2) as pool:
        record("concurrent.futures.ProcessPoolExecutor(2)", pool)
    with multiprocessing.Pool(2) as pool:
        record("multiprocessing.Pool(2)", pool)
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print("dask.distributed is not installed: no Dask rows")
    else:
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster, Client(
            cluster
        ) as client:
            record("dask Client (LocalCluster, 2 workers)", client)
            record("dask client.get_executor()", client.get_executor())
    try:
        import ray
        from ray.util.multiprocessing import Pool as RayPool
    except ImportError:
        print("ray is not installed: no Ray row")
    else:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        with RayPool(2) as pool:
            record("ray.util.multiprocessing.Pool(2)", pool)
        ray.shutdown()

    print(
        f"{serial.evaluations} evaluations of {args.sleep_ms} ms each, "
        f"chunksize {args.chunksize or 'automatic'}"
    )
    print("| executor | seconds | / serial | same solutions as serial |")
    print("|---|---|---|---|")
    for name, s, same in rows:
        print(f"| {name} | {s:.2f} | {s / serial_s:.2f} | {'yes' if same else 'NO'} |")


if __name__ == "__main__":
    main()
