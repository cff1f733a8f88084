//! `hireps`: Hierarchical REPS with a finite mixture of K Gaussian options and a
//! gating distribution (thesis 3.2; Daniel, Neumann, Kroemer and Peters,
//! "Hierarchical Relative Entropy Policy Search", JMLR 2016), as an
//! [`AskTell`](crate::search::ask_tell::AskTell) state machine. A baseline for `dp-reps`: the number of options is
//! fixed in advance.
//!
//! The search distribution is `pi(theta) = sum_o pi(o) N(theta | mu_o, Sigma_o)`.
//! One iteration:
//!
//! 1. **Ask.** `N = K lambda` samples, `N pi(o)` of them from option `o`
//!    ([`super::options`], which also defines the responsibilities, the refits
//!    and the solutions).
//! 2. **E-step.** The responsibilities of the old mixture at every sample,
//!    `p~(o | theta_i)`.
//! 3. **The HiREPS problem** (thesis 3.2.3) on the (sample, option) pairs: the
//!    new joint `p(theta_i, o)` maximises the expected reward subject to
//!    `KL(p || q(theta) p~(o | theta)) <= epsilon` and the expected entropy of the
//!    responsibilities `E_p[H(p~(o | theta))] <= kappa E_q[H(p~(o | theta))]`,
//!    solved through its dual in `eta` and `xi` ([`HiRepsDual`]), with the
//!    closed-form weights
//!    `p_io ∝ q(theta_i) p~_io^(1 + xi / eta) exp(R_i / eta)`.
//! 4. **M-step.** Weighted maximum likelihood: the gating `pi(o) = sum_i p_io`,
//!    and each option the weighted Gaussian fit (thesis 3.1.3) of all samples
//!    with the weights `p_io`. An option whose weights have an effective sample
//!    size below `options.min_ess` (default `d + 1`, too few to estimate a full
//!    covariance) keeps its Gaussian; its gating weight is still updated. An
//!    option whose gating weight reaches zero is no longer sampled: HiREPS has
//!    no mechanism that keeps options alive (that is what `ladips` adds).
//!
//! The derivation is in `docs/algorithm.md`, section "HiREPS".

pub mod dual;

use crate::error::{Error, Result};
use crate::search::algorithms::options::{
    OptionMixture, OptionRule, OptionSearch, OptionsParams, PRUNE, Told, UpdateStats,
    common_from_fields,
};
use crate::search::ask_tell::flag;
use crate::search::params::{ConvergenceParams, below_ln_n};
use crate::search::reps::RepsRegime;
use dual::{EntropyRegime, HiRepsDual};
use serde::{Deserialize, Serialize};

/// Hyperparameters of [`HiReps`]. Every field has a default; unknown fields are
/// rejected when deserialising.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HiRepsParams {
    /// The KL bound `epsilon` of the joint update. Default 0.5 (as `reps`).
    pub epsilon: f64,
    /// The entropy bound, relative to the current expected entropy of the
    /// responsibilities: `E_p[H] <= kappa E_q[H]` (thesis 3.2.2, `kappa~ = kappa
    /// E_q[H(q(o | theta))]`). Default 0.9. With `kappa >= 1` the bound binds only
    /// when the reward-driven update alone would raise the entropy.
    pub kappa: f64,
    /// The options (`[algorithm.options]`: K, samples per option, starts, ...).
    pub options: OptionsParams,
    /// [`crate::search::ask_tell::StopReason::Converged`] when every option with
    /// a gating weight of at least `1e-3 / K` has all standard deviations below
    /// `std_tolerance * width_j`; `FlatRewards` when the last batch spans at most
    /// `reward_tolerance`. Defaults `1e-8` and 0.
    pub convergence: ConvergenceParams,
}

impl Default for HiRepsParams {
    fn default() -> Self {
        HiRepsParams {
            epsilon: 0.5,
            kappa: 0.9,
            options: OptionsParams::default(),
            convergence: ConvergenceParams::strict(),
        }
    }
}

/// Hierarchical REPS with `K` Gaussian options (name `"hireps"`); see the module
/// documentation.
pub type HiReps = OptionSearch<HiRepsParams>;

impl OptionRule for HiRepsParams {
    const NAME: &'static str = "hireps";

    common_from_fields!();

