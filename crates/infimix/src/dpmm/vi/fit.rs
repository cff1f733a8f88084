//! [`fit_vi`]: iterations and merge rounds until the stopping rule, then the
//! fitted mixture of the final state.

use super::params::ViParams;
use super::state::{ViState, ViStepStats};
use crate::dpmm::mixture::Mixture;
use crate::error::Result;
use crate::niw::{BaseMeasure, NiwPrior};
use rand::Rng;

/// The result of [`fit_vi`].
#[derive(Debug, Clone)]
pub struct ViFit {
    /// The fitted mixture of the active components ([`ViState::mixture`]).
    pub mixture: Mixture,
    /// Labels 0..K-1 in mixture order, one per point ([`ViState::labels`]).
    pub labels: Vec<usize>,
    /// The ELBO after each iteration (non-decreasing).
    pub elbo: Vec<f64>,
    /// Whether the stopping rule was met before `max_iter`.
    pub converged: bool,
    /// Iterations run.
    pub n_iter: usize,
    /// E\[alpha\] at the end.
    pub alpha: f64,
    /// For each mixture component, its index k in 0..T.
    pub components: Vec<usize>,
    /// The final responsibilities r_ik over all T components, n x T row-major.
    pub responsibilities: Vec<f64>,
    /// Per-iteration diagnostics.
    pub trace: Vec<ViStepStats>,
    /// The prior of the final state (when it is learned, at the final
    /// hyperparameters).
    pub prior: NiwPrior,
    /// The final hyperparameters (c, g, kappa_0) when the prior is learned.
    pub hyperparameters: Option<(f64, f64, f64)>,
}

/// Fits the DP mixture by variational inference: [`ViState::new`], then
/// iterations and merge rounds as the [module docs](crate::dpmm::vi) say (stop
/// when the ELBO's relative change is at most `params.tol` and no merge is
/// accepted, or after `params.max_iter` iterations), and returns the fitted
/// mixture of the final state ([`ViState::fit`]). With `params.n_init` starts,
/// that from each in turn (the generator continuing), and the fit of highest
/// final ELBO (the first of equals).
pub fn fit_vi<R: Rng + ?Sized>(
    prior: impl Into<BaseMeasure>,
    data: &[f64],
    weights: Option<&[f64]>,
    params: &ViParams,
    rng: &mut R,
) -> Result<ViFit> {
    params.validate()?;
    let prior = prior.into();
    let final_elbo = |f: &ViFit| f.elbo.last().copied().unwrap_or(f64::NEG_INFINITY);
    let mut best = ViState::new(prior.clone(), data, weights, params, rng)?.fit()?;
    for _ in 1..params.n_init {
        let fit = ViState::new(prior.clone(), data, weights, params, rng)?.fit()?;
        if final_elbo(&fit) > final_elbo(&best) {
            best = fit;
        }
    }
    Ok(best)
}

impl ViState {
    /// What [`fit_vi`] does after [`ViState::new`]: iterations and merge rounds
    /// until the stopping rule (or `max_iter` iterations in all), then the fitted
    /// mixture of the final state. Separate so that a caller can time the
    /// initialisation apart from the iterations.
    ///
    /// With a learned prior ([`crate::niw::NiwHyperprior`]) two fits run from
    /// this state and the one of higher final ELBO is returned: one updates the
    /// hyperparameters from the first iteration, the other only once the
    /// starting prior has converged. Each schedule has a data set where it stalls
    /// in a local optimum: from the start's many small pieces the first can keep
    /// a small cluster scale (one Gaussian cut into 17 pieces), and from the
    /// starting prior's few broad clusters the second can keep them (wine: ARI
    /// 0.48 where the first reaches 0.82).
    pub fn fit(self) -> Result<ViFit> {
        let mut eager = self.clone();
        if !eager.activate_hyperparameters() {
            return self.fit_schedule();
        }
        let (a, b) = (eager.fit_schedule()?, self.fit_schedule()?);
        let last = |f: &ViFit| f.elbo.last().copied().unwrap_or(f64::NEG_INFINITY);
        Ok(if last(&a) >= last(&b) { a } else { b })
    }

    /// One fit of [`Self::fit`]: iterations and merge rounds until the stopping
    /// rule; the hyperparameter updates of a learned prior start when the state
    /// first converges, unless they are active already.
    fn fit_schedule(mut self) -> Result<ViFit> {
        let params = self.params().clone();
        let st = &mut self;
        let mut trace = Vec::with_capacity(params.max_iter);
        // Merge rounds are tried once the ELBO has nearly settled (relative change
        // <= min(100 tol, 1e-3)), again after each round that accepted a move, and
        // always before stopping.
        let merges = params.merge_trials > 0;
        let loose = (100.0 * params.tol).min(1e-3).max(params.tol);
        let mut armed = merges;
        while st.n_iter() < params.max_iter {
            let s = st.step()?;
            let settled = s.change.is_some_and(|c| c.abs() <= loose * s.elbo.abs());
            let converged = s.converged;
            trace.push(s);
            if merges && (converged || (armed && settled)) {
                let moved = st.merge_round()?;
                if !moved.is_empty() {
                    st.clear_converged();
                    trace.extend(moved);
                    armed = true;
                    continue;
                }
                armed = false;
            }
            if converged {
                // A learned prior is fitted from the state the starting prior
                // converged to: from the first iterations' many small pieces its
                // type-II step would choose a small cluster scale and keep them.
                if st.activate_hyperparameters() {
                    st.clear_converged();
                    armed = merges;
                    continue;
                }
                break;
            }
        }
        Ok(ViFit {
            mixture: st.mixture()?,
            labels: st.labels()?,
            elbo: st.elbo().to_vec(),
            converged: st.converged(),
            n_iter: st.n_iter(),
            alpha: st.expected_alpha(),
            components: st.active_components(),
            responsibilities: st.take_responsibilities(),
            trace,
            prior: st.prior().into_owned(),
            hyperparameters: st.hyperparameters(),
        })
    }
}
