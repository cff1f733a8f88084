//! `infimix._core`: the Rust half of the Python package `infimix`.
//!
//! A thin layer over the library: arrays in (float64, C order, read without a
//! copy), library calls with the GIL released, plain arrays and dicts out. The
//! Python classes (`infimix.DirichletProcessGaussianMixture`,
//! `infimix.Optimizer`, in `python/infimix/`) validate their arguments the way
//! scikit-learn and pycma users expect and call the functions here.
//!
//! Errors: the library's [`infimix::Error`] becomes `ValueError` when the input
//! or a parameter is wrong ([`Error::InvalidInput`], [`Error::InvalidParameter`])
//! and `RuntimeError` otherwise, with the library's message. A Rust panic never
//! reaches Python as a panic: [`guarded`] catches it and raises `RuntimeError`.

use infimix::Error;
use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::gibbs::SplitMergeParams;
use infimix::dpmm::gibbs::{Estimate, GibbsFitParams, GibbsParams, Init, Variant, fit_gibbs};
use infimix::dpmm::mixture::Mixture;
use infimix::dpmm::vi::{ViInit, ViParams, fit_vi};
use infimix::niw::{BaseMeasure, NiwHyperprior, NiwPrior};
use infimix::persist::StateFile;
use infimix::problems::Bounds;
use infimix::search::ask_tell::AskTell;
use infimix::search::config::{RunConfig, RunSpec};
use infimix::search::session::Session;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use numpy::{PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// A float64 matrix handed to Python.
type Matrix<'py> = Bound<'py, PyArray2<f64>>;
/// A float64 vector handed to Python.
type Vector<'py> = Bound<'py, PyArray1<f64>>;

/// The Python exception for a library error: `ValueError` for bad input or
/// parameters, `RuntimeError` for numerical breakdowns and missing data.
fn to_py_err(e: Error) -> PyErr {
    match e {
        Error::InvalidInput(_) | Error::InvalidParameter(_) => PyValueError::new_err(e.to_string()),
        Error::Numerical(_) | Error::MissingData(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

/// Runs `f` with the GIL released; a library error becomes the Python exception
/// of [`to_py_err`] and a panic a `RuntimeError` (it never unwinds into Python).
fn guarded<T: Send>(py: Python<'_>, f: impl FnOnce() -> infimix::Result<T> + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(f)))
        .map_err(|panic| {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            PyRuntimeError::new_err(format!(
                "internal error in infimix (please report it with the input that caused it): {what}"
            ))
        })?
        .map_err(to_py_err)
}

/// The rows of a C-order (n, d) float64 array as one flat slice (no copy).
fn rows<'a>(what: &str, a: &'a PyReadonlyArray2<'_, f64>) -> PyResult<(&'a [f64], usize, usize)> {
    let (n, d) = (a.shape()[0], a.shape()[1]);
    let flat = a.as_slice().map_err(|_| {
        PyValueError::new_err(format!(
            "{what} must be a C-contiguous float64 array; pass numpy.ascontiguousarray({what}, dtype=float)"
        ))
    })?;
    Ok((flat, n, d))
}

/// A flat row-major buffer as an (n, d) array.
fn to_array2(py: Python<'_>, flat: Vec<f64>, n: usize, d: usize) -> PyResult<Matrix<'_>> {
    Array2::from_shape_vec((n, d), flat)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: array shape: {e}")))
}

/// The fitted mixture as arrays: weights (K,), means (K, d), covariances (K, d, d).
fn mixture_arrays<'py>(py: Python<'py>, m: &Mixture, out: &Bound<'py, PyDict>) -> PyResult<()> {
    let (k, d) = (m.n_components(), m.dim());
    out.set_item(
        "weights",
        Array1::from(m.weights().to_vec()).into_pyarray(py),
    )?;
    let means: Vec<f64> = m.means().into_iter().flatten().collect();
    out.set_item("means", to_array2(py, means, k, d)?)?;
    let mut covs = Array3::<f64>::zeros((k, d, d));
    for (c, s) in m.covariances().iter().enumerate() {
        for i in 0..d {
            for j in 0..d {
                covs[[c, i, j]] = s[(i, j)];
            }
        }
    }
    out.set_item("covariances", covs.into_pyarray(py))?;
    Ok(())
}

/// A mixture from the fitted arrays (checked again: weights >= 0, covariances
/// symmetric positive definite).
fn mixture_from(
    weights: &PyReadonlyArray1<'_, f64>,
    means: &PyReadonlyArray2<'_, f64>,
    covariances: &PyReadonlyArray3<'_, f64>,
) -> PyResult<Mixture> {
    let w = weights.as_array().to_vec();
    let mu = means.as_array();
    let cov = covariances.as_array();
    let (k, d) = (mu.shape()[0], mu.shape()[1]);
    if w.len() != k || cov.shape() != [k, d, d] {
        return Err(PyValueError::new_err(format!(
            "a mixture of {} weights needs means of shape ({}, d) and covariances of shape ({}, d, d); got {:?} and {:?}",
            w.len(),
            w.len(),
            w.len(),
            mu.shape(),
            cov.shape()
        )));
    }
    let means: Vec<Vec<f64>> = mu.outer_iter().map(|r| r.to_vec()).collect();
    let covs = cov
        .outer_iter()
        .map(|s| nalgebra::DMatrix::from_fn(d, d, |i, j| s[[i, j]]))
        .collect();
    Mixture::new(w, means, covs).map_err(to_py_err)
}

/// The Normal-inverse-Wishart prior as the estimator sets it: with none of its four
/// parameters given, learned from the data ([`NiwHyperprior::from_data`]); with
/// any given, fixed, the others infimix's data-scaled defaults
/// ([`NiwPrior::from_data`]).
struct PriorChoice {
    mu_0: Option<Vec<f64>>,
    kappa_0: Option<f64>,
    psi_0: Option<Vec<f64>>,
    nu_0: Option<f64>,
}

impl PriorChoice {
    fn build(
        self,
        data: &[f64],
        d: usize,
        weights: Option<&[f64]>,
    ) -> infimix::Result<BaseMeasure> {
        if self.mu_0.is_none()
            && self.kappa_0.is_none()
            && self.psi_0.is_none()
            && self.nu_0.is_none()
        {
            return Ok(NiwHyperprior::from_data(data, d, weights)?.into());
        }
        let default = NiwPrior::from_data(data, d, weights)?;
        let prior = NiwPrior::new(
            self.mu_0.unwrap_or_else(|| default.mu_0().to_vec()),
            self.kappa_0.unwrap_or(default.kappa_0()),
            self.psi_0.unwrap_or_else(|| default.psi_0().to_vec()),
            self.nu_0.unwrap_or(default.nu_0()),
        )
        .map_err(|e| {
            Error::param(format!(
                "{e} (mean_prior is mu_0, mean_precision_prior kappa_0, covariance_prior Psi_0, \
                 degrees_of_freedom_prior nu_0)"
            ))
        })?;
        Ok(prior.into())
    }
}

/// What either method's fit hands back to Python.
struct Fitted {
    mixture: Mixture,
    labels: Vec<usize>,
    alpha: f64,
    n_iter: usize,
    /// VI only: whether the stopping rule was met.
    converged: Option<bool>,
    /// VI only: the final ELBO.
    lower_bound: Option<f64>,
    /// Gibbs only: ln p(z, x | alpha) of the reported state, and its sweep.
    log_joint: Option<f64>,
    chosen_sweep: Option<usize>,
    /// One row per sweep (Gibbs) or iteration (VI) of the fit kept: its
    /// number, ln p(z, x | alpha) (Gibbs) or the ELBO (VI), and the occupied
    /// (Gibbs) or active (VI) components, n_iter x 3 row-major.
    trace: Vec<f64>,
    /// The prior of the fit: the fixed one, or a learned one at the
    /// hyperparameters of the reported state (Gibbs) or the final ones (VI).
    prior: NiwPrior,
}

/// Fits a Dirichlet-process mixture of Gaussians to the rows of `x` by
/// collapsed Gibbs sampling (`method="gibbs"`) or variational inference
/// (`method="vi"`), with optional sample weights (multiplicities). Returns a
/// dict: weights, means, covariances, labels, alpha, n_iter, converged,
/// lower_bound (VI), log_joint and chosen_sweep (Gibbs), the trace (one row per
/// sweep or iteration: number, log joint or ELBO, components) and the fit's prior.
#[pyfunction]
#[pyo3(signature = (
    x, sample_weight, *, method, seed, max_iter, tol, n_components,
    alpha, alpha_prior, mean_prior, mean_precision_prior, covariance_prior,
    degrees_of_freedom_prior, sampler, split_merge, estimate, prune_fraction, merge_trials,
    n_init, init_labels=None, init_responsibilities=None
))]
#[allow(clippy::too_many_arguments)] // the estimator's hyperparameters, one argument each
fn fit_mixture<'py>(
    py: Python<'py>,
    x: PyReadonlyArray2<'py, f64>,
    sample_weight: Option<PyReadonlyArray1<'py, f64>>,
    method: &str,
    seed: u64,
    max_iter: usize,
    tol: f64,
    n_components: usize,
    alpha: Option<f64>,
    alpha_prior: (f64, f64),
    mean_prior: Option<Vec<f64>>,
    mean_precision_prior: Option<f64>,
    covariance_prior: Option<PyReadonlyArray2<'py, f64>>,
    degrees_of_freedom_prior: Option<f64>,
    sampler: &str,
    split_merge: &str,
    estimate: &str,
    prune_fraction: f64,
    merge_trials: usize,
    n_init: usize,
    init_labels: Option<Vec<usize>>,
    init_responsibilities: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (data, n, d) = rows("X", &x)?;
    let weights = match &sample_weight {
        Some(w) => {
            let w = w.as_slice().map_err(|_| {
                PyValueError::new_err("sample_weight must be a contiguous float64 array")
            })?;
            if w.len() != n {
                return Err(PyValueError::new_err(format!(
                    "sample_weight has {} entries for {n} samples; give one weight per row of X",
                    w.len()
                )));
            }
            Some(w)
        }
        None => None,
    };
    let psi_0 = covariance_prior
        .as_ref()
        .map(|c| rows("covariance_prior", c).map(|(flat, _, _)| flat.to_vec()))
        .transpose()?;
    let concentration = match alpha {
        Some(a) => Concentration::Fixed(a),
        None => Concentration::GammaPrior {
            shape: alpha_prior.0,
            rate: alpha_prior.1,
            initial: alpha_prior.0 / alpha_prior.1,
        },
    };
    let variant = match sampler {
        "collapsed" => Variant::Collapsed,
        "uncollapsed" => Variant::Uncollapsed,
        other => {
            return Err(PyValueError::new_err(format!(
                "sampler = '{other}'; choose 'collapsed' or 'uncollapsed'"
            )));
        }
    };
    let split_merge = match split_merge {
        "plain" => SplitMergeParams::default(),
        "targeted" => SplitMergeParams::targeted(),
        "none" => SplitMergeParams::disabled(),
        other => {
            return Err(PyValueError::new_err(format!(
                "split_merge = '{other}'; choose True or 'plain', 'targeted', or False"
            )));
        }
    };
    let estimate = match estimate {
        "max_joint" => Estimate::MaxJoint,
        "last" => Estimate::Last,
        other => {
            return Err(PyValueError::new_err(format!(
                "estimate = '{other}'; choose 'max_joint' or 'last'"
            )));
        }
    };
    let prior = PriorChoice {
        mu_0: mean_prior,
        kappa_0: mean_precision_prior,
        psi_0,
        nu_0: degrees_of_freedom_prior,
    };
    let fitted = match method {
        "gibbs" => {
            let params = GibbsParams {
                concentration,
                variant,
                split_merge,
                ..GibbsParams::default()
            };
            guarded(py, || {
                let niw = prior.build(data, d, weights)?;
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let fit = fit_gibbs(
                    niw,
                    data,
                    weights,
                    &GibbsFitParams {
                        sampler: params,
                        init: init_labels.map_or_else(Init::default, Init::Labels),
                        sweeps: max_iter,
                        estimate,
                    },
                    &mut rng,
                )?;
                let chosen = fit.trace.iter().find(|s| s.sweep == fit.chosen_sweep);
                Ok(Fitted {
                    log_joint: chosen.map(|s| s.log_joint),
                    chosen_sweep: Some(fit.chosen_sweep),
                    n_iter: fit.trace.len(),
                    trace: fit
                        .trace
                        .iter()
                        .flat_map(|s| [s.sweep as f64, s.log_joint, s.clusters as f64])
                        .collect(),
                    mixture: fit.mixture,
                    labels: fit.labels,
                    alpha: fit.alpha,
                    converged: None,
                    lower_bound: None,
                    prior: fit.prior,
                })
            })?
        }
        "vi" => {
            let params = ViParams {
                truncation: n_components,
                max_iter,
                tol,
                concentration,
                prune_fraction,
                merge_trials,
                n_init,
                init: match &init_responsibilities {
                    None => ViInit::default(),
                    Some(r) => {
                        let (flat, rn, t) = rows("init_responsibilities", r)?;
                        if rn != n || t != n_components {
                            return Err(PyValueError::new_err(format!(
                                "init_responsibilities is {rn} x {t}; expected n x n_components = \
                                 {n} x {n_components}"
                            )));
                        }
                        ViInit::Responsibilities(flat.to_vec())
                    }
                },
            };
            guarded(py, || {
                params.validate()?;
                let niw = prior.build(data, d, weights)?;
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let fit = fit_vi(niw, data, weights, &params, &mut rng)?;
                Ok(Fitted {
                    lower_bound: fit.elbo.last().copied(),
                    trace: fit
                        .trace
                        .iter()
                        .flat_map(|s| [s.iter as f64, s.elbo, s.active as f64])
                        .collect(),
                    mixture: fit.mixture,
                    labels: fit.labels,
                    alpha: fit.alpha,
                    n_iter: fit.n_iter,
                    converged: Some(fit.converged),
                    log_joint: None,
                    chosen_sweep: None,
                    prior: fit.prior,
                })
            })?
        }
        other => {
            return Err(PyValueError::new_err(format!(
                "method = '{other}'; choose 'gibbs' or 'vi'"
            )));
        }
    };
    let out = PyDict::new(py);
    mixture_arrays(py, &fitted.mixture, &out)?;
    out.set_item("labels", Array1::from(fitted.labels).into_pyarray(py))?;
    out.set_item("alpha", fitted.alpha)?;
    out.set_item("n_iter", fitted.n_iter)?;
    out.set_item("converged", fitted.converged)?;
    out.set_item("lower_bound", fitted.lower_bound)?;
    out.set_item("log_joint", fitted.log_joint)?;
    out.set_item("chosen_sweep", fitted.chosen_sweep)?;
    let rows_run = fitted.trace.len() / 3;
    out.set_item("trace", to_array2(py, fitted.trace, rows_run, 3)?)?;
    let (p, d) = (&fitted.prior, fitted.prior.dim());
    out.set_item(
        "mean_prior",
        Array1::from(p.mu_0().to_vec()).into_pyarray(py),
    )?;
    out.set_item("mean_precision_prior", p.kappa_0())?;
    out.set_item("degrees_of_freedom_prior", p.nu_0())?;
    out.set_item("covariance_prior", to_array2(py, p.psi_0().to_vec(), d, d)?)?;
    Ok(out)
}

