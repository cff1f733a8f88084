//! Running the library's Gibbs chain with a per-sweep callback (for progress
//! bars and traces), choosing the returned state as `infimix::dpmm::gibbs::fit_gibbs`
//! does (both use `infimix::dpmm::gibbs::run_chain`): same random-number
//! consumption, same choice, same result.

use anyhow::Result;
use infimix::dpmm::gibbs::{self, Estimate, GibbsSampler, SweepStats};
use infimix::dpmm::mixture::Mixture;
use rand::Rng;

/// The chosen state of a Gibbs chain.
pub struct ChainResult {
    pub mixture: Mixture,
    pub labels: Vec<usize>,
    pub alpha: f64,
    pub log_joint: f64,
    pub chosen_sweep: usize,
}

/// Runs `sweeps` sweeps of `sampler`, calling `on_sweep` after each, and returns
/// the state chosen by `estimate` (the highest joint density, or the last).
pub fn run_chain<R: Rng + ?Sized>(
    sampler: &mut GibbsSampler,
    sweeps: usize,
    estimate: Estimate,
    rng: &mut R,
    on_sweep: impl FnMut(&GibbsSampler, &SweepStats),
) -> Result<ChainResult> {
    let keep = |s: &GibbsSampler| Ok((s.mixture()?, s.labels(), s.alpha()));
    let run = gibbs::run_chain(sampler, sweeps, estimate, rng, keep, on_sweep)?;
    let (mixture, labels, alpha) = run.kept;
    Ok(ChainResult {
        mixture,
        labels,
        alpha,
        log_joint: run.log_joint,
        chosen_sweep: run.chosen_sweep,
    })
}
