"""DirichletProcessGaussianMixture: recovery, weights, errors, the Rust library's
results, and scikit-learn's estimator checks."""

import pickle
import warnings
import threading
import time

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.metrics import adjusted_rand_score
from sklearn.utils.estimator_checks import check_estimator

from infimix import DirichletProcessGaussianMixture, expected_failed_checks

from .conftest import infimix_cli

CENTRES = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 8.0], [8.0, 8.0]])


def blobs(n_per=60, seed=0):
    """Four well-separated isotropic clusters (sd 0.7, centres 8 apart)."""
    rng = np.random.default_rng(seed)
    X = np.concatenate([c + 0.7 * rng.standard_normal((n_per, 2)) for c in CENTRES])
    y = np.repeat(np.arange(len(CENTRES)), n_per)
    return X, y


@pytest.mark.parametrize("method", ["gibbs", "vi"])
def test_recovers_well_separated_clusters(method):
    X, y = blobs()
    m = DirichletProcessGaussianMixture(method=method, random_state=3).fit(X)
    assert m.n_components_ == 4
    assert adjusted_rand_score(y, m.predict(X)) == 1.0
    assert adjusted_rand_score(y, m.labels_) == 1.0
    # Each true centre has a fitted mean within 0.3 (the sampling error is ~0.1).
    for c in CENTRES:
        assert np.min(np.linalg.norm(m.means_ - c, axis=1)) < 0.3
    np.testing.assert_allclose(m.weights_, 0.25, atol=1e-9 if method == "gibbs" else 0.01)
    assert m.weights_.sum() == pytest.approx(1.0)
    assert m.covariances_.shape == (4, 2, 2)
    # Fitted covariances are near 0.49 I.
    np.testing.assert_allclose(m.covariances_[:, 0, 0], 0.49, rtol=0.5)
    proba = m.predict_proba(X)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    assert m.score(X) == pytest.approx(np.mean(m.score_samples(X)))
    if method == "vi":
        assert m.converged_ is True
        assert m.lower_bound_ is not None and np.isfinite(m.lower_bound_)
        assert m.log_joint_ is None
    else:
        assert m.converged_ is None and m.lower_bound_ is None
        assert m.log_joint_ is not None and np.isfinite(m.log_joint_)
        assert m.n_iter_ == 100


def test_same_seed_same_fit_and_fit_predict_is_the_partition():
    X, _ = blobs(seed=1)
    a = DirichletProcessGaussianMixture(random_state=7).fit(X)
    b = DirichletProcessGaussianMixture(random_state=7)
    labels = b.fit_predict(X)
    np.testing.assert_array_equal(a.means_, b.means_)
    np.testing.assert_array_equal(labels, a.labels_)
    assert adjusted_rand_score(labels, a.predict(X)) > 0.99


@pytest.mark.parametrize("method", ["gibbs", "vi"])
def test_integer_weights_equal_duplicated_rows(method):
    X, _ = blobs(n_per=40, seed=2)
    w = np.random.default_rng(5).integers(1, 4, size=len(X))
    weighted = DirichletProcessGaussianMixture(method=method, random_state=1).fit(X, sample_weight=w)
    repeated = DirichletProcessGaussianMixture(method=method, random_state=1).fit(np.repeat(X, w, axis=0))
    assert weighted.n_components_ == repeated.n_components_ == 4
    order_w = np.lexsort(weighted.means_.T)
    order_r = np.lexsort(repeated.means_.T)
    # The same model: the chains differ (they visit the rows differently), but
    # they reach the same partition, so the fitted components agree to rounding.
    np.testing.assert_allclose(weighted.means_[order_w], repeated.means_[order_r], atol=1e-12)
    np.testing.assert_allclose(weighted.weights_[order_w], repeated.weights_[order_r], atol=1e-12)
    np.testing.assert_allclose(
        weighted.covariances_[order_w], repeated.covariances_[order_r], atol=1e-12
    )


def test_zero_weights_leave_rows_out_but_label_them():
    X, y = blobs(n_per=30, seed=3)
    noise = np.random.default_rng(0).uniform(-20, 30, size=(10, 2))
    Xn = np.vstack([X, noise])
    w = np.r_[np.ones(len(X)), np.zeros(10)]
    m = DirichletProcessGaussianMixture(random_state=2).fit(Xn, sample_weight=w)
    assert m.n_components_ == 4
    assert len(m.labels_) == len(Xn)
    assert adjusted_rand_score(y, m.labels_[: len(X)]) == 1.0