/// ln pi_k + ln N(x_i | mu_k, Sigma_k) for every row x_i of `x` and component k:
/// an (n, K) array.
#[pyfunction]
fn mixture_log_joint<'py>(
    py: Python<'py>,
    weights: PyReadonlyArray1<'py, f64>,
    means: PyReadonlyArray2<'py, f64>,
    covariances: PyReadonlyArray3<'py, f64>,
    x: PyReadonlyArray2<'py, f64>,
) -> PyResult<Matrix<'py>> {
    let m = mixture_from(&weights, &means, &covariances)?;
    let (data, n, d) = rows("X", &x)?;
    if d != m.dim() {
        return Err(PyValueError::new_err(format!(
            "X has {d} features but the mixture has {}",
            m.dim()
        )));
    }
    let k = m.n_components();
    let flat = guarded(py, || {
        let mut out = Vec::with_capacity(n * k);
        for i in 0..n {
            out.extend(m.log_joint_components(&data[i * d..(i + 1) * d])?);
        }
        Ok(out)
    })?;
    to_array2(py, flat, n, k)
}

/// `n` draws from the mixture with the generator ChaCha8 seeded by `seed`:
/// the points (n, d) and their components (n,).
#[pyfunction]
fn mixture_sample<'py>(
    py: Python<'py>,
    weights: PyReadonlyArray1<'py, f64>,
    means: PyReadonlyArray2<'py, f64>,
    covariances: PyReadonlyArray3<'py, f64>,
    n: usize,
    seed: u64,
) -> PyResult<(Matrix<'py>, Bound<'py, PyArray1<usize>>)> {
    let m = mixture_from(&weights, &means, &covariances)?;
    let d = m.dim();
    let (xs, ks) = guarded(py, || {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut xs = Vec::with_capacity(n * d);
        let mut ks = Vec::with_capacity(n);
        for _ in 0..n {
            let (k, x) = m.sample(&mut rng);
            ks.push(k);
            xs.extend(x);
        }
        Ok((xs, ks))
    })?;
    Ok((to_array2(py, xs, n, d)?, Array1::from(ks).into_pyarray(py)))
}

