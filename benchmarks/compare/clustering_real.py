"""The peers of `infimix experiment clustering-real`: scikit-learn's bundled data sets,
exported for infimix, and the clusterings a user would otherwise get from
scikit-learn (`BayesianGaussianMixture` with a Dirichlet-process prior and 20
components; `GaussianMixture` with K chosen by BIC) and R's mclust (`Mclust(X,
G = 1:12)`, BIC over covariance models and K).

It installs nothing (see README.md: scikit-learn in a virtual environment; mclust is the
Debian package r-cran-mclust, found through `Rscript`; without it the mclust column is
left out and the script says so).

    python benchmarks/compare/clustering_real.py --data /tmp/infimix-real
    infimix experiment clustering-real --data /tmp/infimix-real

writes, for every data set and scaling (`raw`, `standardised`), `NAME.csv` (the points,
with a header) and `NAME.labels` (the classes, one per line), and `peers.json` with each
peer's ARI, NMI, number of clusters and seconds (scikit-learn: every seed of --seeds).
"""

import os

# One BLAS thread: scikit-learn's fits are small, and several BLAS threads per
# core made them crawl on the 2-core machine (set before numpy is imported).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import shutil
import subprocess
import sys
import time

import numpy as np


def datasets():
    """(name, X, y): iris, wine, breast cancer, digits (64-D) and digits' first 10
    principal components."""
    from sklearn import datasets as d
    from sklearn.decomposition import PCA

    out = []
    for name, loader in [
        ("iris", d.load_iris),
        ("wine", d.load_wine),
        ("breast-cancer", d.load_breast_cancer),
        ("digits", d.load_digits),
    ]:
        b = loader()
        out.append((name, np.asarray(b.data, dtype=float), np.asarray(b.target)))
    digits = out[-1]
    pca = PCA(n_components=10, random_state=0).fit_transform(digits[1])
    out.append(("digits-pca10", pca, digits[2]))
    return out


def scalings(X):
    """The raw points, and the points standardised (mean 0, variance 1 per column;
    constant columns are left at 0)."""
    sd = X.std(axis=0)
    sd[sd == 0] = 1.0
    return [("raw", X), ("standardised", (X - X.mean(axis=0)) / sd)]


def scores(y, labels):
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

    return {
        "ari": float(adjusted_rand_score(y, labels)),
        "nmi": float(normalized_mutual_info_score(y, labels)),
        "clusters": int(len(np.unique(labels))),
    }


def bgmm(X, y, seed):
    from sklearn.mixture import BayesianGaussianMixture

    t = time.perf_counter()
    m = BayesianGaussianMixture(
        n_components=20, weight_concentration_prior_type="dirichlet_process", random_state=seed
    ).fit(X)
    r = scores(y, m.predict(X))
    r["seconds"] = time.perf_counter() - t
    return r


def gmm_bic(X, y, seed, kmax=12):
    from sklearn.mixture import GaussianMixture

    t = time.perf_counter()
    best = None
    for k in range(1, kmax + 1):
        try:
            m = GaussianMixture(n_components=k, random_state=seed).fit(X)
        except ValueError:
            continue
        b = m.bic(X)
        if best is None or b < best[0]:
            best = (b, m)
    r = scores(y, best[1].predict(X))
    r["seconds"] = time.perf_counter() - t
    return r


def mclust(path, y, timeout):
    """Mclust(X, G = 1:12) through Rscript, or None when R or mclust is missing;
    {"timed_out": seconds} when it takes longer than `timeout` seconds."""
    if shutil.which("Rscript") is None:
        return None
    code = (
        "suppressMessages(library(mclust)); X <- read.csv(commandArgs(TRUE)[1]); "
        "t <- system.time(m <- Mclust(X, G = 1:12, verbose = FALSE))[['elapsed']]; "
        "cat(m$classification, sep = '\\n'); cat('#', t, m$modelName, '\\n')"
    )
    try:
        p = subprocess.run(
            ["Rscript", "-e", code, path], capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return {"timed_out": timeout}
    if p.returncode != 0:
        if "mclust" in p.stderr:
            return None
        raise RuntimeError(p.stderr)
    lines = p.stdout.strip().splitlines()
    labels = [int(v) for v in lines[:-1]]
    _, seconds, model = lines[-1].split()
    r = scores(y, labels)
    r["seconds"] = float(seconds)
    r["model"] = model
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True, help="output directory")
    ap.add_argument("--seeds", default="0,1,2", help="scikit-learn's seeds")
    ap.add_argument("--mclust-timeout", type=float, default=900, help="seconds per mclust fit")
    args = ap.parse_args()
    os.makedirs(args.data, exist_ok=True)
    seeds = [int(s) for s in args.seeds.split(",")]
    peers = {}
    have_mclust = True
    for name, X0, y in datasets():
        for scaling, X in scalings(X0):
            key = f"{name}-{scaling}"
            path = os.path.join(args.data, key + ".csv")
            header = ",".join(f"x{j + 1}" for j in range(X.shape[1]))
            np.savetxt(path, X, delimiter=",", header=header, comments="", fmt="%.17g")
            np.savetxt(os.path.join(args.data, key + ".labels"), y, fmt="%d")
            row = {
                "n": int(X.shape[0]),
                "d": int(X.shape[1]),
                "classes": int(len(np.unique(y))),
                "bgmm": [bgmm(X, y, s) for s in seeds],
                "gmm_bic": [gmm_bic(X, y, s) for s in seeds],
            }
            m = mclust(path, y, args.mclust_timeout) if have_mclust else None
            if m is None:
                have_mclust = False
            else:
                row["mclust"] = m
            peers[key] = row
            print(key, json.dumps({k: v for k, v in row.items() if k in ("mclust",)}),
                  [round(r["ari"], 3) for r in row["bgmm"]], [round(r["ari"], 3) for r in row["gmm_bic"]],
                  flush=True)
    if not have_mclust:
        print("R's mclust was not found (Debian: apt install r-cran-mclust): no mclust column",
              file=sys.stderr)
    with open(os.path.join(args.data, "peers.json"), "w") as f:
        json.dump({"seeds": seeds, "peers": peers}, f, indent=1)


if __name__ == "__main__":
    main()