@pytest.mark.parametrize(
    "X, match",
    [
        (np.array([[0.0, 1.0], [np.nan, 2.0]]), "NaN"),
        (np.array([[0.0, 1.0], [np.inf, 2.0]]), "infinity"),
        (np.zeros((0, 2)), "0 sample"),
        (np.arange(5.0), "2D array"),
    ],
)
def test_bad_input_is_a_value_error(X, match):
    with pytest.raises(ValueError, match=match):
        DirichletProcessGaussianMixture().fit(X)


def test_bad_weights_and_parameters_are_value_errors_with_the_reason():
    X, _ = blobs(n_per=10)
    m = DirichletProcessGaussianMixture()
    with pytest.raises(ValueError, match="Negative"):
        m.fit(X, sample_weight=-np.ones(len(X)))
    with pytest.raises(ValueError, match="non-zero"):
        m.fit(X, sample_weight=np.zeros(len(X)))
    with pytest.raises(ValueError, match=r"sample_weight.shape"):
        m.fit(X, sample_weight=np.ones(3))
    with pytest.raises(ValueError, match="kappa_0"):
        DirichletProcessGaussianMixture(mean_precision_prior=-1.0).fit(X)
    with pytest.raises(ValueError, match="nu_0"):
        DirichletProcessGaussianMixture(degrees_of_freedom_prior=0.5).fit(X)
    with pytest.raises(ValueError, match="positive definite"):
        DirichletProcessGaussianMixture(covariance_prior=[[1.0, 2.0], [2.0, 1.0]]).fit(X)
    with pytest.raises(ValueError, match="mean_prior"):
        DirichletProcessGaussianMixture(mean_prior=[0.0]).fit(X)
    with pytest.raises(ValueError, match="alpha"):
        DirichletProcessGaussianMixture(weight_concentration_prior=0.0).fit(X)
    with pytest.raises(ValueError, match="method"):
        DirichletProcessGaussianMixture(method="em").fit(X)
    with pytest.raises(ValueError, match="n_components"):
        DirichletProcessGaussianMixture(method="vi", n_components=0).fit(X)
    with pytest.warns(UserWarning, match="no effect on the Gibbs sampler"):
        DirichletProcessGaussianMixture(method="gibbs", n_components=5).fit(X)
    with pytest.raises(ValueError, match="sampler"):
        DirichletProcessGaussianMixture(sampler="slice").fit(X)
    with pytest.raises(ValueError, match="n_init=2 is the number of starts"):
        DirichletProcessGaussianMixture(method="gibbs", n_init=2).fit(X)
    with pytest.raises(ValueError, match="n_init"):
        DirichletProcessGaussianMixture(method="vi", n_init=0).fit(X)
    # Keyword-only, as scikit-learn's BayesianGaussianMixture: a positional 5
    # (meant as n_components) is not taken as the method.
    with pytest.raises(TypeError, match="positional"):
        DirichletProcessGaussianMixture(5)  # type: ignore[call-arg, arg-type]


def test_unfitted_and_wrong_width_raise():
    X, _ = blobs(n_per=10)
    m = DirichletProcessGaussianMixture()
    with pytest.raises(NotFittedError):
        m.predict(X)
    m.fit(X)
    with pytest.raises(ValueError, match="features"):
        m.predict(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="NaN"):
        m.score_samples(np.array([[np.nan, 0.0]]))


def test_priors_and_sampling():
    X, _ = blobs(n_per=30)
    m = DirichletProcessGaussianMixture(
        weight_concentration_prior=0.5,
        mean_prior=[4.0, 4.0],
        mean_precision_prior=0.1,
        degrees_of_freedom_prior=5.0,
        covariance_prior=0.5,
        random_state=0,
    ).fit(X)
    assert m.n_components_ == 4
    assert m.alpha_ == 0.5
    Xs, ks = m.sample(2000)
    assert Xs.shape == (2000, 2) and ks.shape == (2000,)
    np.testing.assert_array_equal(m.sample(5)[0], m.sample(5)[0])
    # Draws of component k lie near its mean.
    for k in range(m.n_components_):
        assert np.linalg.norm(Xs[ks == k].mean(axis=0) - m.means_[k]) < 0.2
    counts = np.bincount(ks, minlength=m.n_components_) / 2000
    np.testing.assert_allclose(counts, m.weights_, atol=0.05)
    # The fitted prior is the one given.
    np.testing.assert_array_equal(m.mean_prior_, [4.0, 4.0])
    assert m.mean_precision_prior_ == 0.1
    assert m.degrees_of_freedom_prior_ == 5.0
    np.testing.assert_array_equal(m.covariance_prior_, 0.5 * np.eye(2))


