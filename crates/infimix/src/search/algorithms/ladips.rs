//! `ladips`: a layered mixture search in the spirit of LaDiPS (End, Akrour,
//! Peters and Neumann, "Layered Direct Policy Search for Learning Hierarchical
//! Skills", ICRA 2017): the learning problem mirrors the policy's structure,
//! one independent bounded problem per option and a separate, bounded update of
//! the gating, so that every option stays alive. A baseline for `dp-reps`.
//!
//! The search distribution is a finite mixture of `K` Gaussian options, sampled
//! as in [`super::hireps`] (stratified: option `o` draws `N pi(o)` samples,
//! rounded). One iteration, after the responsibilities
//! `p~(o | theta_i)` of the old mixture are computed:
//!
//! 1. **Each option, its own REPS problem** over the samples it is responsible
//!    for: the base is `b_i ∝ p~(o | theta_i)` over the whole batch, and the new
//!    option maximises the expected reward subject to its own bounds
//!    `KL(p || b) <= epsilon` and `-E_p[ln p~(o | theta)] <= kappa (-E_b[ln p~(o |
//!    theta)])` (the option's share of the HiREPS entropy bound: it moves towards
//!    the samples it owns, away from its neighbours). Solved by the same dual as
//!    HiREPS ([`HiRepsDual`]) with one option: `p_i ∝ p~_io^(1 + xi_o / eta_o)
//!    exp(R_i / eta_o)`. The option is refitted by weighted maximum likelihood
//!    (thesis 3.1.3) when the effective sample size of `p` is at least
//!    `options.min_ess`.
//! 2. **The gating, separately**: the value of option `o` is `V_o = sum_i p_i R_i`
//!    under its new weights (the importance-sampling estimate of the new option's
//!    expected reward), and the gating is the REPS update of the old one,
//!    `pi'(o) ∝ pi(o) exp(V_o / eta_g)` with `KL(pi' || pi) <= gating.epsilon`,
//!    then mixed with the uniform distribution just enough that every option
//!    keeps at least `gating.floor / K`: no option can die.
//!
//! With `K = 1` this is `reps` (same samples, same weights).
//!
//! Solutions, stop reasons and randomness are those of [`super::hireps`]. What
//! the paper specifies and what was chosen here is in `docs/algorithm.md`,
//! section "LaDiPS".

use crate::error::Result;
use crate::search::algorithms::hireps::dual::{EntropyRegime, HiRepsDual};
use crate::search::algorithms::options::{
    OptionMixture, OptionRule, OptionSearch, OptionsParams, PRUNE, Told, UpdateStats,
    common_from_fields,
};
use crate::search::ask_tell::flag;
use crate::search::params::{ConvergenceParams, fraction, positive};
use serde::{Deserialize, Serialize};

/// Hyperparameters of [`Ladips`]. Every field has a default; unknown fields are
/// rejected when deserialising.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LadipsParams {
    /// The KL bound of each option's update. Default 0.5 (as `reps`).
    pub epsilon: f64,
    /// Each option's entropy bound, relative to its current value (see the
    /// module documentation). Default 0.9.
    pub kappa: f64,
    /// The options (`[algorithm.options]`: K, samples per option, starts, ...).
    pub options: OptionsParams,
    /// The gating's own update (`[algorithm.gating]`).
    pub gating: GatingParams,
    /// [`crate::search::ask_tell::StopReason::Converged`] when every option's
    /// standard deviations are below `std_tolerance` times the box width;
    /// `FlatRewards` when the last batch spans at most `reward_tolerance`.
    /// Defaults `1e-8` and 0.
    pub convergence: ConvergenceParams,
}

/// The gating's update (`[algorithm.gating]` of `ladips`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GatingParams {
    /// The KL bound of the gating's update. Default 0.1.
    pub epsilon: f64,
    /// Every option keeps a gating weight of at least `floor / K`, in `[0, 1]`.
    /// Default 0.5 (at least half the uniform share).
    pub floor: f64,
}

impl Default for GatingParams {
    fn default() -> Self {
        GatingParams {
            epsilon: 0.1,
            floor: 0.5,
        }
    }
}

impl Default for LadipsParams {
    fn default() -> Self {
        LadipsParams {
            epsilon: 0.5,
            kappa: 0.9,
            options: OptionsParams::default(),
            gating: GatingParams::default(),
            convergence: ConvergenceParams::strict(),
        }
    }
}

/// The layered mixture search (name `"ladips"`); see the module documentation.
pub type Ladips = OptionSearch<LadipsParams>;

impl OptionRule for LadipsParams {
    const NAME: &'static str = "ladips";

    common_from_fields!();

    /// The gating's KL bound positive and its floor in `[0, 1]`.
    fn check_own(&self, _d: usize) -> Result<()> {
        positive(Self::NAME, "gating.epsilon", self.gating.epsilon)?;
        fraction(Self::NAME, "gating.floor", self.gating.floor)
    }