/// One ask/tell run of a policy-search algorithm: the library's [`Session`]
/// (the one run loop, as the command line's `init`/`ask`/`tell` use it), built
/// from a run configuration resolved by the library.
#[pyclass(module = "infimix._core")]
struct AskTellRun {
    config: RunConfig,
    bounds: Bounds,
    session: Session,
}

#[pymethods]
impl AskTellRun {
    /// A run from the JSON text of a run file's settings (the keys of a run
    /// file: seed, budget, max_iterations, target, full_budget, bounds, and
    /// `algorithm`: the hyperparameters, grouped as in a run file's
    /// `[algorithm]` table; unknown or misplaced keys are errors naming the
    /// key). `algo` is the algorithm's or preset's name (`dp-reps`,
    /// `dp-reps-hd`, `hireps:K`, ...): its defaults are what the
    /// hyperparameters replace.
    #[new]
    fn new(py: Python<'_>, algo: &str, config_json: &str) -> PyResult<Self> {
        let (config, bounds, session) = guarded(py, || {
            let mut tree: serde_json::Value = serde_json::from_str(config_json)
                .map_err(|e| Error::param(format!("run configuration: {e}")))?;
            if let Some(a) = tree.get_mut("algorithm").and_then(|a| a.as_object_mut()) {
                a.insert("name".into(), serde_json::Value::String(algo.to_string()));
            }
            let config = RunSpec::from_tree(tree)?.resolve()?;
            let bounds = config.search_box(None)?;
            let session = config.new_session(bounds.clone())?;
            Ok((config, bounds, session))
        })?;
        Ok(AskTellRun {
            config,
            bounds,
            session,
        })
    }