def test_several_vi_starts_keep_the_best_lower_bound():
    rng = np.random.default_rng(4)
    centres = np.array([[0.0, 0.0], [2.5, 0.0], [1.2, 2.2], [6.0, 1.0]])
    X = np.repeat(centres, 100, axis=0) + rng.normal(size=(400, 2))
    better = 0
    for seed in range(4):
        one = DirichletProcessGaussianMixture(method="vi", random_state=seed).fit(X)
        best = DirichletProcessGaussianMixture(method="vi", n_init=4, random_state=seed).fit(X)
        assert one.lower_bound_ is not None and best.lower_bound_ is not None
        assert best.lower_bound_ >= one.lower_bound_
        better += best.lower_bound_ > one.lower_bound_ + 1e-9 * abs(one.lower_bound_)
    assert better >= 1


def test_warm_start_continues_from_the_last_fit():
    X, _ = blobs(n_per=40)
    # VI: from the last fit's responsibilities it needs a quarter of the
    # iterations (66 cold, 16 warm: the merge rounds before stopping and the
    # learned prior's two schedules) and keeps its lower bound.
    m = DirichletProcessGaussianMixture(method="vi", random_state=0).fit(X)
    cold_iter, cold_bound = m.n_iter_, m.lower_bound_
    m.set_params(warm_start=True).fit(X)
    assert m.n_iter_ < cold_iter / 3
    assert m.lower_bound_ is not None and cold_bound is not None
    assert m.lower_bound_ >= cold_bound - 1e-9 * abs(cold_bound)
    # Gibbs: one sweep from the last fit's labels keeps its partition, where
    # one sweep from the default start of a different seed is another chain.
    g = DirichletProcessGaussianMixture(method="gibbs", random_state=0).fit(X)
    before = g.labels_.copy()
    g.set_params(warm_start=True, max_iter=1, random_state=5)
    g.fit(X)
    assert adjusted_rand_score(before, g.labels_) == 1.0
    # A different number of features starts afresh.
    g.fit(np.hstack([X, X[:, :1]]))
    assert g.n_features_in_ == 3
    with pytest.raises(ValueError, match="raise n_components"):
        DirichletProcessGaussianMixture(method="vi", random_state=0).fit(X).set_params(
            warm_start=True, n_components=2
        ).fit(X)


@pytest.mark.parametrize("method", ["gibbs", "vi"])
def test_precisions_and_the_learned_prior(method):
    X, _ = blobs(n_per=30)
    m = DirichletProcessGaussianMixture(method=method, random_state=0).fit(X)
    eye = np.broadcast_to(np.eye(2), m.covariances_.shape)
    np.testing.assert_allclose(m.precisions_ @ m.covariances_, eye, atol=1e-9)
    # precisions_cholesky_ as scikit-learn's: upper triangular, P P^T = precision.
    P = m.precisions_cholesky_
    np.testing.assert_array_equal(np.tril(P, -1), 0.0)
    np.testing.assert_allclose(P @ np.transpose(P, (0, 2, 1)), m.precisions_, rtol=1e-12)
    # The learned prior (the default): mu_0 the data mean, kappa_0 = 0.01,
    # nu_0 = d + 1 + g > d + 1, Psi_0 = c g diag(data variance) with c g > 0.
    np.testing.assert_allclose(m.mean_prior_, X.mean(axis=0), rtol=1e-12)
    assert m.mean_precision_prior_ > 0
    assert m.degrees_of_freedom_prior_ > 3.0
    psi = m.covariance_prior_
    np.testing.assert_array_equal(psi, np.diag(np.diag(psi)))
    ratio = np.diag(psi) / X.var(axis=0)
    assert ratio[0] > 0 and ratio[0] == pytest.approx(ratio[1], rel=1e-9)