    fn update(&self, told: &Told<'_>) -> Result<(OptionMixture, UpdateStats)> {
        let (next, step) = ladips_update(told, self)?;
        let g = &next.gating;
        let gating_entropy = -g
            .iter()
            .filter(|&&p| p > 0.0)
            .map(|p| p * p.ln())
            .sum::<f64>();
        let stats = UpdateStats {
            eta: step.mean_eta,
            kl: step.gating_kl,
            ess: step.min_ess,
            extra: vec![
                ("max_xi".into(), step.max_xi),
                ("entropy_relaxed_options".into(), step.relaxed as f64),
                ("refitted_options".into(), step.refitted as f64),
                ("gating_entropy".into(), gating_entropy),
                (
                    "min_gating".into(),
                    g.iter().copied().fold(f64::INFINITY, f64::min),
                ),
                ("weighted_reward".into(), step.weighted_reward),
                (
                    "converged".into(),
                    flag(next.converged(self.convergence.std_tolerance)),
                ),
            ],
        };
        Ok((next, stats))
    }
}

/// What one LaDiPS update computed.
#[derive(Debug, Default)]
struct LadipsStep {
    mean_eta: f64,
    max_xi: f64,
    relaxed: usize,
    refitted: usize,
    gating_kl: f64,
    weighted_reward: f64,
    min_ess: f64,
}

/// Mixes `pi` with the uniform distribution, as little as needed for every
/// entry to reach `floor / K`.
fn apply_floor(pi: &mut [f64], floor: f64) {
    let k = pi.len() as f64;
    let min = pi.iter().copied().fold(f64::INFINITY, f64::min);
    let target = floor / k;
    if min >= target || min >= 1.0 / k {
        return;
    }
    let nu = ((target - min) / (1.0 / k - min)).clamp(0.0, 1.0);
    for p in pi.iter_mut() {
        *p = (1.0 - nu) * *p + nu / k;
    }
}

fn ladips_update(told: &Told<'_>, params: &LadipsParams) -> Result<(OptionMixture, LadipsStep)> {
    let (mixture, settings, batch, rewards) = told.parts();
    let n = batch.points.len();
    let k = mixture.k();
    let lr = mixture.log_responsibilities(&batch.points);
    let ln_prune = PRUNE.ln();
    let mut next = mixture.clone();
    let mut step = LadipsStep {
        min_ess: f64::INFINITY,
        ..Default::default()
    };
    let mut values = vec![f64::NAN; k];
    let mut etas = Vec::new();
    let mut marginal = vec![0.0; n];
    for (o, value) in values.iter_mut().enumerate() {
        let col: Vec<f64> = lr.iter().map(|row| row[o]).collect();
        let m = col.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !m.is_finite() {
            continue;
        }
        let lb: Vec<f64> = col
            .iter()
            .map(|&l| {
                if l.is_finite() && l >= m + ln_prune {
                    l
                } else {
                    f64::NEG_INFINITY
                }
            })
            .collect();
        let a: Vec<f64> = lb
            .iter()
            .map(|&l| if l.is_finite() { l } else { 0.0 })
            .collect();
        let dual = HiRepsDual::new(&lb, rewards, &a)?;
        let h = dual.base_entropy();
        let sol = dual.solve(params.epsilon, Some(params.kappa * h))?;
        etas.push(sol.eta);
        step.max_xi = step.max_xi.max(sol.xi);
        if sol.entropy_regime == EntropyRegime::Relaxed {
            step.relaxed += 1;
        }
        let ess = 1.0 / sol.weights.iter().map(|p| p * p).sum::<f64>();
        step.min_ess = step.min_ess.min(ess);
        *value = sol.weights.iter().zip(rewards).map(|(p, r)| p * r).sum();
        let g = mixture.gating[o];
        for (mg, p) in marginal.iter_mut().zip(&sol.weights) {
            *mg += g * p;
        }
        if let Some(dist) = mixture.fit(&batch.points, &sol.weights, settings)? {
            next.options[o].dist = dist;
            step.refitted += 1;
        }
    }
    step.mean_eta = etas.iter().sum::<f64>() / etas.len().max(1) as f64;
    // The gating: REPS over the options with base pi and rewards V_o.
    let alive: Vec<usize> = (0..k)
        .filter(|&o| values[o].is_finite() && mixture.gating[o] > 0.0)
        .collect();
    let mut pi = vec![0.0; k];
    if !alive.is_empty() {
        let lb: Vec<f64> = alive.iter().map(|&o| mixture.gating[o].ln()).collect();
        let v: Vec<f64> = alive.iter().map(|&o| values[o]).collect();
        let zeros = vec![0.0; alive.len()];
        let sol = HiRepsDual::new(&lb, &v, &zeros)?.solve(params.gating.epsilon, None)?;
        step.gating_kl = sol.kl;
        for (&o, &p) in alive.iter().zip(&sol.weights) {
            pi[o] = p;
        }
    } else {
        pi = mixture.gating.clone();
    }
    apply_floor(&mut pi, params.gating.floor);
    let total: f64 = pi.iter().sum();
    pi.iter_mut().for_each(|p| *p /= total);
    next.gating = pi;
    let mt: f64 = marginal.iter().sum();
    step.weighted_reward = if mt > 0.0 {
        marginal
            .iter()
            .zip(rewards)
            .map(|(p, r)| p * r)
            .sum::<f64>()
            / mt
    } else {
        f64::NAN
    };
    Ok((next, step))
}
