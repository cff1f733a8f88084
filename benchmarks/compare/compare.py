#!/usr/bin/env python3
"""infimix against what users would pick instead, on the same data and problems.

Measures, in one run (issue 7):

* clustering: infimix Gibbs (100 sweeps, from a subsample burn-in) and VI (the
  library's fit with merge rounds, at most 100 iterations) through
  `infimix bench cluster`, against scikit-learn's BayesianGaussianMixture
  (weight_concentration_prior_type='dirichlet_process', n_components = 5K,
  max_iter = 100, once with tol = 0 so that exactly 100 iterations run, once with
  its default tol = 1e-3), on N = 1e4 and 1e5 points, d = 2 and 8, K = 10, DPMMSubClusters
  protocol data. The points are generated once by `infimix bench cluster
  --save-data` and the very same array is given to scikit-learn: seconds of the
  fit alone and NMI (arithmetic normalisation, as sklearn's default) for each;
* niching: `dp-reps` (`infimix bench niching`, one thread) against pycma's
  IPOP-CMA-ES (cma.fmin with restarts, incpopsize = 2) and NMMSO (pynmmso) on CEC
  2013 problems 1 to 10 at each problem's MaxFEs: peak ratio at epsilon = 1e-4
  (the official count procedure of SPEC.md, implemented below) and wall time per
  run. The Python optimisers evaluate the functions in Python, with our
  independent implementation benchmarks/reference/cec2013_reference.py;
* dp-reps overhead per evaluated sample on CEC problem 4 (time outside the
  objective, in microseconds): its run time divided by the evaluations (the
  Himmelblau objective costs a few nanoseconds, so this bounds the overhead);
* scaling: Gibbs time per sweep against N, d and K (docs/figures/scaling-*.png).

It writes docs/performance.md (tables, machine, date, load average). Installs
nothing itself; see README.md beside it for the pip line. Each part caches its
results in --cache, so parts can be rerun alone (--parts) and the page rebuilt.
"""

import argparse
import datetime
import hashlib
import json
import math
import os
import platform
import random
import subprocess
import sys
import time
import types

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "benchmarks", "reference"))

# CEC 2013, problems 1..10 (SPEC.md): f*, niche radius r, MaxFEs.
F_STAR = {1: 200.0, 2: 1.0, 3: 1.0, 4: 200.0, 5: 1.031628453489877,
          6: 186.7309088310239, 7: 1.0, 8: 2709.093505572820, 9: 1.0, 10: -2.0}
RADIUS = {1: 0.01, 2: 0.01, 3: 0.01, 4: 0.01, 5: 0.5, 6: 0.5, 7: 0.2, 8: 0.5,
          9: 0.2, 10: 0.01}
MAX_FES = {1: 50_000, 2: 50_000, 3: 50_000, 4: 50_000, 5: 50_000, 6: 200_000,
           7: 200_000, 8: 400_000, 9: 400_000, 10: 200_000}
EPSILON = 1e-4
PARTS = ["cluster", "cec-python", "cec-dpreps", "overhead", "scaling"]