@pytest.mark.parametrize("method", ["gibbs", "vi"])
def test_weight_concentration_is_the_stick_posterior(method):
    """Beta(1 + N_k, alpha + sum_{j > k} N_j) with N_k the weighted shares of
    the rows: four equal blobs give N_k = 60 w each (to rounding), weights
    scale them, and E[v_k] reproduces the order of weights_."""
    X, _ = blobs()
    w = np.full(len(X), 2.0)
    m = DirichletProcessGaussianMixture(method=method, random_state=3).fit(X, sample_weight=w)
    a, b = m.weight_concentration_
    assert a.shape == b.shape == (m.n_components_,)
    np.testing.assert_allclose(a - 1.0, 2.0 * 60, rtol=0.05)
    np.testing.assert_allclose(a.sum() - m.n_components_, w.sum(), rtol=1e-9)
    np.testing.assert_allclose(b - m.alpha_, [360.0, 240.0, 120.0, 0.0], atol=0.05 * 120)
    assert b[-1] == pytest.approx(m.alpha_, abs=1e-6)


@pytest.mark.parametrize("method", ["gibbs", "vi"])
def test_verbose_prints_the_fit_and_its_trace(method, capsys):
    X, _ = blobs(n_per=30)
    DirichletProcessGaussianMixture(method=method, random_state=0).fit(X)
    assert capsys.readouterr().out == ""
    m = DirichletProcessGaussianMixture(
        method=method, random_state=0, verbose=2, verbose_interval=5, max_iter=20
    ).fit(X)
    lines = capsys.readouterr().out.splitlines()
    step = "sweep" if method == "gibbs" else "iteration"
    traced = [ln for ln in lines if ln.startswith(f"  {step} ")]
    assert [int(ln.split()[1].rstrip(":")) for ln in traced] == list(
        range(5, m.n_iter_ + 1, 5)
    )
    assert lines[-1].startswith(f"{method}: {m.n_iter_} {step}s")
    assert f"{m.n_components_} components" in lines[-1]
    with pytest.raises(ValueError, match="verbose_interval=0"):
        DirichletProcessGaussianMixture(verbose=1, verbose_interval=0).fit(X)


def test_fits_release_the_gil():
    """Another Python thread runs while a fit runs in Rust."""

    def spin(stop):
        count = 0
        while not stop():
            count += 1
        return count

    t0 = time.perf_counter()
    rate = spin(lambda: time.perf_counter() - t0 > 0.1) / 0.1  # turns per second
    # A fit long enough (about a second of sweeps) that the spinning thread's
    # count tells released from held, whatever the machine's speed and load.
    X, _ = blobs(n_per=2000)
    done = threading.Event()

    def fit_then_signal():
        DirichletProcessGaussianMixture(random_state=0, max_iter=500).fit(X)
        done.set()

    fit = threading.Thread(target=fit_then_signal)
    t0 = time.perf_counter()
    fit.start()
    count = spin(done.is_set)
    elapsed = time.perf_counter() - t0
    fit.join()
    # Holding the GIL, the fit would let this thread run only between Python's
    # 5 ms thread switches before it enters Rust (a few of them); released, this
    # thread spins throughout the fit (about half the time on a busy core).
    assert elapsed > 0.2
    assert count > 0.1 * rate * elapsed, (count, rate, elapsed)


def test_repeated_rows_warn_and_distinct_ones_do_not():
    X, _ = blobs(n_per=20)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        DirichletProcessGaussianMixture(random_state=0).fit(X)
    with pytest.warns(UserWarning, match="240 of the 320 rows repeat an earlier row exactly"):
        DirichletProcessGaussianMixture(random_state=0).fit(np.repeat(X, 4, axis=0))


@pytest.mark.parametrize("covariance_type", ["diag", "spherical", "tied"])
def test_covariance_types_other_than_full_are_refused(covariance_type):
    X, _ = blobs(n_per=10)
    with pytest.raises(ValueError, match=f"covariance_type='{covariance_type}': only 'full'"):
        DirichletProcessGaussianMixture(covariance_type=covariance_type).fit(X)
    m = DirichletProcessGaussianMixture(covariance_type="full", random_state=0).fit(X)
    assert m.covariances_.shape == (m.n_components_, 2, 2)


def test_split_merge_choices_differ_and_bad_ones_say_what_to_pass():
    X, _ = blobs(n_per=25, seed=4)
    alphas = {
        str(choice): DirichletProcessGaussianMixture(random_state=11, split_merge=choice).fit(X).alpha_
        for choice in (True, "plain", "targeted", False)
    }
    assert alphas["True"] == alphas["plain"]
    assert len({alphas["plain"], alphas["targeted"], alphas["False"]}) == 3, alphas
    with pytest.raises(ValueError, match="split_merge='smart'; choose True or 'plain'"):
        DirichletProcessGaussianMixture(split_merge="smart").fit(X)


