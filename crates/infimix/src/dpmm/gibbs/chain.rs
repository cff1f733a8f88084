//! Running the sampler as a chain: [`run_chain`] sweeps and keeps what the caller
//! needs of the state [`Estimate`] chooses; [`fit_gibbs`] is that chain from a
//! fresh sampler, returning a fitted mixture.

use super::params::{GibbsParams, Init};
use super::sampler::{GibbsSampler, SweepStats};
use crate::dpmm::mixture::Mixture;
use crate::error::{Error, Result};
use crate::niw::{BaseMeasure, NiwPrior};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// The result of [`fit_gibbs`].
#[derive(Debug, Clone)]
pub struct GibbsFit {
    /// The fitted mixture of the chosen state.
    pub mixture: Mixture,
    /// Labels 0..K-1, one per point: its most probable component of `mixture`
    /// ([`Mixture::predict`], scikit-learn's `predict`), the Bayes classifier of
    /// the fit. On overlapping clusters the chosen state's own labels are draws,
    /// and a point between two clusters is in either by chance: 8 draws of 10
    /// overlapping 2-D Gaussians (the real-data issue's protocol), NMI 0.9209 ->
    /// 0.9383 and 0.9648 -> 0.9721 against the true parameters' 0.9362 and 0.9727.
    pub labels: Vec<usize>,
    /// Labels 0..K-1 of the chosen state itself (the sampled partition, numbered
    /// as the mixture's components), one per point.
    pub state_labels: Vec<usize>,
    /// alpha of the chosen state.
    pub alpha: f64,
    /// Per-sweep statistics.
    pub trace: Vec<SweepStats>,
    /// The sweep whose state was chosen.
    pub chosen_sweep: usize,
    /// ln p(z, x | alpha) of the chosen state.
    pub log_joint: f64,
    /// The hyperparameters (c, g, kappa_0) of the chosen state when the prior is
    /// learned ([`crate::niw::NiwHyperprior`]).
    pub hyperparameters: Option<(f64, f64, f64)>,
    /// The prior of the chosen state (when it is learned, at its hyperparameters).
    pub prior: NiwPrior,
}

/// Which state of the chain [`fit_gibbs`] returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimate {
    /// The visited state of highest joint density (a MAP estimate of the partition).
    #[default]
    MaxJoint,
    /// The last state.
    Last,
}

/// Settings of [`fit_gibbs`]: the sampler's, how its labels start, and the
/// chain's length and returned state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GibbsFitParams {
    /// The sampler's settings.
    pub sampler: GibbsParams,
    /// How the labels start.
    pub init: Init,
    /// The number of sweeps (>= 1).
    pub sweeps: usize,
    /// Which state of the chain to return.
    pub estimate: Estimate,
}

impl Default for GibbsFitParams {
    /// The default sampler from the default start ([`Init::default`]), 100 sweeps
    /// (as the CLI's `cluster` command), the state of highest joint density.
    fn default() -> Self {
        GibbsFitParams {
            sampler: GibbsParams::default(),
            init: Init::default(),
            sweeps: 100,
            estimate: Estimate::default(),
        }
    }
}

impl GibbsFitParams {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if self.sweeps == 0 {
            return Err(Error::param("the number of sweeps must be at least 1"));
        }
        self.sampler.validate()
    }
}

/// Fits the DP mixture by Gibbs sampling: a [`GibbsSampler`] on the data started
/// as `params.init` says, `params.sweeps` sweeps ([`run_chain`]), and the state
/// `params.estimate` chooses as a fitted mixture.
pub fn fit_gibbs<R: Rng + ?Sized>(
    prior: impl Into<BaseMeasure>,
    data: &[f64],
    weights: Option<&[f64]>,
    params: &GibbsFitParams,
    rng: &mut R,
) -> Result<GibbsFit> {
    fit_gibbs_observed(prior, data, weights, params, rng, |_, _| {
        ControlFlow::Continue(())
    })
}