    /// The next batch, an (n, d) array; (0, d) once the run has finished.
    /// Asking again before `tell` returns the same batch.
    fn ask<'py>(&mut self, py: Python<'py>) -> PyResult<Matrix<'py>> {
        let d = self.session.algorithm().dim();
        let session = &mut self.session;
        let batch = guarded(py, || session.ask())?;
        let n = batch.len();
        to_array2(py, batch.into_iter().flatten().collect(), n, d)
    }

    /// The rewards (maximised) of the pending batch, in the order it was asked.
    /// Errors leave the run unchanged.
    fn tell(&mut self, py: Python<'_>, rewards: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let r = rewards
            .as_slice()
            .map_err(|_| PyValueError::new_err("the rewards must be a contiguous float64 array"))?;
        let session = &mut self.session;
        guarded(py, || session.tell(r).map(|_| ()))
    }

    /// One iteration of the run loop ([`Session::step`]): asks, calls
    /// `evaluate(X)` with the batch (an (n, d) array) for its rewards
    /// (maximised, one per row), checks them and tells them. Returns False once
    /// the run has finished (and `evaluate` is not called).
    fn step(&mut self, py: Python<'_>, evaluate: Bound<'_, PyAny>) -> PyResult<bool> {
        let d = self.session.algorithm().dim();
        // A Python error inside the evaluation is kept and raised as it is.
        let mut raised: Option<PyErr> = None;
        let mut objective = |batch: &[Vec<f64>]| -> infimix::Result<Vec<f64>> {
            let n = batch.len();
            let call = || -> PyResult<Vec<f64>> {
                let x = to_array2(py, batch.iter().flatten().copied().collect(), n, d)?;
                evaluate.call1((x,))?.extract::<Vec<f64>>()
            };
            call().map_err(|e| {
                raised = Some(e);
                Error::input("the objective raised an exception")
            })
        };
        let step = self.session.step(&mut objective);
        if let Some(e) = raised {
            return Err(e);
        }
        step.map(|s| s.is_some()).map_err(to_py_err)
    }

    /// The points asked and not yet told (None when nothing is pending).
    fn pending(&self) -> Option<usize> {
        self.session.pending()
    }

    /// Why the run stopped, as (name, description) pairs; empty while it goes on.
    fn stop_reasons(&self) -> Vec<(String, String)> {
        self.session
            .stop_reasons()
            .iter()
            .map(|r| (r.key().to_string(), r.to_string()))
            .collect()
    }

    /// The algorithm's current solutions, best first: points (m, d), estimated
    /// rewards (m,) and weights (m,).
    fn solutions<'py>(&self, py: Python<'py>) -> PyResult<(Matrix<'py>, Vector<'py>, Vector<'py>)> {
        let sols = self.session.solutions();
        let (m, d) = (sols.len(), self.session.algorithm().dim());
        let x = sols.iter().flat_map(|s| s.x.iter().copied()).collect();
        let r: Vec<f64> = sols.iter().map(|s| s.reward).collect();
        let w: Vec<f64> = sols.iter().map(|s| s.weight).collect();
        Ok((
            to_array2(py, x, m, d)?,
            Array1::from(r).into_pyarray(py),
            Array1::from(w).into_pyarray(py),
        ))
    }

    /// The best evaluated point and its reward, or None before any evaluation.
    fn best<'py>(&self, py: Python<'py>) -> Option<(Vector<'py>, f64)> {
        self.session
            .archive()
            .first()
            .map(|e| (Array1::from(e.x.clone()).into_pyarray(py), e.reward))
    }

    /// Evaluations made so far.
    fn evaluations(&self) -> usize {
        self.session.evaluations()
    }

    /// Completed iterations.
    fn iterations(&self) -> usize {
        self.session.iterations()
    }

    /// The algorithm's name.
    fn algorithm(&self) -> &'static str {
        self.session.algorithm().name()
    }

    /// The seed of the run.
    fn seed(&self) -> u64 {
        self.config.seed
    }

    /// The effective run configuration, as JSON (the keys of a run file).
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.config)
            .map_err(|e| PyRuntimeError::new_err(format!("cannot write the configuration: {e}")))
    }

    /// The complete state, as bytes: the text of an infimix state file (what
    /// `infimix init` writes; `infimix status --state FILE` reads it), what
    /// pickling stores.
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let state = StateFile::new(
            self.config.clone(),
            self.bounds.clone(),
            self.session.clone(),
        );
        let text = guarded(py, || state.to_text())?;
        Ok(PyBytes::new(py, text.as_bytes()))
    }

    /// The run saved by `to_bytes` (or any infimix state file), continuing
    /// exactly where it was.
    #[staticmethod]
    fn from_bytes(py: Python<'_>, data: &[u8]) -> PyResult<Self> {
        let state = guarded(py, || StateFile::from_text(data, "the pickled optimizer"))?;
        Ok(AskTellRun {
            config: state.config,
            bounds: state.bounds,
            session: state.session,
        })
    }
}

