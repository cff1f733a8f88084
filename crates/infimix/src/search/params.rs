//! What the algorithms' hyperparameters share: the groups that mean the same
//! in every algorithm that has them, and the checked form every algorithm is
//! built from.
//!
//! In a run file a group is a table under `[algorithm]`:
//!
//! ```toml
//! [algorithm]
//! name = "reps"
//! epsilon = 0.5
//!
//! [algorithm.convergence]
//! std_tolerance = 1e-8
//! ```
//!
//! One name is one concept everywhere: `epsilon` is the KL bound of a REPS
//! update, `population` the samples each Gaussian (the one of `reps`, an option
//! of `hireps` and `ladips`, a sub-policy of `dp-reps`) draws per iteration,
//! `ridge` the regularisation of a singular covariance fit (times the box width),
//! `max_resamples` the redraws of a sample outside the box before it is
//! clamped, `duplicate_radius` the distance (times the box diagonal) below
//! which two solutions are one, and `[algorithm.convergence]` when a Gaussian
//! has converged.

use crate::error::{Error, Result, check_non_negative, check_positive};
use serde::{Deserialize, Serialize};

/// When a Gaussian search distribution has converged (`[algorithm.convergence]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvergenceParams {
    /// Converged when every standard deviation is below this times the box
    /// width (and the rewards span at most `reward_tolerance`, for `dp-reps`).
    pub std_tolerance: f64,
    /// The span `max R - min R` of a batch's rewards that counts as flat.
    pub reward_tolerance: f64,
}

impl ConvergenceParams {
    /// `std_tolerance = 1e-8`, `reward_tolerance = 0` (only exactly equal
    /// rewards are flat): the default of `reps`, `hireps` and `ladips`, which
    /// converge by their distribution's collapse.
    pub fn strict() -> Self {
        ConvergenceParams {
            std_tolerance: 1e-8,
            reward_tolerance: 0.0,
        }
    }

    /// Checks that both are finite and `>= 0`.
    pub fn validate(&self, algo: &str) -> Result<()> {
        non_negative(algo, "convergence.std_tolerance", self.std_tolerance)?;
        non_negative(algo, "convergence.reward_tolerance", self.reward_tolerance)
    }
}

/// Hyperparameters checked for a search box of dimension `dim`, with the
/// defaults that depend on it resolved by the params type's own methods: what
/// an algorithm is built from. Made only by the params type's `validate`.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked<P> {
    params: P,
    dim: usize,
}

impl<P> Checked<P> {
    /// Marks `params` as checked for dimension `dim` (only `validate` calls it).
    pub(crate) fn new(params: P, dim: usize) -> Self {
        Checked { params, dim }
    }

    /// The dimension they were checked for.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The hyperparameters.
    pub fn into_inner(self) -> P {
        self.params
    }
}

impl<P> std::ops::Deref for Checked<P> {
    type Target = P;
    fn deref(&self) -> &P {
        &self.params
    }
}

/// The error unless `v` is finite and `> 0`.
pub(crate) fn positive(algo: &str, name: &str, v: f64) -> Result<()> {
    check_positive(format_args!("{algo}: {name}"), v)
}

/// The error unless `v` is finite and `>= 0`.
pub(crate) fn non_negative(algo: &str, name: &str, v: f64) -> Result<()> {
    check_non_negative(format_args!("{algo}: {name}"), v)
}

/// The error unless `v` lies in `[0, 1]`.
pub(crate) fn fraction(algo: &str, name: &str, v: f64) -> Result<()> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(Error::param(format!(
            "{algo}: {name} = {} must be a fraction in [0, 1]",
            crate::error::number(v)
        )))
    }
}

/// The error when the check `ok` fails: `"{algo}: {name} must be at least {min}"`.
pub(crate) fn at_least(algo: &str, name: &str, v: usize, min: usize) -> Result<()> {
    if v >= min {
        Ok(())
    } else {
        Err(Error::param(format!(
            "{algo}: {name} = {v} must be at least {min}"
        )))
    }
}

/// The error unless the KL bound `epsilon` is below `ln n`, the largest KL
/// divergence from uniform that the weights of `n` samples can have: at `ln n`
/// the update puts all weight on the best sample and the search collapses.
pub(crate) fn below_ln_n(algo: &str, epsilon: f64, n: usize) -> Result<()> {
    let max_kl = (n as f64).ln();
    if epsilon >= max_kl {
        return Err(Error::param(format!(
            "{algo}: epsilon = {} is at least ln(N) = {max_kl:.4} for N = {n} samples, \
             the largest KL they can have; the update would put all weight on the best sample \
             and collapse. Use a smaller epsilon or a larger population",
            crate::error::number(epsilon)
        )));
    }
    Ok(())
}

/// The dimension of `bounds`, or the error when `params` were checked for another.
pub(crate) fn check_dim<P>(
    algo: &str,
    params: &Checked<P>,
    bounds: &crate::problems::Bounds,
) -> Result<usize> {
    let d = bounds.dim();
    if params.dim() != d {
        return Err(Error::param(format!(
            "{algo}: the hyperparameters were checked for {} dimensions but the box has {d}",
            params.dim()
        )));
    }
    Ok(d)
}