/// [`fit_gibbs`], calling `on_sweep` with the sampler and the sweep's
/// statistics after every sweep (for progress bars, traces and stops): the
/// same draws and the same result, or, if `on_sweep` returns
/// `ControlFlow::Break` after sweep t, the result of a fit of t sweeps (see
/// [`run_chain`]).
pub fn fit_gibbs_observed<R: Rng + ?Sized>(
    prior: impl Into<BaseMeasure>,
    data: &[f64],
    weights: Option<&[f64]>,
    params: &GibbsFitParams,
    rng: &mut R,
    on_sweep: impl FnMut(&GibbsSampler, &SweepStats) -> ControlFlow<()>,
) -> Result<GibbsFit> {
    params.validate()?;
    let (sampler, init) = (params.sampler.clone(), &params.init);
    let mut s = GibbsSampler::new(prior, data, weights, sampler, init, rng)?;
    let keep = |s: &GibbsSampler| {
        let prior = s.prior().into_owned();
        Ok((
            s.labels(),
            s.mixture()?,
            s.alpha(),
            s.hyperparameters(),
            prior,
        ))
    };
    let run = run_chain(&mut s, params.sweeps, params.estimate, rng, keep, on_sweep)?;
    let (state_labels, mixture, alpha, hyperparameters, prior) = run.kept;
    let labels = data
        .chunks_exact(mixture.dim())
        .map(|x| mixture.predict(x))
        .collect();
    Ok(GibbsFit {
        mixture,
        labels,
        state_labels,
        alpha,
        trace: run.trace,
        chosen_sweep: run.chosen_sweep,
        log_joint: run.log_joint,
        hyperparameters,
        prior,
    })
}

/// What [`run_chain`] kept of the chosen state.
#[derive(Debug, Clone)]
pub struct ChainRun<T> {
    /// `keep` of the chosen state.
    pub kept: T,
    /// The log joint density of the chosen state.
    pub log_joint: f64,
    /// Per-sweep statistics.
    pub trace: Vec<SweepStats>,
    /// The sweep whose state was chosen.
    pub chosen_sweep: usize,
}

/// Runs `sweeps` sweeps of `s`, calling `on_sweep` after each (for progress
/// bars and traces), and returns `keep` of the state `estimate` chooses, called
/// only when a sweep's state becomes the chosen one (for [`Estimate::Last`],
/// once, after the last sweep): a caller that needs only the labels does not pay
/// for a mixture per improvement.
///
/// `on_sweep` returning `ControlFlow::Break` after sweep t ends the chain there
/// (a time limit, say): the result is that of `run_chain` with t sweeps, the
/// last sweep being t. What decides the stop is the caller's: a stop on the
/// clock makes the number of sweeps, and so the result, depend on the machine.
pub fn run_chain<R: Rng + ?Sized, T>(
    s: &mut GibbsSampler,
    sweeps: usize,
    estimate: Estimate,
    rng: &mut R,
    mut keep: impl FnMut(&GibbsSampler) -> Result<T>,
    mut on_sweep: impl FnMut(&GibbsSampler, &SweepStats) -> ControlFlow<()>,
) -> Result<ChainRun<T>> {
    if sweeps == 0 {
        return Err(Error::param("the number of sweeps must be at least 1"));
    }
    let mut trace = Vec::with_capacity(sweeps);
    let mut best: Option<(f64, T, usize)> = None;
    for t in 0..sweeps {
        let st = s.sweep(rng)?;
        let stop = on_sweep(s, &st).is_break();
        let last = stop || t + 1 == sweeps;
        let better = match (&best, estimate) {
            (_, Estimate::Last) => last,
            (None, Estimate::MaxJoint) => true,
            (Some(b), Estimate::MaxJoint) => st.log_joint > b.0,
        };
        if better {
            best = Some((st.log_joint, keep(s)?, st.sweep));
        }
        trace.push(st);
        if stop {
            break;
        }
    }
    let (log_joint, kept, chosen_sweep) = best.ok_or_else(|| Error::numerical("no sweep ran"))?;
    Ok(ChainRun {
        kept,
        log_joint,
        trace,
        chosen_sweep,
    })
}