/// A built-in problem by name (`himmelblau`, `cec2013:P`, `arm-reach`,
/// `arm-reach:N`, `via-obstacle`, `via-obstacle:2`, ...; the names of
/// `infimix solve --problem`), maximised, as the library defines it.
#[pyclass(module = "infimix._core", frozen)]
struct BuiltinProblem {
    inner: Box<dyn infimix::problems::Problem>,
}

#[pymethods]
impl BuiltinProblem {
    /// The problem called `name`; `cec_data` is the directory of the CEC 2013
    /// data files (problems 11 to 20; default: the environment variable
    /// INFIMIX_CEC2013_DATA).
    #[new]
    #[pyo3(signature = (name, cec_data=None))]
    fn new(py: Python<'_>, name: String, cec_data: Option<std::path::PathBuf>) -> PyResult<Self> {
        let inner = guarded(py, || {
            infimix::problems::registry::by_name(&name, cec_data.as_deref())
        })?;
        Ok(BuiltinProblem { inner })
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name()
    }

    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// The search box as (lower, upper).
    #[getter]
    fn bounds<'py>(&self, py: Python<'py>) -> (Vector<'py>, Vector<'py>) {
        let b = self.inner.bounds();
        (
            Array1::from(b.lower.clone()).into_pyarray(py),
            Array1::from(b.upper.clone()).into_pyarray(py),
        )
    }

    /// The reward (maximised) of every row of `x`, an (n, dim) array.
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Vector<'py>> {
        let (data, n, d) = rows("X", &x)?;
        if d != self.inner.dim() {
            return Err(PyValueError::new_err(format!(
                "X has {d} columns but {} has dimension {}",
                self.inner.name(),
                self.inner.dim()
            )));
        }
        let inner = &self.inner;
        let out = guarded(py, || {
            Ok((0..n)
                .map(|i| inner.evaluate(&data[i * d..(i + 1) * d]))
                .collect::<Vec<f64>>())
        })?;
        Ok(Array1::from(out).into_pyarray(py))
    }

    /// The known global optima (or best point of each solution class) as an
    /// (m, dim) array, or None.
    fn known_optima<'py>(&self, py: Python<'py>) -> PyResult<Option<Matrix<'py>>> {
        match self.inner.known_optima() {
            None => Ok(None),
            Some(o) => {
                let m = o.len();
                let d = self.inner.dim();
                to_array2(py, o.concat(), m, d).map(Some)
            }
        }
    }

    /// The best reachable reward, or None when unknown.
    fn best_value(&self) -> Option<f64> {
        self.inner.best_value()
    }

    /// The name of the solution class of `x` ("elbow up", "left-right", ...),
    /// or None for problems without classes.
    fn solution_class(&self, x: Vec<f64>) -> PyResult<Option<String>> {
        if x.len() != self.inner.dim() {
            return Err(PyValueError::new_err(format!(
                "x has {} values but {} has dimension {}",
                x.len(),
                self.inner.name(),
                self.inner.dim()
            )));
        }
        Ok(self.inner.solution_class(&x))
    }
}

