"""The overlap protocol of the real-data issue: `infimix cluster` (Gibbs and VI, their
defaults, seed 0) on overlapping Gaussian clusters, against scikit-learn's
`BayesianGaussianMixture` (Dirichlet-process prior, 20 components) and the Bayes
classifier with the true parameters (the oracle), by NMI against the true labels.

Each draw: N = 10 000 points, K = 10 clusters, equal probabilities, means from
N(0, spread^2 I), covariances from inverse-Wishart(d + 2, I); draw r uses numpy's
generator seeded 1000 + r.

    python benchmarks/compare/overlap.py --d 2 --spread 10
    python benchmarks/compare/overlap.py --d 8 --spread 0.8

It installs nothing (numpy, scipy and scikit-learn in a virtual environment, as
README.md says) and prints one line per draw, then the counts the issue's target
asks for: draws where a method's NMI is within 0.003 of the oracle's, and draws where
it is at most 0.002 below scikit-learn's.
"""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import subprocess
import sys
import tempfile

import numpy as np


def draw(r, d, spread, n=10_000, k=10):
    """(points, true labels, means, covariances) of draw r."""
    from scipy.stats import invwishart

    rng = np.random.default_rng(1000 + r)
    means = rng.normal(0.0, spread, (k, d))
    covs = [np.atleast_2d(invwishart.rvs(df=d + 2, scale=np.eye(d), random_state=rng)) for _ in range(k)]
    z = rng.integers(0, k, n)
    x = np.array([rng.multivariate_normal(means[c], covs[c]) for c in z])
    return x, z, means, covs


def oracle_labels(x, z, means, covs):
    """The Bayes classifier with the true means, covariances and the labels' shares."""
    from scipy.stats import multivariate_normal

    k = len(means)
    lp = np.stack(
        [multivariate_normal(means[c], covs[c]).logpdf(x) + np.log(np.mean(z == c)) for c in range(k)], 1
    )
    return lp.argmax(1)


def infimix_labels(binary, method, x, workdir, moves="plain"):
    """`infimix cluster --method METHOD` with its defaults on the points (for Gibbs,
    with the split-merge moves `--moves MOVES`; `plain` is the default)."""
    points, labels = os.path.join(workdir, "x.csv"), os.path.join(workdir, "labels.txt")
    np.savetxt(points, x, delimiter=",")
    subprocess.run(
        [binary, "cluster", "--method", method, "--input", points, "--labels", labels, "--quiet"]
        + (["--moves", moves] if method == "gibbs" else []),
        check=True,
        capture_output=True,
    )
    return np.loadtxt(labels)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--d", type=int, default=2, help="dimension (2 and 8 in the issue)")
    ap.add_argument("--spread", type=float, default=10.0, help="standard deviation of the means (10 for d = 2, 0.8 for d = 8)")
    ap.add_argument("--draws", type=int, default=8)
    ap.add_argument("--infimix", default="target/release/infimix", help="the infimix binary")
    ap.add_argument("--moves", default="plain", choices=["plain", "targeted"], help="Gibbs split-merge moves (infimix cluster --moves)")
    a = ap.parse_args()
    if not os.access(a.infimix, os.X_OK):
        sys.exit(f"{a.infimix} is not an executable: build it (cargo build --release -p infimix-cli) or pass --infimix")
    from sklearn.metrics import normalized_mutual_info_score as nmi
    from sklearn.mixture import BayesianGaussianMixture

    rows = []
    with tempfile.TemporaryDirectory() as work:
        for r in range(a.draws):
            x, z, means, covs = draw(r, a.d, a.spread)
            row = {"oracle": nmi(z, oracle_labels(x, z, means, covs))}
            for m in ("gibbs", "vi"):
                row[m] = nmi(z, infimix_labels(a.infimix, m, x, work, a.moves))
            bgmm = BayesianGaussianMixture(
                n_components=20, weight_concentration_prior_type="dirichlet_process", random_state=0, max_iter=500
            ).fit(x)
            row["bgmm"] = nmi(z, bgmm.predict(x))
            rows.append(row)
            print(f"draw {r}: " + " ".join(f"{k} {v:.4f}" for k, v in row.items()), flush=True)
    mean = {k: np.mean([row[k] for row in rows]) for k in rows[0]}
    print("mean: " + " ".join(f"{k} {v:.4f}" for k, v in mean.items()))
    for m in ("gibbs", "vi"):
        near = sum(row[m] >= row["oracle"] - 0.003 for row in rows)
        above = sum(row[m] >= row["bgmm"] - 0.002 for row in rows)
        print(f"{m}: within 0.003 of the oracle on {near} of {len(rows)} draws, "
              f"at most 0.002 below scikit-learn on {above} of {len(rows)}")


if __name__ == "__main__":
    main()