def test_fitted_estimator_pickles():
    X, _ = blobs(n_per=20)
    m = DirichletProcessGaussianMixture(random_state=0).fit(X)
    back = pickle.loads(pickle.dumps(m))
    np.testing.assert_array_equal(back.predict_proba(X), m.predict_proba(X))


@pytest.mark.parametrize(
    "method, flags, settings",
    [
        ("gibbs", [], {}),
        ("vi", [], {}),
        ("gibbs", ["--moves", "targeted"], {"split_merge": "targeted"}),
        ("gibbs", ["--no-split-merge"], {"split_merge": False}),
    ],
)
def test_same_result_as_the_command_line(method, flags, settings, tmp_path):
    """The estimator with random_state=s is the Rust library's fit with seed s:
    `infimix cluster --seed s` with the same settings gives the same labels, the
    same components and the same concentration (a draw of the chain's chosen
    state, which differs between the split-merge moves)."""
    exe = infimix_cli()
    X, _ = blobs(n_per=25, seed=4)
    w = np.random.default_rng(1).uniform(0.5, 2.0, size=len(X))
    np.savetxt(tmp_path / "x.csv", X, delimiter=",", fmt="%.17g")
    np.savetxt(tmp_path / "w.csv", w, fmt="%.17g")
    import json
    import subprocess

    subprocess.run(
        [exe, "--quiet", "cluster", "--input", tmp_path / "x.csv", "--weights", tmp_path / "w.csv",
         "--labels", tmp_path / "l.csv", "--model", tmp_path / "m.json", "--seed", "11",
         "--method", method, *flags],
        check=True,
    )
    labels = np.loadtxt(tmp_path / "l.csv", dtype=int)
    model = json.loads((tmp_path / "m.json").read_text())
    m = DirichletProcessGaussianMixture(method=method, random_state=11, **settings)
    m.fit(X, sample_weight=w)
    np.testing.assert_array_equal(m.labels_, labels)
    assert m.alpha_ == model["fit"]["alpha"]
    comps = model["components"]
    np.testing.assert_allclose(m.weights_, [c["weight"] for c in comps], rtol=1e-12)
    np.testing.assert_allclose(m.means_, [c["mean"] for c in comps], rtol=1e-12)


# check_estimator: every check passes for Gibbs; for VI one is expected to fail
# (docs/python.md, "scikit-learn's estimator checks"), as the package says.
@pytest.mark.parametrize("method", ["gibbs", "vi"])
def test_check_estimator(method):
    estimator = DirichletProcessGaussianMixture(method=method, random_state=0)
    expected = expected_failed_checks(estimator)
    assert set(expected) == (
        {"check_sample_weight_equivalence_on_dense_data"} if method == "vi" else set()
    )
    results = check_estimator(estimator, expected_failed_checks=expected, on_fail=None)
    failed = [r["check_name"] for r in results if r["status"] == "failed"]
    assert failed == [], failed
    xfailed = {r["check_name"] for r in results if r["status"] == "xfail"}
    assert xfailed == set(expected)
    assert sum(r["status"] == "passed" for r in results) >= 45


@pytest.mark.parametrize("method", ["gibbs", "vi"])
@pytest.mark.parametrize("d", [5, 20, 60])
def test_one_gaussian_is_one_cluster_in_any_dimension(method, d):
    # The learned prior: the old fixed default cut 500 points of one standard
    # Gaussian into 463 clusters at d = 10 and 500 at d = 100.
    X = np.random.default_rng(d).standard_normal((300, d))
    m = DirichletProcessGaussianMixture(method=method, random_state=0).fit(X)
    assert m.n_components_ == 1


@pytest.mark.parametrize("method", ["gibbs", "vi"])
def test_relative_weights_warn_and_rescaled_fit_the_unweighted_data(method):
    from infimix import relative_weights

    X, y = blobs()
    w = np.full(len(X), 1.0 / len(X))
    with pytest.warns(UserWarning, match="multiplicities"):
        DirichletProcessGaussianMixture(method=method, random_state=3).fit(X, sample_weight=w)
    m = DirichletProcessGaussianMixture(method=method, random_state=3).fit(
        X, sample_weight=relative_weights(w)
    )
    np.testing.assert_allclose(relative_weights(w), 1.0)
    assert adjusted_rand_score(y, m.labels_) == 1.0