/// Checks a search box for the Python side: the library's own rule.
#[pyfunction]
fn check_bounds(py: Python<'_>, lower: Vec<f64>, upper: Vec<f64>) -> PyResult<()> {
    guarded(py, || Bounds::new(lower, upper).map(|_| ()))
}

/// The names of the algorithms and presets (`hireps:K` and `ladips:K` take a
/// number of options), as the library's registry lists them.
#[pyfunction]
fn algorithms() -> Vec<&'static str> {
    infimix::search::registry::ALGORITHMS
        .iter()
        .map(|a| a.form)
        .collect()
}

/// The Rust half of infimix: Dirichlet-process mixture fits and ask/tell runs.
/// The warning for weights that sum to less than half the number of weighted
/// points ([`infimix::dpmm::weight_scale_warning`]), or None.
#[pyfunction]
fn weight_scale_warning(w: PyReadonlyArray1<'_, f64>) -> PyResult<Option<String>> {
    Ok(infimix::dpmm::weight_scale_warning(w.as_slice()?))
}

/// The warning for data whose rows repeat ([`infimix::dpmm::repeated_rows_warning`]),
/// or None.
#[pyfunction]
#[pyo3(signature = (x, sample_weight=None))]
fn repeated_rows_warning<'py>(
    x: PyReadonlyArray2<'py, f64>,
    sample_weight: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Option<String>> {
    let (data, _, d) = rows("X", &x)?;
    let w = sample_weight.as_ref().map(|w| w.as_slice()).transpose()?;
    Ok(infimix::dpmm::repeated_rows_warning(data, d, w))
}

/// Relative weights rescaled to multiplicities that sum to the number of points
/// with positive weight (their ratios kept): pass the result as `sample_weight`
/// when only the ratios of your weights mean something.
#[pyfunction]
fn relative_weights<'py>(
    py: Python<'py>,
    w: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    Ok(PyArray1::from_vec(
        py,
        infimix::dpmm::relative_weights(w.as_slice()?),
    ))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(fit_mixture, m)?)?;
    m.add_function(wrap_pyfunction!(mixture_log_joint, m)?)?;
    m.add_function(wrap_pyfunction!(mixture_sample, m)?)?;
    m.add_function(wrap_pyfunction!(check_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(algorithms, m)?)?;
    m.add_function(wrap_pyfunction!(weight_scale_warning, m)?)?;
    m.add_function(wrap_pyfunction!(repeated_rows_warning, m)?)?;
    m.add_function(wrap_pyfunction!(relative_weights, m)?)?;
    m.add_class::<AskTellRun>()?;
    m.add_class::<BuiltinProblem>()?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