    /// The KL bound below `ln N` for the batch of `N = K lambda` samples.
    fn check_own(&self, d: usize) -> Result<()> {
        // A run or state file may hold counts whose product overflows.
        let (population, k) = (self.options.population(d), self.options.k);
        let n = population.checked_mul(k).ok_or_else(|| {
            Error::param(format!(
                "{}: options.k = {k} options of population = {population} samples each are \
                 more samples than a batch can hold",
                Self::NAME
            ))
        })?;
        below_ln_n(Self::NAME, self.epsilon, n)
    }

    fn update(&self, told: &Told<'_>) -> Result<(OptionMixture, UpdateStats)> {
        let (next, step) = hireps_update(told, self.epsilon, self.kappa)?;
        let stats = UpdateStats {
            eta: step.eta,
            kl: step.kl,
            ess: step.ess,
            extra: vec![
                ("xi".into(), step.xi),
                ("entropy".into(), step.entropy),
                ("entropy_before".into(), step.base_entropy),
                ("entropy_bound".into(), step.entropy_bound),
                ("entropy_relaxed".into(), flag(step.relaxed)),
                ("greedy".into(), flag(step.greedy)),
                ("dual_iterations".into(), step.iterations as f64),
                ("weighted_reward".into(), step.weighted_reward),
                ("refitted_options".into(), step.refitted as f64),
                ("pairs".into(), step.pairs as f64),
            ],
        };
        Ok((next, stats))
    }
}

/// The HiREPS update of `mixture` for one batch (steps 2 to 4 of the module
/// documentation): returns the new mixture and the dual's solution.
fn hireps_update(told: &Told<'_>, epsilon: f64, kappa: f64) -> Result<(OptionMixture, HiRepsStep)> {
    let (mixture, settings, batch, rewards) = told.parts();
    let n = batch.points.len();
    let k = mixture.k();
    let lr = mixture.log_responsibilities(&batch.points);
    let ln_n = (n as f64).ln();
    let ln_prune = PRUNE.ln();
    let (mut lb, mut r, mut a, mut pair) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (i, row) in lr.iter().enumerate() {
        let m = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        for (o, &l) in row.iter().enumerate() {
            if l.is_finite() && l >= m + ln_prune {
                lb.push(l - ln_n);
                r.push(rewards[i]);
                a.push(l);
                pair.push((i, o));
            }
        }
    }
    let dual = HiRepsDual::new(&lb, &r, &a)?;
    let base_entropy = dual.base_entropy();
    let sol = dual.solve(epsilon, Some(kappa * base_entropy))?;
    let mut w = vec![vec![0.0; n]; k];
    let mut marginal = vec![0.0; n];
    for (&(i, o), &p) in pair.iter().zip(&sol.weights) {
        w[o][i] += p;
        marginal[i] += p;
    }
    let mut next = mixture.clone();
    let mut refitted = 0;
    for o in 0..k {
        next.gating[o] = w[o].iter().sum();
        if let Some(g) = mixture.fit(&batch.points, &w[o], settings)? {
            next.options[o].dist = g;
            refitted += 1;
        }
    }
    let total: f64 = next.gating.iter().sum();
    next.gating.iter_mut().for_each(|g| *g /= total);
    let weighted_reward = marginal.iter().zip(rewards).map(|(p, r)| p * r).sum();
    let ess = 1.0 / marginal.iter().map(|p| p * p).sum::<f64>();
    Ok((
        next,
        HiRepsStep {
            eta: sol.eta,
            xi: sol.xi,
            kl: sol.kl,
            entropy: sol.entropy,
            base_entropy,
            entropy_bound: sol.entropy_bound.unwrap_or(f64::NAN),
            relaxed: sol.entropy_regime == EntropyRegime::Relaxed,
            greedy: sol.regime == RepsRegime::Greedy,
            iterations: sol.iterations + sol.outer_iterations,
            ess,
            weighted_reward,
            refitted,
            pairs: pair.len(),
        },
    ))
}

/// What one HiREPS update computed.
struct HiRepsStep {
    eta: f64,
    xi: f64,
    kl: f64,
    entropy: f64,
    base_entropy: f64,
    entropy_bound: f64,
    relaxed: bool,
    greedy: bool,
    iterations: usize,
    ess: f64,
    weighted_reward: f64,
    refitted: usize,
    pairs: usize,
}
