"""Clustering with sample weights, next to scikit-learn's BayesianGaussianMixture.

10 000 points from 10 Gaussian clusters in 2-D. Four fits:

1. infimix's DirichletProcessGaussianMixture (collapsed Gibbs sampling with
   split-merge moves) on the points;
2. the same on a weighted summary of the points: each point rounded to a grid of
   step 0.1 and the distinct grid points weighted by their counts (scikit-learn's
   BayesianGaussianMixture has no sample_weight, so it cannot fit such data);
3. infimix's variational inference on the points;
4. scikit-learn's BayesianGaussianMixture (variational, Dirichlet-process prior,
   truncated at 20 components) on the points.

For each: the time, the number of components it uses (weight > 1%) and the
normalised mutual information (NMI) of its labels with the true clusters.

    pip install ./crates/infimix-py               # from the checkout; brings scikit-learn
    python examples/python/cluster_weights.py
"""

import time

import numpy as np
from sklearn.metrics import normalized_mutual_info_score as nmi
from sklearn.mixture import BayesianGaussianMixture

from infimix import DirichletProcessGaussianMixture


def make_data(n=10_000, k=10, seed=0):
    """k clusters with centres uniform in [-20, 20]^2, random covariances of
    standard deviation 0.5 to 1.5, and random sizes."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-20, 20, size=(k, 2))
    sizes = rng.dirichlet(np.full(k, 5.0))
    y = rng.choice(k, size=n, p=sizes)
    X = np.empty((n, 2))
    for j in range(k):
        a = rng.normal(size=(2, 2))
        q, _ = np.linalg.qr(a)
        scale = np.diag(rng.uniform(0.5, 1.5, size=2))
        L = q @ scale
        X[y == j] = centres[j] + rng.standard_normal(((y == j).sum(), 2)) @ L.T
    return X, y


def occupied(weights):
    return int(np.sum(np.asarray(weights) > 0.01))


def main():
    X, y = make_data()
    rows = []

    t = time.perf_counter()
    m = DirichletProcessGaussianMixture(method="gibbs", random_state=0).fit(X)
    rows.append(("infimix Gibbs, points", time.perf_counter() - t, occupied(m.weights_), nmi(y, m.labels_)))

    # The weighted summary: distinct grid points and their counts.
    grid, inverse, counts = np.unique(np.round(X, 1), axis=0, return_inverse=True, return_counts=True)
    t = time.perf_counter()
    mw = DirichletProcessGaussianMixture(method="gibbs", random_state=0).fit(grid, sample_weight=counts)
    elapsed = time.perf_counter() - t
    rows.append(
        (f"infimix Gibbs, {len(grid)} weighted grid points", elapsed, occupied(mw.weights_),
         nmi(y, mw.labels_[inverse.ravel()]))
    )

    t = time.perf_counter()
    mv = DirichletProcessGaussianMixture(method="vi", random_state=0).fit(X)
    rows.append(("infimix VI, points", time.perf_counter() - t, occupied(mv.weights_), nmi(y, mv.labels_)))

    t = time.perf_counter()
    sk = BayesianGaussianMixture(
        n_components=20, weight_concentration_prior_type="dirichlet_process", max_iter=500,
        random_state=0,
    ).fit(X)
    rows.append(
        ("scikit-learn BayesianGaussianMixture", time.perf_counter() - t, occupied(sk.weights_),
         nmi(y, sk.predict(X)))
    )

    print(f"N = {len(X)}, d = 2, K = 10 true clusters")
    print(f"{'fit':45} {'time (s)':>9} {'components':>11} {'NMI':>7}")
    for name, secs, k, score in rows:
        print(f"{name:45} {secs:9.2f} {k:11d} {score:7.4f}")


if __name__ == "__main__":
    main()