def sh(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def load_average():
    return os.getloadavg()


def machine():
    model, cpus = platform.processor() or "unknown", os.cpu_count()
    try:
        for line in sh(["lscpu"]).splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return {"cpu": model, "cores": cpus, "python": platform.python_version()}


# ------------------------------------------------------------------ scoring


def count_global_optima(solutions, f_star, n_optima, radius, eps):
    """SPEC.md's count: sort best first, seed unless within r of a seed, count
    the seeds within eps of f*, capped at the number of global optima."""
    seeds = []
    for x, f in sorted(solutions, key=lambda s: -s[1]):
        if all(math.dist(x, s) > radius for s, _ in seeds):
            seeds.append((x, f))
    return min(n_optima, sum(1 for _, f in seeds if abs(f - f_star) <= eps))


# --------------------------------------------------------------- clustering


def sklearn_fit(x, truth, k, seed, tol, cache, data_path, rerun):
    """scikit-learn's BayesianGaussianMixture on the points x: seconds of the fit,
    iterations run (n_iter_), convergence flag, NMI and clusters used. The result is
    cached in `cache` under (a hash of the data file, K, seed, tol, scikit-learn
    version), so that a rerun of infimix alone need not refit scikit-learn on the
    same points (`--sklearn-rerun` refits). tol = 0 cannot be met (its test is
    |change| < tol), so max_iter = 100 iterations always run."""
    import sklearn
    from sklearn.metrics import normalized_mutual_info_score
    from sklearn.mixture import BayesianGaussianMixture

    with open(data_path, "rb") as fh:
        digest = hashlib.sha256(fh.read()).hexdigest()[:16]
    path = os.path.join(cache, f"sklearn-{digest}-{k}-{seed}-tol{tol:g}-{sklearn.__version__}.json")
    if os.path.exists(path) and not rerun:
        with open(path) as fh:
            return json.load(fh)
    load = load_average()[0]
    bgm = BayesianGaussianMixture(
        n_components=5 * k, weight_concentration_prior_type="dirichlet_process",
        max_iter=100, tol=tol, random_state=seed)
    t = time.perf_counter()
    bgm.fit(x)
    seconds = time.perf_counter() - t
    labels = bgm.predict(x)
    out = {"seconds": seconds, "iterations": int(bgm.n_iter_), "tol": tol,
           "converged": bool(bgm.converged_), "load": load,
           "nmi": float(normalized_mutual_info_score(truth, labels)),
           "clusters": int(len(set(labels.tolist()))), "version": sklearn.__version__,
           "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
    with open(path, "w") as fh:
        json.dump(out, fh)
    return out


def part_cluster(args, cache):
    import numpy as np

    rows = []
    for n in args.sizes:
        for d in args.dims:
            k = 10
            path = os.path.join(cache, f"data-{n}-{d}.csv")
            base = [args.infimix, "bench", "cluster", "--n", str(n), "--d", str(d),
                    "--k", str(k), "--seed", str(args.seed), "--sweeps", "100"]
            load = load_average()[0]
            gibbs = json.loads(sh(base + ["--method", "gibbs", "--threads", "1",
                                          "--save-data", path]))
            vi = json.loads(sh(base + ["--method", "vi"]))
            data = np.loadtxt(path, delimiter=",")
            x, truth = data[:, :d].copy(), data[:, d].astype(int)
            # The protocol: 100 iterations (tol = 0, so it cannot stop
            # early); and scikit-learn as a user would run it (default tol = 1e-3).
            sk = sklearn_fit(x, truth, k, args.seed, 0.0, cache, path, args.sklearn_rerun)
            sk_default = sklearn_fit(x, truth, k, args.seed, 1e-3, cache, path,
                                     args.sklearn_rerun)
            rows.append({"n": n, "d": d, "k": k, "load": load, "gibbs": gibbs, "vi": vi,
                         "sklearn": sk, "sklearn_default_tol": sk_default})
            print(json.dumps(rows[-1]), flush=True)
            os.remove(path)
    return rows


# ------------------------------------------------------------------ niching


def cec_objective(p):
    import cec2013_reference as ref
    name, dim, lower, upper, _ = ref.PROBLEMS[p]
    f = ref.BASIC[name]

    def objective(x):
        return f([min(max(float(v), lo), hi) for v, lo, hi in zip(x, lower, upper)])

    return objective, dim, lower, upper


def run_cma(p, seed):
    """IPOP-CMA-ES: cma.fmin with restarts (incpopsize = 2) from uniform random
    starts, to MaxFEs evaluations in all; the solution set is the best point of
    each restart. pycma needs d >= 2, so 1-D problems get a second, ignored
    coordinate."""
    import cma
    import numpy as np

    f, dim, lower, upper = cec_objective(p)
    lo, hi = list(lower), list(upper)
    if dim == 1:
        lo, hi = lo + [0.0], hi + [1.0]
    span = [b - a for a, b in zip(lo, hi)]
    rng = np.random.default_rng(seed)
    bests = {}

    def callback(es):
        bests[id(es)] = (list(es.best.x[:dim]), -float(es.best.f))

    cma.fmin(lambda x: -f(x[:dim]), lambda: rng.uniform(lo, hi), 0.25 * max(span),
             options={"bounds": [lo, hi], "CMA_stds": [s / max(span) for s in span],
                      "maxfevals": MAX_FES[p], "verbose": -9, "seed": seed + 1},
             restarts=1000, incpopsize=2, callback=callback)
    return list(bests.values())


def run_nmmso(p, seed):
    """NMMSO (pynmmso) to MaxFEs evaluations; the solution set is its modes."""
    import pynmmso.pynmmso as pm
    from pynmmso import Nmmso

    # pynmmso 1.0.1 calls random.sample on a set, which Python 3.11 refuses:
    # give its module a random whose sample takes the set as a list.
    shim = types.SimpleNamespace(**{a: getattr(random, a) for a in dir(random)
                                    if not a.startswith("_")})
    shim.sample = lambda population, k: random.sample(list(population), k)
    pm.random = shim
    random.seed(seed)
    import numpy as np
    np.random.seed(seed)
    f, _, lower, upper = cec_objective(p)

    class Problem:
        def fitness(self, x):
            return f(x)

        def get_bounds(self):
            return list(lower), list(upper)

    modes = Nmmso(Problem()).run(MAX_FES[p])
    return [(list(m.location), float(m.value)) for m in modes]


def part_cec_python(args, cache):
    # With --cec-problems, only those problems are rerun; the others keep their
    # cached rows (each row records when it was measured and at what load).
    path = os.path.join(cache, "cec-python.json")
    out = {}
    if os.path.exists(path):
        with open(path) as fh:
            out = json.load(fh)
    for name, runner in (("ipop-cma-es", run_cma), ("nmmso", run_nmmso)):
        per = out.get(name, {})
        for p in args.cec_problems:
            found, seconds = [], []
            for r in range(args.cec_runs):
                t = time.perf_counter()
                sols = runner(p, args.seed + r)
                seconds.append(time.perf_counter() - t)
                n_opt = cec_objective_n(p)
                found.append(count_global_optima(sols, F_STAR[p], n_opt, RADIUS[p], EPSILON))
            per[str(p)] = {"found": found, "seconds": seconds, "n_optima": cec_objective_n(p),
                           "load": load_average()[0],
                           "date": datetime.datetime.now(datetime.timezone.utc)
                           .strftime("%Y-%m-%d %H:%M UTC")}
            print(name, p, per[str(p)], flush=True)
        out[name] = per
    return out


def cec_objective_n(p):
    import cec2013_reference as ref
    return ref.PROBLEMS[p][4]


def part_cec_dpreps(args, cache):
    outdir = os.path.join(cache, "niching")
    sh([args.infimix, "bench", "niching", "--algo", "dp-reps", "--problems", "1-10",
        "--runs", str(args.cec_runs), "--threads", "1", "--seed", str(args.seed),
        "--out", outdir])
    with open(os.path.join(outdir, "niching.json")) as fh:
        res = json.load(fh)
    level = res["accuracy_levels"].index(EPSILON)
    per = {}
    for p in range(1, 11):
        runs = [r for r in res["runs_detail"] if r["problem"] == p]
        per[p] = {"found": [r["found"][level] for r in runs],
                  "seconds": [r["seconds"] for r in runs],
                  "evaluations": [r["evaluations"] for r in runs],
                  "n_optima": cec_objective_n(p)}
    return {"dp-reps": per}


def part_overhead(args, cache):
    """dp-reps on CEC problem 4 at MaxFEs, timed by `infimix bench niching` (one
    thread), per evaluated sample."""
    res = []
    for r in range(3):
        outdir = os.path.join(cache, f"overhead-{r}")
        sh([args.infimix, "bench", "niching", "--algo", "dp-reps", "--problems", "4",
            "--runs", "1", "--threads", "1", "--seed", str(args.seed + r), "--out", outdir])
        with open(os.path.join(outdir, "niching.json")) as fh:
            run = json.load(fh)["runs_detail"][0]
        res.append(run)
    # The objective is a dozen flops (a few ns per call, under 0.1 % of the figure),
    # so the run time per evaluation bounds the overhead from above.
    seconds = sorted(r["seconds"] for r in res)[len(res) // 2]
    evals = res[0]["evaluations"]
    return {"seconds": seconds, "evaluations": evals,
            "us_per_sample": 1e6 * seconds / evals, "load": load_average()[0]}


# ------------------------------------------------------------------ scaling


def part_scaling(args, cache):
    def per_sweep(n, d, k):
        best = []
        for _ in range(3):
            out = json.loads(sh([args.infimix, "bench", "cluster", "--n", str(n), "--d",
                                 str(d), "--k", str(k), "--sweeps", "20", "--threads", "1",
                                 "--seed", str(args.seed)]))
            best.append(out["seconds_per_sweep"])
        return sorted(best)[1]

    res = {"N": [], "d": [], "K": [], "load": load_average()[0]}
    for n in (1000, 3000, 10_000, 30_000, 100_000):
        res["N"].append((n, per_sweep(n, 2, 10)))
    for d in (1, 2, 4, 8, 16):
        res["d"].append((d, per_sweep(10_000, d, 10)))
    for k in (2, 5, 10, 20, 40):
        res["K"].append((k, per_sweep(10_000, 2, k)))
    print(res, flush=True)
    return res


def scaling_figure(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    for ax, key, label, fixed in zip(
            axes, ("N", "d", "K"), ("points N", "dimension d", "true clusters K"),
            ("d = 2, K = 10", "N = 10 000, K = 10", "N = 10 000, d = 2")):
        xs = [a for a, _ in res[key]]
        ys = [1e3 * b for _, b in res[key]]
        ax.plot(xs, ys, "o-")
        if key == "N":
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("ms per sweep (one core)")
        ax.set_title(fixed)
        ax.grid(alpha=0.3)
    fig.suptitle("collapsed Gibbs with split-merge: time per sweep")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


# --------------------------------------------------------------- the page


def median(v):
    v = sorted(v)
    return v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])


def write_page(args, cache, results):
    m = results["meta"]["machine"]
    lines = ["# Performance", "",
             "Generated by `benchmarks/compare/compare.py` (see benchmarks/compare/README.md); "
             "do not edit the tables by hand.", "",
             f"Machine: {m['cpu']}, {m['cores']} cores (shared with other work: "
             "the load average is given with each table). Python "
             f"{m['python']}. Date: {results['meta']['date']}.", ""]
    for static in ("notes.md", "criterion.md"):
        path = os.path.join(HERE, static)
        if os.path.exists(path):
            with open(path) as fh:
                lines += [fh.read().rstrip(), ""]
    if "cluster" in results:
        rows = results["cluster"]
        lines += ["## Clustering: infimix against scikit-learn", "",
                  "Same points for both (DPMMSubClusters protocol, K = 10, seed "
                  f"{args.seed}); fit time only. infimix Gibbs: collapsed, split-merge, 100 "
                  "sweeps, one thread, started by `Init::Subsample` (20 sweeps on 2000 random "
                  "points, then the others seated one by one; timed with the fit); its NMI is "
                  "that of the sampled labels of the last state, and \"argmax\" that of each "
                  "point's most probable component of the last state's mixture (what "
                  "scikit-learn's `predict` gives). infimix VI: the library's fit (coordinate "
                  "ascent with merge rounds, relative tolerance 1e-6), T = 5K, at most 100 "
                  "iterations, rayon on all cores. scikit-learn: BayesianGaussianMixture(n_components = 5K, "
                  "weight_concentration_prior_type = 'dirichlet_process', max_iter = 100), "
                  "default k-means initialisation, BLAS on all cores, twice: with tol = 0, so "
                  "that it runs exactly the 100 iterations of the issue's protocol (\"sklearn "
                  "100 it.\"), and with its default tol = 1e-3, as a user would run it, which "
                  "stops when the lower bound changes by less than 1e-3 (\"sklearn tol 1e-3\"; "
                  "the iterations it ran in brackets). \"load\" is the 1-minute load average "
                  "when the infimix fits started; scikit-learn's own is in the second table "
                  "(its fits are cached by data and reused when only infimix is rerun, see "
                  "benchmarks/compare/README.md).", "",
                  "| N | d | load | Gibbs s | Gibbs ms/sweep | Gibbs NMI (K) | argmax NMI | VI s (iters) "
                  "| VI NMI (K) | sklearn 100 it. s | NMI (K) | sklearn tol 1e-3 s (iters) | NMI (K) |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            g, v, s = r["gibbs"], r["vi"], r["sklearn"]
            t = r.get("sklearn_default_tol")
            default = (f"{t['seconds']:.2f} ({t['iterations']}) | {t['nmi']:.4f} ({t['clusters']})"
                       if t else "- | -")
            lines.append(
                f"| {r['n']} | {r['d']} | {r['load']:.2f} | {g['seconds']:.3f} | "
                f"{1e3 * g['seconds_per_sweep']:.2f} | {g['nmi']:.4f} ({g['clusters']}) | "
                + (f"{g['nmi_argmax']:.4f} | " if "nmi_argmax" in g else "- | ")
                + f"{v['seconds']:.3f} ({v['sweeps']}) | {v['nmi']:.4f} ({v['clusters']}) | "
                f"{s['seconds']:.2f} ({s['iterations']}) | {s['nmi']:.4f} ({s['clusters']}) | "
                f"{default} |")
        lines += ["", "Ratios of wall-clock fit times (scikit-learn's seconds over infimix's), "
                  "and per iteration (scikit-learn's seconds per iteration over VI's):", "",
                  "| N | d | sklearn 100 it. / Gibbs | sklearn tol 1e-3 / Gibbs | sklearn 100 it. / VI "
                  "| sklearn tol 1e-3 / VI | per iteration: sklearn / VI | sklearn load (100 it., tol 1e-3) |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in rows:
            g, v, s = r["gibbs"], r["vi"], r["sklearn"]
            t = r.get("sklearn_default_tol")
            per_iter = (s['seconds'] / s['iterations']) / (v['seconds'] / v['sweeps'])
            loads = f"{s['load']:.2f}" if "load" in s else "-"
            if t and "load" in t:
                loads += f", {t['load']:.2f}"
            lines.append(
                f"| {r['n']} | {r['d']} | {s['seconds'] / g['seconds']:.1f}x | "
                + (f"{t['seconds'] / g['seconds']:.1f}x | " if t else "- | ")
                + f"{s['seconds'] / v['seconds']:.1f}x | "
                + (f"{t['seconds'] / v['seconds']:.1f}x | " if t else "- | ")
                + f"{per_iter:.1f}x | {loads} |")
        lines.append("")
    cec = {}
    for key in ("cec-dpreps", "cec-python"):
        cec.update(results.get(key, {}))
    if cec:
        algos = [a for a in ("dp-reps", "ipop-cma-es", "nmmso") if a in cec]
        runs = {a: len(cec[a]["1"]["found"]) for a in algos}
        lines += ["## Niching: dp-reps against IPOP-CMA-ES and NMMSO", "",
                  "CEC 2013 problems 1 to 10, every run stopped at the problem's MaxFEs; "
                  "peak ratio at epsilon = 1e-4 by the official count (SPEC.md); median "
                  "wall time per run in seconds, one thread each. Runs per problem: "
                  + ", ".join(f"{a} {runs[a]}" for a in algos)
                  + " (the protocol asks for 50; fewer here to fit the time). "
                  "pycma: cma.fmin(restarts, incpopsize = 2), sigma0 = 1/4 of the box, "
                  "uniform random starts, solution set = each restart's best (1-D problems "
                  "get a second, ignored coordinate: pycma needs d >= 2). NMMSO: pynmmso 1.0.1 "
                  "defaults, solution set = its modes. The Python optimisers evaluate "
                  "benchmarks/reference/cec2013_reference.py in Python, dp-reps the Rust "
                  "suite: their times include that slower objective.", "",
                  "| P | MaxFEs | " + " | ".join(f"{a} PR | {a} s" for a in algos) + " |",
                  "|---|---|" + "---|---|" * len(algos)]
        means = {a: [] for a in algos}
        for p in range(1, 11):
            cells = []
            for a in algos:
                e = cec[a][str(p)]
                pr = sum(e["found"]) / (e["n_optima"] * len(e["found"]))
                means[a].append(pr)
                cells.append(f"{pr:.3f} | {median(e['seconds']):.3f}")
            lines.append(f"| {p} | {MAX_FES[p]} | " + " | ".join(cells) + " |")
        lines.append("| mean | | " + " | ".join(
            f"{sum(means[a]) / 10:.3f} | " for a in algos) + " |")
        lines.append("")
        for a in ("ipop-cma-es", "nmmso"):
            when = [f"P{p} {cec[a][str(p)]['date']}, load {cec[a][str(p)]['load']:.1f}"
                    for p in range(1, 11) if a in cec and "date" in cec[a][str(p)]]
            if when:
                lines += [f"{a} rows measured (date, 1-minute load average at the end of "
                          "the problem's runs): " + "; ".join(when) + ".", ""]
    if "overhead" in results:
        o = results["overhead"]
        lines += ["## dp-reps overhead per sample", "",
                  f"CEC problem 4 (Himmelblau) at MaxFEs = {o['evaluations']}: median run "
                  f"{o['seconds']:.3f} s over 3 seeds, one thread (load {o['load']:.2f}), so "
                  f"**{o['us_per_sample']:.1f} microseconds per evaluated sample** of dp-reps's "
                  "own work: the objective itself is a dozen flops (nanoseconds), so the "
                  "whole run time (scoring aside) is an upper bound on the overhead. The "
                  "criterion bench `dp-reps iteration, CEC 2013 problem 4` (`cargo bench -p "
                  "infimix --bench search`) times one ask + evaluate + tell alone.", ""]
    if "scaling" in results:
        s = results["scaling"]
        lines += ["## Scaling of a Gibbs sweep", "",
                  f"![time per sweep](figures/scaling-gibbs.png)", "",
                  "Median of 3 runs of `infimix bench cluster --sweeps 20 --threads 1` "
                  f"(sweep time only, initialisation excluded; load {s['load']:.2f}).", "",
                  "| varied | value | ms per sweep |", "|---|---|---|"]
        for key in ("N", "d", "K"):
            for a, b in s[key]:
                lines.append(f"| {key} | {a} | {1e3 * b:.3f} |")
        lines.append("")
    with open(args.out, "w") as fh:
        fh.write("\n".join(lines))


def parse_problems(text):
    """'1-10' or '3,5,6,8' (or a mix) as a sorted list of problem numbers in 1..10."""
    out = set()
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.update(range(int(lo), int(hi or lo) + 1))
    if not out or not out <= set(range(1, 11)):
        sys.exit(f"--cec-problems {text!r}: choose problems among 1-10")
    return sorted(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--infimix", default=os.path.join(ROOT, "target", "release", "infimix"))
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "performance.md"))
    ap.add_argument("--cache", default="/tmp/infimix-compare")
    ap.add_argument("--parts", default=",".join(PARTS),
                    help="comma-separated subset of " + ",".join(PARTS)
                    + " to run now; the others are read from --cache")
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument("--dims", default="2,8",
                    help="the dimensions of the cluster part (comma-separated)")
    ap.add_argument("--cec-runs", type=int, default=5)
    ap.add_argument("--cec-problems", default="1-10",
                    help="the CEC problems the cec-python part reruns (a range or a list, "
                    "e.g. 3,5,6,8); the others keep their cached rows")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sklearn-rerun", action="store_true",
                    help="refit scikit-learn even when --cache holds its result for the same data")
    args = ap.parse_args()
    args.sizes = [int(v) for v in args.sizes.split(",")]
    args.dims = [int(v) for v in args.dims.split(",")]
    args.cec_problems = parse_problems(args.cec_problems)
    os.makedirs(args.cache, exist_ok=True)
    # One file per part, so that parts can run at the same time in separate processes.
    results = {}
    for part in PARTS + ["meta"]:
        path = os.path.join(args.cache, f"{part}.json")
        if os.path.exists(path):
            with open(path) as fh:
                results[part] = json.load(fh)
    fns = {"cluster": part_cluster, "cec-python": part_cec_python,
           "cec-dpreps": part_cec_dpreps, "overhead": part_overhead, "scaling": part_scaling}
    for part in [p for p in args.parts.split(",") if p]:
        if part not in fns:
            sys.exit(f"unknown part {part!r}; choose from {PARTS}")
        results[part] = json.loads(json.dumps(fns[part](args, args.cache)))
        with open(os.path.join(args.cache, f"{part}.json"), "w") as fh:
            json.dump(results[part], fh)
    results["meta"] = {"machine": machine(),
                       "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")}
    with open(os.path.join(args.cache, "meta.json"), "w") as fh:
        json.dump(results["meta"], fh)
    if "scaling" in results:
        figures = os.path.join(os.path.dirname(os.path.abspath(args.out)), "figures")
        os.makedirs(figures, exist_ok=True)
        scaling_figure(results["scaling"], os.path.join(figures, "scaling-gibbs.png"))
    write_page(args, args.cache, results)


if __name__ == "__main__":
    main()
