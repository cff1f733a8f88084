"""A Dirichlet-process mixture of Gaussians as a scikit-learn estimator."""

from __future__ import annotations

import numbers
import time
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import solve_triangular
from scipy.special import logsumexp
from sklearn.base import BaseEstimator, DensityMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils import check_random_state
from sklearn.utils.validation import _check_sample_weight, check_is_fitted, validate_data

from . import _core

if TYPE_CHECKING:
    from typing_extensions import Self

#: The default ``max_iter`` of each method: Gibbs sweeps, VI iterations.
DEFAULT_MAX_ITER = {"gibbs": 100, "vi": 200}

_VI_WEIGHT_CHECK = (
    "truncated VI's stick-breaking posterior is not exchangeable: E[pi_k] depends "
    "on a cluster's stick position k, which comes from the weighted k-means++ "
    "start; integer weights and repeated rows draw different starts, so on the "
    "check's data they reach the same partition with clusters of equal size on "
    "different sticks, hence different weights and predict_proba"
)


def expected_failed_checks(estimator: DirichletProcessGaussianMixture) -> dict[str, str]:
    """The scikit-learn estimator checks that ``estimator`` is known to fail,
    each with the reason, for ``sklearn.utils.estimator_checks.check_estimator(
    estimator, expected_failed_checks=expected_failed_checks(estimator))`` or
    ``parametrize_with_checks(..., expected_failed_checks=expected_failed_checks)``:
    none with ``method="gibbs"``; with ``method="vi"``,
    ``check_sample_weight_equivalence_on_dense_data`` (docs/python.md,
    "scikit-learn's estimator checks")."""
    if getattr(estimator, "method", None) == "vi":
        return {"check_sample_weight_equivalence_on_dense_data": _VI_WEIGHT_CHECK}
    return {}


class DirichletProcessGaussianMixture(DensityMixin, BaseEstimator):
    """Dirichlet-process mixture of Gaussians with a Normal-inverse-Wishart prior.

    The number of components is inferred from the data. Two inference methods:
    collapsed Gibbs sampling with split-merge moves (``method="gibbs"``, Neal
    2000 algorithm 3, Jain and Neal 2004), which returns the visited partition
    of highest joint density, and truncated variational inference
    (``method="vi"``, Blei and Jordan 2006) with merge moves. Both take sample
    weights: a weight is a multiplicity (weight 2 counts as a duplicated row,
    weight 0 leaves the row out of the fit).

    Parameters are named as in :class:`sklearn.mixture.BayesianGaussianMixture`
    where they mean the same, and are keyword-only as there (so that
    ``DirichletProcessGaussianMixture(5)`` is an error, not ``method=5``).

    Parameters
    ----------
    method : {"gibbs", "vi"}, default="gibbs"
        The inference method.
    n_components : int or None, default=None
        VI only: the truncation level, the most components the fit can use
        (keep it well above the number of clusters you expect); None: 20.
        Gibbs sampling needs no bound: a value given with ``method="gibbs"``
        has no effect and says so in a warning.
    covariance_type : {"full"}, default="full"
        Each component's covariance is a full matrix (the Normal-inverse-Wishart
        base measure). scikit-learn's "tied", "diag" and "spherical" are not
        implemented and are refused with an error that says so (not silently
        fitted as "full").
    max_iter : int or None, default=None
        Gibbs: the number of sweeps (default 100). VI: the most iterations
        (default 200).
    tol : float, default=1e-6
        VI only: stop when the relative change of the lower bound is at most
        ``tol`` (and no merge move improves it).
    weight_concentration_prior : float or None, default=None
        The concentration alpha of the Dirichlet process (> 0; larger values
        favour more components). None: alpha is learned under the Gamma prior
        ``alpha_prior``.
    alpha_prior : (float, float), default=(1.0, 1.0)
        The (shape, rate) of the Gamma prior on alpha when
        ``weight_concentration_prior`` is None (resampled every sweep by
        Escobar and West's method for Gibbs, updated variationally for VI),
        started at its mean shape / rate.
    mean_prior, mean_precision_prior, degrees_of_freedom_prior, covariance_prior
        The Normal-inverse-Wishart prior. With all four None (the default) the
        prior is **learned** from the data, so that it is right in any
        dimension and on any scale: mu_0 = the data mean, kappa_0 = 0.01,
        Psi_0 = c g diag(data variance) and nu_0 = n_features + 1 + g, with
        the cluster scale c and the shape tie g resampled every sweep under a
        log-uniform hyperprior (Gibbs) or set to their most likely values
        (VI); see docs/algorithm.md. With any of them given the prior is fixed,
        and the others take the data-scaled defaults below.
    mean_prior : array-like of shape (n_features,) or None, default=None
        mu_0, the prior mean of the component means. None: the (weighted) data
        mean.
    mean_precision_prior : float or None, default=None
        kappa_0 (> 0): how strongly the component means are drawn to
        ``mean_prior``. None: 0.01 (means may lie anywhere within about ten
        cluster widths of the data mean).
    degrees_of_freedom_prior : float or None, default=None
        nu_0 (> n_features - 1) of the inverse-Wishart prior on the
        covariances. None: n_features + 2 in a fixed prior, the smallest
        integer for which the prior mean of a covariance exists.
    covariance_prior : float, array-like of shape (n_features,) or (n_features, n_features), or None, default=None
        Psi_0, the scale matrix of the inverse-Wishart prior (a float means
        that multiple of the identity, a vector that diagonal). None in a
        fixed prior: diag(data variance) / 16 (a component's standard
        deviation a quarter of the data's in each coordinate; right in two
        dimensions, too small in ten or more).
    random_state : int, RandomState instance or None, default=None
        The seed of the sampler (the generator is ChaCha8, seeded with this
        integer; the same seed gives the same fit, as the Rust library and the
        ``infimix cluster`` command give with ``--seed``).
    sampler : {"collapsed", "uncollapsed"}, default="collapsed"
        Gibbs only: integrate the component parameters out (Neal's algorithm
        3), or sample them every sweep as the thesis's Algorithm 1 does.
    split_merge : bool or {"plain", "targeted"}, default=True
        Gibbs only: the split-merge proposals made after every sweep. True or
        "plain": Jain and Neal's, from uniformly drawn pairs of points;
        "targeted": also greedy launch scans, splits proposed from within a
        cluster and reallocations of two clusters' points (they mix better on
        overlapping clusters and cost two to three times as much per sweep; the
        same moves as ``infimix cluster --moves targeted``); False: none.
    estimate : {"max_joint", "last"}, default="max_joint"
        Gibbs only: report the visited state of highest joint density (a MAP
        partition) or the last one.
    prune_fraction : float, default=1e-3
        VI only: components with less than this fraction of the total weight
        are left out of the fitted mixture.
    merge_trials : int, default=10
        VI only: merge proposals per round (0: plain coordinate ascent).
    n_init : int, default=1
        VI only: the number of starts (k-means++ seedings drawn one after the
        other); the fit of highest lower bound is kept, and the first start is
        the fit of ``n_init=1``. A Gibbs chain starts once: ``n_init > 1`` with
        ``method="gibbs"`` is a ValueError (run several ``random_state`` instead).
    warm_start : bool, default=False
        Start each fit after the first from the last fitted mixture, as
        scikit-learn's ``warm_start``: Gibbs from its labels of the rows
        (``predict``), VI from its responsibilities (``predict_proba``, one
        start: ``n_init`` then applies to the first fit only). A fit on a
        different number of features starts afresh.

    Attributes
    ----------
    weights_ : ndarray of shape (n_components_,)
        The weights of the occupied components, largest first, summing to 1.
    means_ : ndarray of shape (n_components_, n_features)
        The component means.
    covariances_ : ndarray of shape (n_components_, n_features, n_features)
        The component covariances.
    precisions_ : ndarray of shape (n_components_, n_features, n_features)
        Their inverses.
    precisions_cholesky_ : ndarray of shape (n_components_, n_features, n_features)
        The Cholesky factors of the precisions, as scikit-learn's ``full``
        covariance type: ``precisions_[k] = P @ P.T`` for the upper-triangular
        ``P = precisions_cholesky_[k]``.
    mean_prior_, mean_precision_prior_, degrees_of_freedom_prior_, covariance_prior_
        The Normal-inverse-Wishart prior of the fit (mu_0 of shape (n_features,),
        kappa_0, nu_0, and Psi_0 of shape (n_features, n_features)): the one
        given, or the learned one at the hyperparameters of the reported state
        (Gibbs) or the final ones (VI).
    n_components_ : int
        The number of occupied components.
    labels_ : ndarray of shape (n_samples,)
        The component of each training row (what :meth:`fit_predict` returns):
        Gibbs, its most probable component of the fitted mixture (as
        :meth:`predict`; the chosen state's own labels are draws, which put
        some rows between overlapping clusters in the less probable one); VI,
        its largest responsibility.
    converged_ : bool or None
        VI: whether the stopping rule was met before ``max_iter``. Gibbs: None
        (a Gibbs chain has no stopping rule; it runs ``max_iter`` sweeps).
    n_iter_ : int
        Sweeps (Gibbs) or iterations (VI) run.
    lower_bound_ : float or None
        VI: the final evidence lower bound. Gibbs: None.
    log_joint_ : float or None
        Gibbs: ln p(z, x | alpha) of the reported state. VI: None.
    alpha_ : float
        The concentration alpha of the reported state (Gibbs) or its
        posterior mean (VI).
    weight_concentration_ : tuple of two ndarrays of shape (n_components_,)
        The Beta(a_k, b_k) posterior of each stick-breaking fraction v_k, as
        scikit-learn's for its Dirichlet-process prior, with the components in
        the order of ``weights_``: a_k = 1 + N_k and b_k = alpha_ + sum over
        j > k of N_j, where N_k = sum_i w_i p(k | x_i) is the component's
        (weighted) share of the training rows under the fitted mixture (the
        coordinate update of q(v_k) in Blei and Jordan 2006, given alpha_ and
        these shares).
    n_features_in_ : int
        The number of features seen during fit.
    """

    weights_: NDArray[np.float64]
    means_: NDArray[np.float64]
    covariances_: NDArray[np.float64]
    precisions_: NDArray[np.float64]
    precisions_cholesky_: NDArray[np.float64]
    mean_prior_: NDArray[np.float64]
    mean_precision_prior_: float
    degrees_of_freedom_prior_: float
    covariance_prior_: NDArray[np.float64]
    n_components_: int
    labels_: NDArray[np.intp]
    converged_: bool | None
    n_iter_: int
    lower_bound_: float | None
    log_joint_: float | None
    alpha_: float
    weight_concentration_: tuple[NDArray[np.float64], NDArray[np.float64]]
    n_features_in_: int

    def __init__(
        self,
        *,
        method: str = "gibbs",
        n_components: int | None = None,
        covariance_type: str = "full",
        max_iter: int | None = None,
        tol: float = 1e-6,
        weight_concentration_prior: float | None = None,
        alpha_prior: tuple[float, float] = (1.0, 1.0),
        mean_prior: ArrayLike | None = None,
        mean_precision_prior: float | None = None,
        degrees_of_freedom_prior: float | None = None,
        covariance_prior: ArrayLike | None = None,
        random_state: int | np.random.RandomState | None = None,
        sampler: str = "collapsed",
        split_merge: bool | str = True,
        estimate: str = "max_joint",
        prune_fraction: float = 1e-3,
        merge_trials: int = 10,
        n_init: int = 1,
        warm_start: bool = False,
        verbose: int = 0,
        verbose_interval: int = 10,
    ) -> None:
        self.method = method
        self.n_components = n_components
        self.covariance_type = covariance_type
        self.max_iter = max_iter
        self.tol = tol
        self.weight_concentration_prior = weight_concentration_prior
        self.alpha_prior = alpha_prior
        self.mean_prior = mean_prior
        self.mean_precision_prior = mean_precision_prior
        self.degrees_of_freedom_prior = degrees_of_freedom_prior
        self.covariance_prior = covariance_prior
        self.random_state = random_state
        self.sampler = sampler
        self.split_merge = split_merge
        self.estimate = estimate
        self.prune_fraction = prune_fraction
        self.merge_trials = merge_trials
        self.n_init = n_init
        self.warm_start = warm_start
        self.verbose = verbose
        self.verbose_interval = verbose_interval

    # -- fitting ------------------------------------------------------------

    def fit(self, X: ArrayLike, y: object = None, sample_weight: ArrayLike | None = None) -> Self:
        """Fit the mixture to the rows of X.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : ignored
        sample_weight : array-like of shape (n_samples,) or None
            Non-negative multiplicities, not all zero. None: weight 1 each.

        Returns
        -------
        self
        """
        self._fit(X, sample_weight)
        return self

    def fit_predict(
        self, X: ArrayLike, y: object = None, sample_weight: ArrayLike | None = None
    ) -> NDArray[np.intp]:
        """Fit the mixture and return the component of each row (``labels_``):
        Gibbs, the same as :meth:`predict` on the same rows; VI, the largest
        responsibility, which agrees with :meth:`predict` except, rarely, at
        component borders."""
        self._fit(X, sample_weight)
        return self.labels_

    def _fit(self, X: ArrayLike, sample_weight: ArrayLike | None) -> None:
        previous_d = getattr(self, "n_features_in_", None) if hasattr(self, "weights_") else None
        data: NDArray[np.float64] = validate_data(
            self, X, dtype=np.float64, order="C", ensure_min_samples=1
        )
        n, d = data.shape
        warm = bool(self.warm_start) and previous_d == d
        if self.method not in DEFAULT_MAX_ITER:
            raise ValueError(f"method={self.method!r}; choose 'gibbs' or 'vi'")
        if self.covariance_type != "full":
            raise ValueError(
                f"covariance_type={self.covariance_type!r}: only 'full' is implemented "
                "(each component has a full covariance, under a Normal-inverse-Wishart "
                "prior); leave covariance_type='full'"
            )
        if sample_weight is not None:
            sample_weight = np.ascontiguousarray(
                _check_sample_weight(sample_weight, data, dtype=np.float64, ensure_non_negative=True)
            )
            message = _core.weight_scale_warning(sample_weight)
            if message is not None:
                warnings.warn(message.replace("`infimix cluster --relative-weights`, ", ""),
                              UserWarning, stacklevel=3)
        message = _core.repeated_rows_warning(data, sample_weight)
        if message is not None:
            warnings.warn(message, UserWarning, stacklevel=3)
        if self.method == "gibbs" and self.n_components is not None:
            # A warning, not an error: scikit-learn's estimator checks set
            # n_components on every estimator that has it.
            warnings.warn(
                f"n_components={self.n_components!r} is the truncation of variational "
                "inference and has no effect on the Gibbs sampler, which has no bound on "
                "the number of components (it infers it); leave n_components=None, or use "
                "method='vi'",
                UserWarning,
                stacklevel=3,
            )
        n_init = _count("n_init", self.n_init)
        if self.method == "gibbs" and n_init != 1:
            raise ValueError(
                f"n_init={n_init} is the number of starts of variational inference; a Gibbs "
                "chain starts once: use method='vi', or fit with several random_state values"
            )
        n_components = _count(
            "n_components", 20 if self.n_components is None else self.n_components
        )
        max_iter = DEFAULT_MAX_ITER[self.method] if self.max_iter is None else self.max_iter
        init_labels: list[int] | None = None
        init_responsibilities: NDArray[np.float64] | None = None
        if warm and self.method == "gibbs":
            init_labels = [int(k) for k in self.predict(data)]
        elif warm:
            resp = self.predict_proba(data)
            if resp.shape[1] > n_components:
                raise ValueError(
                    f"warm_start: the last fit has {resp.shape[1]} components, more than "
                    f"n_components={n_components}; raise n_components or set warm_start=False"
                )
            init_responsibilities = np.zeros((n, n_components))
            init_responsibilities[:, : resp.shape[1]] = resp
            n_init = 1
        alpha = self.weight_concentration_prior
        verbose = _count("verbose", self.verbose, minimum=0)
        verbose_interval = _count("verbose_interval", self.verbose_interval)
        started = time.perf_counter()
        result = _core.fit_mixture(
            data,
            sample_weight,
            method=self.method,
            seed=self._seed(),
            max_iter=_count("max_iter", max_iter),
            tol=float(self.tol),
            n_components=n_components,
            alpha=None if alpha is None else float(alpha),
            alpha_prior=_pair("alpha_prior", self.alpha_prior),
            mean_prior=self._mean_prior(d),
            mean_precision_prior=_optional_float(self.mean_precision_prior),
            covariance_prior=self._covariance_prior(d),
            degrees_of_freedom_prior=_optional_float(self.degrees_of_freedom_prior),
            sampler=str(self.sampler),
            split_merge=_split_merge(self.split_merge),
            estimate=str(self.estimate),
            prune_fraction=float(self.prune_fraction),
            merge_trials=_count("merge_trials", self.merge_trials, minimum=0),
            n_init=n_init,
            init_labels=init_labels,
            init_responsibilities=init_responsibilities,
        )
        # Components by decreasing weight (the library's order), equal weights
        # (to rounding) by their means: the order then depends on the fitted
        # model only, not on the chain's bookkeeping, so that integer weights
        # and repeated rows that reach the same partition also number it alike.
        weights, means = result["weights"], result["means"]
        order = np.lexsort(tuple(means.T[::-1]) + (-np.round(weights, 12),))
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        self.weights_ = weights[order]
        self.means_ = means[order]
        self.covariances_ = result["covariances"][order]
        self.precisions_cholesky_ = _precisions_cholesky(self.covariances_)
        self.precisions_ = self.precisions_cholesky_ @ np.transpose(
            self.precisions_cholesky_, (0, 2, 1)
        )
        self.mean_prior_ = result["mean_prior"]
        self.mean_precision_prior_ = result["mean_precision_prior"]
        self.degrees_of_freedom_prior_ = result["degrees_of_freedom_prior"]
        self.covariance_prior_ = result["covariance_prior"]
        self.n_components_ = len(self.weights_)
        self.labels_ = rank[result["labels"]].astype(np.intp)
        self.converged_ = result["converged"]
        self.n_iter_ = result["n_iter"]
        self.lower_bound_ = result["lower_bound"]
        self.log_joint_ = result["log_joint"]
        self.alpha_ = result["alpha"]
        self.weight_concentration_ = self._stick_posterior(data, sample_weight)
        if verbose:
            self._report(result["trace"], time.perf_counter() - started, verbose, verbose_interval)
        if self.converged_ is False:
            warnings.warn(
                f"variational inference did not converge in {self.n_iter_} iterations; "
                "raise max_iter or tol",
                ConvergenceWarning,
            )

    def _stick_posterior(
        self, data: NDArray[np.float64], sample_weight: NDArray[np.float64] | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``weight_concentration_``: Beta(1 + N_k, alpha + sum_{j > k} N_j)."""
        resp = self.predict_proba(data)
        counts = resp.sum(axis=0) if sample_weight is None else sample_weight @ resp
        later = counts[::-1].cumsum()[::-1] - counts
        return 1.0 + counts, self.alpha_ + later

    def _report(
        self, trace: NDArray[np.float64], seconds: float, verbose: int, interval: int
    ) -> None:
        """What ``verbose`` prints: the fit's summary and, at 2, its trace."""
        gibbs = self.method == "gibbs"
        step, value = ("sweep", "log joint") if gibbs else ("iteration", "lower bound")
        if verbose >= 2:
            for number, v, k in trace:
                if int(number) % interval == 0:
                    print(f"  {step} {int(number)}: {value} {v:.6g}, {int(k)} components")
        final = self.log_joint_ if gibbs else self.lower_bound_
        status = "" if gibbs else (", converged" if self.converged_ else ", not converged")
        print(
            f"{self.method}: {self.n_iter_} {step}s{status}, {value} {final:.6g}, "
            f"{self.n_components_} components, {seconds:.2f} s"
        )

    def _seed(self) -> int:
        rs = self.random_state
        if isinstance(rs, numbers.Integral) and not isinstance(rs, bool):
            if rs < 0 or rs >= 2**64:
                raise ValueError(f"random_state={rs}; give an integer in [0, 2**64)")
            return int(rs)
        return int(check_random_state(rs).randint(0, 2**63 - 1, dtype=np.int64))

    def _mean_prior(self, d: int) -> list[float] | None:
        if self.mean_prior is None:
            return None
        mu = np.asarray(self.mean_prior, dtype=np.float64).ravel()
        if mu.shape != (d,):
            raise ValueError(
                f"mean_prior has {mu.size} entries but X has {d} features; give one per feature"
            )
        return [float(v) for v in mu]

    def _covariance_prior(self, d: int) -> NDArray[np.float64] | None:
        if self.covariance_prior is None:
            return None
        c = np.asarray(self.covariance_prior, dtype=np.float64)
        if c.ndim == 0:
            c = float(c) * np.eye(d)
        elif c.ndim == 1 and c.shape == (d,):
            c = np.diag(c)
        if c.shape != (d, d):
            raise ValueError(
                f"covariance_prior has shape {c.shape}; give a float, a vector of {d} "
                f"variances or a ({d}, {d}) matrix"
            )
        return np.ascontiguousarray(c)

    # -- using the fitted mixture -------------------------------------------

    def _log_joint(self, X: ArrayLike) -> NDArray[np.float64]:
        check_is_fitted(self)
        data: NDArray[np.float64] = validate_data(
            self, X, reset=False, dtype=np.float64, order="C"
        )
        return _core.mixture_log_joint(self.weights_, self.means_, self.covariances_, data)

    def predict(self, X: ArrayLike) -> NDArray[np.intp]:
        """The most probable component of each row of X."""
        return np.argmax(self._log_joint(X), axis=1)

    def predict_proba(self, X: ArrayLike) -> NDArray[np.float64]:
        """p(k | x) for each row x of X and component k: shape (n_samples, n_components_)."""
        lj = self._log_joint(X)
        return np.exp(lj - logsumexp(lj, axis=1, keepdims=True))

    def score_samples(self, X: ArrayLike) -> NDArray[np.float64]:
        """ln p(x) of each row x of X under the fitted mixture."""
        return logsumexp(self._log_joint(X), axis=1)

    def score(self, X: ArrayLike, y: object = None) -> float:
        """The mean of ln p(x) over the rows of X."""
        return float(np.mean(self.score_samples(X)))

    def sample(self, n_samples: int = 1) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
        """Draw n_samples points from the fitted mixture (seeded by random_state).

        Returns
        -------
        X : ndarray of shape (n_samples, n_features)
        y : ndarray of shape (n_samples,), the component of each point
        """
        check_is_fitted(self)
        n = _count("n_samples", n_samples)
        x, k = _core.mixture_sample(
            self.weights_, self.means_, self.covariances_, n, self._seed()
        )
        return x, k.astype(np.intp)


def _count(name: str, value: object, minimum: int = 1) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, bool) or value < minimum:
        raise ValueError(f"{name}={value!r}; give an integer >= {minimum}")
    return int(value)


def _split_merge(value: object) -> str:
    # bool first: True == 1, and a numpy bool is not a str
    if isinstance(value, (bool, np.bool_)):
        return "plain" if value else "none"
    if value in ("plain", "targeted"):
        return str(value)
    raise ValueError(f"split_merge={value!r}; choose True or 'plain', 'targeted', or False")


def _pair(name: str, value: Any) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r}; give a pair (shape, rate) of positive numbers") from None
    return a, b


def _optional_float(value: float | None) -> float | None:
    return None if value is None else float(value)


def _precisions_cholesky(covariances: NDArray[np.float64]) -> NDArray[np.float64]:
    """For each covariance S = L L^T (L lower triangular), the upper-triangular
    P = L^{-T} with S^{-1} = P P^T (scikit-learn's ``precisions_cholesky_``)."""
    out = np.empty_like(covariances)
    eye = np.eye(covariances.shape[1])
    for k, s in enumerate(covariances):
        lower = np.linalg.cholesky(s)
        out[k] = solve_triangular(lower, eye, lower=True).T
    return out
